//! What is wrong with one input, judged against what the robot expects of it, each problem with
//! its fix in one line. A problem "blocks driving" when the robot would stand still with it: a
//! required input not heard, of another type, undecodable, slower than the watchdog allows, on
//! another clock, or (for the camera) of another size than the camera model. Everything else is a
//! warning the operator should still read (a frame that does not match ros2.toml).

use super::heard::Heard;
use crate::ros2::source::STAMP_TOLERANCE_S;

/// What the robot expects of one input.
#[derive(Debug, Clone)]
pub struct Expectation {
    /// The input's name in the report: camera, camera_info, imu, wheel_odometry, lidar_odometry,
    /// scan, clock.
    pub input: &'static str,
    pub topic: String,
    /// The DDS type name the robot reads.
    pub dds_type: String,
    /// The robot stands still without it (the watchdog's streams; the camera for TerraPN).
    pub required: bool,
    /// Below this rate the watchdog takes the stream for stale (Hz).
    pub min_rate_hz: Option<f64>,
    /// The rate the config assumes (camera.toml's `rate_hz`), warned about below half of it.
    pub nominal_rate_hz: Option<f64>,
    /// The header frame the config names, and the key that names it.
    pub frame: Option<(String, &'static str)>,
    /// The image size of the camera model (camera.toml).
    pub image_size: Option<(u32, u32)>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Problem {
    pub what: String,
    pub fix: String,
    pub blocks_driving: bool,
}

/// Every problem of input `e`, from what was heard of it over `listened_s` seconds.
pub fn diagnose(e: &Expectation, h: &Heard, listened_s: f64) -> Vec<Problem> {
    let mut out = Vec::new();
    let mut problem = |what: String, fix: String, blocks: bool| {
        out.push(Problem {
            what,
            fix,
            blocks_driving: blocks && e.required,
        })
    };
    if h.count == 0 {
        problem(
            format!("{}: nothing heard on {} in {listened_s:.0} s", e.input, e.topic),
            format!(
                "start the driver that publishes it, or set topics.{} in ros2.toml to the topic it \
                 publishes on (`ros2 topic list`)",
                e.input
            ),
            true,
        );
        return out;
    }
    if let Some(ty) = h.dds_type.as_deref().filter(|ty| *ty != e.dds_type) {
        problem(
            format!(
                "{}: {} carries {ty}, the robot reads {}",
                e.input, e.topic, e.dds_type
            ),
            format!(
                "point topics.{} at the topic that carries {}",
                e.input, e.dds_type
            ),
            true,
        );
    }
    if h.undecodable > 0 {
        problem(
            format!(
                "{}: {} of {} messages could not be read ({})",
                e.input,
                h.undecodable,
                h.count,
                h.first_error.as_deref().unwrap_or("?")
            ),
            "publish the standard message (CDR, little endian); an image as rgb8 or bgr8".into(),
            h.undecodable == h.count,
        );
    }
    rate_problems(e, h, &mut problem);
    if let (Some((want, key)), Some(got)) = (&e.frame, &h.frame_id) {
        if want != got {
            problem(
                format!(
                    "{}: header.frame_id is `{got}`, ros2.toml {key} is `{want}`",
                    e.input
                ),
                format!("set {key} = \"{got}\" in ros2.toml, or publish in `{want}`"),
                false,
            );
        }
    }
    if let Some(offset) = h.stamp_offset().filter(|o| o.abs() > STAMP_TOLERANCE_S) {
        problem(
            format!(
                "{}: stamped {offset:+.1} s from the robot's clock (tolerance {STAMP_TOLERANCE_S} s): \
                 the watchdog takes it for stale",
                e.input
            ),
            "stamp on the robot's clock: sync the machines (chrony/NTP), or with a simulator set \
             use_sim_time = true in ros2.toml"
                .into(),
            true,
        );
    }
    image_problems(e, h, &mut problem);
    out
}

fn rate_problems(e: &Expectation, h: &Heard, problem: &mut impl FnMut(String, String, bool)) {
    let Some(rate) = h.rate_hz() else {
        if e.min_rate_hz.is_some() {
            problem(
                format!("{}: only {} message heard, no rate", e.input, h.count),
                "publish it continuously (the watchdog needs a steady stream)".into(),
                true,
            );
        }
        return;
    };
    if let Some(min) = e.min_rate_hz.filter(|&min| rate < min) {
        problem(
            format!(
                "{}: {rate:.1} Hz; below {min:.1} Hz the watchdog stops the robot",
                e.input
            ),
            "raise the driver's rate, or navigation.stale_after_periods in navigation.toml".into(),
            true,
        );
    }
    if let Some(nominal) = e.nominal_rate_hz.filter(|&n| rate < 0.5 * n) {
        problem(
            format!("{}: {rate:.1} Hz, camera.toml says {nominal} Hz", e.input),
            "set camera.toml rate_hz to the camera's rate, or the driver's frame rate".into(),
            false,
        );
    }
}

fn image_problems(e: &Expectation, h: &Heard, problem: &mut impl FnMut(String, String, bool)) {
    let (Some((want_w, want_h)), Some((encoding, w, hgt))) = (e.image_size, &h.image) else {
        return;
    };
    if (*w, *hgt) != (want_w, want_h) {
        problem(
            format!(
                "{}: images are {w}×{hgt}, camera.toml says {want_w}×{want_h}",
                e.input
            ),
            "set width and height in camera.toml (and the intrinsics that go with them) to the \
             driver's, or the driver's resolution to camera.toml's"
                .into(),
            true,
        );
    }
    // A CompressedImage names its codec in its own bytes (refused as undecodable if not JPEG or
    // PNG); the raw encodings apply to sensor_msgs/Image only.
    let compressed = e.dds_type.ends_with("CompressedImage_");
    if !compressed && encoding != "rgb8" && encoding != "bgr8" {
        problem(
            format!("{}: encoding `{encoding}`; the robot reads rgb8 or bgr8", e.input),
            "set the driver's output encoding to rgb8 or bgr8 (or convert with image_proc)".into(),
            true,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odometry() -> Expectation {
        Expectation {
            input: "wheel_odometry",
            topic: "/odom".into(),
            dds_type: "nav_msgs::msg::dds_::Odometry_".into(),
            required: true,
            min_rate_hz: Some(10.0 / 3.0),
            nominal_rate_hz: None,
            frame: Some(("odom".into(), "frames.odom")),
            image_size: None,
        }
    }

    /// `n` messages 0.1 s apart, stamped `offset` s from their arrival, in `frame`.
    fn heard(n: u64, offset: f64, frame: &str) -> Heard {
        Heard {
            count: n,
            timed: n,
            first: (n > 0).then_some(0.0),
            last: (n > 0).then_some(0.1 * (n.max(1) - 1) as f64),
            dds_type: Some("nav_msgs::msg::dds_::Odometry_".into()),
            type_hash: None,
            frame_id: Some(frame.into()),
            offsets: vec![offset; n as usize],
            ..Heard::default()
        }
    }

    #[test]
    fn a_healthy_stream_has_no_problem() {
        assert_eq!(diagnose(&odometry(), &heard(50, 0.01, "odom"), 5.0), vec![]);
    }

    #[test]
    fn a_missing_topic_blocks_and_names_the_key_to_set() {
        let p = diagnose(&odometry(), &Heard::default(), 5.0);
        assert_eq!(p.len(), 1);
        assert!(p[0].blocks_driving);
        assert!(
            p[0].what.contains("/odom") && p[0].fix.contains("topics.wheel_odometry"),
            "{p:?}"
        );
        // The same input, not required: named, not blocking.
        let optional = Expectation {
            required: false,
            ..odometry()
        };
        assert!(!diagnose(&optional, &Heard::default(), 5.0)[0].blocks_driving);
    }

    #[test]
    fn a_wrong_frame_warns_and_a_stamp_off_the_clock_blocks() {
        let p = diagnose(&odometry(), &heard(50, 0.0, "base_link"), 5.0);
        assert_eq!(p.len(), 1, "{p:?}");
        assert!(!p[0].blocks_driving);
        assert!(p[0].fix.contains("frames.odom = \"base_link\""), "{p:?}");
        let p = diagnose(&odometry(), &heard(50, 5.0, "odom"), 5.0);
        assert_eq!(p.len(), 1, "{p:?}");
        assert!(p[0].blocks_driving && p[0].what.contains("+5.0 s"), "{p:?}");
    }

    #[test]
    fn a_stream_slower_than_the_watchdog_allows_blocks() {
        // 2 Hz: five messages over 2 s.
        let mut h = heard(5, 0.0, "odom");
        h.last = Some(2.0);
        let p = diagnose(&odometry(), &h, 5.0);
        assert_eq!(p.len(), 1, "{p:?}");
        assert!(p[0].blocks_driving && p[0].what.contains("2.0 Hz"), "{p:?}");
    }

    /// A camera heard at 640 × 480 in `encoding` (a compressed one's format string).
    fn camera(dds_type: &str, encoding: &str, size: (u32, u32)) -> (Expectation, Heard) {
        let e = Expectation {
            input: "camera",
            topic: "/camera/image_raw".into(),
            dds_type: dds_type.into(),
            frame: Some(("camera".into(), "frames.camera")),
            image_size: Some((640, 480)),
            ..odometry()
        };
        let h = Heard {
            image: Some((encoding.into(), size.0, size.1)),
            dds_type: Some(dds_type.into()),
            ..heard(50, 0.0, "camera")
        };
        (e, h)
    }

    #[test]
    fn a_raw_image_needs_rgb_and_a_compressed_one_only_the_size() {
        const RAW: &str = "sensor_msgs::msg::dds_::Image_";
        const COMPRESSED: &str = "sensor_msgs::msg::dds_::CompressedImage_";
        let (e, h) = camera(RAW, "mono8", (640, 480));
        let p = diagnose(&e, &h, 5.0);
        assert!(
            p.len() == 1 && p[0].what.contains("mono8") && p[0].blocks_driving,
            "{p:?}"
        );
        let (e, h) = camera(COMPRESSED, "bgr8; jpeg compressed bgr8", (640, 480));
        assert_eq!(diagnose(&e, &h, 5.0), vec![]);
        let (e, h) = camera(COMPRESSED, "bgr8; jpeg compressed bgr8", (1280, 720));
        let p = diagnose(&e, &h, 5.0);
        assert!(
            p.len() == 1 && p[0].what.contains("1280×720") && p[0].blocks_driving,
            "{p:?}"
        );
    }
}
