//! The robot's telemetry: one record per cycle, offered to the telemetry sink (the link publishes the
//! latest at its own rate). The sink never makes the loop wait.

use crate::costmap::CostMap;
use crate::ports::TelemetrySink;
use terrapn_core::geometry::Pose2;
use terrapn_core::robot_io::VelocityCommand;
use terrapn_protocol::{CycleTimings, Telemetry};

/// What one cycle reports.
pub struct CycleReport<'a> {
    pub robot_id: &'a str,
    pub pose: &'a Pose2,
    pub command: &'a VelocityCommand,
    pub map: Option<&'a CostMap>,
    pub model_version: u64,
    pub perception_ms: f64,
    pub planning_ms: f64,
    pub cycle_ms: f64,
    pub late_cycles: u64,
}

/// Build the cycle's record and offer it; the sink fills in its own spool figures.
pub fn publish(sink: &dyn TelemetrySink, r: &CycleReport) {
    // The cost of the ground straight ahead at the image's bottom edge: what the robot drives onto next.
    let cost = r
        .map
        .and_then(|m| m.cost_at(f64::from(m.grid.width) / 2.0, f64::from(m.grid.height) - 1.0))
        .unwrap_or(0.0);
    sink.offer(Telemetry {
        robot_id: r.robot_id.to_string(),
        t: r.command.t,
        pose: [r.pose.x, r.pose.y, r.pose.theta],
        v: r.command.v,
        omega: r.command.omega,
        surface_cost: cost,
        model_version: r.model_version,
        cycle: CycleTimings {
            perception_ms: r.perception_ms as f32,
            planning_ms: r.planning_ms as f32,
            total_ms: r.cycle_ms as f32,
            late_cycles: r.late_cycles,
        },
        spool_pending: 0,
        spool_dropped: 0,
    });
}
