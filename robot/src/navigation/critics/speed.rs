//! Speed (the paper's `vel`): v / v_max.

use super::{Candidate, Critic, Scene};
use crate::navigation::dwa::DwaParams;

pub struct Speed;

impl Critic for Speed {
    fn name(&self) -> &'static str {
        "speed"
    }

    fn score(&self, c: &Candidate, _scene: &Scene, p: &DwaParams) -> f64 {
        (c.v / p.v_max).clamp(0.0, 1.0)
    }
}
