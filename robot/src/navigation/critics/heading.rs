//! Heading to goal (the paper's `head`): 1 − |heading error| / π at the trajectory's end pose.

use super::{Candidate, Critic, Scene};
use terrapn_core::geometry::normalize_angle;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingParams {
    /// Weight α.
    pub weight: f64,
}

/// Prepared with the bearing it aims at this cycle (the goal's, or a point along the route).
#[derive(Default)]
pub struct Heading {
    direction: f64,
}

impl<'a> Critic<'a> for Heading {
    fn name(&self) -> &'static str {
        "heading"
    }

    fn prepare(&mut self, scene: &Scene<'a>) {
        self.direction = scene.goal.direction;
    }

    fn score(&mut self, c: &Candidate) -> f64 {
        let end = c.trajectory.last().copied().unwrap_or_default();
        let error = normalize_angle(self.direction - end.theta).abs();
        1.0 - error / std::f64::consts::PI
    }
}
