use crate::config::{CameraConfig, CameraMount};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// REP-103's optical frame in its camera body frame: columns are the optical axes (x right, y down,
/// z forward) in the body frame (x forward, y left, z up); the fixed rotation rpy = (−90°, 0, −90°)
/// every URDF puts between `camera_link` and `camera_optical_frame`.
fn body_from_optical() -> Matrix3<f64> {
    Matrix3::from_columns(&[
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(1.0, 0.0, 0.0),
    ])
}

impl CameraMount {
    /// The optical frame's axes in the robot frame (columns): Rz(yaw)·Ry(pitch)·Rx(roll), the
    /// camera body's roll-pitch-yaw, then the fixed optical rotation. Pitch about y is positive
    /// looking down, as REP-103's right-handed rotation about y is.
    pub fn robot_from_optical(&self) -> Matrix3<f64> {
        let rotation = Rotation3::from_euler_angles(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        );
        rotation.matrix() * body_from_optical()
    }

    /// The mount whose optical frame sits at `position` with axes `robot_from_optical` (columns, in
    /// the robot frame), as a tf chain gives it: the inverse of [`Self::robot_from_optical`]. Any
    /// rotation has such a roll-pitch-yaw (at pitch ±90° the split between roll and yaw is one of
    /// many, the rotation the same).
    pub fn from_optical_pose(position: Vector3<f64>, robot_from_optical: &Matrix3<f64>) -> Self {
        // Unchecked: the matrix is a rotation already (from a unit quaternion or from
        // `robot_from_optical`), and the checked form runs an iterative solver on network input.
        let body = Rotation3::from_matrix_unchecked(robot_from_optical * body_from_optical().transpose());
        let (roll, pitch, yaw) = body.euler_angles();
        Self {
            x: position.x,
            y: position.y,
            z: position.z,
            pitch_deg: pitch.to_degrees(),
            yaw_deg: yaw.to_degrees(),
            roll_deg: roll.to_degrees(),
        }
    }
}

/// A pinhole camera mounted on the robot: intrinsics plus H_cam_rob.
///
/// Frames: the robot frame has x forward, y left, z up, with its origin on the ground under the robot's
/// centre. The optical frame has z along the optical axis, x to the image's right and y down. Pixel
/// coordinates are continuous, with pixel (i, j) covering [i, i+1) × [j, j+1): its centre is
/// (i + 0.5, j + 0.5).
///
/// The simulator renders through this type and the planner projects trajectories through it, so a
/// rendered frame and a projected trajectory always agree.
#[derive(Debug, Clone)]
pub struct CameraModel {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Optical centre in the robot frame.
    position: Vector3<f64>,
    /// Columns: the optical frame's axes expressed in the robot frame.
    robot_from_cam: Matrix3<f64>,
}

impl CameraModel {
    pub fn from_config(c: &CameraConfig) -> Self {
        let robot_from_cam = c.mount.robot_from_optical();
        Self {
            width: c.width,
            height: c.height,
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            position: Vector3::new(c.mount.x, c.mount.y, c.mount.z),
            robot_from_cam,
        }
    }

    pub fn position(&self) -> Vector3<f64> {
        self.position
    }

    /// Direction (not normalised) of the ray through pixel coordinate (u, v), in the robot frame.
    pub fn ray_robot(&self, u: f64, v: f64) -> Vector3<f64> {
        let ray_cam = Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0);
        self.robot_from_cam * ray_cam
    }

    /// Where the ray through (u, v) meets the ground plane z = 0, in the robot frame; `None` at or
    /// above the horizon.
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let d = self.ray_robot(u, v);
        if d.z >= -1e-12 {
            return None;
        }
        let t = -self.position.z / d.z;
        Some((self.position.x + t * d.x, self.position.y + t * d.y))
    }

    /// Project a robot-frame point; `None` when it is behind the camera. The result may lie outside
    /// the image: check with [`CameraModel::in_image`].
    pub fn point_to_pixel(&self, p: Vector3<f64>) -> Option<(f64, f64)> {
        let pc = self.robot_from_cam.transpose() * (p - self.position);
        if pc.z <= 1e-9 {
            return None;
        }
        Some((self.fx * pc.x / pc.z + self.cx, self.fy * pc.y / pc.z + self.cy))
    }

    /// Project a ground point (z = 0) given in the robot frame.
    pub fn ground_to_pixel(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        self.point_to_pixel(Vector3::new(x, y, 0.0))
    }

    pub fn in_image(&self, u: f64, v: f64) -> bool {
        u >= 0.0 && v >= 0.0 && u < f64::from(self.width) && v < f64::from(self.height)
    }

    /// Top-left pixel of the n×n patch at the image's centre bottom: the patch the robot labels.
    pub fn center_bottom_patch(&self, n: u32) -> (u32, u32) {
        ((self.width - n) / 2, self.height - n)
    }

    /// Ground footprint (robot frame) of a pixel rectangle, as its four corners in image order:
    /// top-left, top-right, bottom-right, bottom-left. `None` if any corner sees no ground.
    pub fn ground_footprint(&self, u0: f64, v0: f64, u1: f64, v1: f64) -> Option<[[f64; 2]; 4]> {
        let mut out = [[0.0; 2]; 4];
        for (slot, (u, v)) in out.iter_mut().zip([(u0, v0), (u1, v0), (u1, v1), (u0, v1)]) {
            let (x, y) = self.pixel_to_ground(u, v)?;
            *slot = [x, y];
        }
        Some(out)
    }

    /// First image row whose centre ray hits the ground (rows above it see sky).
    pub fn first_ground_row(&self) -> u32 {
        (0..self.height)
            .find(|&v| self.pixel_to_ground(self.cx, f64::from(v) + 0.5).is_some())
            .unwrap_or(self.height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_mount() -> CameraMount {
        camera_config().mount
    }

    fn camera() -> CameraModel {
        CameraModel::from_config(&camera_config())
    }

    fn camera_config() -> CameraConfig {
        CameraConfig {
            width: 640,
            height: 480,
            fx: 460.0,
            fy: 460.0,
            cx: 320.0,
            cy: 240.0,
            rate_hz: 10.0,
            mount: CameraMount {
                x: 0.35,
                y: 0.0,
                z: 0.75,
                pitch_deg: 25.0,
                yaw_deg: 0.0,
                roll_deg: 0.0,
            },
        }
    }

    /// The axes the mount gives, by hand: pitched p down, the optical axis is (cos p, 0, −sin p),
    /// the image's right is the robot's −y and its down (−sin p, 0, −cos p); a yaw turns all three
    /// about z.
    #[test]
    fn pitch_and_yaw_turn_the_optical_axes_as_derived_by_hand() {
        let (p, y) = (25f64.to_radians(), 30f64.to_radians());
        let mount = CameraMount {
            pitch_deg: 25.0,
            yaw_deg: 30.0,
            ..camera_mount()
        };
        let r = mount.robot_from_optical();
        let turn =
            |v: Vector3<f64>| Vector3::new(v.x * y.cos() - v.y * y.sin(), v.x * y.sin() + v.y * y.cos(), v.z);
        let expected = [
            turn(Vector3::new(0.0, -1.0, 0.0)),
            turn(Vector3::new(-p.sin(), 0.0, -p.cos())),
            turn(Vector3::new(p.cos(), 0.0, -p.sin())),
        ];
        for (k, e) in expected.iter().enumerate() {
            assert!(
                (r.column(k) - e).norm() < 1e-12,
                "axis {k}: {} vs {e}",
                r.column(k)
            );
        }
    }

    /// Rolled 90° about the forward axis (level, no yaw), the image's right looks straight down:
    /// the ray through (cx + 115, cy) descends 115 / 460 = 0.25 m per metre ahead, so from 0.75 m up
    /// it meets the ground 3 m ahead of the camera, on the centre line.
    #[test]
    fn a_rolled_camera_sees_the_ground_to_its_images_right() {
        let mut cfg = camera_config();
        cfg.mount.pitch_deg = 0.0;
        cfg.mount.roll_deg = 90.0;
        let cam = CameraModel::from_config(&cfg);
        let (x, y) = cam.pixel_to_ground(320.0 + 115.0, 240.0).expect("ground");
        assert!((x - (0.35 + 3.0)).abs() < 1e-9 && y.abs() < 1e-9, "{x} {y}");
        assert!(
            cam.pixel_to_ground(320.0 - 115.0, 240.0).is_none(),
            "the left sees sky"
        );
    }

    /// Any mount, turned into axes and back, is the same mount (pitch inside ±90°).
    #[test]
    fn a_mount_comes_back_from_its_optical_pose() {
        for (pitch, yaw, roll) in [(25.0, 0.0, 0.0), (10.0, -35.0, 4.0), (-5.0, 170.0, -60.0)] {
            let mount = CameraMount {
                pitch_deg: pitch,
                yaw_deg: yaw,
                roll_deg: roll,
                ..camera_mount()
            };
            let back = CameraMount::from_optical_pose(
                Vector3::new(mount.x, mount.y, mount.z),
                &mount.robot_from_optical(),
            );
            for (a, b) in [
                (back.pitch_deg, pitch),
                (back.yaw_deg, yaw),
                (back.roll_deg, roll),
                (back.x, mount.x),
                (back.z, mount.z),
            ] {
                assert!((a - b).abs() < 1e-9, "{back:?} vs {mount:?}");
            }
        }
    }

    #[test]
    fn optical_centre_ray_hits_ground_at_pitch_angle() {
        let cam = camera();
        let (x, y) = cam.pixel_to_ground(320.0, 240.0).unwrap();
        let expected = 0.35 + 0.75 / 25f64.to_radians().tan();
        assert!((x - expected).abs() < 1e-9 && y.abs() < 1e-9, "{x} {y}");
    }

    #[test]
    fn pixel_ground_pixel_round_trip_within_half_a_pixel() {
        let cam = camera();
        let mut worst: f64 = 0.0;
        for v in (cam.first_ground_row()..480).step_by(7) {
            for u in (0..640).step_by(11) {
                let (u, v) = (f64::from(u) + 0.5, f64::from(v) + 0.5);
                let (x, y) = cam.pixel_to_ground(u, v).unwrap();
                let (u2, v2) = cam.ground_to_pixel(x, y).unwrap();
                worst = worst.max((u2 - u).hypot(v2 - v));
            }
        }
        assert!(worst < 0.5, "worst round-trip error {worst} px");
    }

    #[test]
    fn left_of_robot_is_left_of_image() {
        let cam = camera();
        let (u_left, _) = cam.ground_to_pixel(2.0, 0.5).unwrap();
        let (u_right, _) = cam.ground_to_pixel(2.0, -0.5).unwrap();
        assert!(u_left < 320.0 && u_right > 320.0);
    }

    #[test]
    fn points_behind_the_camera_do_not_project() {
        assert!(camera().ground_to_pixel(-3.0, 0.0).is_none());
    }
}
