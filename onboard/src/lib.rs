//! The robot process: sensing → labels → samples → link; link → weights → cost map → DWA → command.
//!
//! [`runtime`] is the one control loop; it reads sensors and sends commands only through the seam in
//! `terrapn_core::robot_io`, so the same loop drives the simulator, a log or a robot.
//!
//! Built with the `sim` feature (the default) the crate also has the simulator's adapter users: the
//! evaluation (trials, oracle, metrics, pictures), the main job and the simulator commands. Built with
//! `--no-default-features` it has the runtime, the link, labels, cost maps, navigation, recording
//! ([`record`], [`ros2msg`]) and the commands that need no simulator (`replay`, `labels`, `costmap`,
//! `predict`, `replay-scans`, `check-config`, `bench-protocol`, `bench-costnet`). Its one sensor source
//! today is a recorded log (`replay`); a live ROS 2 source plugs into the same seam.

pub mod cli;
pub mod collect;
pub mod commands;
pub mod costmap;
pub mod evaluation;
pub mod labels;
pub mod link;
pub mod localisation;
pub mod navigation;
pub mod record;
pub mod ros2msg;
pub mod runtime;
pub mod samples;
