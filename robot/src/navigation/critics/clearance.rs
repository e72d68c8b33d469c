//! Clearance (the paper's `dist`): the free distance along the candidate's arc over
//! `clearance_horizon_m`, capped at 1. It is taken along the arc's curvature, not along the
//! time-sampled trajectory, so it does not depend on speed: a slow candidate covers less ground in
//! the horizon, and scoring that as "clearer" made standing still the safest choice near any
//! obstacle (Fox et al. 1997 define `dist` on the curvature for this reason). Half of the score is
//! the free distance of the footprint grown by `clearance_buffer`, so an arc that grazes an obstacle
//! scores below one that passes it wide: along the arc alone both are "free" and the fastest graze wins.

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;

pub struct Clearance;

impl Critic for Clearance {
    fn name(&self) -> &'static str {
        "clearance"
    }

    fn score(&self, c: &Candidate, _scene: &Scene, p: &DwaParams) -> f64 {
        let part = |d: f64| (d / p.clearance_horizon).clamp(0.0, 1.0);
        0.5 * (part(c.free_distance) + part(c.free_distance_wide))
    }
}
