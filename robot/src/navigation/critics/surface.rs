//! Surface (TerraPN's `sur`): the mean cost of the ground under the two wheel tracks along the
//! candidate's arc, over π/2. The centre line alone would let the wheels ride on a rock edge the
//! centre passes beside. Ground no layer knows costs `out_of_image_cost`. Scored as 1 − sur.

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;
use std::f64::consts::FRAC_PI_2;

pub struct Surface;

/// sur in [0, 1] of a candidate (reported for every method, so TerraPN and DWA can be compared).
pub fn sur(c: &Candidate, scene: &Scene, p: &DwaParams) -> f64 {
    let v = if p.velocity_conditioned { c.v } else { scene.v_now };
    let mut sum = 0.0;
    let mut n = 0usize;
    for pose in &c.arc {
        for side in [p.track_half, -p.track_half] {
            let (x, y) = pose.transform_point(0.0, side);
            sum += scene.ground.cost(x, y, v).unwrap_or(p.out_of_image_cost);
            n += 1;
        }
    }
    (sum / n.max(1) as f64 / FRAC_PI_2).clamp(0.0, 1.0)
}

impl Critic for Surface {
    fn name(&self) -> &'static str {
        "surface"
    }

    fn score(&self, c: &Candidate, scene: &Scene, p: &DwaParams) -> f64 {
        1.0 - sur(c, scene, p)
    }
}
