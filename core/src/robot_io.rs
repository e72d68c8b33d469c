//! The seam between the robot's runtime and whatever produces its sensor data and takes its commands:
//! the simulator, a recorded log, or a real robot. The runtime's control loop sees only these types,
//! so it runs unchanged on every source, and ground truth cannot reach it through them.

use crate::sensors::{CameraFrame, GoalPose, ImuSample, LaserScan, LidarOdometry, WheelOdometry};

/// One timestamped message, as the source delivers it: a sensor's, or a new goal from the operator
/// (which arrives on the robot's own message bus, like its sensors).
#[derive(Debug, Clone)]
pub enum SensorEvent {
    Imu(ImuSample),
    WheelOdometry(WheelOdometry),
    LidarOdometry(LidarOdometry),
    Scan(LaserScan),
    Camera(CameraFrame),
    Goal(GoalPose),
}

impl SensorEvent {
    /// The message's time on the robot's clock (s).
    pub fn time(&self) -> f64 {
        match self {
            Self::Imu(s) => s.t,
            Self::WheelOdometry(o) => o.t,
            Self::LidarOdometry(l) => l.t,
            Self::Scan(s) => s.t,
            Self::Camera(f) => f.t,
            Self::Goal(g) => g.t,
        }
    }
}

/// What a source or sink failed at, in words (a device, a file, a connection).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RobotIoError(pub String);

/// Where sensor data comes from. The source owns the clock: the simulator steps its physics, a log
/// plays its messages, a real robot waits for the wall clock.
pub trait SensorSource {
    /// Move the clock on by `period` seconds (one control cycle), appending every message that
    /// arrived meanwhile to `out`, oldest first. Returns the clock's time after the move, or `None`
    /// once the source has nothing more to give (a log played to its end).
    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError>;

    /// Whether the clock is the wall clock: only then can a cycle be late, and only then does the
    /// control loop's deadline apply. A simulator run as fast as it goes, or a log replay, is not.
    fn realtime(&self) -> bool;
}

/// Why the robot stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// A sensor the loop plans with has gone quiet (the watchdog).
    StaleSensor,
    /// The goal is reached.
    Goal,
    /// No candidate command is admissible (obstacles all around).
    NoPlan,
    /// No cost model yet, or every set of weights was refused: the ground's cost is unknown.
    NoModel,
    /// No pose estimate yet (no odometry has arrived).
    NoPose,
    /// The cycle ran past its deadline: its plan is too old to trust.
    Overrun,
    /// The source ended or the run was asked to stop.
    Shutdown,
    /// A person drives (teleoperation): the robot watches and commands nothing.
    Teleop,
}

/// Why the robot moves (or does not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandReason {
    /// The planner's choice toward the goal.
    Plan,
    /// A data-collection maneuver (or the planner steering it around an obstacle).
    Maneuver,
    /// Backing out of a dead end the planner found no forward way out of.
    Recovery,
    Stop(StopReason),
}

/// A velocity command (REP-103: v forward in m/s, ω counter-clockwise in rad/s), with its reason.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VelocityCommand {
    pub t: f64,
    pub v: f64,
    pub omega: f64,
    pub reason: CommandReason,
}

impl VelocityCommand {
    pub fn stop(t: f64, why: StopReason) -> Self {
        Self {
            t,
            v: 0.0,
            omega: 0.0,
            reason: CommandReason::Stop(why),
        }
    }
}

/// Where velocity commands go: the simulator's drive, a log (replay compares them), a real robot's
/// base.
pub trait CommandSink {
    fn send(&mut self, command: &VelocityCommand) -> Result<(), RobotIoError>;
}
