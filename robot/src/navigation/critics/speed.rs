//! Speed (the paper's `vel`): v / v_max.

use super::{Candidate, Critic, Scene};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedParams {
    /// Weight γ.
    pub weight: f64,
    /// The speed that scores 1 (m/s).
    pub v_max: f64,
}

pub struct Speed(pub SpeedParams);

impl<'a> Critic<'a> for Speed {
    fn name(&self) -> &'static str {
        "speed"
    }

    fn prepare(&mut self, _scene: &Scene<'a>) {}

    fn score(&mut self, c: &Candidate) -> f64 {
        (c.v / self.0.v_max).clamp(0.0, 1.0)
    }
}
