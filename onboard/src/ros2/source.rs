//! A live ROS 2 graph as the runtime's sensor source. Zenoh's threads decode each message as it
//! arrives into a bounded inbox; each control cycle waits for its slot on the robot's clock and takes
//! what arrived. Camera frames are kept newest-only (a cycle maps one frame); everything else
//! queues up to `queue_messages`, past which the oldest is dropped and counted, which only happens
//! when the loop has stalled.
//!
//! Time: the robot's clock is the graph's clock counted from the first cycle: the system clock, or
//! with `use_sim_time` the simulator's `/clock` (the cycle then waits for the simulated time, and
//! pauses while the simulator does). Message times are their header stamps on the same clock. A
//! stamp more than [`STAMP_TOLERANCE_S`] from that clock is counted (`stamps_off_clock`) and warned
//! about once: the watchdog would take such a stream for stale. A `/clock` that goes back (a
//! simulator reset) is refused and counted: the robot's clock never runs backwards.

use super::graph::Qos;
use super::node::{unix_time_ns, Ros2Error, Ros2Node, Topic};
use crate::ros2msg::events::{DecodeContext, SensorStream};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::Ros2Config;
use terrapn_core::robot_io::{RobotIoError, SensorEvent, SensorSource};
use terrapn_core::sensors::CameraFrame;

/// How far a header stamp may be from the robot's clock (the system clock, or `/clock` with
/// `use_sim_time`) before it is counted as off the clock (s).
pub const STAMP_TOLERANCE_S: f64 = 1.0;

/// What came in, per stream, and what was lost on the way.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Ros2InputStats {
    /// Messages decoded, by stream name.
    pub received: Vec<(String, u64)>,
    /// Messages that did not decode (wrong type, corrupt, unsupported encoding), by stream name.
    pub undecodable: Vec<(String, u64)>,
    /// Messages dropped because the inbox was full (the loop stalled).
    pub dropped: u64,
    /// Camera frames replaced by a newer one before a cycle took them (normal above 10 Hz).
    pub frames_superseded: u64,
    /// Messages whose header stamp was more than [`STAMP_TOLERANCE_S`] from the robot's clock.
    pub stamps_off_clock: u64,
    /// Camera frames refused because their size is not the camera model's.
    pub images_wrong_size: u64,
}

#[derive(Default)]
struct Counters {
    received: [AtomicU64; 6],
    undecodable: [AtomicU64; 6],
    dropped: AtomicU64,
    frames_superseded: AtomicU64,
    stamps_off_clock: AtomicU64,
    images_wrong_size: AtomicU64,
}

/// The graph-clock time (s: unix time, or the simulator's with `use_sim_time`) of the robot
/// clock's zero, shared with the outputs, which stamp what they publish on the graph's clock.
#[derive(Debug, Clone)]
pub struct RobotEpoch(Arc<AtomicU64>);

impl RobotEpoch {
    fn new(at: f64) -> Self {
        Self(Arc::new(AtomicU64::new(at.to_bits())))
    }

    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }

    fn set(&self, at: f64) {
        self.0.store(at.to_bits(), Ordering::Relaxed);
    }

    /// Robot time `t` as a graph-clock stamp.
    pub fn stamp(&self, t: f64) -> f64 {
        self.get() + t
    }
}

/// The simulator's clock, as the latest `/clock` said (never backwards).
#[derive(Debug)]
struct SimClock {
    /// f64 bits; NaN until the first `/clock`.
    now_bits: AtomicU64,
    went_back: AtomicU64,
}

impl SimClock {
    fn new() -> Self {
        Self {
            now_bits: AtomicU64::new(f64::NAN.to_bits()),
            went_back: AtomicU64::new(0),
        }
    }

    fn now(&self) -> Option<f64> {
        Some(f64::from_bits(self.now_bits.load(Ordering::Relaxed))).filter(|t| t.is_finite())
    }

    /// Take a `/clock` reading; one earlier than the last is refused and counted (one atomic
    /// update, so two callbacks at once cannot store the older of their two readings).
    fn advance(&self, t: f64) {
        let moved = self
            .now_bits
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
                let now = f64::from_bits(bits);
                (!now.is_finite() || t >= now).then_some(t.to_bits())
            });
        if let Err(bits) = moved {
            let now = f64::from_bits(bits);
            if self.went_back.fetch_add(1, Ordering::Relaxed) == 0 {
                tracing::error!(
                    "/clock went back from {now:.3} s to {t:.3} s (a simulator reset?): the robot keeps \
                     its clock and waits for the simulator to pass {now:.3} s again; restart the robot \
                     after resetting a simulation"
                );
            }
        }
    }
}

/// Shared between Zenoh's callbacks and the cycle.
struct Inbox {
    queue: Mutex<VecDeque<SensorEvent>>,
    camera: Mutex<Option<CameraFrame>>,
    capacity: usize,
    epoch: RobotEpoch,
    /// The simulator's clock with `use_sim_time`; `None`: the system clock.
    sim: Option<Arc<SimClock>>,
    /// The camera model's image size: a frame of another size is refused.
    image_size: Option<(u32, u32)>,
    counters: Counters,
}

impl Inbox {
    fn epoch(&self) -> f64 {
        self.epoch.get()
    }

    /// The graph clock now (`None` before a simulator's first `/clock`).
    fn graph_now(&self) -> Option<f64> {
        match &self.sim {
            Some(sim) => sim.now(),
            None => Some(unix_time_ns() as f64 * 1e-9),
        }
    }

    fn take(&self, stream: SensorStream, bytes: &[u8], ctx: &DecodeContext) {
        let k = stream_index(stream);
        let event = match stream.decode(bytes, ctx) {
            Ok(e) => e,
            Err(e) => {
                if self.counters.undecodable[k].fetch_add(1, Ordering::Relaxed) == 0 {
                    tracing::warn!(
                        "ROS 2 {}: a message did not decode ({e}); counting the rest",
                        stream.name()
                    );
                }
                return;
            }
        };
        self.counters.received[k].fetch_add(1, Ordering::Relaxed);
        if let (SensorEvent::Camera(f), Some(size)) = (&event, self.image_size) {
            if f.image.dimensions() != size {
                if self.counters.images_wrong_size.fetch_add(1, Ordering::Relaxed) == 0 {
                    let (w, h) = f.image.dimensions();
                    tracing::warn!(
                        "ROS 2 camera: a {w}×{h} image where the camera model (camera_info or camera.toml) \
                         is {}×{}: refused, counting the rest",
                        size.0,
                        size.1
                    );
                }
                return;
            }
        }
        let stamp = event.time();
        if let Some(now) = self
            .graph_now()
            .filter(|now| (stamp - now).abs() > STAMP_TOLERANCE_S)
        {
            if self.counters.stamps_off_clock.fetch_add(1, Ordering::Relaxed) == 0 {
                tracing::warn!(
                    "ROS 2 {}: header stamp {stamp:.3} is {:.1} s from the robot's clock ({}), so \
                     this stream will look stale",
                    stream.name(),
                    stamp - now,
                    if self.sim.is_some() {
                        "/clock, use_sim_time"
                    } else {
                        "the system clock"
                    }
                );
            }
        }
        // The queue's lock is held from reading the epoch to storing the event, and the clock's
        // start sets the epoch under it: an event is never shifted by one epoch and kept past the
        // other's start (the lock order is queue, then camera, here and at the start).
        let Ok(mut q) = self.queue.lock() else {
            return;
        };
        let event = shifted(event, -self.epoch());
        match event {
            SensorEvent::Camera(f) => {
                if let Ok(mut slot) = self.camera.lock() {
                    if slot.replace(f).is_some() {
                        self.counters.frames_superseded.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
            other => {
                if q.len() >= self.capacity {
                    q.pop_front();
                    if self.counters.dropped.fetch_add(1, Ordering::Relaxed) == 0 {
                        tracing::warn!(
                            "ROS 2 inbox full ({} messages): dropping the oldest; the control loop is not keeping up",
                            self.capacity
                        );
                    }
                }
                q.push_back(other);
            }
        }
    }
}

fn stream_index(s: SensorStream) -> usize {
    SensorStream::ALL.iter().position(|&x| x == s).unwrap_or(0)
}

/// The event with its time moved by `by` seconds (onto the robot's clock).
fn shifted(mut e: SensorEvent, by: f64) -> SensorEvent {
    match &mut e {
        SensorEvent::Imu(s) => s.t += by,
        SensorEvent::WheelOdometry(o) => o.t += by,
        SensorEvent::LidarOdometry(l) => l.t += by,
        SensorEvent::Scan(s) => s.t += by,
        SensorEvent::Camera(f) => f.t += by,
        SensorEvent::Goal(g) => g.t += by,
    }
    e
}

pub struct Ros2Source {
    inbox: Arc<Inbox>,
    /// When the first cycle started (the robot clock's zero), and how many cycles have run.
    start: Option<Instant>,
    cycle: u64,
    /// Set from outside to end a run that waits on a paused simulator.
    stop: Option<Arc<AtomicBool>>,
    /// The source ends after this much robot time (s): a collection's `--minutes`.
    time_limit: Option<f64>,
}

impl Ros2Source {
    /// Subscribe to every sensor stream of `cfg.topics` on `node`; camera frames must be
    /// `image_size` (the camera model's).
    pub fn subscribe(
        node: &Ros2Node,
        cfg: &Ros2Config,
        ctx: DecodeContext,
        image_size: (u32, u32),
    ) -> Result<Self, Ros2Error> {
        let inbox = Arc::new(Inbox {
            queue: Mutex::new(VecDeque::new()),
            camera: Mutex::new(None),
            capacity: cfg.queue_messages as usize,
            epoch: RobotEpoch::new(unix_time_ns() as f64 * 1e-9),
            sim: cfg.use_sim_time.then(|| Arc::new(SimClock::new())),
            image_size: Some(image_size),
            counters: Counters::default(),
        });
        if let Some(sim) = &inbox.sim {
            let sim = sim.clone();
            node.subscribe(
                &Topic {
                    name: &cfg.topics.clock,
                    ty: &crate::ros2msg::schema::CLOCK,
                    qos: Qos::SENSOR_DATA,
                },
                move |bytes| {
                    if let Ok(t) = crate::ros2msg::messages::read_clock(bytes) {
                        sim.advance(t);
                    }
                },
            )?;
        }
        let t = &cfg.topics;
        for (stream, topic) in [
            (SensorStream::Imu, &t.imu),
            (SensorStream::WheelOdometry, &t.wheel_odometry),
            (SensorStream::LidarOdometry, &t.lidar_odometry),
            (SensorStream::Scan, &t.scan),
            (SensorStream::Camera, &t.camera),
            (SensorStream::Goal, &t.goal),
        ] {
            let ty = stream.message_type_in(&ctx);
            // Goals are sparse commands from an operator: ROS 2's default (reliable) profile.
            let qos = if stream == SensorStream::Goal {
                Qos::DEFAULT
            } else {
                Qos::SENSOR_DATA
            };
            let (inbox, ctx) = (inbox.clone(), ctx.clone());
            node.subscribe(
                &Topic {
                    name: topic,
                    ty: &ty,
                    qos,
                },
                move |bytes| inbox.take(stream, bytes, &ctx),
            )?;
        }
        Ok(Self {
            inbox,
            start: None,
            cycle: 0,
            stop: None,
            time_limit: None,
        })
    }

    /// End the run (`next_cycle` gives `None`) once the robot's clock passes `seconds`: on the
    /// system clock, or on the simulator's with `use_sim_time` (a paused simulator pauses it too).
    pub fn with_time_limit(mut self, seconds: f64) -> Self {
        self.time_limit = Some(seconds);
        self
    }

    /// End the run (`next_cycle` gives `None`) when `stop` is set while waiting on a paused
    /// simulator's clock; on the system clock a cycle never waits longer than a period.
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = Some(stop);
        self
    }

    /// Where the robot clock's zero is on the graph's clock, for stamping outputs.
    pub fn epoch(&self) -> RobotEpoch {
        self.inbox.epoch.clone()
    }

    pub fn stats(&self) -> Ros2InputStats {
        let c = &self.inbox.counters;
        let by_stream = |counts: &[AtomicU64; 6]| {
            SensorStream::ALL
                .iter()
                .zip(counts)
                .map(|(s, n)| (s.name().to_string(), n.load(Ordering::Relaxed)))
                .collect()
        };
        Ros2InputStats {
            received: by_stream(&c.received),
            undecodable: by_stream(&c.undecodable),
            dropped: c.dropped.load(Ordering::Relaxed),
            frames_superseded: c.frames_superseded.load(Ordering::Relaxed),
            stamps_off_clock: c.stamps_off_clock.load(Ordering::Relaxed),
            images_wrong_size: c.images_wrong_size.load(Ordering::Relaxed),
        }
    }

    /// Start the robot clock at graph time `at`: what arrived before belongs to no cycle and is
    /// dropped.
    fn start_clock(&mut self, at: f64) -> Instant {
        let now = Instant::now();
        if let Ok(mut q) = self.inbox.queue.lock() {
            self.inbox.epoch.set(at);
            q.clear();
            if let Ok(mut c) = self.inbox.camera.lock() {
                *c = None;
            }
        }
        self.start = Some(now);
        now
    }
}

impl Ros2Source {
    /// Wait until graph time `due` on the simulator's clock; `false` when stopped meanwhile.
    fn wait_for_sim(&self, sim: &SimClock, due: f64) -> bool {
        while sim.now().is_none_or(|now| now < due) {
            if self.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        true
    }

    /// Take what arrived, oldest first.
    fn drain(&self, out: &mut Vec<SensorEvent>) {
        let first = out.len();
        if let Ok(mut q) = self.inbox.queue.lock() {
            out.extend(q.drain(..));
        }
        if let Some(frame) = self.inbox.camera.lock().ok().and_then(|mut c| c.take()) {
            out.push(SensorEvent::Camera(frame));
        }
        // Streams arrive interleaved in any order; the loop takes them oldest first.
        out[first..].sort_by(|a, b| a.time().total_cmp(&b.time()));
    }

    /// The next cycle on the system clock.
    fn next_wall_cycle(&mut self, period: f64) -> f64 {
        let start = match self.start {
            Some(s) => s,
            None => self.start_clock(unix_time_ns() as f64 * 1e-9),
        };
        self.cycle += 1;
        let elapsed = start.elapsed().as_secs_f64();
        let behind = (elapsed / period).floor() as u64;
        if behind > self.cycle {
            self.cycle = behind;
        }
        let due = start + Duration::from_secs_f64(self.cycle as f64 * period);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        self.cycle as f64 * period
    }

    /// The next cycle on the simulator's clock (`None`: stopped while waiting for it).
    fn next_sim_cycle(&mut self, sim: &SimClock, period: f64) -> Option<f64> {
        if self.start.is_none() {
            // The robot clock starts at the first simulated time heard.
            if !self.wait_for_sim(sim, f64::NEG_INFINITY) {
                return None;
            }
            let at = sim.now()?;
            self.start_clock(at);
        }
        let epoch = self.inbox.epoch();
        self.cycle += 1;
        let elapsed = sim.now().map_or(0.0, |now| now - epoch);
        let behind = (elapsed / period).floor() as u64;
        if behind > self.cycle {
            self.cycle = behind;
        }
        let t = self.cycle as f64 * period;
        self.wait_for_sim(sim, epoch + t).then_some(t)
    }
}

impl SensorSource for Ros2Source {
    /// Wait for the next cycle's slot (`cycle × period` after the first, on the system clock or
    /// the simulator's), take what arrived, and return the slot's time. A loop that fell more than a
    /// period behind skips the slots it missed instead of running them back to back.
    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError> {
        let t = match self.inbox.sim.clone() {
            None => Some(self.next_wall_cycle(period)),
            Some(sim) => self.next_sim_cycle(&sim, period),
        }
        .filter(|&t| self.time_limit.is_none_or(|limit| t <= limit));
        if t.is_some() {
            self.drain(out);
        }
        Ok(t)
    }

    /// On the system clock only: a simulator's clock may run at any rate.
    fn realtime(&self) -> bool {
        self.inbox.sim.is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::compressed;
    use crate::ros2msg::events::CameraInput;
    use crate::ros2msg::messages::{self, Frames};
    use terrapn_core::geometry::Pose2;
    use terrapn_core::sensors::{ImuSample, WheelOdometry};

    fn inbox(capacity: usize, epoch: f64) -> Inbox {
        Inbox {
            queue: Mutex::new(VecDeque::new()),
            camera: Mutex::new(None),
            capacity,
            epoch: RobotEpoch::new(epoch),
            sim: None,
            image_size: None,
            counters: Counters::default(),
        }
    }

    fn ctx() -> DecodeContext {
        DecodeContext {
            track_width: 0.5,
            odom_frame: "odom".into(),
            camera: CameraInput::Raw,
        }
    }

    fn imu_at(t: f64) -> Vec<u8> {
        messages::imu(
            &ImuSample {
                t,
                gyro: [0.0; 3],
                accel: [0.0, 0.0, 9.81],
            },
            &Frames::default(),
        )
    }

    #[test]
    fn a_simulators_clock_never_runs_backwards() {
        let sim = SimClock::new();
        assert_eq!(sim.now(), None, "no time before the first /clock");
        sim.advance(5.0);
        sim.advance(4.0);
        assert_eq!(sim.now(), Some(5.0), "a reset is refused");
        assert_eq!(sim.went_back.load(Ordering::Relaxed), 1);
        sim.advance(5.5);
        assert_eq!(sim.now(), Some(5.5));
    }

    #[test]
    fn a_full_inbox_drops_the_oldest_and_counts_it() {
        let now = unix_time_ns() as f64 * 1e-9;
        let inbox = inbox(16, now - 10.0);
        for k in 0..20 {
            inbox.take(SensorStream::Imu, &imu_at(now + f64::from(k) * 0.01), &ctx());
        }
        let q = inbox.queue.lock().expect("queue");
        assert_eq!(q.len(), 16);
        assert_eq!(inbox.counters.dropped.load(Ordering::Relaxed), 4);
        // The four oldest went; times are on the robot clock (10 s after its zero).
        assert!((q[0].time() - (10.0 + 0.04)).abs() < 1e-6, "{}", q[0].time());
        assert_eq!(inbox.counters.stamps_off_clock.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn garbage_and_off_clock_stamps_are_counted_not_taken_for_truth() {
        let now = unix_time_ns() as f64 * 1e-9;
        let inbox = inbox(16, now);
        inbox.take(SensorStream::Imu, b"\x00\x01\x00\x00garbage", &ctx());
        inbox.take(SensorStream::Scan, &imu_at(now), &ctx());
        let k = |s| stream_index(s);
        assert_eq!(
            inbox.counters.undecodable[k(SensorStream::Imu)].load(Ordering::Relaxed),
            1
        );
        assert_eq!(
            inbox.counters.undecodable[k(SensorStream::Scan)].load(Ordering::Relaxed),
            1
        );
        let odom = messages::wheel_odometry(
            &WheelOdometry {
                t: 100.0,
                pose: Pose2::default(),
                v: 0.0,
                omega: 0.0,
                wheel_speeds: [0.0; 2],
            },
            &Frames::default(),
        );
        inbox.take(SensorStream::WheelOdometry, &odom, &ctx());
        assert_eq!(
            inbox.counters.stamps_off_clock.load(Ordering::Relaxed),
            1,
            "stamped 1970"
        );
    }

    #[test]
    fn only_the_newest_camera_frame_waits_for_a_cycle() {
        let now = unix_time_ns() as f64 * 1e-9;
        let inbox = inbox(16, now);
        let img = image::RgbImage::new(4, 2);
        for k in 0..3 {
            let bytes = messages::image_rgb8(now + f64::from(k) * 0.1, &img, "camera");
            inbox.take(SensorStream::Camera, &bytes, &ctx());
        }
        assert_eq!(inbox.counters.frames_superseded.load(Ordering::Relaxed), 2);
        let frame = inbox.camera.lock().expect("slot").take().expect("a frame");
        assert!((frame.t - 0.2).abs() < 1e-6);
    }

    /// A JPEG made here (the image crate's encoder) on a compressed camera topic: the frame the
    /// cycle takes is the decoded picture; a frame larger than the camera model is refused by the
    /// decoder's limits before it allocates, and counted as undecodable.
    #[test]
    fn a_compressed_camera_frame_is_decoded_on_arrival() {
        let now = unix_time_ns() as f64 * 1e-9;
        let mut inbox = inbox(16, now);
        inbox.image_size = Some((16, 8));
        let ctx = DecodeContext {
            camera: CameraInput::Compressed { max: (16, 8) },
            ..ctx()
        };
        let picture = image::RgbImage::from_fn(16, 8, |x, _| {
            if x < 8 {
                image::Rgb([230, 30, 30])
            } else {
                image::Rgb([30, 30, 230])
            }
        });
        let jpeg = |img: &image::RgbImage| {
            let mut out = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
                .encode_image(img)
                .expect("encode");
            out
        };
        let bytes =
            compressed::compressed_image(now, "rgb8; jpeg compressed rgb8", &jpeg(&picture), "camera");
        inbox.take(SensorStream::Camera, &bytes, &ctx);
        let frame = inbox.camera.lock().expect("slot").take().expect("a frame");
        assert_eq!(frame.image.dimensions(), (16, 8));
        let (left, right) = (frame.image.get_pixel(2, 4), frame.image.get_pixel(13, 4));
        assert!(left[0] > 180 && left[2] < 80, "left {left:?}");
        assert!(right[2] > 180 && right[0] < 80, "right {right:?}");

        let big = image::RgbImage::new(32, 8);
        let bytes = compressed::compressed_image(now, "rgb8; jpeg compressed rgb8", &jpeg(&big), "camera");
        inbox.take(SensorStream::Camera, &bytes, &ctx);
        assert!(inbox.camera.lock().expect("slot").is_none());
        assert_eq!(
            inbox.counters.undecodable[stream_index(SensorStream::Camera)].load(Ordering::Relaxed),
            1
        );
    }
}
