//! Path to goal (DWB's goal-distance critic over a global cost-to-go): ranks candidates by the total
//! cost of reaching the goal through them, J = (cost of driving the candidate's arc) + C(arc end),
//! against C(robot), the cost of the best route from here. The arc's own cost reads the same ground
//! as `sur` (the wheel tracks: the camera's view, then the remembered map) at the global layer's
//! rate ([`metre_cost`]), so the near field is judged at the camera's resolution and the far field by
//! the layer. Score 1 − (J − C(robot)) / (2 · arc length), clamped to
//! [0, 1]: 1 on the best route, 0 for an arc that wastes twice its length (or ends off the layer).
//! Without a global layer every candidate scores the same (0.5).
//!
//! An arc the footprint cannot follow to its end (blocked within the clearance horizon) is judged
//! up to where it is blocked, and the rest of its length counts as driven for nothing: reading the
//! cost-to-go at an end beyond a wall credited an arc through the wall with the route on its far
//! side, and a robot whose every arc is blocked stood still beside the wall scoring 1.

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;
use crate::navigation::ground::metre_cost;
use terrapn_core::geometry::Pose2;

pub struct PathProgress;

/// How many of the arc's points the footprint reaches: all of them unless the candidate is blocked
/// within the clearance horizon, else those up to its free distance.
fn reachable_points(c: &Candidate, p: &DwaParams) -> usize {
    if c.free_distance >= p.clearance_horizon - 1e-9 {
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

/// Cost of driving `arc`, in metres of free ground.
fn arc_cost(arc: &[Pose2], c: &Candidate, scene: &Scene, p: &DwaParams) -> f64 {
    let v = if p.velocity_conditioned { c.v } else { scene.v_now };
    let mut cost = 0.0;
    for w in arc.windows(2) {
        let seg = (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
        let ground: f64 = [p.track_half, -p.track_half]
            .iter()
            .map(|&side| {
                let (x, y) = w[1].transform_point(0.0, side);
                scene.ground.cost(x, y, v).unwrap_or(p.path_unknown_cost)
            })
            .sum::<f64>()
            / 2.0;
        cost += seg * metre_cost(ground, p.tau_min);
    }
    cost
}

impl Critic for PathProgress {
    fn name(&self) -> &'static str {
        "path"
    }

    fn score(&self, c: &Candidate, scene: &Scene, p: &DwaParams) -> f64 {
        let Some(path) = scene.path else { return 0.5 };
        let full = length(&c.arc);
        let reached = &c.arc[..reachable_points(c, p)];
        let (Some(first), Some(end)) = (reached.first(), reached.last()) else {
            return 0.5;
        };
        if full < 1e-6 {
            return 0.5;
        }
        let cost = arc_cost(reached, c, scene, p);
        let wasted = full - length(reached);
        match (path.at(first.x, first.y), path.at(end.x, end.y)) {
            (Some(c0), Some(c1)) => 1.0 - ((cost + c1 - c0 + wasted) / (2.0 * full)).clamp(0.0, 1.0),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::critics::CostToGo;
    use crate::navigation::dwa::{ground_arc, rollout, tests::params, Goal};
    use crate::navigation::ground::FlatGround;

    /// A route straight ahead: the cost-to-go is 10 m less the distance along x.
    struct Ahead;
    impl CostToGo for Ahead {
        fn at(&self, x: f64, _y: f64) -> Option<f64> {
            Some(10.0 - x)
        }
    }

    fn straight(free_distance: f64) -> Candidate {
        let p = params();
        Candidate {
            v: 0.0,
            omega: 0.0,
            trajectory: rollout(0.0, 0.0, p.s_num, p.dt),
            arc: ground_arc(0.0, 0.0, f64::INFINITY, &p),
            free_distance,
            free_distance_wide: free_distance,
        }
    }

    #[test]
    fn an_arc_blocked_by_a_wall_gets_no_credit_for_the_route_beyond_it() {
        let p = params();
        let scene = Scene {
            goal: Goal::at(10.0, 0.0),
            ground: &FlatGround,
            path: Some(&Ahead),
            v_now: 0.0,
        };
        // The judged arc: 15 steps of 0.15 m (v_max 0.6 × 15 × 0.25 s = 2.25 m) on free ground.
        let full = 2.25;
        // Free over the whole clearance horizon (2 m): on the best route, score 1.
        let free = PathProgress.score(&straight(2.0), &scene, &p);
        assert!((free - 1.0).abs() < 1e-9, "{free}");
        // Blocked at once: no progress, the whole arc wasted, 1 − 2.25 / (2 × 2.25) = 0.5. Read at
        // the arc's end (beyond the wall) it scored 1, as high as the free arc.
        let blocked = PathProgress.score(&straight(0.0), &scene, &p);
        assert!((blocked - 0.5).abs() < 1e-9, "{blocked}");
        // Blocked after 1.05 m (seven steps): progress 1.05 m at its cost, the other 1.2 m wasted:
        // 1 − 1.2 / 4.5.
        let partway = PathProgress.score(&straight(1.05), &scene, &p);
        assert!(
            (partway - (1.0 - (full - 1.05) / (2.0 * full))).abs() < 1e-9,
            "{partway}"
        );
    }
}
