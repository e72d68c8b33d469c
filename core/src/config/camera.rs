use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `camera.toml`: pinhole intrinsics and the camera's pose on the robot.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width w (px).
    pub width: u32,
    /// Image height h (px).
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub rate_hz: f64,
    pub mount: CameraMount,
}

/// Camera position in the robot frame (x forward, y left, z up, origin on the ground under the robot's
/// centre) and its downward pitch. Together they are H_cam_rob.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMount {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Rotation of the optical axis below the horizontal (degrees, positive looks down).
    pub pitch_deg: f64,
    /// Rotation about the robot's z axis (degrees, positive looks left).
    pub yaw_deg: f64,
    /// Rotation about the camera's forward axis (degrees; right-handed about x forward, so positive
    /// lowers the image's right side). With pitch and yaw it is the roll-pitch-yaw of REP-103's
    /// camera body frame (x forward, y left, z up), as a URDF writes it. Older files: 0.
    #[serde(default)]
    pub roll_deg: f64,
}

impl Validate for CameraConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("width", self.width.into(), 16, 8192)?;
        c.int_range("height", self.height.into(), 16, 8192)?;
        c.range_open_low("fx", self.fx, 0.0, 1e5)?;
        c.range_open_low("fy", self.fy, 0.0, 1e5)?;
        c.range("cx", self.cx, 0.0, self.width.into())?;
        c.range("cy", self.cy, 0.0, self.height.into())?;
        c.range_open_low("rate_hz", self.rate_hz, 0.0, 200.0)?;
        c.range("mount.x", self.mount.x, -5.0, 5.0)?;
        c.range("mount.y", self.mount.y, -5.0, 5.0)?;
        c.range_open_low("mount.z", self.mount.z, 0.0, 5.0)?;
        c.range("mount.yaw_deg", self.mount.yaw_deg, -180.0, 180.0)?;
        c.range("mount.roll_deg", self.mount.roll_deg, -180.0, 180.0)?;
        // The ground must be visible at the image's bottom row, or no patch can be labelled.
        let bottom_ray_deg = ((self.height as f64 - self.cy) / self.fy).atan().to_degrees();
        c.rule(
            "mount.pitch_deg",
            self.mount.pitch_deg,
            self.mount.pitch_deg > -bottom_ray_deg && self.mount.pitch_deg < 89.0,
            format!(
                "({:.1}, 89): the bottom image row must look at the ground",
                -bottom_ray_deg
            ),
        )
    }
}
