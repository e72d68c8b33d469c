//! Path to goal (DWB's goal-distance critic over a global cost-to-go): ranks candidates by the total
//! cost of reaching the goal through them, J = (cost of driving the candidate's arc) + C(arc end),
//! against C(robot), the cost of the best route from here (read once per cycle, in
//! [`Critic::prepare`]). The arc's own cost reads the same ground as `sur` (the candidate's wheel
//! tracks: the camera's view, then the remembered map) at the global layer's rate ([`metre_cost`]),
//! so the near field is judged at the camera's resolution and the far field by the layer. Score
//! 1 − (J − C(robot)) / (2 · arc length), clamped to [0, 1]: 1 on the best route, 0 for an arc that
//! wastes twice its length (or ends off the layer). Without a global layer every candidate scores
//! the same (0.5).
//!
//! An arc the footprint cannot follow to its end (blocked within the clearance horizon) is judged
//! up to where it is blocked, and the rest of its length counts as driven for nothing: reading the
//! cost-to-go at an end beyond a wall credited an arc through the wall with the route on its far
//! side, and a robot whose every arc is blocked stood still beside the wall scoring 1.

use super::{Candidate, CostToGo, Critic, Scene};
use crate::navigation::ground::metre_cost;
use terrapn_core::geometry::Pose2;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathParams {
    pub weight: f64,
    /// The global layer's unknown-ground cost (rad), for the arc's own cost.
    pub unknown_cost: f64,
    /// The global layer's smallest τ, so the arc is priced at the layer's rate.
    pub tau_min: f64,
}

pub struct PathProgress<'a> {
    p: PathParams,
    path: Option<&'a dyn CostToGo>,
    /// C(robot): the cost-to-go where every candidate starts.
    at_robot: Option<f64>,
}

impl PathProgress<'_> {
    pub fn new(p: PathParams) -> Self {
        Self {
            p,
            path: None,
            at_robot: None,
        }
    }
}

/// How many of the arc's points the footprint reaches: all of them unless the candidate is blocked
/// within the clearance horizon, else those up to its free distance.
fn reachable_points(c: &Candidate) -> usize {
    if !c.blocked {
        return c.arc.len();
    }
    let mut length = 0.0;
    for (k, w) in c.arc.windows(2).enumerate() {
        length += (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
        if length > c.free_distance + 1e-9 {
            return k + 1;
        }
    }
    c.arc.len()
}

/// Length of an arc (m).
fn length(arc: &[Pose2]) -> f64 {
    arc.windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum()
}

/// Cost of driving the candidate's first `points` arc points, in metres of free ground.
fn arc_cost(c: &Candidate, points: usize, p: &PathParams) -> f64 {
    let mut cost = 0.0;
    for (w, tracks) in c.arc[..points].windows(2).zip(c.tracks.iter().skip(1)) {
        let seg = (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
        let ground: f64 = tracks.iter().map(|t| t.unwrap_or(p.unknown_cost)).sum::<f64>() / 2.0;
        cost += seg * metre_cost(ground, p.tau_min);
    }
    cost
}

impl<'a> Critic<'a> for PathProgress<'a> {
    fn name(&self) -> &'static str {
        "path"
    }

    fn prepare(&mut self, scene: &Scene<'a>) {
        self.path = scene.path;
        // Every candidate's judged ground starts at the robot.
        self.at_robot = scene.path.and_then(|path| path.at(0.0, 0.0));
    }

    fn score(&mut self, c: &Candidate) -> f64 {
        let Some(path) = self.path else { return 0.5 };
        let full = length(&c.arc);
        let points = reachable_points(c);
        let reached = &c.arc[..points];
        let Some(end) = reached.last() else {
            return 0.5;
        };
        if full < 1e-6 {
            return 0.5;
        }
        let cost = arc_cost(c, points, &self.p);
        let wasted = full - length(reached);
        match (self.at_robot, path.at(end.x, end.y)) {
            (Some(c0), Some(c1)) => 1.0 - ((cost + c1 - c0 + wasted) / (2.0 * full)).clamp(0.0, 1.0),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::critics::Course;
    use crate::navigation::goal::Goal;

    /// A route straight ahead: the cost-to-go is 10 m less the distance along x.
    struct Ahead;
    impl CostToGo for Ahead {
        fn at(&self, x: f64, _y: f64) -> Option<f64> {
            Some(10.0 - x)
        }
    }

    /// Straight ahead on free ground (cost 0): 15 steps of 0.15 m, 2.25 m, blocked after
    /// `free_distance` when that is under the 2 m clearance horizon.
    fn straight(free_distance: f64) -> Candidate {
        let arc: Vec<Pose2> = (0..=15)
            .map(|i| Pose2::new(0.15 * f64::from(i), 0.0, 0.0))
            .collect();
        Candidate {
            v: 0.0,
            omega: 0.0,
            trajectory: vec![Pose2::default(); 16],
            course: Course::Arc { curvature: 0.0 },
            tracks: vec![[Some(0.0), Some(0.0)]; arc.len()],
            arc,
            free_distance,
            blocked: free_distance < 2.0,
        }
    }

    fn prepared<'a>(path: &'a dyn CostToGo) -> PathProgress<'a> {
        let mut critic = PathProgress::new(PathParams {
            weight: 1.0,
            unknown_cost: 0.6,
            tau_min: 0.1,
        });
        critic.prepare(&Scene {
            goal: Goal::at(10.0, 0.0),
            points: &[],
            path: Some(path),
        });
        critic
    }

    #[test]
    fn an_arc_blocked_by_a_wall_gets_no_credit_for_the_route_beyond_it() {
        let mut critic = prepared(&Ahead);
        let full = 2.25;
        // Free over the whole clearance horizon (2 m): on the best route, score 1.
        let free = critic.score(&straight(2.0));
        assert!((free - 1.0).abs() < 1e-9, "{free}");
        // Blocked at once: no progress, the whole arc wasted, 1 − 2.25 / (2 × 2.25) = 0.5. Read at
        // the arc's end (beyond the wall) it scored 1, as high as the free arc.
        let blocked = critic.score(&straight(0.0));
        assert!((blocked - 0.5).abs() < 1e-9, "{blocked}");
        // Blocked after 1.05 m (seven steps): progress 1.05 m at its cost, the other 1.2 m wasted:
        // 1 − 1.2 / 4.5.
        let partway = critic.score(&straight(1.05));
        assert!(
            (partway - (1.0 - (full - 1.05) / (2.0 * full))).abs() < 1e-9,
            "{partway}"
        );
    }

    #[test]
    fn costly_ground_under_the_tracks_is_paid_for_at_the_layers_rate() {
        let mut critic = prepared(&Ahead);
        // Both tracks at cost c everywhere: one metre there costs 1 / cos(c) metres of free ground
        // (cos 0.8 is above τ_min), so the 2.25 m arc costs 2.25 / cos(c), makes 2.25 m of
        // progress, and J − C(robot) = 2.25 · (1 / cos(c) − 1); one track unknown (0.6) and the other
        // at 1.0 average to 0.8 as well.
        let c: f64 = 0.8;
        let mut costly = straight(2.0);
        costly.tracks = vec![[Some(c), Some(c)]; costly.arc.len()];
        let expected = 1.0 - 2.25 * (1.0 / c.cos() - 1.0) / 4.5;
        let got = critic.score(&costly);
        assert!((got - expected).abs() < 1e-9, "{got} vs {expected}");
        assert!(got < critic.score(&straight(2.0)));
        let mut mixed = straight(2.0);
        mixed.tracks = vec![[None, Some(1.0)]; mixed.arc.len()];
        let got = critic.score(&mixed);
        assert!((got - expected).abs() < 1e-9, "{got} vs {expected}");
    }
}
