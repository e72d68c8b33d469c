use super::{load_toml, Check, ConfigError, Validate};
use serde::Deserialize;
use std::path::Path;

/// Which ROS 2 distro's rmw_zenoh the robot publishes for. They differ in the type hash of every key:
/// Jazzy's is a real RIHS01 hash, Humble's the literal `TypeHashNotSupported`, and the two cannot
/// hear each other's publishers, so the robot has to pick one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ros2Distro {
    Humble,
    Jazzy,
}

/// How the camera's frames arrive on `topics.camera`, named as image_transport names its plugins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraTransport {
    /// sensor_msgs/Image, rgb8 or bgr8.
    #[default]
    Raw,
    /// sensor_msgs/CompressedImage, JPEG or PNG (image_transport's `compressed`, e.g.
    /// `/camera/image_raw/compressed`), decoded on arrival, off the control loop.
    Compressed,
}

/// `ros2.toml`: the robot on a ROS 2 graph over Zenoh (rmw_zenoh's wire format).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Config {
    pub domain_id: u32,
    pub distro: Ros2Distro,
    pub node_name: String,
    pub namespace: String,
    /// Messages held between two cycles; when full the oldest is dropped (and counted).
    pub queue_messages: u32,
    pub costmap_hz: f64,
    /// Run on the graph's `/clock` (`rosgraph_msgs/Clock`, a simulator's) instead of the system
    /// clock, as a ROS 2 node with `use_sim_time` does: stamps are checked against it and the cycle
    /// runs on it, pausing while it pauses. Older files without the key run on the system clock.
    #[serde(default)]
    pub use_sim_time: bool,
    /// How long `run` waits at start for the camera's `camera_info` (s; 0: camera.toml only). Heard
    /// in time, its size and intrinsics replace camera.toml's.
    #[serde(default = "default_camera_info_wait")]
    pub camera_info_wait_s: f64,
    /// How long `run` waits at start for the camera's mount on `topics.tf_static` (s; 0:
    /// camera.toml's mount). Heard in time, the chain from `frames.base` to the camera's frame
    /// replaces camera.toml's mount (older files: 2 s).
    #[serde(default = "default_tf_static_wait")]
    pub tf_static_wait_s: f64,
    /// `topics.camera` is a rectified image (image_proc's `image_rect_color`): its intrinsics are
    /// camera_info's P, and the raw image's distortion D does not apply.
    #[serde(default)]
    pub camera_info_rectified: bool,
    /// What `topics.camera` carries (older files: raw images).
    #[serde(default)]
    pub camera_transport: CameraTransport,
    pub topics: Ros2Topics,
    pub frames: Ros2Frames,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Topics {
    pub camera: String,
    pub imu: String,
    pub wheel_odometry: String,
    pub lidar_odometry: String,
    pub scan: String,
    pub goal: String,
    pub cmd_vel: String,
    pub costmap: String,
    pub costmap_image: String,
    /// The simulator's clock, read with `use_sim_time` (older files: `/clock`).
    #[serde(default = "default_clock_topic")]
    pub clock: String,
    /// The camera's sensor_msgs/CameraInfo (older files: `/camera/camera_info`).
    #[serde(default = "default_camera_info_topic")]
    pub camera_info: String,
    /// tf2_msgs/TFMessage with the robot's fixed frames (robot_state_publisher's; older files:
    /// `/tf_static`), read for the camera's mount.
    #[serde(default = "default_tf_static_topic")]
    pub tf_static: String,
}

fn default_tf_static_topic() -> String {
    "/tf_static".into()
}

fn default_clock_topic() -> String {
    "/clock".into()
}

fn default_camera_info_topic() -> String {
    "/camera/camera_info".into()
}

fn default_camera_info_wait() -> f64 {
    2.0
}

fn default_tf_static_wait() -> f64 {
    2.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Frames {
    pub odom: String,
    pub camera: String,
    /// The robot frame the camera's mount is taken in from `/tf_static`: x forward, z up, its origin
    /// on the ground under the robot's centre, as camera.toml's mount is (REP-105's
    /// `base_footprint`; on robots without one, `base_link` when it sits on the ground). Older
    /// files: `base_link`.
    #[serde(default = "default_base_frame")]
    pub base: String,
}

fn default_base_frame() -> String {
    "base_link".into()
}

impl Ros2Config {
    /// `<dir>/ros2.toml`, validated. Only the ROS 2 source reads it, so a robot on another source
    /// needs no such file.
    pub fn load(dir: &Path) -> Result<Self, ConfigError> {
        load_toml(&dir.join("ros2.toml"))
    }
}

impl Ros2Topics {
    /// (key, topic) pairs, for checks and listings.
    pub fn all(&self) -> [(&'static str, &str); 12] {
        [
            ("topics.camera", &self.camera),
            ("topics.imu", &self.imu),
            ("topics.wheel_odometry", &self.wheel_odometry),
            ("topics.lidar_odometry", &self.lidar_odometry),
            ("topics.scan", &self.scan),
            ("topics.goal", &self.goal),
            ("topics.cmd_vel", &self.cmd_vel),
            ("topics.costmap", &self.costmap),
            ("topics.costmap_image", &self.costmap_image),
            ("topics.clock", &self.clock),
            ("topics.camera_info", &self.camera_info),
            ("topics.tf_static", &self.tf_static),
        ]
    }
}

/// A fully qualified ROS 2 name: `/` then tokens of A–Z, a–z, 0–9 and `_` separated by single `/`,
/// no token starting with a digit (ROS 2's topic name rules, without `~` and substitutions, which
/// only a node's own name resolution expands).
pub fn is_ros_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('/') else {
        return false;
    };
    !rest.is_empty()
        && name.len() <= 255
        && rest.split('/').all(|token| {
            !token.is_empty()
                && !token.starts_with(|c: char| c.is_ascii_digit())
                && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

/// A ROS node name or frame id: one token of A–Z, a–z, 0–9 and `_`, not starting with a digit.
fn is_ros_token(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 255
        && !name.starts_with(|c: char| c.is_ascii_digit())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Validate for Ros2Config {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        // ROS 2 maps domain ids to DDS ports up to 232; rmw_zenoh keeps the same range.
        c.int_range("domain_id", self.domain_id.into(), 0, 232)?;
        c.rule(
            "node_name",
            &self.node_name,
            is_ros_token(&self.node_name),
            "one token of A–Z, a–z, 0–9, '_', not starting with a digit",
        )?;
        c.rule(
            "namespace",
            &self.namespace,
            self.namespace == "/" || is_ros_name(&self.namespace),
            "`/` or an absolute ROS name such as `/robot1`",
        )?;
        c.int_range("queue_messages", self.queue_messages.into(), 16, 1_000_000)?;
        c.range_open_low("costmap_hz", self.costmap_hz, 0.0, 50.0)?;
        c.range("camera_info_wait_s", self.camera_info_wait_s, 0.0, 60.0)?;
        c.range("tf_static_wait_s", self.tf_static_wait_s, 0.0, 60.0)?;
        let mut seen = std::collections::HashSet::new();
        for (key, topic) in self.topics.all() {
            c.rule(
                key,
                topic,
                is_ros_name(topic),
                "an absolute ROS name: `/` then tokens of A–Z, a–z, 0–9, '_' (not starting with a digit) separated by single `/`",
            )?;
            c.rule(
                key,
                topic,
                seen.insert(topic),
                "a topic no other key of [topics] uses",
            )?;
        }
        for (key, frame) in [
            ("frames.odom", &self.frames.odom),
            ("frames.camera", &self.frames.camera),
            ("frames.base", &self.frames.base),
        ] {
            c.rule(
                key,
                frame,
                is_ros_token(frame),
                "a frame id: one token of A–Z, a–z, 0–9, '_'",
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_names_follow_the_ros2_rules() {
        for ok in ["/cmd_vel", "/odom/lidar", "/a1/b_2"] {
            assert!(is_ros_name(ok), "{ok}");
        }
        for bad in ["cmd_vel", "/", "//x", "/x/", "/1x", "/x-y", "/x y", "/x/~", ""] {
            assert!(!is_ros_name(bad), "{bad}");
        }
    }

    #[test]
    fn the_shipped_file_loads_and_a_bad_topic_names_its_key() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let cfg = Ros2Config::load(&dir).expect("shipped ros2.toml");
        assert_eq!(cfg.distro, Ros2Distro::Jazzy);
        assert_eq!(cfg.topics.cmd_vel, "/cmd_vel");
        let text = std::fs::read_to_string(dir.join("ros2.toml"))
            .expect("read")
            .replace("scan = \"/scan\"", "scan = \"scan with spaces\"");
        let err = super::super::parse_toml::<Ros2Config>(&text, &dir.join("ros2.toml"))
            .expect_err("a topic with spaces");
        let msg = err.to_string();
        assert!(msg.contains("ros2.toml") && msg.contains("topics.scan"), "{msg}");
        let text = std::fs::read_to_string(dir.join("ros2.toml"))
            .expect("read")
            .replace("domain_id = 0", "domain_id = 300");
        let msg = super::super::parse_toml::<Ros2Config>(&text, &dir.join("ros2.toml"))
            .expect_err("domain 300")
            .to_string();
        assert!(msg.contains("domain_id") && msg.contains("232"), "{msg}");
    }
}
