//! Goal distance on the final approach (nav2 DWB's GoalDist, over the time-sampled trajectory):
//! within `range` of the goal, 1 − (distance from the trajectory's end to the goal) / (the robot's
//! distance now): 0 for standing still, 1 for a trajectory that ends on the goal; farther out every
//! candidate scores the same 0.5. The other critics judge a candidate's course over a fixed length,
//! not how far along it the robot gets, so near the goal standing still scored as well as driving
//! on (only the speed critic, γ = 0.1, told them apart): a robot beside a goal on rocks stood or
//! circled there until its time ran out.

use super::{Candidate, Critic, Scene};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalDistanceParams {
    pub weight: f64,
    /// The final approach (m): the critic judges within this distance of the goal.
    pub range: f64,
}

pub struct GoalDistance {
    p: GoalDistanceParams,
    /// The goal in the robot frame and its distance, on the final approach.
    goal: Option<((f64, f64), f64)>,
}

impl GoalDistance {
    pub fn new(p: GoalDistanceParams) -> Self {
        Self { p, goal: None }
    }
}

impl<'a> Critic<'a> for GoalDistance {
    fn name(&self) -> &'static str {
        "goal_distance"
    }

    fn prepare(&mut self, scene: &Scene<'a>) {
        let g = scene.goal;
        self.goal = g
            .point
            .filter(|_| g.distance <= self.p.range && g.distance > 1e-6)
            .map(|p| (p, g.distance));
    }

    fn score(&mut self, c: &Candidate) -> f64 {
        let Some(((gx, gy), now)) = self.goal else {
            return 0.5;
        };
        let end = c.trajectory.last().copied().unwrap_or_default();
        (1.0 - (gx - end.x).hypot(gy - end.y) / now).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::critics::Course;
    use crate::navigation::goal::Goal;
    use terrapn_core::geometry::Pose2;

    fn ending_at(x: f64, y: f64) -> Candidate {
        Candidate {
            v: 0.1,
            omega: 0.0,
            trajectory: vec![Pose2::default(), Pose2::new(x, y, 0.0)],
            course: Course::Arc { curvature: 0.0 },
            arc: Vec::new(),
            tracks: Vec::new(),
            free_distance: 2.0,
            blocked: false,
        }
    }

    fn score(goal: Goal, c: &Candidate) -> f64 {
        let mut g = GoalDistance::new(GoalDistanceParams {
            weight: 1.0,
            range: 2.0,
        });
        g.prepare(&Scene {
            goal,
            points: &[],
            path: None,
        });
        g.score(c)
    }

    /// The goal 1 m ahead. Standing: 1 − 1/1 = 0; ending 0.6 m ahead: 1 − 0.4 = 0.6; ending at
    /// (0.6, 0.3): 1 − √(0.16 + 0.09) = 0.5; on the goal: 1. A goal 3 m off (beyond the 2 m
    /// approach) or a bare direction: 0.5 for all.
    #[test]
    fn on_the_final_approach_getting_closer_scores_higher() {
        let goal = Goal::at(1.0, 0.0);
        assert_eq!(score(goal, &ending_at(0.0, 0.0)), 0.0);
        assert!((score(goal, &ending_at(0.6, 0.0)) - 0.6).abs() < 1e-12);
        assert!((score(goal, &ending_at(0.6, 0.3)) - 0.5).abs() < 1e-12);
        assert_eq!(score(goal, &ending_at(1.0, 0.0)), 1.0);
        assert_eq!(score(Goal::at(3.0, 0.0), &ending_at(0.0, 0.0)), 0.5);
        assert_eq!(score(Goal::toward(0.0), &ending_at(0.0, 0.0)), 0.5);
    }
}
