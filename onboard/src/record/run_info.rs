//! What run a recording is of: the behaviour and the ground it planned on, so a replay can run the
//! same runtime over the recorded sensors.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// `terrapn`, `dwa` or `oracle` (an oracle run read the simulator's truth: it cannot be replayed).
    pub method: String,
    /// The goal (x, y, tolerance) in the odometry frame, for a drive to a goal.
    pub goal: Option<[f64; 3]>,
    /// Where the run started (x, y, θ), odometry frame: the rolling cost map's first centre.
    pub start: [f64; 3],
    pub robot_id: String,
    /// The log has a `/terrapn/cycle` record after each cycle's sensor messages: a replay takes its
    /// cycle boundaries from them.
    pub cycle_records: bool,
}

/// JSON schema of [`RunInfo`], for the MCAP channel (`jsonschema` encoding).
pub const SCHEMA: &str = r#"{"type":"object","properties":{"method":{"type":"string"},"goal":{"type":["array","null"],"items":{"type":"number"}},"start":{"type":"array","items":{"type":"number"}},"robot_id":{"type":"string"},"cycle_records":{"type":"boolean"}}}"#;
