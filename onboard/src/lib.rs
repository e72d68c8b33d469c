//! The robot's runtime library: sensing → labels → samples → link; link → weights → cost map → DWA
//! → command.
//!
//! [`runtime`] is the one control loop; it reads sensors and sends commands only through the seam in
//! `terrapn_core::robot_io`, so the same loop drives the simulator, a log or a robot. Around it: the
//! labels ([`labels`]), the samples cut from camera frames ([`samples`]), the link to the trainer
//! ([`link`]), the cost map ([`costmap`]), the planner ([`navigation`]), the pose estimate
//! ([`localisation`]), data collection's maneuvers ([`collect`]), and recording and replay in MCAP
//! with ROS 2 messages ([`record`], [`ros2msg`]), and a live ROS 2 graph over Zenoh in rmw_zenoh's
//! wire format as a sensor source and command sink ([`ros2`]).
//!
//! The binary (`terrapn-onboard`) drives the robot on a ROS 2 graph (`run --source ros2`), runs it
//! from a recorded log (`replay`) and checks a config folder. With the `sim` feature (off by default; the workspace's builds turn it on through `terrapn-evaluation`) the simulated robot is one more sensor source
//! ([`sim_adapter`]) and the binary collects data in the simulator (`collect`). Trials, the oracle,
//! metrics, pictures, the main job, benchmarks and dataset readers are not here: they are the
//! `terrapn-evaluation` crate, which uses this one.

pub mod collect;
pub mod costmap;
pub mod labels;
pub mod link;
pub mod localisation;
pub mod navigation;
pub mod record;
pub mod ros2;
pub mod ros2msg;
pub mod runtime;
pub mod samples;
pub mod shutdown;
#[cfg(feature = "sim")]
pub mod sim_adapter;
