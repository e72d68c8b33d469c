//! What the control loop knows from its sensors: the latest odometry and scan, this cycle's camera
//! frame, the pose estimate fused from odometry, gyro and lidar odometry, the recent velocity
//! history, and when each sensor last spoke (the watchdog).

use crate::localisation::PoseEstimator;
use crate::navigation::watchdog::{Sensor, Watchdog};
use crate::samples::SampleRecorder;
use std::collections::VecDeque;
use terrapn_core::config::LocalisationConfig;
use terrapn_core::geometry::Pose2;
use terrapn_core::robot_io::SensorEvent;
use terrapn_core::sensors::{CameraFrame, GoalPose, LaserScan, WheelOdometry};

pub struct Sensing {
    localisation: LocalisationConfig,
    estimator: Option<PoseEstimator>,
    pub odom: Option<WheelOdometry>,
    pub scan: Option<LaserScan>,
    /// Measured (v, ω) at the end of each cycle, newest last: the cost network's velocity input.
    history: VecDeque<[f32; 2]>,
    history_len: usize,
    pub watchdog: Watchdog,
    /// Camera frames that arrived.
    pub frames_received: u64,
    /// The newest goal that arrived and has not been handed to the behaviour yet.
    pub new_goal: Option<GoalPose>,
}

impl Sensing {
    pub fn new(localisation: &LocalisationConfig, watchdog: Watchdog, history_len: usize) -> Self {
        Self {
            localisation: localisation.clone(),
            estimator: None,
            odom: None,
            scan: None,
            history: VecDeque::with_capacity(history_len + 1),
            history_len,
            watchdog,
            frames_received: 0,
            new_goal: None,
        }
    }

    /// Take one cycle's messages, oldest first; the labeller (when the robot streams samples) sees
    /// every IMU, odometry and lidar-odometry message too. Returns the cycle's newest camera frame.
    pub fn ingest(
        &mut self,
        events: impl Iterator<Item = SensorEvent>,
        mut labeller: Option<&mut SampleRecorder>,
    ) -> Option<CameraFrame> {
        let mut frame = None;
        for e in events {
            match e {
                SensorEvent::Imu(s) => {
                    if let Some(e) = self.estimator.as_mut() {
                        e.imu(&s);
                    }
                    if let Some(r) = labeller.as_deref_mut() {
                        r.push_imu(s);
                    }
                }
                SensorEvent::WheelOdometry(o) => {
                    self.watchdog.saw(Sensor::Odometry, o.t);
                    let cfg = &self.localisation;
                    self.estimator
                        .get_or_insert_with(|| PoseEstimator::new(cfg, o.pose))
                        .wheel(&o);
                    self.odom = Some(o);
                    if let Some(r) = labeller.as_deref_mut() {
                        r.push_odom(o);
                    }
                }
                SensorEvent::LidarOdometry(l) => {
                    if let Some(e) = self.estimator.as_mut() {
                        e.lidar(&l);
                    }
                    if let Some(r) = labeller.as_deref_mut() {
                        r.push_lidar(l);
                    }
                }
                SensorEvent::Scan(s) => {
                    self.watchdog.saw(Sensor::Lidar, s.t);
                    self.scan = Some(s);
                }
                SensorEvent::Camera(f) => {
                    self.watchdog.saw(Sensor::Camera, f.t);
                    self.frames_received += 1;
                    frame = Some(f);
                }
                SensorEvent::Goal(g) => self.new_goal = Some(g),
            }
        }
        if let Some(o) = self.odom {
            self.history.push_back([o.v as f32, o.omega as f32]);
            if self.history.len() > self.history_len {
                self.history.pop_front();
            }
        }
        frame
    }

    /// The pose estimate (odometry frame); `None` before the first odometry message.
    pub fn pose(&self) -> Option<Pose2> {
        self.estimator.as_ref().map(PoseEstimator::pose)
    }

    pub fn history(&self) -> Vec<[f32; 2]> {
        self.history.iter().copied().collect()
    }

    /// Scan end points in the robot frame (none before the first scan).
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.scan
            .as_ref()
            .map(|s| s.points().collect())
            .unwrap_or_default()
    }
}
