//! Heading to goal (the paper's `head`): 1 − |heading error| / π at the trajectory's end pose.

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;
use terrapn_core::geometry::normalize_angle;

pub struct Heading;

impl Critic for Heading {
    fn name(&self) -> &'static str {
        "heading"
    }

    fn score(&self, c: &Candidate, scene: &Scene, _p: &DwaParams) -> f64 {
        let end = c.trajectory.last().copied().unwrap_or_default();
        let error = normalize_angle(scene.goal.direction - end.theta).abs();
        1.0 - error / std::f64::consts::PI
    }
}
