//! The robot's binary on a ROS 2 graph, seen from outside: this test plays the rmw_zenoh side with
//! nothing of the project's adapter code. It is the graph's router (as `rmw_zenohd` is), it plays a
//! recorded sensor stream as ROS 2 messages (the recording's CDR bytes, restamped, under keys and
//! attachments built here from rmw_zenoh's format and rosbags' type hashes), and it listens to
//! `cmd_vel`, the terrain cost map and the graph's liveliness tokens.
//!
//! The tests run beside one another (`light`): they replay streams at their recorded pace and keep
//! 0.03 cores busy on average (the binary run alone, `/proc/stat`, 2-core AMD EPYC); their timing
//! checks are medians of the robot's own stamps.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_tests::harness::{free_port, light, repo_root, start_trainer, store_stats, Proc};
use terrapn_tests::ros2_graph::{
    attachment, clock_cdr, dds, grey_image, liveliness_keys, router, type_hash, unix_now, Cdr,
};
use zenoh::Wait;

/// One recorded message to play.
struct Recorded {
    topic: String,
    ros_type: String,
    stamp: f64,
    /// Shared: every camera frame of the teleop test carries the same image.
    cdr: Arc<Vec<u8>>,
    /// Seconds added to the stamp when played (a publisher on another clock).
    skew_s: f64,
}

/// The sensor messages of the checked-in recording, and the goal it drove to.
fn recording() -> (Vec<Recorded>, (f64, f64)) {
    let bytes = std::fs::read(repo_root().join("fixtures/ros2/dwa-scenario-3.mcap")).expect("fixture");
    let mut out = Vec::new();
    let mut goal = None;
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        let topic = m.channel.topic.clone();
        if topic == "/terrapn/run" {
            let info: serde_json::Value = serde_json::from_slice(&m.data).expect("run info");
            goal = Some((
                info["goal"][0].as_f64().expect("x"),
                info["goal"][1].as_f64().expect("y"),
            ));
            continue;
        }
        let Some(schema) = m.channel.schema.as_ref() else {
            continue;
        };
        if !["/imu/data", "/odom", "/odom/lidar", "/scan"].contains(&topic.as_str()) {
            continue;
        }
        // Every played type starts with std_msgs/Header: the stamp right after the 4-byte
        // encapsulation header.
        let sec = i32::from_le_bytes(m.data[4..8].try_into().expect("sec"));
        let nanosec = u32::from_le_bytes(m.data[8..12].try_into().expect("nanosec"));
        out.push(Recorded {
            topic,
            ros_type: schema.name.clone(),
            stamp: f64::from(sec) + f64::from(nanosec) * 1e-9,
            cdr: Arc::new(m.data.to_vec()),
            skew_s: 0.0,
        });
    }
    out.sort_by(|a, b| a.stamp.total_cmp(&b.stamp));
    (out, goal.expect("the recording names its goal"))
}

/// A sample as it came back: when, its key, payload and attachment.
type Heard = (Instant, String, Vec<u8>, Vec<u8>);

/// A Twist that came back: when, (v, ω), and its attachment's seq and source time.
#[derive(Debug, Clone, Copy)]
struct Command {
    at: Instant,
    v: f64,
    omega: f64,
    seq: i64,
    source_ns: i64,
}

fn wait_for_graph(session: &zenoh::Session, robot: &Proc) -> Vec<String> {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let keys = liveliness_keys(session);
        if keys.iter().filter(|k| k.contains("/MS/")).count() >= 6 && keys.iter().any(|k| k.contains("/MP/"))
        {
            return keys;
        }
        assert!(
            Instant::now() < deadline,
            "the robot's node did not appear on the graph: {keys:?}\n{}",
            robot.log_tail()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Play `msgs` at their recorded pace, restamped onto the wall clock; `/scan` as a Humble publisher
/// would (no type hash), the rest as Jazzy.
fn play(session: &zenoh::Session, msgs: &[Recorded]) {
    play_paced(session, msgs, 1.0, None);
}

/// Play `msgs` `speed` times faster than recorded, restamped from `stamp_zero` (a simulator's
/// clock) or from the wall clock now.
fn play_paced(session: &zenoh::Session, msgs: &[Recorded], speed: f64, stamp_zero: Option<f64>) {
    let mut publishers = BTreeMap::new();
    let mut seqs: BTreeMap<String, i64> = BTreeMap::new();
    let (t0, start) = (msgs[0].stamp, Instant::now());
    let zero = stamp_zero.unwrap_or_else(unix_now);
    for m in msgs {
        let due = start + Duration::from_secs_f64((m.stamp - t0) / speed);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let hash = if m.topic == "/scan" {
            "TypeHashNotSupported".to_string()
        } else {
            type_hash(&m.ros_type)
        };
        let key = format!("0/{}/{}/{hash}", m.topic.trim_matches('/'), dds(&m.ros_type));
        let publisher = publishers
            .entry(key.clone())
            .or_insert_with(|| session.declare_publisher(key.clone()).wait().expect("publisher"));
        let stamp = zero + (m.stamp - t0) + m.skew_s;
        let mut cdr = m.cdr.as_ref().clone();
        cdr[4..8].copy_from_slice(&(stamp.floor() as i32).to_le_bytes());
        cdr[8..12].copy_from_slice(
            &(((stamp - stamp.floor()) * 1e9) as u32)
                .min(999_999_999)
                .to_le_bytes(),
        );
        let seq = seqs.entry(key).or_insert(0);
        *seq += 1;
        publisher
            .put(cdr)
            .attachment(attachment(*seq, 0xAB))
            .wait()
            .expect("put");
    }
}

/// A Twist as rmw_zenoh sends it, checked by hand: the Jazzy key, 52 bytes of CDR (encapsulation,
/// then linear and angular as six f64), and the 33-byte attachment.
fn decode_twist((at, key, p, a): &Heard) -> Command {
    assert_eq!(
        key.rsplit('/').next(),
        Some(type_hash("geometry_msgs/msg/Twist").as_str()),
        "{key}"
    );
    assert_eq!(p.len(), 52, "Twist in CDR is 52 bytes");
    assert_eq!(&p[..4], &[0, 1, 0, 0], "CDR little-endian encapsulation");
    assert_eq!(a.len(), 33, "rmw_zenoh's attachment");
    assert_eq!(a[16], 0x10, "a 16-byte GID");
    let f = |i: usize| f64::from_le_bytes(p[i..i + 8].try_into().expect("f64"));
    Command {
        at: *at,
        v: f(4),
        omega: f(44),
        seq: i64::from_le_bytes(a[..8].try_into().expect("seq")),
        source_ns: i64::from_le_bytes(a[8..16].try_into().expect("ts")),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every cmd_vel sample that comes back, as heard.
fn listen_cmd_vel(graph: &zenoh::Session) -> (Arc<Mutex<Vec<Heard>>>, zenoh::pubsub::Subscriber<()>) {
    let heard: Arc<Mutex<Vec<Heard>>> = Arc::default();
    let h = heard.clone();
    let sub = graph
        .declare_subscriber("0/cmd_vel/geometry_msgs::msg::dds_::Twist_/*")
        .callback(move |s| {
            let a = s.attachment().map(|a| a.to_bytes().to_vec()).unwrap_or_default();
            if let Ok(mut h) = h.lock() {
                h.push((
                    Instant::now(),
                    s.key_expr().to_string(),
                    s.payload().to_bytes().to_vec(),
                    a,
                ));
            }
        })
        .wait()
        .expect("cmd_vel subscriber");
    (heard, sub)
}

/// The node and its endpoints as rmw_zenoh spells them (topic slashes as `%`).
fn check_tokens(keys: &[String]) {
    for expected in [
        "/NN/%/%/terrapn_onboard",
        "/MP/%/%/terrapn_onboard/%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_",
        "/MP/%/%/terrapn_onboard/%terrain_costmap/nav_msgs::msg::dds_::OccupancyGrid_/RIHS01_",
        "/MS/%/%/terrapn_onboard/%imu%data/sensor_msgs::msg::dds_::Imu_/RIHS01_",
        "/MS/%/%/terrapn_onboard/%odom%lidar/nav_msgs::msg::dds_::Odometry_/",
        "/MS/%/%/terrapn_onboard/%scan/sensor_msgs::msg::dds_::LaserScan_/",
    ] {
        assert!(
            keys.iter().any(|k| k.contains(expected)),
            "no token with {expected}: {keys:?}"
        );
    }
}

/// While the stream ran (after a second to settle): 10 Hz by the robot's own stamps, consecutive
/// sequence numbers, and driving; after it stopped (plus 1 s, well past the watchdog's 3 periods):
/// only stops.
fn check_commands(cmds: &[Command], stream: (Instant, Instant), out: &serde_json::Value) {
    let during: Vec<&Command> = cmds
        .iter()
        .filter(|c| c.at > stream.0 + Duration::from_secs(1) && c.at < stream.1)
        .collect();
    assert!(
        during.len() > 30,
        "{} commands while the stream ran: {out}",
        during.len()
    );
    let gaps = during
        .windows(2)
        .map(|w| (w[1].source_ns - w[0].source_ns) as f64 * 1e-9)
        .collect();
    let period = median(gaps);
    let after: Vec<&Command> = cmds
        .iter()
        .filter(|c| c.at > stream.1 + Duration::from_secs(1))
        .collect();
    eprintln!(
        "{} commands during the stream, median period {period:.4} s; {} after it; inputs {}",
        during.len(),
        after.len(),
        out["inputs"]
    );
    assert!(
        (0.09..=0.11).contains(&period),
        "commands every {period:.3} s (median of the robot's own stamps), not 10 Hz"
    );
    assert!(
        during.windows(2).all(|w| w[1].seq == w[0].seq + 1),
        "sequence numbers skip"
    );
    assert!(
        during.iter().any(|c| c.v > 0.05),
        "the robot never drove toward the goal: {out}"
    );
    assert!(
        after.len() > 10,
        "the loop kept commanding after the stream: {}",
        after.len()
    );
    assert!(
        after.iter().all(|c| c.v == 0.0 && c.omega == 0.0),
        "the robot moved without sensors: {:?}",
        after.iter().find(|c| c.v != 0.0 || c.omega != 0.0)
    );
    let stops = &out["stats"]["watchdog_stops"];
    assert!(stops.as_array().is_some_and(|s| !s.is_empty()), "{out}");
}

/// Every played message was heard and decoded, Humble-keyed scans included.
fn check_inputs(msgs: &[Recorded], out: &serde_json::Value) {
    let received: BTreeMap<String, u64> = out["inputs"]["received"]
        .as_array()
        .expect("received")
        .iter()
        .map(|p| {
            (
                p[0].as_str().expect("name").to_string(),
                p[1].as_u64().expect("n"),
            )
        })
        .collect();
    let played = |topic: &str| msgs.iter().filter(|m| m.topic == topic).count() as u64;
    assert_eq!(received["imu"], played("/imu/data"), "{out}");
    assert_eq!(received["wheel_odometry"], played("/odom"), "{out}");
    assert_eq!(received["lidar_odometry"], played("/odom/lidar"), "{out}");
    assert_eq!(
        received["scan"],
        played("/scan"),
        "Humble-keyed scans heard too: {out}"
    );
    assert_eq!(out["inputs"]["dropped"], 0, "{out}");
}

#[test]
fn a_ros2_graph_drives_the_robot_at_10_hz_and_it_stops_when_the_sensors_stop() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let (msgs, goal) = recording();
    assert!(msgs.len() > 1000, "{} messages", msgs.len());
    let port = free_port();
    let graph = router(port);
    let (heard, _cmd_sub) = listen_cmd_vel(&graph);
    let (goal_arg, connect) = (format!("{},{}", goal.0, goal.1), format!("tcp/127.0.0.1:{port}"));
    let args = [
        "run",
        "--source",
        "ros2",
        "--connect",
        &connect,
        "--goal",
        &goal_arg,
        "--method",
        "dwa",
        "--json",
    ];
    let mut robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), "robot");
    check_tokens(&wait_for_graph(&graph, &robot));
    // The loop runs (stopped, no sensors yet) before the stream starts.
    let deadline = Instant::now() + Duration::from_secs(20);
    while heard.lock().expect("commands").is_empty() {
        assert!(
            Instant::now() < deadline,
            "no cmd_vel before the stream:\n{}",
            robot.log_tail()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let stream_start = Instant::now();
    play(&graph, &msgs);
    let stream_end = Instant::now();
    std::thread::sleep(Duration::from_secs(3));
    // A late subscriber still gets the last terrain cost map (TRANSIENT_LOCAL).
    let late = late_costmap(&graph);
    robot.terminate();
    robot.wait(Duration::from_secs(20));
    let out = robot.summary();
    let cmds: Vec<Command> = heard.lock().expect("commands").iter().map(decode_twist).collect();
    check_commands(&cmds, (stream_start, stream_end), &out);
    check_inputs(&msgs, &out);
    check_costmap(&late);
}

/// The last OccupancyGrid, fetched by a subscriber declared now (zenoh-ext's advanced subscriber
/// with history, as rmw_zenoh's TRANSIENT_LOCAL subscriptions are).
fn late_costmap(session: &zenoh::Session) -> Vec<u8> {
    use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig};
    let sub = session
        .declare_subscriber("0/terrain_costmap/nav_msgs::msg::dds_::OccupancyGrid_/*")
        .history(HistoryConfig::default().detect_late_publishers())
        .wait()
        .expect("advanced subscriber");
    let sample = sub
        .recv_timeout(Duration::from_secs(5))
        .expect("recv")
        .expect("no terrain cost map reached a late subscriber");
    sample.payload().to_bytes().to_vec()
}

/// nav_msgs/OccupancyGrid by hand: header (stamp, "odom"), map_load_time, resolution, width,
/// height, origin pose, then int8 cells, each -1 (unknown) or 0–100.
fn check_costmap(p: &[u8]) {
    assert_eq!(&p[..4], &[0, 1, 0, 0]);
    assert_eq!(&p[12..16], &5u32.to_le_bytes(), "frame id `odom` + NUL");
    assert_eq!(&p[16..21], b"odom\0");
    let u32_at = |i: usize| u32::from_le_bytes(p[i..i + 4].try_into().expect("u32"));
    let resolution = f32::from_le_bytes(p[32..36].try_into().expect("f32"));
    let (width, height) = (u32_at(36), u32_at(40));
    let config = terrapn_core::config::ConfigSet::load(&repo_root().join("config")).expect("config");
    let map = &config.navigation.rolling_map;
    let side = (map.size_m / map.resolution_m).round() as u32;
    assert_eq!((width, height), (side, side));
    assert!((f64::from(resolution) - map.resolution_m).abs() < 1e-6);
    let n = u32_at(100) as usize;
    assert_eq!(n, (side * side) as usize);
    assert_eq!(p.len(), 104 + n);
    assert!(p[104..]
        .iter()
        .all(|&c| c as i8 == -1 || (0..=100).contains(&(c as i8))));
}

/// sensor_msgs/CompressedImage by hand: header (stamp, frame_id), format, data; the data a JPEG of
/// the same mid-grey 640 × 480 frame, as image_transport's `compressed` plugin names it.
fn grey_jpeg(frame_id: &str) -> Vec<u8> {
    let grey = image::RgbImage::from_pixel(640, 480, image::Rgb([128, 128, 128]));
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&grey)
        .expect("jpeg");
    Cdr::default()
        .header(0.0, frame_id) // the stamp is set by `play`
        .string("rgb8; jpeg compressed rgb8")
        .octets(&jpeg)
        .bytes()
}

/// The recording with a camera frame every 0.1 s from its first stamp to its last.
fn recording_with_camera(camera_frame: &str) -> (Vec<Recorded>, (f64, f64)) {
    let (mut msgs, goal) = recording();
    let image = Arc::new(grey_image(camera_frame));
    let (first, last) = (msgs[0].stamp, msgs[msgs.len() - 1].stamp);
    let frames = ((last - first) / 0.1).floor() as usize;
    msgs.extend((0..frames).map(|k| Recorded {
        topic: "/camera/image_raw".into(),
        ros_type: "sensor_msgs/msg/Image".into(),
        stamp: first + 0.1 * k as f64 + 0.05,
        cdr: image.clone(),
        skew_s: 0.0,
    }));
    msgs.sort_by(|a, b| a.stamp.total_cmp(&b.stamp));
    (msgs, goal)
}

#[test]
fn a_robot_driven_by_hand_publishes_no_cmd_vel_and_its_samples_reach_the_trainer() {
    let (msgs, _goal) = recording_with_camera("camera");
    driven_by_hand(None, &msgs);
}

/// A camera driver that publishes only image_transport's `compressed` topic (JPEG, made here by the
/// image crate's encoder): with `camera_transport = "compressed"` the robot decodes it and labels
/// what it is driven over, as from raw frames.
#[test]
fn a_compressed_camera_teaches_like_a_raw_one() {
    let config = terrapn_tests::harness::config_copy(&[
        (
            "ros2.toml",
            "camera_transport = \"raw\"",
            "camera_transport = \"compressed\"",
        ),
        (
            "ros2.toml",
            "camera = \"/camera/image_raw\"",
            "camera = \"/camera/image_raw/compressed\"",
        ),
    ]);
    let (mut msgs, _goal) = recording_with_camera("camera");
    let jpeg = Arc::new(grey_jpeg("camera"));
    for m in msgs.iter_mut().filter(|m| m.topic == "/camera/image_raw") {
        m.topic = "/camera/image_raw/compressed".into();
        m.ros_type = "sensor_msgs/msg/CompressedImage".into();
        m.cdr = jpeg.clone();
    }
    driven_by_hand(Some(config.path()), &msgs);
}

/// The robot driven by hand over `msgs` (`config`: its config folder, else the repository's):
/// no cmd_vel on the graph, and every sample it labelled reaches the trainer's store once.
fn driven_by_hand(config: Option<&std::path::Path>, msgs: &[Recorded]) {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let (port, trainer_port) = (free_port(), free_port());
    let graph = router(port);
    let (heard, _cmd_sub) = listen_cmd_vel(&graph);
    let store = tmp.path().join("store.sqlite");
    let _trainer = start_trainer(trainer_port, &store, tmp.path(), "trainer", &[]);
    let (connect, trainer) = (
        format!("tcp/127.0.0.1:{port}"),
        format!("tcp/127.0.0.1:{trainer_port}"),
    );
    let spool = tmp.path().join("spool").display().to_string();
    let config_dir = config.map_or_else(
        || repo_root().join("config").display().to_string(),
        |c| c.display().to_string(),
    );
    let args = [
        "--config-dir",
        &config_dir,
        "run",
        "--source",
        "ros2",
        "--connect",
        &connect,
        "--teleop",
        "--trainer",
        &trainer,
        "--spool",
        &spool,
        "--json",
    ];
    let mut robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), "robot");
    let keys = wait_for_graph(&graph, &robot);
    assert!(
        !keys.iter().any(|k| k.contains("cmd_vel")),
        "a cmd_vel endpoint is on the graph: {keys:?}"
    );
    assert!(keys
        .iter()
        .any(|k| k.contains("/MP/") && k.contains("terrain_costmap")));
    play(&graph, msgs);
    std::thread::sleep(Duration::from_secs(3));
    let keys = liveliness_keys(&graph);
    assert!(
        !keys.iter().any(|k| k.contains("cmd_vel")),
        "a cmd_vel endpoint is on the graph: {keys:?}"
    );
    robot.terminate();
    robot.wait(Duration::from_secs(30));
    let out = robot.summary();
    assert_eq!(heard.lock().expect("commands").len(), 0, "cmd_vel heard: {out}");
    assert_eq!(out["teleop"], true, "{out}");
    assert_eq!(out["outputs"]["commands"], 0, "{out}");
    let written = out["samples_written"].as_u64().expect("samples_written");
    assert!(written > 0, "nothing labelled while driven by hand: {out}");
    // Every sample the robot labelled is stored once (the spool drains before the robot exits).
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut stored = store_stats(&store, "husky1");
    while stored["count"].as_u64() != Some(written) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(500));
        stored = store_stats(&store, "husky1");
    }
    assert_eq!(
        stored["count"].as_u64(),
        Some(written),
        "store: {stored}, robot: {out}"
    );
    assert_eq!(stored["missing"], 0, "{stored}");
}

/// Wait until `n` subscriptions of the process are on the graph.
fn wait_for_subscriptions(graph: &zenoh::Session, proc: &Proc, n: usize) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while liveliness_keys(graph)
        .iter()
        .filter(|k| k.contains("/MS/"))
        .count()
        < n
    {
        assert!(
            Instant::now() < deadline,
            "not on the graph:\n{}",
            proc.log_tail()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The doctor report's row for `input`.
fn doctor_row(out: &serde_json::Value, input: &str) -> serde_json::Value {
    out["inputs"]
        .as_array()
        .and_then(|rows| rows.iter().find(|r| r["input"] == input))
        .cloned()
        .unwrap_or_else(|| panic!("no row for {input}: {out}"))
}

/// A row's problems as (what, fix, blocks driving).
fn problems_of(row: &serde_json::Value) -> Vec<(String, String, bool)> {
    let text = |p: &serde_json::Value, k: &str| p[k].as_str().unwrap_or("").to_string();
    row["problems"]
        .as_array()
        .map(|ps| {
            ps.iter()
                .map(|p| (text(p, "what"), text(p, "fix"), p["blocks_driving"] == true))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn doctor_names_a_missing_topic_a_wrong_frame_and_a_stamp_off_the_clock_and_exits_1() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    // No /scan at all; the camera in `cam_optical` where ros2.toml says `camera`; wheel odometry
    // stamped 5 s ahead of the clock.
    let (mut msgs, _goal) = recording_with_camera("cam_optical");
    msgs.retain(|m| m.topic != "/scan");
    for m in msgs.iter_mut().filter(|m| m.topic == "/odom") {
        m.skew_s = 5.0;
    }
    let port = free_port();
    let graph = router(port);
    let connect = format!("tcp/127.0.0.1:{port}");
    let args = [
        "doctor",
        "--source",
        "ros2",
        "--connect",
        &connect,
        "--seconds",
        "6",
        "--json",
    ];
    let mut doctor = Proc::spawn("terrapn-onboard", &args, tmp.path(), "doctor");
    wait_for_subscriptions(&graph, &doctor, 5);
    play(&graph, &msgs);
    let status = doctor.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{}", doctor.log_tail());
    let out = doctor.summary();
    assert_eq!(out["can_drive"], false, "{out}");
    let row = |input: &str| doctor_row(&out, input);
    let problems = |input: &str| problems_of(&row(input));
    // The missing topic: named, with the key to set, blocking.
    let scan = problems("scan");
    assert!(
        scan.iter().any(|(what, fix, blocks)| *blocks
            && what.contains("nothing heard on /scan")
            && fix.contains("topics.scan")),
        "{scan:?}"
    );
    // The wrong frame: named with the config key, a warning.
    let camera = problems("camera");
    assert!(
        camera.iter().any(|(what, fix, blocks)| !blocks
            && what.contains("`cam_optical`")
            && fix.contains("frames.camera = \"cam_optical\"")),
        "{camera:?}"
    );
    assert_eq!(
        row("camera")["image"],
        serde_json::json!(["rgb8", 640, 480]),
        "{out}"
    );
    // The stamp 5 s off: measured within 0.5 s of what was played, blocking, with its fix.
    let offset = row("wheel_odometry")["stamp_offset_s"].as_f64().expect("offset");
    assert!((offset - 5.0).abs() < 0.5, "{offset}");
    let odom = problems("wheel_odometry");
    assert!(
        odom.iter()
            .any(|(what, fix, blocks)| *blocks && what.contains("+5.0 s") && fix.contains("chrony")),
        "{odom:?}"
    );
    // What was played correctly has no problem, and its rate is the recording's.
    assert!(problems("imu").is_empty(), "{:?}", problems("imu"));
    let imu_rate = row("imu")["rate_hz"].as_f64().expect("imu rate");
    assert!((imu_rate - 100.0).abs() < 15.0, "imu at {imu_rate} Hz");
    assert_eq!(row("imu")["dds_type"], "sensor_msgs::msg::dds_::Imu_");
}

/// `run --check`: the bring-up check before driving. With `/scan` missing the robot refuses to
/// start, names the topic and commands nothing; with the whole recording it drives.
#[test]
fn run_with_a_check_refuses_to_drive_on_a_graph_without_a_scan() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let (mut msgs, goal) = recording_with_camera("camera");
    msgs.retain(|m| m.topic != "/scan");
    let port = free_port();
    let graph = router(port);
    let (heard, _cmd_sub) = listen_cmd_vel(&graph);
    let (goal_arg, connect) = (format!("{},{}", goal.0, goal.1), format!("tcp/127.0.0.1:{port}"));
    // The robot with a `check_s` check, on the graph once the check listens, `msgs` played.
    let checked_run = |check_s: &str, name: &str, msgs: &[Recorded]| {
        let args = [
            "run",
            "--source",
            "ros2",
            "--connect",
            &connect,
            "--goal",
            &goal_arg,
            "--method",
            "dwa",
            "--check",
            check_s,
            "--json",
        ];
        let robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), name);
        wait_for_subscriptions(&graph, &robot, 4);
        play(&graph, msgs);
        robot
    };
    let mut robot = checked_run("5", "robot", &msgs);
    let status = robot.wait(Duration::from_secs(30));
    let log = robot.log_tail();
    assert!(!status.success(), "it drove without a scan:\n{log}");
    assert!(
        log.contains("not driving") && log.contains("nothing heard on /scan"),
        "{log}"
    );
    assert_eq!(heard.lock().expect("commands").len(), 0, "commanded: {log}");

    // The whole recording: the check passes within its 2 s and the robot drives on what is left.
    let (msgs, _) = recording_with_camera("camera");
    let mut robot = checked_run("2", "robot-ok", &msgs);
    robot.terminate();
    robot.wait(Duration::from_secs(30));
    let log = robot.log_tail();
    assert!(log.contains("the robot can drive with what it heard"), "{log}");
    let driving = heard
        .lock()
        .expect("commands")
        .iter()
        .map(decode_twist)
        .filter(|c| c.v > 0.0)
        .count();
    assert!(driving > 10, "{driving} driving commands after the check:\n{log}");
}

/// A config folder with `use_sim_time = true`.
fn sim_time_config() -> tempfile::TempDir {
    terrapn_tests::harness::config_copy(&[("ros2.toml", "use_sim_time = false", "use_sim_time = true")])
}

/// The recording with the simulator's /clock every 10 ms of simulated time.
fn recording_with_clock() -> (Vec<Recorded>, (f64, f64)) {
    let (mut msgs, goal) = recording();
    let (first, last) = (msgs[0].stamp, msgs[msgs.len() - 1].stamp);
    let clock = Arc::new(clock_cdr(0.0));
    let ticks = ((last - first) / 0.01).floor() as usize;
    msgs.extend((0..=ticks).map(|k| Recorded {
        topic: "/clock".into(),
        ros_type: "rosgraph_msgs/msg/Clock".into(),
        stamp: first + 0.01 * k as f64,
        cdr: clock.clone(),
        skew_s: 0.0,
    }));
    msgs.sort_by(|a, b| a.stamp.total_cmp(&b.stamp));
    (msgs, goal)
}

#[test]
fn on_a_simulators_clock_at_twice_real_time_the_robot_cycles_every_tenth_of_a_simulated_second() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let config = sim_time_config();
    let (msgs, goal) = recording_with_clock();
    let (first, last) = (msgs[0].stamp, msgs[msgs.len() - 1].stamp);
    let port = free_port();
    let graph = router(port);
    let (heard, _cmd_sub) = listen_cmd_vel(&graph);
    let (goal_arg, connect) = (format!("{},{}", goal.0, goal.1), format!("tcp/127.0.0.1:{port}"));
    let config_dir = config.path().display().to_string();
    let args = [
        "--config-dir",
        &config_dir,
        "run",
        "--source",
        "ros2",
        "--connect",
        &connect,
        "--goal",
        &goal_arg,
        "--method",
        "dwa",
        "--json",
    ];
    let mut robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), "robot");
    wait_for_graph(&graph, &robot);
    // Simulated time starts at 1000 s, far from the wall clock: only /clock makes these stamps fresh.
    let (sim_zero, speed) = (1000.0, 2.0);
    let stream_start = Instant::now();
    play_paced(&graph, &msgs, speed, Some(sim_zero));
    let stream_end = Instant::now();
    std::thread::sleep(Duration::from_secs(2));
    let late = late_costmap(&graph);
    robot.terminate();
    robot.wait(Duration::from_secs(30));
    let out = robot.summary();
    let cmds: Vec<Command> = heard.lock().expect("commands").iter().map(decode_twist).collect();
    let during: Vec<&Command> = cmds
        .iter()
        .filter(|c| c.at > stream_start + Duration::from_millis(500) && c.at < stream_end)
        .collect();
    assert!(
        during.len() > 30,
        "{} commands while the clock ran: {out}",
        during.len()
    );
    // Cycles 0.1 s apart on the simulated clock: 0.05 s of wall time at 2×.
    let gaps: Vec<f64> = during
        .windows(2)
        .map(|w| (w[1].source_ns - w[0].source_ns) as f64 * 1e-9 * speed)
        .collect();
    let period = median(gaps);
    assert!(
        (0.09..=0.11).contains(&period),
        "cycles {period:.3} simulated s apart"
    );
    let simulated = last - first;
    let cycles = out["stats"]["cycles"].as_f64().expect("cycles");
    assert!(
        (cycles - simulated / 0.1).abs() <= 0.1 * simulated / 0.1 + 2.0,
        "{cycles} cycles over {simulated:.1} simulated s"
    );
    assert!(
        during.iter().any(|c| c.v > 0.05),
        "the robot never drove on the simulated clock: {out}"
    );
    assert_eq!(out["inputs"]["stamps_off_clock"], 0, "{out}");
    // The terrain cost map is stamped on the simulated clock.
    let sec = i32::from_le_bytes(late[4..8].try_into().expect("sec"));
    assert!(
        (f64::from(sec) - sim_zero) >= -1.0 && f64::from(sec) <= sim_zero + simulated + 1.0,
        "cost map stamped {sec} s, simulated time ran {sim_zero}–{:.0} s",
        sim_zero + simulated
    );
}

#[test]
fn doctor_judges_stamps_against_the_simulators_clock_with_use_sim_time() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let config = sim_time_config();
    let (msgs, _goal) = recording_with_clock();
    let port = free_port();
    let graph = router(port);
    let (connect, config_dir) = (
        format!("tcp/127.0.0.1:{port}"),
        config.path().display().to_string(),
    );
    let args = [
        "--config-dir",
        &config_dir,
        "doctor",
        "--source",
        "ros2",
        "--connect",
        &connect,
        "--seconds",
        "4",
        "--method",
        "dwa",
        "--json",
    ];
    let mut doctor = Proc::spawn("terrapn-onboard", &args, tmp.path(), "doctor");
    wait_for_subscriptions(&graph, &doctor, 6);
    // Simulated time from 1000 s at 2×: every stamp is 1000 s off the wall clock, none off /clock.
    play_paced(&graph, &msgs, 2.0, Some(1000.0));
    let status = doctor.wait(Duration::from_secs(30));
    let out = doctor.summary();
    assert_eq!(status.code(), Some(0), "{out}\n{}", doctor.log_tail());
    assert_eq!(out["can_drive"], true, "{out}");
    let clock = doctor_row(&out, "clock");
    assert!(clock["heard"].as_u64().unwrap_or(0) > 100, "{clock}");
    for input in ["wheel_odometry", "scan", "imu"] {
        let row = doctor_row(&out, input);
        let offset = row["stamp_offset_s"].as_f64().expect("offset");
        assert!(offset.abs() < 0.5, "{input}: {offset} s off the simulated clock");
    }
}

/// sensor_msgs/CameraInfo by hand (CDR): header, height, width, distortion model, D, K, R, P,
/// binning, ROI; each field aligned to its size from after the encapsulation header.
fn camera_info_cdr(k: [f64; 9], d: &[f64]) -> Vec<u8> {
    let mut cdr = Cdr::default();
    cdr.header(unix_now().floor(), "camera")
        .u32(480)
        .u32(640)
        .string("plumb_bob")
        .u32(d.len() as u32)
        .f64s(d)
        .f64s(&k)
        .f64s(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        .f64s(&[k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0]);
    // binning_x, binning_y, and the roi's x_offset, y_offset, height, width.
    for _ in 0..6 {
        cdr.u32(0);
    }
    cdr.octet(0).bytes() // do_rectify
}

/// `run` watching a person drive for 3 s on the graph at `connect`, its summary as JSON: what the
/// camera-model tests start the robot with.
fn teleop_for_3_s(connect: &str) -> [&str; 9] {
    [
        "run",
        "--source",
        "ros2",
        "--connect",
        connect,
        "--teleop",
        "--duration",
        "3",
        "--json",
    ]
}

/// Publish `payload` on /camera/camera_info every 100 ms until `stop`.
fn publish_camera_info(graph: &zenoh::Session, payload: Vec<u8>, stop: Arc<std::sync::atomic::AtomicBool>) {
    let key = format!(
        "0/camera/camera_info/sensor_msgs::msg::dds_::CameraInfo_/{}",
        type_hash("sensor_msgs/msg/CameraInfo")
    );
    let publisher = graph.declare_publisher(key).wait().expect("publisher");
    let mut seq = 0;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        seq += 1;
        publisher
            .put(payload.clone())
            .attachment(attachment(seq, 0xCD))
            .wait()
            .expect("put");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_cameras_intrinsics_come_from_camera_info_and_a_distorted_camera_is_refused() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let port = free_port();
    let graph = Arc::new(router(port));
    let connect = format!("tcp/127.0.0.1:{port}");
    let args = teleop_for_3_s(&connect);
    let k = [400.0, 0.0, 321.5, 0.0, 410.0, 239.5, 0.0, 0.0, 1.0];
    for (d, tag) in [
        (vec![0.0; 5], "rectified"),
        (vec![0.1, -0.02, 0.0, 0.0, 0.0], "distorted"),
    ] {
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let publisher = {
            let (graph, stop, payload) = (graph.clone(), stop.clone(), camera_info_cdr(k, &d));
            std::thread::spawn(move || publish_camera_info(&graph, payload, stop))
        };
        let mut robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), tag);
        let status = robot.wait(Duration::from_secs(30));
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        publisher.join().expect("publisher");
        if tag == "rectified" {
            assert!(status.success(), "{}", robot.log_tail());
            let camera = &robot.summary()["camera"];
            assert_eq!(camera["from"], "/camera/camera_info", "{camera}");
            let got: Vec<f64> = ["fx", "fy", "cx", "cy"]
                .iter()
                .map(|n| camera[n].as_f64().expect("f"))
                .collect();
            assert_eq!(got, vec![400.0, 410.0, 321.5, 239.5], "{camera}");
            assert!(
                robot.log().contains("fx 400 px (camera.toml 460"),
                "{}",
                robot.log_tail()
            );
        } else {
            assert_eq!(status.code(), Some(1), "{}", robot.log_tail());
            let log = robot.log();
            assert!(
                log.contains("plumb_bob") && log.contains("image_rect_color"),
                "{}",
                robot.log_tail()
            );
        }
    }
}

/// tf2_msgs/TFMessage by hand (CDR): a count, then each transform's header (stamp, parent),
/// child frame, translation and quaternion (x, y, z, w), doubles aligned to 8 from after the
/// encapsulation header.
fn tf_message_cdr(transforms: &[(&str, &str, [f64; 3], [f64; 4])]) -> Vec<u8> {
    let mut cdr = Cdr::default();
    cdr.u32(transforms.len() as u32);
    for (parent, child, t, q) in transforms {
        cdr.header(unix_now().floor(), parent)
            .string(child)
            .f64s(t)
            .f64s(q);
    }
    cdr.bytes()
}

/// A quaternion (x, y, z, w) from roll, pitch, yaw in degrees (REP-103, applied roll, pitch, yaw
/// about fixed axes), as a URDF's `rpy` gives it.
fn quaternion_rpy(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (r, p, y) = (
        roll.to_radians() / 2.0,
        pitch.to_radians() / 2.0,
        yaw.to_radians() / 2.0,
    );
    let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// Publish `payload` once on /tf_static as robot_state_publisher does (TRANSIENT_LOCAL: an
/// advanced publisher keeping it for late subscribers), and keep the publisher.
fn latch_tf_static(graph: &zenoh::Session, payload: Vec<u8>) -> zenoh_ext::AdvancedPublisher<'static> {
    use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig};
    let key = format!(
        "0/tf_static/tf2_msgs::msg::dds_::TFMessage_/{}",
        type_hash("tf2_msgs/msg/TFMessage")
    );
    let publisher = graph
        .declare_publisher(key)
        .cache(CacheConfig::default().max_samples(1))
        .publisher_detection()
        .wait()
        .expect("advanced publisher");
    publisher
        .put(payload)
        .attachment(attachment(1, 0xEF))
        .wait()
        .expect("put");
    publisher
}

/// A URDF's camera 0.2 m ahead, 0.9 m up, pitched 30° down, turned 5° left and rolled 3°
/// (camera.toml says 0.35, 0.75, 25°, 0°, 0°; the quaternion from the test's own rpy formula), published before the robot starts: the robot takes that mount, reports it,
/// and warns how far it is from camera.toml's. A /tf_static without the camera's frame is refused,
/// naming the frame. `doctor` says the same in its `tf_static` row.
#[test]
fn the_cameras_mount_comes_from_tf_static_and_a_missing_camera_frame_is_refused() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let port = free_port();
    let graph = router(port);
    let connect = format!("tcp/127.0.0.1:{port}");
    let args = teleop_for_3_s(&connect);
    let optical = quaternion_rpy(-90.0, 0.0, -90.0);
    let mast = (
        "base_link",
        "camera_link",
        [0.2, 0.0, 0.9],
        quaternion_rpy(3.0, 30.0, 5.0),
    );
    for tag in ["mounted", "no_camera_frame"] {
        let payload = if tag == "mounted" {
            tf_message_cdr(&[mast, ("camera_link", "camera", [0.0; 3], optical)])
        } else {
            tf_message_cdr(&[mast])
        };
        let publisher = latch_tf_static(&graph, payload);
        std::thread::sleep(Duration::from_millis(300));
        let doctor_args = [
            "doctor",
            "--source",
            "ros2",
            "--connect",
            &connect,
            "--seconds",
            "2",
            "--json",
        ];
        let mut doctor = Proc::spawn(
            "terrapn-onboard",
            &doctor_args,
            tmp.path(),
            &format!("doctor_{tag}"),
        );
        doctor.wait(Duration::from_secs(30));
        let report = doctor.summary();
        let tf_problems = problems_of(&doctor_row(&report, "tf_static"));
        let mut robot = Proc::spawn("terrapn-onboard", &args, tmp.path(), tag);
        let status = robot.wait(Duration::from_secs(30));
        drop(publisher);
        if tag == "mounted" {
            assert!(status.success(), "{}", robot.log_tail());
            let mount = &robot.summary()["camera"]["mount"];
            assert_eq!(mount["from"], "/tf_static: base_link → camera", "{mount}");
            for (key, want) in [
                ("x", 0.2),
                ("y", 0.0),
                ("z", 0.9),
                ("pitch_deg", 30.0),
                ("yaw_deg", 5.0),
                ("roll_deg", 3.0),
            ] {
                let got = mount[key].as_f64().expect("number");
                assert!((got - want).abs() < 1e-6, "{key}: {got} vs {want}: {mount}");
            }
            // (0.15, 0, 0.15) apart: 21.2 cm.
            let cm = mount["from_camera_toml"]["distance_m"]
                .as_f64()
                .expect("distance")
                * 100.0;
            assert!((cm - 21.21).abs() < 0.01, "{cm}");
            // The rotation from Ry(25°) to Rz(5°)·Ry(30°)·Rx(3°): 6.717° (numpy, from the matrices).
            let angle = mount["from_camera_toml"]["angle_deg"].as_f64().expect("angle");
            assert!((angle - 6.717).abs() < 0.01, "{angle}");
            assert!(
                robot.log().contains("WARN") && robot.log().contains("21.2 cm"),
                "{}",
                robot.log_tail()
            );
            assert!(tf_problems.is_empty(), "{tf_problems:?}");
            let said = report["camera_model"].as_str().expect("camera_model");
            assert!(
                said.contains("/tf_static: base_link → camera") && said.contains("21.2 cm"),
                "{said}"
            );
        } else {
            assert!(
                tf_problems.iter().any(|(what, fix, blocks)| *blocks
                    && what.contains("no frame `camera`")
                    && fix.contains("tf_static_wait_s")),
                "{tf_problems:?}"
            );
            assert_eq!(status.code(), Some(1), "{}", robot.log_tail());
            assert!(
                robot.log().contains("no frame `camera` on /tf_static"),
                "{}",
                robot.log_tail()
            );
        }
    }
}
