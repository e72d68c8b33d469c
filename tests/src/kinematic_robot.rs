//! A robot played by a test on a ROS 2 graph, with nothing of the project's code: it integrates
//! the `/cmd_vel` it hears into its pose (a unicycle within acceleration limits, that stops when
//! commands stop for half a second, as a base's command timeout does) and publishes what a robot's
//! drivers would: wheel and lidar odometry, an IMU, a lidar scan of the posts around it and a grey
//! camera frame, all stamped on its own simulated clock, which it publishes on `/clock`.
//!
//! Its track (every 10 ms of simulated time) is the ground truth a test judges the robot by.

use crate::ros2_graph::{attachment, clock_cdr, grey_image, imu_cdr, jazzy_key, odometry_cdr, scan_cdr};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// Simulated seconds per step.
const STEP_S: f64 = 0.01;

/// A base stops when no command came for this long (simulated s).
const COMMAND_TIMEOUT_S: f64 = 0.5;

pub struct KinematicOptions {
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Simulated time at the start (s): far from the wall clock, so that only `/clock` makes the
    /// stamps fresh.
    pub t0: f64,
    /// x, y (m) and heading (rad) in the odometry frame.
    pub start: [f64; 3],
    /// Round posts (x, y, radius) the scan sees.
    pub posts: Vec<[f64; 3]>,
    /// Linear and angular acceleration limits (m/s², rad/s²).
    pub accel: (f64, f64),
}

/// One step of the robot's true motion.
#[derive(Debug, Clone, Copy)]
pub struct TrackPoint {
    pub t: f64,
    pub pose: [f64; 3],
    pub v: f64,
}

pub struct KinematicRobot {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Vec<TrackPoint>>>,
    commands: Arc<Mutex<u64>>,
    _cmd_vel: zenoh::pubsub::Subscriber<()>,
}

/// The latest command heard: (v, ω) and when (wall clock).
type Latest = Arc<Mutex<Option<((f64, f64), Instant)>>>;

impl KinematicRobot {
    pub fn start(graph: &zenoh::Session, opts: KinematicOptions) -> Self {
        let latest: Latest = Arc::default();
        let commands: Arc<Mutex<u64>> = Arc::default();
        let (l, c) = (latest.clone(), commands.clone());
        let cmd_vel = graph
            .declare_subscriber("0/cmd_vel/geometry_msgs::msg::dds_::Twist_/*")
            .callback(move |s| {
                // geometry_msgs/Twist: encapsulation, then linear xyz and angular xyz as f64.
                let p = s.payload().to_bytes();
                if p.len() >= 52 {
                    let f = |at: usize| f64::from_le_bytes(p[at..at + 8].try_into().expect("8 bytes"));
                    if let Ok(mut l) = l.lock() {
                        *l = Some(((f(4), f(44)), Instant::now()));
                    }
                    if let Ok(mut c) = c.lock() {
                        *c += 1;
                    }
                }
            })
            .wait()
            .expect("cmd_vel subscriber");
        let stop = Arc::new(AtomicBool::new(false));
        let (session, s) = (graph.clone(), stop.clone());
        let thread = std::thread::spawn(move || drive(&session, &opts, &latest, &s));
        Self {
            stop,
            thread: Some(thread),
            commands,
            _cmd_vel: cmd_vel,
        }
    }

    /// Commands heard so far.
    pub fn commands_heard(&self) -> u64 {
        self.commands.lock().map_or(0, |c| *c)
    }

    /// Stop publishing; the track it drove.
    pub fn finish(mut self) -> Vec<TrackPoint> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .take()
            .map(|t| t.join().expect("kinematic robot thread"))
            .unwrap_or_default()
    }
}

impl Drop for KinematicRobot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Publishes each message under its Jazzy key with a per-key sequence number.
struct Publishers<'a> {
    session: &'a zenoh::Session,
    by_key: BTreeMap<String, (zenoh::pubsub::Publisher<'static>, i64)>,
}

impl Publishers<'_> {
    fn put(&mut self, topic: &str, ros_type: &str, cdr: Vec<u8>) {
        let key = jazzy_key(topic, ros_type);
        let session = self.session;
        let (publisher, seq) = self
            .by_key
            .entry(key.clone())
            .or_insert_with(|| (session.declare_publisher(key).wait().expect("publisher"), 0));
        *seq += 1;
        // A put can fail only when the session closes, at the end of the test.
        let _ = publisher.put(cdr).attachment(attachment(*seq, 0x4B)).wait();
    }
}

/// The robot's loop: a step of motion every 10 ms of simulated time, paced to `opts.speed`.
fn drive(
    session: &zenoh::Session,
    opts: &KinematicOptions,
    latest: &Latest,
    stop: &AtomicBool,
) -> Vec<TrackPoint> {
    let mut out = Publishers {
        session,
        by_key: BTreeMap::new(),
    };
    let image = grey_image("camera");
    let mut track = Vec::new();
    let [mut x, mut y, mut yaw] = opts.start;
    let (mut v, mut w) = (0.0, 0.0);
    let started = Instant::now();
    let mut noise = Lcg(12345);
    for k in 1u64.. {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let due = started + Duration::from_secs_f64(k as f64 * STEP_S / opts.speed);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let t = opts.t0 + k as f64 * STEP_S;
        let wanted = match *latest.lock().expect("latest command") {
            Some((cmd, at)) if at.elapsed().as_secs_f64() * opts.speed < COMMAND_TIMEOUT_S => cmd,
            _ => (0.0, 0.0),
        };
        let v_before = v;
        v += (wanted.0 - v).clamp(-opts.accel.0 * STEP_S, opts.accel.0 * STEP_S);
        w += (wanted.1 - w).clamp(-opts.accel.1 * STEP_S, opts.accel.1 * STEP_S);
        x += v * yaw.cos() * STEP_S;
        y += v * yaw.sin() * STEP_S;
        yaw += w * STEP_S;
        track.push(TrackPoint {
            t,
            pose: [x, y, yaw],
            v,
        });
        out.put("/clock", "rosgraph_msgs/msg/Clock", clock_cdr(t));
        // Ground vibration: a little noise on every axis, more the faster the robot drives.
        let shake = 0.05 + 0.5 * v.abs();
        let accel = [
            (v - v_before) / STEP_S + shake * noise.next(),
            v * w + shake * noise.next(),
            9.81 + shake * noise.next(),
        ];
        out.put(
            "/imu/data",
            "sensor_msgs/msg/Imu",
            imu_cdr(t, "imu_link", yaw, w, accel),
        );
        let pose = [x, y, yaw];
        if k % 2 == 0 {
            let odom = odometry_cdr(t, ("odom", "base_link"), pose, (v, w));
            out.put("/odom", "nav_msgs/msg/Odometry", odom);
        }
        if k % 10 == 0 {
            let odom = odometry_cdr(t, ("odom", "base_link"), pose, (v, w));
            out.put("/odom/lidar", "nav_msgs/msg/Odometry", odom);
            let ranges = scan_ranges(pose, &opts.posts, 360);
            out.put(
                "/scan",
                "sensor_msgs/msg/LaserScan",
                scan_cdr(t, "laser", &ranges, 30.0),
            );
        }
        if k % 10 == 5 {
            let mut frame = image.clone();
            frame[4..8].copy_from_slice(&(t.floor() as i32).to_le_bytes());
            frame[8..12].copy_from_slice(&(((t - t.floor()) * 1e9) as u32).min(999_999_999).to_le_bytes());
            out.put("/camera/image_raw", "sensor_msgs/msg/Image", frame);
        }
    }
    track
}

/// Ranges of `beams` rays over a full turn from −π (robot frame) to the nearest post, +∞ where
/// none is hit (REP-117's "no return").
fn scan_ranges(pose: [f64; 3], posts: &[[f64; 3]], beams: usize) -> Vec<f32> {
    let [x, y, yaw] = pose;
    (0..beams)
        .map(|i| {
            let a = yaw - std::f64::consts::PI + i as f64 * std::f64::consts::TAU / beams as f64;
            let (dx, dy) = (a.cos(), a.sin());
            posts
                .iter()
                .filter_map(|&[px, py, r]| {
                    // |o + s·d − p|² = r², nearest s > 0.
                    let (ox, oy) = (x - px, y - py);
                    let b = ox * dx + oy * dy;
                    let c = ox * ox + oy * oy - r * r;
                    let disc = b * b - c;
                    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|&s| s > 0.0)
                })
                .fold(f64::INFINITY, f64::min) as f32
        })
        .collect()
}

/// A tiny deterministic noise source in [−1, 1].
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}
