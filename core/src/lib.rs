//! Foundations shared by the simulator, the robot and the trainer.
//!
//! - [`config`]: the typed schema of every TOML file in `config/`, validated on load so that a bad value
//!   is reported with its file, key, value and allowed range instead of surfacing later as odd behaviour.
//! - [`geometry`]: poses, exact unicycle arcs, the pinhole camera model and planar shapes. The simulator
//!   renders with the same camera model the robot uses to project trajectories, so they cannot disagree.
//! - [`sensors`]: the sensor messages a robot (real or simulated) produces.
//! - [`robot_io`]: the seam between the robot's runtime and its sensor source and command sink (the
//!   simulator, a recorded log, a real robot).
//! - [`draw`]: small raster helpers for the pictures the commands write.
//! - [`stats`]: the median every report uses.
//! - [`durable`]: files replaced whole and flushed to disk (checkpoints, version marks, weights).
//! - [`process`]: the binaries' logging and exit codes, written once.

pub mod config;
pub mod draw;
pub mod durable;
pub mod geometry;
pub mod process;
pub mod robot_io;
pub mod sensors;
pub mod speed_bins;
pub mod stats;
