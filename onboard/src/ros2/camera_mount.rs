//! The camera's mount from the graph: a ROS robot publishes where its camera sits on `/tf_static`
//! (robot_state_publisher, from the URDF), and a camera.toml that disagrees puts every patch on the
//! wrong ground. At start `run` listens a little for the chain from `frames.base` to the camera's
//! optical frame (REP-103: z forward, x right, y down); heard, it replaces camera.toml's mount, and
//! the robot says once how far apart they were (a warning above [`WARN_DISTANCE_M`] or
//! [`WARN_ANGLE_DEG`]). `/tf_static` heard without that chain is an error with the fix: the robot
//! would otherwise drive on a mount its owner believes came from the URDF.

use super::graph::Qos;
use super::node::{Ros2Error, Ros2Node, Topic};
use super::tf_tree::{TfError, TfTree};
use crate::ros2msg::schema;
use crate::ros2msg::tf::read_tf_message;
use nalgebra::{Isometry3, Matrix3};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::{CameraConfig, CameraMount, Check, ConfigError, Validate};
use terrapn_core::geometry::CameraModel;

/// Apart by more than this, the graph's mount and camera.toml's are reported as a warning.
pub const WARN_DISTANCE_M: f64 = 0.02;
pub const WARN_ANGLE_DEG: f64 = 1.0;

#[derive(Debug, thiserror::Error)]
pub enum MountError {
    #[error("the camera's mount from {topic}: {source}{also}")]
    Tf {
        topic: String,
        #[source]
        source: Box<TfError>,
        /// A malformed transform or message heard as well (it may be the missing link), or empty.
        also: String,
    },
    /// The mount breaks one of camera.toml's own rules (the error names the topic as its file).
    #[error("the camera's mount from {base} to {camera}: {source}")]
    OutOfRange {
        base: String,
        camera: String,
        #[source]
        source: Box<ConfigError>,
    },
    #[error(
        "the camera's mount from {topic} ({base} → {camera}) puts the camera {z:.3} m above the \
         ground and no image row on it; [frames] base in ros2.toml must be the frame on the ground \
         under the robot (base_footprint), and the camera's optical frame z forward, y down (REP-103)"
    )]
    SeesNoGround {
        topic: String,
        base: String,
        camera: String,
        z: f64,
    },
}

/// How the graph's mount differs from camera.toml's.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MountDifference {
    /// Between the two optical centres (m).
    pub distance_m: f64,
    /// The angle of the rotation from one optical frame to the other (degrees).
    pub angle_deg: f64,
}

impl MountDifference {
    pub fn between(a: &CameraMount, b: &CameraMount) -> Self {
        let distance_m = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt();
        let relative: Matrix3<f64> = a.robot_from_optical().transpose() * b.robot_from_optical();
        let cos = ((relative.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
        Self {
            distance_m,
            angle_deg: cos.acos().to_degrees(),
        }
    }

    pub fn worth_a_warning(&self) -> bool {
        self.distance_m > WARN_DISTANCE_M || self.angle_deg > WARN_ANGLE_DEG
    }
}

/// Where the camera's mount came from, reported at the end of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MountSource {
    /// The tf chain (`/tf_static: base_link → camera_optical`) or `camera.toml`.
    pub from: String,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub pitch_deg: f64,
    pub yaw_deg: f64,
    pub roll_deg: f64,
    /// How far it is from camera.toml's (zero when it is camera.toml's).
    pub from_camera_toml: MountDifference,
}

impl MountSource {
    pub fn of(from: &str, mount: &CameraMount, file: &CameraMount) -> Self {
        Self {
            from: from.into(),
            x: mount.x,
            y: mount.y,
            z: mount.z,
            pitch_deg: mount.pitch_deg,
            yaw_deg: mount.yaw_deg,
            roll_deg: mount.roll_deg,
            from_camera_toml: MountDifference::between(mount, file),
        }
    }
}

/// What the chain is looked up for: the topic it came on and its two ends.
pub struct Chain<'a> {
    pub topic: &'a str,
    pub base: &'a str,
    pub camera: &'a str,
}

/// Whether the image's bottom row sees the ground at its left end, centre and right end: where
/// the labelled patch is cut (a camera rolled upside down sees ground in its top rows only).
fn bottom_row_sees_ground(camera: &CameraConfig) -> bool {
    let model = CameraModel::from_config(camera);
    let v = f64::from(camera.height) - 0.5;
    [0.5, camera.cx, f64::from(camera.width) - 0.5]
        .into_iter()
        .all(|u| model.pixel_to_ground(u, v).is_some())
}

impl Chain<'_> {
    /// `/tf_static: base_link → camera`, as logs and reports name it.
    pub fn name(&self) -> String {
        format!("{}: {} → {}", self.topic, self.base, self.camera)
    }
}

/// The mount and how far it is from camera.toml's, in one line for logs and the bring-up check.
pub fn describe(m: &CameraMount, d: &MountDifference) -> String {
    format!(
        "x {:.3} y {:.3} z {:.3} m, pitch {:.2}° yaw {:.2}° roll {:.2}°, {:.1} cm and {:.1}° from \
         camera.toml's",
        m.x,
        m.y,
        m.z,
        m.pitch_deg,
        m.yaw_deg,
        m.roll_deg,
        d.distance_m * 100.0,
        d.angle_deg
    )
}

/// camera.toml's camera with the mount `base_from_optical` gives (the optical frame's pose in the
/// robot frame), refused when the camera would see no ground.
pub fn apply(
    base_from_optical: &Isometry3<f64>,
    chain: &Chain,
    toml: &CameraConfig,
) -> Result<(CameraConfig, MountDifference), MountError> {
    let rotation = base_from_optical.rotation.to_rotation_matrix();
    let mount = CameraMount::from_optical_pose(base_from_optical.translation.vector, rotation.matrix());
    let mut camera = toml.clone();
    camera.mount = mount;
    if mount.z <= 0.0 || !bottom_row_sees_ground(&camera) {
        return Err(MountError::SeesNoGround {
            topic: chain.topic.into(),
            base: chain.base.into(),
            camera: chain.camera.into(),
            z: mount.z,
        });
    }
    // camera.toml's ranges hold for a mount from the graph too; the error names the topic.
    camera
        .validate(&Check::new(std::path::Path::new(chain.topic)))
        .map_err(|e| MountError::OutOfRange {
            base: chain.base.into(),
            camera: chain.camera.into(),
            source: Box::new(e),
        })?;
    let difference = MountDifference::between(&mount, &toml.mount);
    Ok((camera, difference))
}

/// `/tf_static` as it arrives, from the moment the robot subscribes: listening starts before the
/// camera_info wait, so the two waits overlap.
pub struct TfListener {
    heard: Arc<Mutex<TfHeard>>,
    since: Instant,
}

#[derive(Default)]
struct TfHeard {
    tree: TfTree,
    /// The first malformed transform, reported if the chain never comes.
    bad: Option<TfError>,
    messages: u64,
}

impl TfListener {
    /// Subscribed as rmw_zenoh subscribes to TRANSIENT_LOCAL topics, so a robot_state_publisher
    /// that published long before the robot started is still heard.
    pub fn subscribe(node: &Ros2Node, topic: &str) -> Result<Self, Ros2Error> {
        let heard: Arc<Mutex<TfHeard>> = Arc::default();
        let into = heard.clone();
        node.subscribe_latched(
            &Topic {
                name: topic,
                ty: &schema::TF_MESSAGE,
                qos: Qos::LATCHED,
            },
            move |bytes| {
                let Ok(mut t) = into.lock() else { return };
                t.messages += 1;
                let transforms = match read_tf_message(bytes) {
                    Ok(transforms) => transforms,
                    Err(e) => {
                        t.bad.get_or_insert(TfError::Undecodable {
                            reason: e.to_string(),
                        });
                        return;
                    }
                };
                for x in &transforms {
                    if let Err(e) = t.tree.insert(x) {
                        t.bad.get_or_insert(e);
                    }
                }
            },
        )?;
        Ok(Self {
            heard,
            since: Instant::now(),
        })
    }

    /// The chain `base → camera` once it is known, waiting until `wait` after subscribing: `None`
    /// when nothing came (camera.toml's mount stands), an error when transforms came but not that
    /// chain, or a malformed one.
    pub fn chain(&self, chain: &Chain, wait: Duration) -> Result<Option<Isometry3<f64>>, MountError> {
        let deadline = self.since + wait;
        loop {
            let now = Instant::now();
            if let Ok(t) = self.heard.lock() {
                match t.tree.lookup(chain.base, chain.camera) {
                    Ok(pose) => return Ok(Some(pose)),
                    Err(_) if now < deadline => {}
                    Err(_) if t.tree.is_empty() && t.bad.is_none() => return Ok(None),
                    Err(e) => {
                        // The lookup names the missing link; a malformed transform heard as well
                        // may be why it is missing, so it is named too.
                        let (source, also) = match (&t.bad, t.tree.is_empty()) {
                            (Some(bad), true) => (bad.clone(), String::new()),
                            (Some(bad), false) => (e, format!("; also heard: {bad}")),
                            (None, _) => (e, String::new()),
                        };
                        return Err(MountError::Tf {
                            topic: chain.topic.into(),
                            source: Box::new(source),
                            also,
                        });
                    }
                }
            }
            if now >= deadline {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether `frame` was heard on `/tf_static` so far.
    pub fn knows(&self, frame: &str) -> bool {
        self.heard.lock().is_ok_and(|t| t.tree.knows(frame))
    }

    /// TFMessages heard so far.
    pub fn messages(&self) -> u64 {
        self.heard.lock().map(|t| t.messages).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::tf::FrameTransform;
    use nalgebra::{Translation3, UnitQuaternion};
    use terrapn_core::config::ConfigSet;

    fn toml() -> CameraConfig {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        ConfigSet::load(&dir).expect("config").camera
    }

    const CHAIN: Chain = Chain {
        topic: "/tf_static",
        base: "base_link",
        camera: "camera_optical",
    };

    /// A URDF's camera: base_link → camera_link at `t`, rpy `rpy_deg`, → camera_optical with
    /// REP-103's fixed rpy (−90°, 0, −90°).
    fn urdf_camera(t: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
        let mut tree = TfTree::default();
        let [r, p, y] = rpy_deg.map(f64::to_radians);
        for (parent, child, t, q) in [
            (
                "base_link",
                "camera_link",
                t,
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
            (
                "camera_link",
                "camera_optical",
                [0.0; 3],
                UnitQuaternion::from_euler_angles(
                    -std::f64::consts::FRAC_PI_2,
                    0.0,
                    -std::f64::consts::FRAC_PI_2,
                ),
            ),
        ] {
            tree.insert(&FrameTransform {
                t: 0.0,
                parent: parent.into(),
                child: child.into(),
                translation: t,
                rotation: [q.i, q.j, q.k, q.w],
            })
            .expect("insert");
        }
        tree.lookup("base_link", "camera_optical").expect("chain")
    }

    /// camera_link pitched 20° down (a rotation of +20° about y, REP-103), yawed 10° left: the mount
    /// is x, y, z as published, pitch 20°, yaw 10°, no roll; and the ground under the image's
    /// bottom-centre pixel moves as the pinhole says, z / tan(pitch + atan((h − cy) / fy)) ahead.
    #[test]
    fn a_urdf_camera_link_gives_its_pitch_and_yaw_and_moves_the_ground_as_derived_by_hand() {
        let file = toml();
        let pose = urdf_camera([0.3, -0.05, 0.6], [0.0, 20.0, 10.0]);
        let (camera, difference) = apply(&pose, &CHAIN, &file).expect("apply");
        let m = camera.mount;
        for (got, want) in [
            (m.x, 0.3),
            (m.y, -0.05),
            (m.z, 0.6),
            (m.pitch_deg, 20.0),
            (m.yaw_deg, 10.0),
            (m.roll_deg, 0.0),
        ] {
            assert!((got - want).abs() < 1e-9, "{m:?}");
        }
        // camera.toml: (0.35, 0, 0.75), pitch 25°, yaw 0: 0.158 m apart, and the rotation between
        // them is 11.1775° (numpy: the angle of Ry(25°)ᵀ·Rz(10°)·Ry(20°)).
        let d = ((0.05f64).powi(2) + 0.05f64.powi(2) + 0.15f64.powi(2)).sqrt();
        assert!((difference.distance_m - d).abs() < 1e-9, "{difference:?}");
        assert!((difference.angle_deg - 11.1775).abs() < 1e-3, "{difference:?}");
        assert!(difference.worth_a_warning());
        let model = CameraModel::from_config(&camera);
        let (h, cy, fy) = (f64::from(camera.height), camera.cy, camera.fy);
        let below = 20f64.to_radians() + ((h - cy) / fy).atan();
        let ahead = 0.6 / below.tan();
        let (x, y) = model.pixel_to_ground(camera.cx, h).expect("ground");
        let (yaw_c, yaw_s) = (10f64.to_radians().cos(), 10f64.to_radians().sin());
        assert!(
            (x - (0.3 + ahead * yaw_c)).abs() < 1e-9,
            "{x} vs {}",
            0.3 + ahead * yaw_c
        );
        assert!((y - (-0.05 + ahead * yaw_s)).abs() < 1e-9, "{y}");
    }

    #[test]
    fn the_same_mount_as_camera_toml_is_no_warning_and_a_camera_looking_up_is_refused() {
        let file = toml();
        let m = file.mount;
        let same = urdf_camera([m.x, m.y, m.z], [0.0, m.pitch_deg, m.yaw_deg]);
        let (_, difference) = apply(&same, &CHAIN, &file).expect("apply");
        assert!(
            difference.distance_m < 1e-9 && difference.angle_deg < 1e-4,
            "{difference:?}"
        );
        assert!(!difference.worth_a_warning());
        // 1.5 cm and 0.8° off: still within what is not worth a warning; 2.5 cm is.
        let near = urdf_camera([m.x + 0.015, m.y, m.z], [0.0, m.pitch_deg + 0.8, m.yaw_deg]);
        assert!(!apply(&near, &CHAIN, &file).expect("near").1.worth_a_warning());
        let off = urdf_camera([m.x + 0.025, m.y, m.z], [0.0, m.pitch_deg, m.yaw_deg]);
        assert!(apply(&off, &CHAIN, &file).expect("off").1.worth_a_warning());
        // Pitched 30° up: no image row sees the ground.
        let up = urdf_camera([m.x, m.y, m.z], [0.0, -30.0, 0.0]);
        let e = apply(&up, &CHAIN, &file).expect_err("looking up");
        assert!(matches!(e, MountError::SeesNoGround { .. }), "{e}");
        // Upside down (rolled 180°) at camera.toml's 25° pitch: its top rows see the ground, its
        // bottom row looks 25° − atan(240 / 460) = −2.6° above the horizon, so the labelled
        // patch would be sky.
        let flipped = urdf_camera([m.x, m.y, m.z], [180.0, m.pitch_deg, 0.0]);
        let e = apply(&flipped, &CHAIN, &file).expect_err("upside down");
        assert!(matches!(e, MountError::SeesNoGround { .. }), "{e}");
        // 7 m ahead of the robot's centre: outside camera.toml's ±5 m for mount.x, named as such.
        let far = urdf_camera([7.0, m.y, m.z], [0.0, m.pitch_deg, 0.0]);
        let e = apply(&far, &CHAIN, &file).expect_err("7 m ahead");
        assert!(
            matches!(e, MountError::OutOfRange { .. })
                && e.to_string().contains("mount.x")
                && e.to_string().contains("/tf_static"),
            "{e}"
        );
        // A camera under the ground (a base frame that is not on the ground, far off).
        let below = Isometry3::from_parts(Translation3::new(m.x, m.y, -0.1), UnitQuaternion::identity());
        assert!(apply(&below, &CHAIN, &file).is_err(), "under the ground");
    }
}
