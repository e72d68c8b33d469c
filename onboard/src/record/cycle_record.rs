//! The project's own per-cycle record (JSON in the log): what a ROS tool cannot read from a Twist.

use serde::{Deserialize, Serialize};
use terrapn_core::robot_io::VelocityCommand;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleRecord {
    pub cycle: u64,
    pub command: VelocityCommand,
    /// The cost model the cycle used (0: none).
    pub model_version: u64,
    pub perception_ms: Option<f64>,
    pub planning_ms: Option<f64>,
}

/// JSON schema of [`CycleRecord`], for the MCAP channel (`jsonschema` encoding).
pub const SCHEMA: &str = r#"{"type":"object","properties":{"cycle":{"type":"integer"},"command":{"type":"object","properties":{"t":{"type":"number"},"v":{"type":"number"},"omega":{"type":"number"},"reason":{}}},"model_version":{"type":"integer"},"perception_ms":{"type":["number","null"]},"planning_ms":{"type":["number","null"]}}}"#;
