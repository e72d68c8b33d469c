//! Readers of real recordings, and the robot's computations run on them: the labels on BorealTC's
//! IMU runs ([`borealtc`]) and on CARMEN odometry logs ([`carmen`]), and the planner on a CARMEN
//! log's scans ([`scan_replay`]). They check the simulator and the runtime against real robots.

pub mod borealtc;
pub mod carmen;
pub mod scan_replay;

#[derive(Debug, thiserror::Error)]
/// A recording that cannot be read: the file and why.
pub enum LabelError {
    #[error("{file}: {reason}")]
    Input { file: String, reason: String },
}
