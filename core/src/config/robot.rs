use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `robot.toml`: a Husky-like differential-drive robot.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    pub name: String,
    /// Linear speed limit (m/s). The paper ran at 0.6.
    pub v_max: f64,
    /// Yaw-rate limit (rad/s).
    pub omega_max: f64,
    /// v̇_max (m/s²).
    pub accel_max: f64,
    /// ω̇_max (rad/s²).
    pub omega_accel_max: f64,
    /// Distance between the left and right wheel centres (m).
    pub track_width: f64,
    /// Distance between front and rear axles (m).
    pub wheel_base: f64,
    pub wheel_radius: f64,
    pub footprint: Footprint,
}

/// Rectangle centred on the robot's origin, x forward.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Footprint {
    pub length: f64,
    pub width: f64,
}

impl Validate for RobotConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.rule(
            "name",
            &self.name,
            !self.name.trim().is_empty(),
            "a non-empty name",
        )?;
        c.range_open_low("v_max", self.v_max, 0.0, 5.0)?;
        c.range_open_low("omega_max", self.omega_max, 0.0, 6.0)?;
        c.range_open_low("accel_max", self.accel_max, 0.0, 20.0)?;
        c.range_open_low("omega_accel_max", self.omega_accel_max, 0.0, 40.0)?;
        c.range_open_low("track_width", self.track_width, 0.0, 3.0)?;
        c.range_open_low("wheel_base", self.wheel_base, 0.0, 3.0)?;
        c.range_open_low("wheel_radius", self.wheel_radius, 0.0, 1.0)?;
        c.range_open_low("footprint.length", self.footprint.length, 0.0, 5.0)?;
        c.range_open_low("footprint.width", self.footprint.width, 0.0, 5.0)?;
        c.rule(
            "footprint.width",
            self.footprint.width,
            self.footprint.width >= self.track_width,
            format!("at least track_width ({})", self.track_width),
        )
    }
}
