//! What the weights take from the robots' own config, not from `trainer.toml`.
//!
//! The network's velocity input is scaled by the robot's limits, and the slip term reads the
//! odometry error over the interval the robot's labeller used: both are facts of the robots that
//! made the samples. A provisioned fleet gives the trainer the same `robot.toml` and
//! `labels.toml` as its robots (`provision` copies one folder into each).

use terrapn_core::config::{ConfigSet, TrainerConfig};
use terrapn_protocol::SlipCostParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotFacts {
    /// The velocity input is (v / velocity_scale[0], ω / velocity_scale[1]): `robot.toml`'s
    /// `v_max` and `omega_max`.
    pub velocity_scale: [f32; 2],
    /// `labels.toml: odometry_window_s`: the interval each label's d_error spans.
    pub odometry_window_s: f32,
    /// `labels.toml: stuck_min_wheel_m`: below this much commanded travel over a window the robot
    /// is not judged stuck, nor is its slip priced.
    pub min_travel_m: f32,
}

impl RobotFacts {
    pub fn from_config(config: &ConfigSet) -> Self {
        Self {
            velocity_scale: [config.robot.v_max as f32, config.robot.omega_max as f32],
            odometry_window_s: config.labels.odometry_window_s as f32,
            min_travel_m: config.labels.stuck_min_wheel_m as f32,
        }
    }

    /// The slip term the weights ship: this robot's window and least travel, `trainer.toml`'s
    /// ramp; off when `slip_cost_full` is 0.
    pub fn slip(&self, config: &TrainerConfig) -> SlipCostParams {
        if config.slip_cost_full <= 0.0 {
            return SlipCostParams::default();
        }
        SlipCostParams {
            window_s: self.odometry_window_s,
            min_travel_m: self.min_travel_m,
            from: config.slip_cost_from as f32,
            full: config.slip_cost_full as f32,
        }
    }
}

#[cfg(test)]
impl RobotFacts {
    /// The facts of the shipped `config/` folder, read from it (not restated here).
    pub fn shipped() -> Self {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        Self::from_config(&ConfigSet::load(&dir).expect("the shipped config"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slip_term_takes_the_robots_window_and_the_trainers_ramp() {
        let mut config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("the shipped config");
        config.labels.odometry_window_s = 0.8;
        config.labels.stuck_min_wheel_m = 0.1;
        config.trainer.slip_cost_from = 0.3;
        config.trainer.slip_cost_full = 0.6;
        let facts = RobotFacts::from_config(&config);
        assert_eq!(
            facts.velocity_scale,
            [config.robot.v_max as f32, config.robot.omega_max as f32]
        );
        let slip = facts.slip(&config.trainer);
        assert_eq!(
            (slip.window_s, slip.min_travel_m, slip.from, slip.full),
            (0.8, 0.1, 0.3, 0.6)
        );
        config.trainer.slip_cost_full = 0.0;
        assert_eq!(
            facts.slip(&config.trainer),
            SlipCostParams::default(),
            "0 turns it off"
        );
    }
}
