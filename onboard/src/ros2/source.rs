//! A live ROS 2 graph as the runtime's sensor source. Zenoh's threads decode each message as it
//! arrives into a bounded inbox; each control cycle waits for its slot on the wall clock and takes
//! what arrived. Camera frames are kept newest-only (a cycle maps one frame); everything else
//! queues up to `queue_messages`, past which the oldest is dropped and counted, which only happens
//! when the loop has stalled.
//!
//! Time: the robot's clock is the wall clock, counted from the first cycle. Message times are their
//! header stamps on the same clock, so a driver must stamp with the system time (ROS 2's default;
//! `use_sim_time` stamps are not supported). A stamp more than [`STAMP_TOLERANCE_S`] from the wall
//! clock is counted (`stamps_off_clock`) and warned about once: the watchdog would take such a
//! stream for stale.

use super::graph::Qos;
use super::node::{unix_time_ns, Ros2Error, Ros2Node, Topic};
use crate::ros2msg::events::{DecodeContext, SensorStream};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::Ros2Config;
use terrapn_core::robot_io::{RobotIoError, SensorEvent, SensorSource};
use terrapn_core::sensors::CameraFrame;

/// How far a header stamp may be from the wall clock before it is counted as off the clock (s).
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
    /// Messages whose header stamp was more than [`STAMP_TOLERANCE_S`] from the wall clock.
    pub stamps_off_clock: u64,
}

#[derive(Default)]
struct Counters {
    received: [AtomicU64; 6],
    undecodable: [AtomicU64; 6],
    dropped: AtomicU64,
    frames_superseded: AtomicU64,
    stamps_off_clock: AtomicU64,
}

/// Shared between Zenoh's callbacks and the cycle.
struct Inbox {
    queue: Mutex<VecDeque<SensorEvent>>,
    camera: Mutex<Option<CameraFrame>>,
    capacity: usize,
    /// Unix time (s, as f64 bits) of the robot clock's zero.
    epoch_bits: AtomicU64,
    counters: Counters,
}

impl Inbox {
    fn epoch(&self) -> f64 {
        f64::from_bits(self.epoch_bits.load(Ordering::Relaxed))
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
        let now = unix_time_ns() as f64 * 1e-9;
        let stamp = event.time();
        if (stamp - now).abs() > STAMP_TOLERANCE_S
            && self.counters.stamps_off_clock.fetch_add(1, Ordering::Relaxed) == 0
        {
            tracing::warn!(
                "ROS 2 {}: header stamp {stamp:.3} is {:.1} s from the wall clock; the robot runs on \
                 the system clock (no use_sim_time), so this stream will look stale",
                stream.name(),
                stamp - now
            );
        }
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
                if let Ok(mut q) = self.queue.lock() {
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
}

impl Ros2Source {
    /// Subscribe to every sensor stream of `cfg.topics` on `node`.
    pub fn subscribe(node: &Ros2Node, cfg: &Ros2Config, ctx: DecodeContext) -> Result<Self, Ros2Error> {
        let inbox = Arc::new(Inbox {
            queue: Mutex::new(VecDeque::new()),
            camera: Mutex::new(None),
            capacity: cfg.queue_messages as usize,
            epoch_bits: AtomicU64::new((unix_time_ns() as f64 * 1e-9).to_bits()),
            counters: Counters::default(),
        });
        let t = &cfg.topics;
        for (stream, topic) in [
            (SensorStream::Imu, &t.imu),
            (SensorStream::WheelOdometry, &t.wheel_odometry),
            (SensorStream::LidarOdometry, &t.lidar_odometry),
            (SensorStream::Scan, &t.scan),
            (SensorStream::Camera, &t.camera),
            (SensorStream::Goal, &t.goal),
        ] {
            let ty = stream.message_type();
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
        })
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
        }
    }

    /// Start the robot clock now: what arrived before belongs to no cycle and is dropped.
    fn start_clock(&mut self) -> Instant {
        let now = Instant::now();
        let unix = unix_time_ns() as f64 * 1e-9;
        self.inbox.epoch_bits.store(unix.to_bits(), Ordering::Relaxed);
        if let Ok(mut q) = self.inbox.queue.lock() {
            q.clear();
        }
        if let Ok(mut c) = self.inbox.camera.lock() {
            *c = None;
        }
        self.start = Some(now);
        now
    }
}

impl SensorSource for Ros2Source {
    /// Wait for the next cycle's slot (`cycle × period` after the first), take what arrived, and
    /// return the slot's time. A loop that fell more than a period behind skips the slots it
    /// missed instead of running them back to back.
    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError> {
        let start = match self.start {
            Some(s) => s,
            None => self.start_clock(),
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
        let first = out.len();
        if let Ok(mut q) = self.inbox.queue.lock() {
            out.extend(q.drain(..));
        }
        if let Some(frame) = self.inbox.camera.lock().ok().and_then(|mut c| c.take()) {
            out.push(SensorEvent::Camera(frame));
        }
        // Streams arrive interleaved in any order; the loop takes them oldest first.
        out[first..].sort_by(|a, b| a.time().total_cmp(&b.time()));
        Ok(Some(self.cycle as f64 * period))
    }

    fn realtime(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::messages::{self, Frames};
    use terrapn_core::geometry::Pose2;
    use terrapn_core::sensors::{ImuSample, WheelOdometry};

    fn inbox(capacity: usize, epoch: f64) -> Inbox {
        Inbox {
            queue: Mutex::new(VecDeque::new()),
            camera: Mutex::new(None),
            capacity,
            epoch_bits: AtomicU64::new(epoch.to_bits()),
            counters: Counters::default(),
        }
    }

    fn ctx() -> DecodeContext {
        DecodeContext {
            track_width: 0.5,
            odom_frame: "odom".into(),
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
}
