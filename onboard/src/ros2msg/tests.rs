//! Our CDR against rosbags' (fixtures/ros2/golden.json, made by fixtures/ros2/make_golden.py): the
//! bytes must be identical, and decoding rosbags' bytes must give back the inputs.

use super::messages::{self, Frames};
use serde_json::Value;
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::{ImuSample, LaserScan};

fn golden() -> Value {
    serde_json::from_str(include_str!("../../../fixtures/ros2/golden.json")).expect("golden.json")
}

fn case(name: &str) -> (Value, Vec<u8>) {
    let g = golden();
    let c = &g["cases"][name];
    let hex = c["cdr_hex"].as_str().expect("cdr_hex");
    let bytes = (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
        .collect();
    (c["inputs"].clone(), bytes)
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn t(i: &Value) -> f64 {
    messages::seconds_of(
        i["sec"].as_i64().expect("sec") as i32,
        i["nanosec"].as_u64().expect("ns") as u32,
    )
}

fn frames_with(name: &str, value: &str) -> Frames {
    let mut frames = Frames::default();
    match name {
        "imu" => frames.imu = value.into(),
        "laser" => frames.laser = value.into(),
        "odom" => frames.odom = value.into(),
        _ => {}
    }
    frames
}

#[test]
fn twist_matches_rosbags() {
    let (i, bytes) = case("twist");
    assert_eq!(messages::twist(f(&i["v"]), f(&i["omega"])), bytes);
    assert_eq!(messages::read_twist(&bytes), Ok((f(&i["v"]), f(&i["omega"]))));
}

#[test]
fn imu_matches_rosbags() {
    let (i, bytes) = case("imu");
    let v3 = |k: &str| -> [f64; 3] {
        let a = i[k].as_array().expect("array");
        [f(&a[0]), f(&a[1]), f(&a[2])]
    };
    let sample = ImuSample {
        t: t(&i),
        gyro: v3("gyro"),
        accel: v3("accel"),
    };
    let frames = frames_with("imu", i["frame_id"].as_str().expect("frame"));
    assert_eq!(messages::imu(&sample, &frames), bytes);
    assert_eq!(messages::read_imu(&bytes), Ok(sample));
}

#[test]
fn laser_scan_matches_rosbags() {
    let (i, bytes) = case("scan");
    let scan = LaserScan {
        t: t(&i),
        angle_min: f(&i["angle_min"]),
        angle_increment: f(&i["angle_increment"]),
        range_min: f(&i["range_min"]),
        range_max: f(&i["range_max"]),
        ranges: i["ranges"]
            .as_array()
            .expect("ranges")
            .iter()
            .map(|r| f(r) as f32)
            .collect(),
    };
    let frames = frames_with("laser", i["frame_id"].as_str().expect("frame"));
    assert_eq!(messages::laser_scan(&scan, f(&i["scan_time"]), &frames), bytes);
    let back = messages::read_laser_scan(&bytes).expect("decodes");
    // Angles and range limits are float32 on the wire.
    assert_eq!(back.ranges, scan.ranges);
    assert_eq!(back.t, scan.t);
    assert!((back.angle_min - scan.angle_min).abs() < 1e-6);
    assert!((back.angle_increment - scan.angle_increment).abs() < 1e-7);
}

#[test]
fn odometry_matches_rosbags() {
    let (i, bytes) = case("odometry");
    let pose = Pose2::new(f(&i["x"]), f(&i["y"]), f(&i["theta"]));
    let frames = frames_with("odom", i["frame_id"].as_str().expect("frame"));
    assert_eq!(i["child_frame_id"].as_str(), Some(frames.base.as_str()));
    assert_eq!(
        messages::odometry(t(&i), &pose, (f(&i["v"]), f(&i["omega"])), &frames),
        bytes
    );
    let (bt, back, (v, omega)) = messages::read_odometry(&bytes).expect("decodes");
    assert_eq!(
        (bt, back.x, back.y, v, omega),
        (t(&i), pose.x, pose.y, f(&i["v"]), f(&i["omega"]))
    );
    assert!((back.theta - pose.theta).abs() < 1e-12);
}

#[test]
fn goal_pose_matches_rosbags() {
    let (i, bytes) = case("goal_pose");
    let frames = frames_with("odom", i["frame_id"].as_str().expect("frame"));
    let goal = terrapn_core::sensors::GoalPose {
        t: t(&i),
        x: f(&i["x"]),
        y: f(&i["y"]),
    };
    assert_eq!(messages::goal_pose(&goal, f(&i["theta"]), &frames), bytes);
    assert_eq!(
        messages::read_goal_pose(&bytes, &frames.odom).expect("decodes"),
        goal
    );
    // A goal in another frame (e.g. `map`) is refused: the robot cannot transform it.
    assert!(messages::read_goal_pose(&bytes, "map").is_err());
}

#[test]
fn image_matches_rosbags() {
    let (i, bytes) = case("image");
    let (w, h) = (
        i["width"].as_u64().expect("w") as u32,
        i["height"].as_u64().expect("h") as u32,
    );
    let data: Vec<u8> = i["data"]
        .as_array()
        .expect("data")
        .iter()
        .map(|v| v.as_u64().expect("byte") as u8)
        .collect();
    let image = image::RgbImage::from_raw(w, h, data).expect("image");
    assert_eq!(
        messages::image_rgb8(t(&i), &image, i["frame_id"].as_str().expect("frame")),
        bytes
    );
    let frame = messages::read_camera_frame(&bytes).expect("decodes");
    assert_eq!((frame.t, frame.image), (t(&i), image));
}

#[test]
fn the_schema_texts_name_their_nested_types() {
    // The generator's output, checked in: each nested definition follows a line of 80 `=`.
    let odom = super::schema::ODOMETRY.schema;
    assert!(odom.contains("MSG: geometry_msgs/PoseWithCovariance"));
    assert!(odom.lines().any(|l| l.len() == 80 && l.chars().all(|c| c == '=')));
    assert!(super::schema::IMAGE.schema.contains("uint8[] data"));
}

#[test]
fn stamps_round_to_the_nearest_nanosecond_and_carry_into_the_seconds() {
    // By hand: 0.9999999999 s is 999 999 999.9 ns, nearest 1 000 000 000 ns = 1 s exactly.
    assert_eq!(messages::time_of(1.0 - 1e-10), (1, 0));
    assert_eq!(messages::time_of(2.5), (2, 500_000_000));
    // A stamp read back and written again is the same stamp (replay sees what the robot saw).
    for ns in [1u32, 123_456_789, 999_999_999] {
        let t = messages::seconds_of(7, ns);
        assert_eq!(messages::time_of(t), (7, ns), "{t}");
    }
}

#[test]
fn occupancy_grid_matches_rosbags() {
    let (i, bytes) = case("occupancy_grid");
    let data: Vec<i8> = i["data"]
        .as_array()
        .expect("data")
        .iter()
        .map(|v| v.as_i64().expect("cell") as i8)
        .collect();
    let grid = messages::OccupancyGrid {
        t: t(&i),
        frame: i["frame_id"].as_str().expect("frame"),
        resolution: f(&i["resolution"]) as f32,
        width: i["width"].as_u64().expect("width") as u32,
        height: i["height"].as_u64().expect("height") as u32,
        origin: (f(&i["origin_x"]), f(&i["origin_y"])),
        data: &data,
    };
    assert_eq!(messages::occupancy_grid(&grid), bytes);
}

#[test]
fn camera_info_matches_rosbags() {
    let (i, bytes) = case("camera_info");
    let info = messages::read_camera_info(&bytes).expect("camera_info");
    let floats = |k: &str| -> Vec<f64> { i[k].as_array().expect("array").iter().map(f).collect() };
    assert_eq!(info.t, t(&i));
    assert_eq!(info.frame_id, i["frame_id"].as_str().expect("frame"));
    assert_eq!((u64::from(info.width), u64::from(info.height)), (640, 480));
    assert_eq!(info.distortion_model, "plumb_bob");
    assert_eq!(info.d, floats("d"));
    assert_eq!(info.k.to_vec(), floats("k"));
    // make_golden.py's P: K's focal lengths and centre, as for an undistorted camera.
    assert_eq!(
        info.p.to_vec(),
        vec![400.0, 0.0, 321.5, 0.0, 0.0, 410.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    );
    assert_eq!((info.binning, info.roi), ((0, 0), [0; 4]));
    assert!(
        messages::read_camera_info(&bytes[..60]).is_err(),
        "a cut CameraInfo is an error"
    );
}

#[test]
fn clock_matches_rosbags() {
    let (i, bytes) = case("clock");
    assert_eq!(messages::read_clock(&bytes), Ok(t(&i)));
    assert!(
        messages::read_clock(&bytes[..8]).is_err(),
        "a short clock is an error"
    );
}

/// Pillow's PNG and JPEG of a two-colour frame, in rosbags' CDR: the decoded frame has the inputs'
/// size, stamp and colours (exact for PNG; JPEG is lossy, within a few levels on flat 8 × 8 blocks),
/// the layout is read without decoding, and our writer's bytes are rosbags'.
#[test]
fn compressed_images_match_rosbags_and_pillow() {
    use super::compressed::{compressed_image, read_compressed_frame, read_compressed_layout};
    for (name, tolerance) in [("compressed_png", 0), ("compressed_jpeg", 6)] {
        let (i, bytes) = case(name);
        let frame = read_compressed_frame(&bytes, (16, 8)).expect(name);
        assert_eq!(frame.t, t(&i), "{name}");
        assert_eq!(frame.image.dimensions(), (16, 8), "{name}");
        let colour = |k: &str| -> Vec<i64> {
            i[k].as_array()
                .expect("rgb")
                .iter()
                .map(|c| c.as_i64().expect("level"))
                .collect()
        };
        for (x, y) in [(0, 0), (7, 7), (3, 4), (8, 0), (15, 7), (12, 3)] {
            let want = colour(if x < 8 { "left" } else { "right" });
            let got = frame.image.get_pixel(x, y).0;
            for c in 0..3 {
                let off = (i64::from(got[c]) - want[c]).abs();
                assert!(
                    off <= tolerance,
                    "{name} ({x}, {y}) channel {c}: {got:?} against {want:?}"
                );
            }
        }
        let format = i["format"].as_str().expect("format");
        assert_eq!(
            read_compressed_layout(&bytes),
            Ok((format.to_string(), 16, 8)),
            "{name}"
        );
        let mut r = super::cdr::CdrReader::new(&bytes).expect("cdr");
        let (_, frame_id) = messages::read_header(&mut r).expect("header");
        assert_eq!(r.string().as_deref(), Ok(format));
        let data = r.bytes_seq().expect("data");
        assert_eq!(
            compressed_image(t(&i), format, data, &frame_id),
            bytes,
            "{name}: our writer"
        );
    }
}

/// Hostile compressed frames are errors, never panics or big allocations: larger than the camera
/// model, cut anywhere, or not JPEG or PNG.
#[test]
fn compressed_images_refuse_what_they_cannot_trust() {
    use super::compressed::{compressed_image, read_compressed_frame};
    let (_, bytes) = case("compressed_jpeg");
    assert!(
        read_compressed_frame(&bytes, (15, 8)).is_err(),
        "wider than the camera model"
    );
    assert!(
        read_compressed_frame(&bytes, (16, 7)).is_err(),
        "taller than the camera model"
    );
    for cut in (0..bytes.len()).step_by(7) {
        assert!(
            read_compressed_frame(&bytes[..cut], (16, 8)).is_err(),
            "cut at {cut}"
        );
    }
    let gif = compressed_image(1.0, "gif", b"GIF89a\x10\x00\x08\x00", "camera");
    assert!(read_compressed_frame(&gif, (16, 8)).is_err(), "a GIF");
    let text = compressed_image(1.0, "jpeg", b"not an image at all", "camera");
    assert!(read_compressed_frame(&text, (16, 8)).is_err(), "no codec");
}

/// rosbags' /tf_static of a camera on a mast: both transforms back with their frames, stamp,
/// translation and quaternion; our writer gives rosbags' bytes; a cut message or a count that cannot
/// fit is an error.
#[test]
fn tf_message_matches_rosbags() {
    use super::tf::{read_tf_message, tf_message};
    let (i, bytes) = case("tf_static");
    let got = read_tf_message(&bytes).expect("TFMessage");
    let expected = i["transforms"].as_array().expect("transforms");
    assert_eq!(got.len(), expected.len());
    let floats = |v: &Value| -> Vec<f64> { v.as_array().expect("array").iter().map(f).collect() };
    for (g, e) in got.iter().zip(expected) {
        assert_eq!(g.t, t(&i));
        assert_eq!(g.parent, e["parent"].as_str().expect("parent"));
        assert_eq!(g.child, e["child"].as_str().expect("child"));
        assert_eq!(g.translation.to_vec(), floats(&e["t"]));
        assert_eq!(g.rotation.to_vec(), floats(&e["q"]));
    }
    assert_eq!(tf_message(&got), bytes);
    // Python's quaternions of a camera_link pitched 20° down and REP-103's optical rotation give
    // that mount back: pitch 20°, no yaw or roll, 0.3 m ahead and 0.6 m up.
    let mut tree = crate::ros2::tf_tree::TfTree::default();
    for x in &got {
        tree.insert(x).expect("insert");
    }
    let pose = tree.lookup("base_link", "camera_optical").expect("chain");
    let mount = terrapn_core::config::CameraMount::from_optical_pose(
        pose.translation.vector,
        pose.rotation.to_rotation_matrix().matrix(),
    );
    for (got, want) in [
        (mount.x, 0.3),
        (mount.z, 0.6),
        (mount.pitch_deg, 20.0),
        (mount.yaw_deg, 0.0),
        (mount.roll_deg, 0.0),
    ] {
        assert!((got - want).abs() < 1e-9, "{mount:?}");
    }
    assert!(read_tf_message(&bytes[..bytes.len() - 1]).is_err(), "cut");
    let mut huge = bytes.clone();
    huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(
        matches!(
            read_tf_message(&huge),
            Err(super::cdr::CdrError::SequenceTooLong { .. })
        ),
        "a count that cannot fit"
    );
}

/// The type hashes in the keys are rosbags' RIHS01 (REP-2011) for Jazzy.
#[test]
fn type_hashes_are_rosbags_rihs01() {
    use super::schema::*;
    let g = golden();
    let hashes = &g["type_hashes_jazzy"];
    for ty in [
        TWIST,
        IMU,
        LASER_SCAN,
        ODOMETRY,
        IMAGE,
        POSE_STAMPED,
        OCCUPANCY_GRID,
        CLOCK,
        CAMERA_INFO,
        COMPRESSED_IMAGE,
        TF_MESSAGE,
    ] {
        assert_eq!(hashes[ty.name].as_str(), Some(ty.rihs01), "{}", ty.name);
    }
}
