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
    /// Heights of neighbouring surfaces blend over about twice this distance (m). Real ground has no
    /// centimetre steps where grass meets concrete; independent height fields would make one.
    pub height_blend_m: f64,
    /// Length of the tyre's contact patch (m): the tyre envelops bumps shorter than this, so a wheel
    /// feels the height field averaged over it, not at one point.
    pub tyre_contact_length_m: f64,
    /// Time constant with which the body's velocity follows the wheels' (s): slip builds up through
    /// the tyre's deformation, not in one physics tick.
    pub slip_relaxation_s: f64,
    /// Natural frequency (Hz) and damping ratio of the body bouncing on its tyres over rigid ground;
    /// soft ground adds its surface's `ground_damping`.
    pub body_vertical_hz: f64,
    pub body_vertical_damping: f64,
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
        c.range("tile_brightness_jitter", self.tile_brightness_jitter, 0.0, 0.5)?;
        c.range("height_blend_m", self.height_blend_m, self.surface_raster, 2.0)?;
        c.range("tyre_contact_length_m", self.tyre_contact_length_m, 0.0, 0.5)?;
        c.range_open_low("slip_relaxation_s", self.slip_relaxation_s, 0.0, 2.0)?;
        // The body's bounce must be resolved by the physics ticks (≤ physics_hz / 8) to stay stable.
        c.rule(
            "body_vertical_hz",
            self.body_vertical_hz,
            self.body_vertical_hz > 0.5 && self.body_vertical_hz <= self.physics_hz / 8.0,
            format!("(0.5, physics_hz / 8 = {}]", self.physics_hz / 8.0),
        )?;
        c.range("body_vertical_damping", self.body_vertical_damping, 0.0, 2.0)
    }
}
