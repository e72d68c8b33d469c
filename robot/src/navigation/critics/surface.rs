//! Surface (TerraPN's `sur`): the mean cost of the ground under the two wheel tracks along the
//! candidate's arc, over π/2. The centre line alone would let the wheels ride on a rock edge the
//! centre passes beside. Ground no layer knows costs `unknown_cost`. Scored as 1 − sur.

use super::{Candidate, Critic, Scene};
use std::f64::consts::FRAC_PI_2;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// Weight δ (TerraPN only).
    pub weight: f64,
    /// Cost of ground no layer knows (the config's `out_of_image_cost`), in [0, π/2].
    pub unknown_cost: f64,
}

pub struct Surface(pub SurfaceParams);

/// sur in [0, 1] of the ground under a candidate's tracks (the planner reports it for every method,
/// so TerraPN and DWA can be compared).
pub fn sur(tracks: &[[Option<f64>; 2]], unknown_cost: f64) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for point in tracks {
        for cost in point {
            sum += cost.unwrap_or(unknown_cost);
            n += 1;
        }
    }
    (sum / n.max(1) as f64 / FRAC_PI_2).clamp(0.0, 1.0)
}

impl<'a> Critic<'a> for Surface {
    fn name(&self) -> &'static str {
        "surface"
    }

    fn prepare(&mut self, _scene: &Scene<'a>) {}

    fn score(&mut self, c: &Candidate) -> f64 {
        1.0 - sur(&c.tracks, self.0.unknown_cost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sur_is_the_mean_of_both_tracks_over_half_pi_with_unknown_ground_at_its_price() {
        // Four track samples: 0.2, 0.4, unknown (priced 1.0), 0.6 → mean 0.55, over π/2.
        let tracks = [[Some(0.2), Some(0.4)], [None, Some(0.6)]];
        let expected = 0.55 / FRAC_PI_2;
        assert!((sur(&tracks, 1.0) - expected).abs() < 1e-12);
        // Costs above π/2 saturate at 1.
        assert_eq!(sur(&[[Some(3.0), Some(3.0)]], 0.0), 1.0);
    }
}
