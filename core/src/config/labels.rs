use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// What to do with label windows taken while standing still or turning in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StationaryPolicy {
    Skip,
    Flag,
}

/// `labels.toml`: windows and alignment of the self-supervised labels.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelsConfig {
    pub imu_window: u32,
    /// The IMU channels are high-passed at this frequency before the PCA (Hz; 0 = the paper's raw
    /// window). Below it lies the maneuver (turns, accelerations), above it the ground's vibration.
    pub vibration_highpass_hz: f64,
    pub odometry_window_s: f64,
    pub min_moving_speed: f64,
    pub stationary: StationaryPolicy,
    /// A window whose wheel-odometry speed strays further than this (m/s) from its least-squares
    /// line over the window is a maneuver, not the ground, and is skipped (0 = keep every window, as
    /// the paper does). An acceleration starting or ending inside the window is a step in the
    /// accelerometer that the high-pass lets through. Absent from a file: 0 (config folders from before the key load as
    /// they did).
    #[serde(default)]
    pub max_speed_change: f64,
    /// The same for the yaw rate (rad/s): a turn starting or ending inside the window.
    #[serde(default)]
    pub max_yaw_rate_change: f64,
    pub crossing_radius: f64,
    pub crossing_timeout_s: f64,
    pub max_pending: u32,
    /// Ground distances (m, straight ahead of the robot's origin) where a patch is cut from every
    /// frame besides the centre-bottom one, each labelled when the robot drives over its ground like
    /// the centre-bottom patch. The robot sees ground from 10 m down to 1 m before crossing it, and
    /// the cost map prices it at every distance: patches seen only near teach neither the cost nor
    /// the novelty test what far ground looks like. Empty (or absent): the centre-bottom patch only.
    #[serde(default)]
    pub far_patch_distances: Vec<f64>,
    /// Seconds of wheel against lidar odometry that show the robot stuck: wheels that drove at
    /// least `stuck_min_wheel_m` while the lidar saw less than `stuck_progress_ratio` of it. The
    /// ground within `stuck_radius` of where it stood is then labelled with what it felt, since a
    /// stuck robot never crosses that ground (`labels/stuck.rs`). 0 (or absent: config folders from
    /// before the key load as they did): off.
    #[serde(default)]
    pub stuck_window_s: f64,
    #[serde(default = "default_stuck_progress_ratio")]
    pub stuck_progress_ratio: f64,
    #[serde(default = "default_stuck_min_wheel_m")]
    pub stuck_min_wheel_m: f64,
    #[serde(default = "default_stuck_radius")]
    pub stuck_radius: f64,
    /// The ground the robot drove over on its way into a stuck episode, within this distance (m)
    /// of where it stood, is labelled again with the stuck window. A robot sinks over seconds:
    /// its crossings of the trap's first metre were labelled before the slip built up, and they
    /// outnumber the stuck labels, so the trap's look would stay cheap. 0 (or absent: config
    /// folders from before the key load as they did): off.
    #[serde(default)]
    pub stuck_lead_in_m: f64,
}

fn default_stuck_progress_ratio() -> f64 {
    0.2
}

fn default_stuck_min_wheel_m() -> f64 {
    0.15
}

fn default_stuck_radius() -> f64 {
    0.5
}

impl Validate for LabelsConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("imu_window", self.imu_window.into(), 8, 100_000)?;
        c.range("vibration_highpass_hz", self.vibration_highpass_hz, 0.0, 20.0)?;
        c.range_open_low("odometry_window_s", self.odometry_window_s, 0.0, 60.0)?;
        c.range("min_moving_speed", self.min_moving_speed, 0.0, 5.0)?;
        c.range("max_speed_change", self.max_speed_change, 0.0, 10.0)?;
        c.range("max_yaw_rate_change", self.max_yaw_rate_change, 0.0, 20.0)?;
        c.range_open_low("crossing_radius", self.crossing_radius, 0.0, 5.0)?;
        c.range_open_low("crossing_timeout_s", self.crossing_timeout_s, 0.0, 600.0)?;
        c.int_range("max_pending", self.max_pending.into(), 1, 100_000)?;
        for (i, d) in self.far_patch_distances.iter().enumerate() {
            c.range_open_low(&format!("far_patch_distances[{i}]"), *d, 0.0, 30.0)?;
        }
        c.int_range("far_patch_distances", self.far_patch_distances.len() as i64, 0, 8)?;
        c.range("stuck_window_s", self.stuck_window_s, 0.0, 30.0)?;
        c.range_open_low("stuck_progress_ratio", self.stuck_progress_ratio, 0.0, 1.0)?;
        c.range_open_low("stuck_min_wheel_m", self.stuck_min_wheel_m, 0.0, 10.0)?;
        c.range_open_low("stuck_radius", self.stuck_radius, 0.0, 5.0)?;
        c.range("stuck_lead_in_m", self.stuck_lead_in_m, 0.0, 5.0)
    }
}
