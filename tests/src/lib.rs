//! Harness for end-to-end tests: a fault-injecting TCP proxy and helpers that run the real binaries.

pub mod harness;
pub mod kinematic_robot;
pub mod proxy;
pub mod ros2_graph;
