use super::{Check, ConfigError, Validate};
use serde::Deserialize;
use std::f64::consts::FRAC_PI_2;

/// `navigation.toml`: the DWA / TerraPN planner and the control loop.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavigationConfig {
    /// Control-loop rate (Hz): image → cost map → DWA → command.
    pub control_rate_hz: f64,
    /// Trajectory steps s_num.
    pub s_num: u32,
    /// Step Δt between trajectory points (s).
    pub dt: f64,
    /// Weight α of the heading term.
    pub alpha: f64,
    /// Weight β of the obstacle-distance term.
    pub beta: f64,
    /// Weight γ of the velocity term.
    pub gamma: f64,
    /// Weight δ of the surface-cost term (0 turns TerraPN into plain DWA's objective).
    pub delta: f64,
    /// Velocity samples across the dynamic window.
    pub v_samples: u32,
    pub omega_samples: u32,
    /// Cost given to trajectory points outside the image, in [0, π/2].
    pub out_of_image_cost: f64,
    /// Score each candidate's surface cost at that candidate's own speed (beyond the paper).
    pub velocity_conditioned_cost: bool,
    /// Smallest τ = cos C̄ (0 would let costly ground pin a stopped robot for good).
    pub tau_min: f64,
    /// Within this distance of the goal δ fades to 0 (m; 0 turns the fade off).
    pub goal_fade_m: f64,
    /// Extra clearance kept around the footprint (m).
    pub safety_margin: f64,
    /// A sensor older than this many control periods makes the watchdog stop the robot.
    pub stale_after_periods: f64,
}

impl Validate for NavigationConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range_open_low("control_rate_hz", self.control_rate_hz, 0.0, 100.0)?;
        c.int_range("s_num", self.s_num.into(), 2, 200)?;
        c.range_open_low("dt", self.dt, 0.0, 2.0)?;
        c.range("alpha", self.alpha, 0.0, 1e3)?;
        c.range("beta", self.beta, 0.0, 1e3)?;
        c.range("gamma", self.gamma, 0.0, 1e3)?;
        c.range("delta", self.delta, 0.0, 1e4)?;
        c.int_range("v_samples", self.v_samples.into(), 2, 200)?;
        c.int_range("omega_samples", self.omega_samples.into(), 2, 400)?;
        c.range("out_of_image_cost", self.out_of_image_cost, 0.0, FRAC_PI_2)?;
        c.range("safety_margin", self.safety_margin, 0.0, 2.0)?;
        c.range("tau_min", self.tau_min, 0.0, 1.0)?;
        c.range("goal_fade_m", self.goal_fade_m, 0.0, 100.0)?;
        c.range("stale_after_periods", self.stale_after_periods, 1.0, 100.0)
    }
}
