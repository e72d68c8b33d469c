//! Recording and replay (MCAP, the ROS 2 profile): [`recorder`] writes every sensor message, command
//! and cost map of a run beside the control loop; [`replay`] plays such a log (or a ROS 2 bag of the
//! same topics, [`topics`]) back into the runtime as its sensor source.

pub mod cycle_record;
pub mod mcap_log;
pub mod recorder;
pub mod replay;
pub mod replay_run;
pub mod run_info;
pub mod topics;
