//! The recorder beside the control loop: every sensor message, every command (as a Twist and as the
//! project's cycle record with its reason), and the learned cost map of each new frame as a mono8
//! image, into one MCAP file Foxglove and ROS 2 tools open as it is.

use super::cycle_record::CycleRecord;
use super::mcap_log::{Channel, LogSummary, McapLog, RecordError};
use super::run_info::RunInfo;
use crate::ros2msg::messages::{self, Frames};
use std::collections::BTreeMap;
use std::path::Path;
use terrapn_core::robot_io::SensorEvent;
use terrapn_robot::{ControlLoop, CycleObserver, CycleOutput};

/// The cost image is the camera's size divided by this.
const COSTMAP_IMAGE_DIVISOR: u32 = 4;

pub struct McapRecorder {
    log: McapLog,
    frames: Frames,
    /// The lidar's period (s), the scans' `scan_time`.
    scan_time: f64,
}

impl McapRecorder {
    /// Create the file and write what run it is. `virtual_clock`: wait for the disk rather than
    /// drop (see [`McapLog`]).
    pub fn create(
        path: &Path,
        info: &RunInfo,
        scan_time: f64,
        virtual_clock: bool,
    ) -> Result<Self, RecordError> {
        let mut log = McapLog::create(path, virtual_clock)?;
        let json = serde_json::to_vec(info).unwrap_or_default();
        log.push(Channel::Run, 0.0, json);
        let mut values = BTreeMap::new();
        values.insert("method".to_string(), info.method.clone());
        values.insert("robot_id".to_string(), info.robot_id.clone());
        if let Some([x, y, tol]) = info.goal {
            values.insert("goal".to_string(), format!("{x},{y},{tol}"));
        }
        log.metadata("terrapn.run", values);
        Ok(Self {
            log,
            frames: Frames::default(),
            scan_time,
        })
    }

    pub fn finish(self) -> Result<LogSummary, RecordError> {
        self.log.finish()
    }
}

impl CycleObserver for McapRecorder {
    fn before_cycle(&mut self, _t: f64, events: &[SensorEvent]) {
        for e in events {
            let f = &self.frames;
            let (channel, data) = match e {
                SensorEvent::Imu(s) => (Channel::Imu, messages::imu(s, f)),
                SensorEvent::WheelOdometry(o) => (Channel::WheelOdometry, messages::wheel_odometry(o, f)),
                SensorEvent::LidarOdometry(l) => (Channel::LidarOdometry, messages::lidar_odometry(l, f)),
                SensorEvent::Scan(s) => (Channel::Scan, messages::laser_scan(s, self.scan_time, f)),
                SensorEvent::Camera(c) => (Channel::Camera, messages::image_rgb8(c.t, &c.image, &f.camera)),
                SensorEvent::Goal(g) => (Channel::Goal, messages::goal_pose(g, 0.0, f)),
            };
            self.log.push(channel, e.time(), data);
        }
    }

    fn after_cycle(&mut self, cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        let c = &output.command;
        self.log.push(Channel::CmdVel, c.t, messages::twist(c.v, c.omega));
        // Only a map built this cycle: an old one re-sent would read as a new view.
        if let (true, Some(map)) = (output.mapped, lp.map()) {
            let (w, h, data) = map.mono8_view(COSTMAP_IMAGE_DIVISOR);
            self.log.push(
                Channel::CostmapImage,
                c.t,
                messages::image_mono8(c.t, w, h, &data, &self.frames.camera),
            );
        }
        let record = CycleRecord {
            cycle,
            command: *c,
            model_version: output.model_version,
            perception_ms: output.timings.map(|t| t.0),
            planning_ms: output.timings.map(|t| t.1),
        };
        // The cycle record goes last: a replay reads it as the end of the cycle's messages.
        self.log.push(
            Channel::Cycle,
            c.t,
            serde_json::to_vec(&record).unwrap_or_default(),
        );
    }
}
