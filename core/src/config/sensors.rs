use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `sensors.toml`: rates and noise of the robot's sensors, shared by the simulator and the robot's
/// staleness watchdog.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsConfig {
    pub imu: ImuConfig,
    pub wheel_odometry: WheelOdometryConfig,
    pub lidar_odometry: LidarOdometryConfig,
    pub lidar: LidarConfig,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    pub rate_hz: f64,
    /// White-noise standard deviation of each accelerometer axis (m/s²).
    pub accel_noise: f64,
    /// White-noise standard deviation of each gyro axis (rad/s).
    pub gyro_noise: f64,
    /// Largest constant bias per accelerometer axis, drawn once per run (m/s²).
    pub accel_bias: f64,
    /// Largest constant bias per gyro axis (rad/s).
    pub gyro_bias: f64,
    /// Height of the IMU above the axles (m): the body's rocking moves it sideways and fore-aft, so
    /// it feels roll and pitch accelerations times this lever arm.
    pub mount_height: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelOdometryConfig {
    pub rate_hz: f64,
    /// Relative standard deviation of each wheel-speed reading.
    pub encoder_noise: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarOdometryConfig {
    pub rate_hz: f64,
    /// Standard deviation of each increment's translation (m).
    pub translation_noise: f64,
    /// Standard deviation of each increment's rotation (rad).
    pub rotation_noise: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarConfig {
    pub rate_hz: f64,
    pub beams: u32,
    pub range_min: f64,
    pub range_max: f64,
    /// Standard deviation of each range (m).
    pub range_noise: f64,
}

impl Validate for SensorsConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        let i = &self.imu;
        c.range_open_low("imu.rate_hz", i.rate_hz, 0.0, 1000.0)?;
        c.range("imu.accel_noise", i.accel_noise, 0.0, 5.0)?;
        c.range("imu.gyro_noise", i.gyro_noise, 0.0, 1.0)?;
        c.range("imu.accel_bias", i.accel_bias, 0.0, 2.0)?;
        c.range("imu.gyro_bias", i.gyro_bias, 0.0, 0.5)?;
        c.range("imu.mount_height", i.mount_height, 0.0, 3.0)?;
        let w = &self.wheel_odometry;
        c.range_open_low("wheel_odometry.rate_hz", w.rate_hz, 0.0, 1000.0)?;
        c.range("wheel_odometry.encoder_noise", w.encoder_noise, 0.0, 0.2)?;
        let l = &self.lidar_odometry;
        c.range_open_low("lidar_odometry.rate_hz", l.rate_hz, 0.0, 100.0)?;
        c.range("lidar_odometry.translation_noise", l.translation_noise, 0.0, 0.5)?;
        c.range("lidar_odometry.rotation_noise", l.rotation_noise, 0.0, 0.5)?;
        let s = &self.lidar;
        c.range_open_low("lidar.rate_hz", s.rate_hz, 0.0, 100.0)?;
        c.int_range("lidar.beams", s.beams.into(), 8, 10_000)?;
        c.range_open_low("lidar.range_min", s.range_min, 0.0, 10.0)?;
        c.rule(
            "lidar.range_max",
            s.range_max,
            s.range_max > s.range_min && s.range_max <= 200.0,
            format!("({}, 200]", s.range_min),
        )?;
        c.range("lidar.range_noise", s.range_noise, 0.0, 1.0)
    }
}
