//! A recorded log as the runtime's sensor source: the messages are played in file order, cycle by
//! cycle. A log the runtime wrote ends each cycle with its cycle record, so the replay's cycles are
//! the recorded ones, at the same times; a log of sensors only (a ROS 2 bag of a real robot) is cut
//! into control periods by the messages' own stamps. Messages that do not decode are skipped and
//! counted; the file is streamed, so memory is bounded by its largest record. Paced
//! ([`ReplaySource::paced`]), cycles start when the recorded times come round on the wall clock,
//! as they would on the robot: a trainer then has the time it had.

use super::cycle_record::CycleRecord;
use super::run_info::RunInfo;
use super::topics;
use crate::ros2msg::events::{CameraInput, DecodeContext, SensorStream};
use crate::ros2msg::messages;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use terrapn_core::robot_io::{CommandSink, RobotIoError, SensorEvent, SensorSource, VelocityCommand};

/// The largest record a replay accepts (a 4K rgb8 frame is 25 MB).
pub const MAX_RECORD_BYTES: usize = 64 << 20;

pub struct ReplaySource {
    path: PathBuf,
    messages: mcap::io::MessageReader<BufReader<std::fs::File>>,
    /// Track width, and goals taken in the recorder's odometry frame only.
    decode: DecodeContext,
    pub info: Option<RunInfo>,
    /// The recorded cycle records, in order: what the replay is compared with.
    pub recorded: Vec<CycleRecord>,
    /// Messages skipped because they did not decode (or sat on an unknown topic).
    pub undecodable: u64,
    /// Sensors-only logs: the clock, and a message read past the current cycle.
    clock: Option<f64>,
    held: Option<SensorEvent>,
    /// The first message, read while looking for the run's description.
    first: Option<mcap::Message<'static>>,
    /// Paced to the wall clock: when the first cycle started, and its recorded time.
    pacing: Option<Option<(Instant, f64)>>,
}

impl ReplaySource {
    /// Open `path` and read its run description, if it starts with one.
    pub fn open(path: &Path, track_width: f64) -> Result<Self, RobotIoError> {
        let file = std::fs::File::open(path)
            .map_err(|e| RobotIoError(format!("opening {}: {e}", path.display())))?;
        let options =
            mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(MAX_RECORD_BYTES);
        let mut source = Self {
            path: path.to_path_buf(),
            messages: mcap::io::MessageReader::new_with_options(BufReader::new(file), options),
            decode: DecodeContext {
                track_width,
                odom_frame: messages::Frames::default().odom,
                // The recorder writes every camera frame as a raw sensor_msgs/Image.
                camera: CameraInput::Raw,
            },
            info: None,
            recorded: Vec::new(),
            undecodable: 0,
            clock: None,
            held: None,
            first: None,
            pacing: None,
        };
        match source.next_message()? {
            Some(m) if m.channel.topic == topics::RUN => {
                source.info = serde_json::from_slice(&m.data).ok();
            }
            other => source.first = other,
        }
        Ok(source)
    }

    fn next_message(&mut self) -> Result<Option<mcap::Message<'static>>, RobotIoError> {
        if let Some(m) = self.first.take() {
            return Ok(Some(m));
        }
        self.messages
            .next()
            .transpose()
            .map_err(|e| RobotIoError(format!("reading {}: {e}", self.path.display())))
    }

    /// The sensor event a message carries; `None` for other topics.
    fn decode(&self, m: &mcap::Message) -> Option<Result<SensorEvent, crate::ros2msg::cdr::CdrError>> {
        let stream = match m.channel.topic.as_str() {
            topics::IMU => SensorStream::Imu,
            topics::WHEEL_ODOMETRY => SensorStream::WheelOdometry,
            topics::LIDAR_ODOMETRY => SensorStream::LidarOdometry,
            topics::SCAN => SensorStream::Scan,
            topics::CAMERA => SensorStream::Camera,
            topics::GOAL => SensorStream::Goal,
            _ => return None,
        };
        Some(stream.decode(&m.data, &self.decode))
    }

    fn cycle_records(&self) -> bool {
        self.info.as_ref().is_some_and(|i| i.cycle_records)
    }
}

impl ReplaySource {
    /// Play the log at its recorded pace instead of as fast as it reads.
    pub fn paced(mut self) -> Self {
        self.pacing = Some(None);
        self
    }

    /// Sleep until cycle `t` is due on the wall clock, counted from the first cycle.
    fn wait_until_due(&mut self, t: f64) {
        let Some(pacing) = self.pacing.as_mut() else {
            return;
        };
        let (start, t0) = *pacing.get_or_insert((Instant::now(), t));
        let due = start + Duration::from_secs_f64((t - t0).max(0.0));
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }

    /// The next cycle's messages and end time, read as fast as the file allows.
    fn read_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError> {
        if let Some(e) = self.held.take() {
            self.clock.get_or_insert(e.time() - period);
            out.push(e);
        }
        let boundary = self.clock.map(|c| c + period);
        while let Some(m) = self.next_message()? {
            if m.channel.topic == topics::CYCLE {
                match serde_json::from_slice::<CycleRecord>(&m.data) {
                    Ok(record) if self.cycle_records() => {
                        let t = record.command.t;
                        self.recorded.push(record);
                        return Ok(Some(t));
                    }
                    Ok(_) => {}
                    Err(_) => self.undecodable += 1,
                }
                continue;
            }
            match self.decode(&m) {
                Some(Ok(e)) if self.cycle_records() => out.push(e),
                Some(Ok(e)) => {
                    let start = *self.clock.get_or_insert(e.time() - period);
                    let end = boundary.unwrap_or(start + period);
                    if e.time() > end {
                        self.held = Some(e);
                        self.clock = Some(end);
                        return Ok(Some(end));
                    }
                    out.push(e);
                }
                Some(Err(_)) => self.undecodable += 1,
                None => {}
            }
        }
        // The log's end: a last partial cycle of a sensors-only log still runs.
        match (self.cycle_records(), out.is_empty()) {
            (false, false) => {
                let end = boundary.unwrap_or(0.0);
                self.clock = Some(end);
                Ok(Some(end))
            }
            _ => Ok(None),
        }
    }
}

impl SensorSource for ReplaySource {
    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError> {
        let t = self.read_cycle(period, out)?;
        if let Some(t) = t {
            self.wait_until_due(t);
        }
        Ok(t)
    }

    /// Paced, the replay keeps the robot's deadlines (late cycles, overruns) on the wall clock.
    fn realtime(&self) -> bool {
        self.pacing.is_some()
    }
}

/// The replayed commands, kept to compare with the recorded ones.
#[derive(Default)]
pub struct CommandLog(pub Vec<VelocityCommand>);

impl CommandSink for CommandLog {
    fn send(&mut self, command: &VelocityCommand) -> Result<(), RobotIoError> {
        self.0.push(*command);
        Ok(())
    }
}

/// How the replayed commands compare with the recorded ones, cycle by cycle.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Comparison {
    pub recorded: usize,
    pub replayed: usize,
    pub max_dv: f64,
    pub max_domega: f64,
    pub max_dt: f64,
    /// Cycles whose command reason differs.
    pub reasons_differ: usize,
}

/// Compare cycle k's replayed command with the recorded one (the replay's last command, the stop at
/// the log's end, has no recorded counterpart).
pub fn compare(recorded: &[CycleRecord], replayed: &[VelocityCommand]) -> Comparison {
    let mut c = Comparison {
        recorded: recorded.len(),
        replayed: replayed.len(),
        ..Default::default()
    };
    for (r, p) in recorded.iter().zip(replayed) {
        let r = &r.command;
        c.max_dv = c.max_dv.max((r.v - p.v).abs());
        c.max_domega = c.max_domega.max((r.omega - p.omega).abs());
        c.max_dt = c.max_dt.max((r.t - p.t).abs());
        c.reasons_differ += usize::from(r.reason != p.reason);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::recorder::McapRecorder;
    use terrapn_core::geometry::Pose2;
    use terrapn_core::sensors::{GoalPose, WheelOdometry};
    use terrapn_robot::CycleObserver;

    /// A goal sent on `/goal_pose` comes back from the log as a goal, in order with the sensors.
    #[test]
    fn a_recorded_goal_replays_as_a_goal() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("goal.mcap");
        let info = RunInfo {
            method: "dwa".into(),
            goal: None,
            start: [0.0; 3],
            robot_id: "husky1".into(),
            cycle_records: false,
        };
        let odom = |t| {
            SensorEvent::WheelOdometry(WheelOdometry {
                t,
                pose: Pose2::default(),
                v: 0.0,
                omega: 0.0,
                wheel_speeds: [0.0; 2],
            })
        };
        let goal = GoalPose {
            t: 0.15,
            x: 4.5,
            y: -1.25,
        };
        let mut recorder = McapRecorder::create(&path, &info, 0.1, true).expect("create");
        recorder.before_cycle(0.1, &[odom(0.1)]);
        recorder.before_cycle(0.2, &[SensorEvent::Goal(goal), odom(0.2)]);
        recorder.finish().expect("finish");
        let mut source = ReplaySource::open(&path, 0.5).expect("open");
        let (mut events, mut cycle) = (Vec::new(), Vec::new());
        while source.next_cycle(0.1, &mut cycle).expect("read").is_some() {
            events.append(&mut cycle);
        }
        let goals: Vec<GoalPose> = events
            .iter()
            .filter_map(|e| match e {
                SensorEvent::Goal(g) => Some(*g),
                _ => None,
            })
            .collect();
        assert_eq!(goals.len(), 1, "{goals:?}");
        assert_eq!((goals[0].x, goals[0].y), (goal.x, goal.y));
        // Stamps travel as whole nanoseconds.
        assert!((goals[0].t - goal.t).abs() < 1e-9, "{goals:?}");
        assert_eq!(source.undecodable, 0);
    }
}
