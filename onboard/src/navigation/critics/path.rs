//! Path to goal (DWB's goal-distance critic over a global cost-to-go): ranks candidates by the total
//! cost of reaching the goal through them, J = (cost of driving the candidate's arc) + C(arc end),
//! against C(robot), the cost of the best route from here. The arc's own cost reads the same ground
//! as `sur` (the wheel tracks: the camera's view, then the remembered map) at the global layer's
//! rate ([`metre_cost`]), so the near field is judged at the camera's resolution and the far field by
//! the layer. Score 1 − (J − C(robot)) / (2 · arc length), clamped to
//! [0, 1]: 1 on the best route, 0 for an arc that wastes twice its length (or ends off the layer).
//! Without a global layer every candidate scores the same (0.5).

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;
use crate::navigation::ground::metre_cost;

pub struct PathProgress;

/// Cost of driving the arc, in metres of free ground.
fn arc_cost(c: &Candidate, scene: &Scene, p: &DwaParams) -> (f64, f64) {
    let v = if p.velocity_conditioned { c.v } else { scene.v_now };
    let (mut cost, mut length) = (0.0, 0.0);
    for w in c.arc.windows(2) {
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
        length += seg;
    }
    (cost, length)
}

impl Critic for PathProgress {
    fn name(&self) -> &'static str {
        "path"
    }

    fn score(&self, c: &Candidate, scene: &Scene, p: &DwaParams) -> f64 {
        let Some(path) = scene.path else { return 0.5 };
        let (Some(first), Some(end)) = (c.arc.first(), c.arc.last()) else {
            return 0.5;
        };
        let (cost, length) = arc_cost(c, scene, p);
        if length < 1e-6 {
            return 0.5;
        }
        match (path.at(first.x, first.y), path.at(end.x, end.y)) {
            (Some(c0), Some(c1)) => 1.0 - ((cost + c1 - c0) / (2.0 * length)).clamp(0.0, 1.0),
            _ => 0.0,
        }
    }
}
