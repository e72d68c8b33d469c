//! The rmw_zenoh side of a ROS 2 graph, built here from rmw_zenoh's format and rosbags' type hashes
//! with nothing of the project's adapter code: the graph's router, keys, attachments, liveliness
//! queries and hand-made messages, shared by the tests that play a robot's drivers.

use std::time::{Duration, SystemTime, UNIX_EPOCH};
use zenoh::Wait;

use crate::harness::repo_root;

/// rosbags' RIHS01 hashes (fixtures/ros2/golden.json).
pub fn type_hash(ros_type: &str) -> String {
    let text = std::fs::read_to_string(repo_root().join("fixtures/ros2/golden.json")).expect("golden.json");
    let golden: serde_json::Value = serde_json::from_str(&text).expect("json");
    golden["type_hashes_jazzy"][ros_type]
        .as_str()
        .unwrap_or_else(|| panic!("no hash for {ros_type}"))
        .to_string()
}

/// `pkg/msg/Name` → `pkg::msg::dds_::Name_`.
pub fn dds(ros_type: &str) -> String {
    let (ns, name) = ros_type.rsplit_once('/').expect("pkg/msg/Name");
    format!("{}::dds_::{name}_", ns.replace('/', "::"))
}

pub fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("clock")
        .as_secs_f64()
}

/// rmw_zenoh's attachment: i64 seq, i64 ns timestamp, 0x10, 16-byte GID.
pub fn attachment(seq: i64, gid: u8) -> Vec<u8> {
    let mut a = Vec::with_capacity(33);
    a.extend_from_slice(&seq.to_le_bytes());
    a.extend_from_slice(&((unix_now() * 1e9) as i64).to_le_bytes());
    a.push(0x10);
    a.extend_from_slice(&[gid; 16]);
    a
}

pub fn router(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", r#""router""#).expect("mode");
    c.insert_json5("listen/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#))
        .expect("listen");
    c.insert_json5("scouting/multicast/enabled", "false")
        .expect("scouting");
    c.insert_json5("timestamping/enabled", "true")
        .expect("timestamping");
    zenoh::open(c).wait().expect("router session")
}

pub fn liveliness_keys(session: &zenoh::Session) -> Vec<String> {
    let replies = session
        .liveliness()
        .get("@ros2_lv/0/**")
        .timeout(Duration::from_secs(2))
        .wait()
        .expect("liveliness get");
    let mut keys = Vec::new();
    while let Ok(r) = replies.recv() {
        if let Ok(s) = r.result() {
            keys.push(s.key_expr().to_string());
        }
    }
    keys
}

/// sensor_msgs/Image by hand (CDR, little endian): header (stamp, frame_id), height, width,
/// encoding, is_bigendian, step, data; every field aligned to its size from after the 4-byte
/// encapsulation header. A mid-grey 640 × 480 rgb8 frame: what a camera on flat ground might show.
pub fn grey_image(frame_id: &str) -> Vec<u8> {
    let (width, height) = (640u32, 480u32);
    Cdr::default()
        .header(0.0, frame_id) // the stamp is set by whoever plays it
        .u32(height)
        .u32(width)
        .string("rgb8")
        .octet(0) // is_bigendian
        .u32(3 * width)
        .octets(&vec![128; (3 * width * height) as usize])
        .bytes()
}

/// The key a Jazzy publisher of `ros_type` on `topic` puts under in domain 0.
pub fn jazzy_key(topic: &str, ros_type: &str) -> String {
    format!(
        "0/{}/{}/{}",
        topic.trim_matches('/'),
        dds(ros_type),
        type_hash(ros_type)
    )
}

/// A little-endian CDR message built by hand from the ROS IDL: every primitive aligned to its own
/// size, counted from after the 4-byte encapsulation header.
pub struct Cdr(Vec<u8>);

impl Default for Cdr {
    fn default() -> Self {
        Self(vec![0, 1, 0, 0])
    }
}

impl Cdr {
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }

    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    pub fn f64s(&mut self, vs: &[f64]) -> &mut Self {
        for &v in vs {
            self.f64(v);
        }
        self
    }

    pub fn octet(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }

    /// A `uint8[]`: its length, then the bytes.
    pub fn octets(&mut self, data: &[u8]) -> &mut Self {
        self.u32(data.len() as u32);
        self.0.extend_from_slice(data);
        self
    }

    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
        self
    }

    /// std_msgs/Header: builtin_interfaces/Time (i32 sec, u32 nanosec), then frame_id.
    pub fn header(&mut self, stamp: f64, frame_id: &str) -> &mut Self {
        let sec = stamp.floor();
        self.i32(sec as i32)
            .u32((((stamp - sec) * 1e9) as u32).min(999_999_999))
            .string(frame_id)
    }

    pub fn bytes(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.0)
    }
}

/// nav_msgs/Odometry: the planar pose (x, y, yaw) and twist (v, ω), covariances zero.
pub fn odometry_cdr(stamp: f64, frames: (&str, &str), pose: [f64; 3], twist: (f64, f64)) -> Vec<u8> {
    let [x, y, yaw] = pose;
    Cdr::default()
        .header(stamp, frames.0)
        .string(frames.1)
        .f64s(&[x, y, 0.0, 0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()])
        .f64s(&[0.0; 36])
        .f64s(&[twist.0, 0.0, 0.0, 0.0, 0.0, twist.1])
        .f64s(&[0.0; 36])
        .bytes()
}

/// sensor_msgs/Imu: orientation from yaw, angular velocity about z, linear acceleration.
pub fn imu_cdr(stamp: f64, frame: &str, yaw: f64, omega: f64, accel: [f64; 3]) -> Vec<u8> {
    Cdr::default()
        .header(stamp, frame)
        .f64s(&[0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()])
        .f64s(&[0.0; 9])
        .f64s(&[0.0, 0.0, omega])
        .f64s(&[0.0; 9])
        .f64s(&accel)
        .f64s(&[0.0; 9])
        .bytes()
}

/// sensor_msgs/LaserScan over a full turn from −π, one range per beam, no intensities.
pub fn scan_cdr(stamp: f64, frame: &str, ranges: &[f32], range_max: f32) -> Vec<u8> {
    let n = ranges.len().max(1) as f32;
    let pi = std::f32::consts::PI;
    let mut m = Cdr::default();
    m.header(stamp, frame)
        .f32(-pi)
        .f32(pi - 2.0 * pi / n)
        .f32(2.0 * pi / n)
        .f32(0.0)
        .f32(0.1)
        .f32(0.1)
        .f32(range_max)
        .u32(ranges.len() as u32);
    for &r in ranges {
        m.f32(r);
    }
    m.u32(0).bytes()
}

/// rosgraph_msgs/Clock.
pub fn clock_cdr(t: f64) -> Vec<u8> {
    let sec = t.floor();
    Cdr::default()
        .i32(sec as i32)
        .u32((((t - sec) * 1e9) as u32).min(999_999_999))
        .bytes()
}
