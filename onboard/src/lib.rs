//! The robot process's adapters around `terrapn-robot` (the runtime, the planner, the cost map, the
//! labels and samples, which need no network, no ROS messages and no recording):
//!
//! - [`link`]: the link to the trainer over Zenoh: samples out (the spool), telemetry out, signed
//!   weights in (the robot's model source). It implements all three of `terrapn_robot::ports`.
//! - [`ros2`], [`ros2msg`]: a live ROS 2 graph in rmw_zenoh's wire format as a sensor source and
//!   command sink, and the ROS 2 messages (CDR) it and the recordings speak.
//! - [`record`]: recording and replay in MCAP.
//! - [`sim_adapter`], [`sim_collect`] (the `sim` feature): the simulated robot as a sensor source,
//!   and data collection in it.
//! - [`shutdown`]: Ctrl-C as a stop flag the loop polls.
//!
//! The binary (`terrapn-onboard`) drives the robot on a ROS 2 graph (`run --source ros2`), runs it
//! from a recorded log (`replay`) and checks a config folder. With the `sim` feature (off by
//! default; the workspace's builds turn it on through `terrapn-evaluation`) the binary collects data
//! in the simulator (`collect`). Trials, the oracle, metrics, pictures, the main job, benchmarks and
//! dataset readers are not here: they are the `terrapn-evaluation` crate.

pub mod link;
pub mod record;
pub mod ros2;
pub mod ros2msg;
pub mod shutdown;
#[cfg(feature = "sim")]
pub mod sim_adapter;
#[cfg(feature = "sim")]
pub mod sim_collect;
