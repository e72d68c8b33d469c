use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `surfaces.toml`: every ground surface the simulator knows, with its look and its physics.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfacesConfig {
    #[serde(rename = "surface")]
    pub surfaces: Vec<SurfaceConfig>,
}

/// One surface. The physical parameters are chosen so that the properties the paper's labels measure
/// (bumpiness, traction, deformability) each have their own knob.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceConfig {
    pub name: String,
    /// Whether the training world contains it. Untrained surfaces test generalisation.
    pub trained: bool,
    /// Folder of ground photographs, relative to the config folder.
    pub texture_dir: String,
    /// Road-profile roughness: the displacement PSD G_d(n0) at n0 = 0.1 cycles/m (m³), as in ISO 8608
    /// (class A ≤ 32e-6, B ≤ 128e-6, C ≤ 512e-6, D ≤ 2048e-6, E ≤ 8192e-6). The profile falls as n⁻².
    pub roughness_gd: f64,
    /// Fraction of the motors' acceleration the ground can transmit (1 = full grip).
    pub traction: f64,
    /// Steady longitudinal slip while driving straight (0 = none, 1 = wheels spin in place).
    pub slip: f64,
    /// Extra longitudinal slip at full acceleration.
    pub accel_slip: f64,
    /// Fraction of the wheels' yaw rate lost to skid while turning.
    pub turn_slip: f64,
    /// How fast the wheels sink when driven above `stuck_speed` (0 = rigid ground).
    pub deformability: f64,
    /// Speed above which a deformable surface builds sinkage (m/s).
    pub stuck_speed: f64,
    /// Seconds of driving above `stuck_speed` before the robot is stuck for good.
    pub stuck_time: f64,
    /// Damping ratio the ground adds to the body's bounce (0 = rigid). Soft ground stops the body ringing
    /// near its natural frequency; far above it a damper transmits more, as the textbook says.
    pub ground_damping: f64,
}

impl SurfacesConfig {
    pub fn find(&self, name: &str) -> Option<(usize, &SurfaceConfig)> {
        self.surfaces.iter().enumerate().find(|(_, s)| s.name == name)
    }

    pub fn names(&self) -> Vec<&str> {
        self.surfaces.iter().map(|s| s.name.as_str()).collect()
    }
}

impl Validate for SurfacesConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("surface", self.surfaces.len() as i64, 1, 250)?;
        for (i, s) in self.surfaces.iter().enumerate() {
            let key = |k: &str| format!("surface[{i}].{k}");
            c.rule(
                &key("name"),
                &s.name,
                !s.name.trim().is_empty(),
                "a non-empty name",
            )?;
            let duplicate = self.surfaces[..i].iter().any(|o| o.name == s.name);
            c.rule(
                &key("name"),
                &s.name,
                !duplicate,
                "a name not used by an earlier surface",
            )?;
            c.rule(
                &key("texture_dir"),
                &s.texture_dir,
                !s.texture_dir.is_empty(),
                "a folder",
            )?;
            c.range(&key("roughness_gd"), s.roughness_gd, 0.0, 10.0)?;
            c.range_open_low(&key("traction"), s.traction, 0.0, 1.0)?;
            c.range(&key("slip"), s.slip, 0.0, 0.9)?;
            c.range(&key("accel_slip"), s.accel_slip, 0.0, 0.9)?;
            c.range(&key("turn_slip"), s.turn_slip, 0.0, 0.9)?;
            c.range(&key("deformability"), s.deformability, 0.0, 1.0)?;
            c.range(&key("stuck_speed"), s.stuck_speed, 0.0, 10.0)?;
            c.range(&key("stuck_time"), s.stuck_time, 0.0, 3600.0)?;
            c.range(&key("ground_damping"), s.ground_damping, 0.0, 2.0)?;
            if s.deformability > 0.0 {
                c.rule(
                    &key("stuck_time"),
                    s.stuck_time,
                    s.stuck_time > 0.0,
                    "(0, 3600] when deformability > 0",
                )?;
            }
        }
        Ok(())
    }
}
