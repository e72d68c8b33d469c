use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `sim.toml`: how the simulator integrates and renders. Not read on a real robot.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Physics rate (Hz). Sensors fire on the physics tick nearest their own schedule.
    pub physics_hz: f64,
    /// Cell size of the precomputed surface raster (m). Surface boundaries are this sharp.
    pub surface_raster: f64,
    /// Texels per metre of the ground photographs (one tile covers 1 m).
    pub tile_metres: f64,
    /// Lowest and highest spatial frequency (cycles/m) of the road profile.
    pub profile_min_frequency: f64,
    pub profile_max_frequency: f64,
    /// Beyond this distance the ground fades into haze (m).
    pub haze_distance: f64,
    /// Strength of the per-tile brightness variation (0 = none).
    pub tile_brightness_jitter: f64,
}

impl Validate for SimConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range("physics_hz", self.physics_hz, 50.0, 5000.0)?;
        c.range("surface_raster", self.surface_raster, 0.005, 0.5)?;
        c.range("tile_metres", self.tile_metres, 0.1, 10.0)?;
        c.range_open_low("profile_min_frequency", self.profile_min_frequency, 0.0, 10.0)?;
        c.rule(
            "profile_max_frequency",
            self.profile_max_frequency,
            self.profile_max_frequency > self.profile_min_frequency && self.profile_max_frequency <= 100.0,
            format!("({}, 100]", self.profile_min_frequency),
        )?;
        c.range("haze_distance", self.haze_distance, 1.0, 1000.0)?;
        c.range("tile_brightness_jitter", self.tile_brightness_jitter, 0.0, 0.5)
    }
}
