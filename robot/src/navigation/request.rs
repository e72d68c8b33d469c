//! What the planner is asked each cycle: the robot's state and what it knows of the world.

use super::critics::CostToGo;
use super::goal::Goal;
use super::ground::GroundCost;
use super::method::Method;

/// One planning request: the robot's state and what it knows of the world this cycle.
pub struct PlanRequest<'a> {
    pub method: Method,
    /// Measured velocities.
    pub v: f64,
    pub omega: f64,
    pub goal: Goal,
    /// Scan points in the robot frame.
    pub points: &'a [(f64, f64)],
    pub ground: &'a dyn GroundCost,
    /// The global layer's cost-to-go, when there is one.
    pub path: Option<&'a dyn CostToGo>,
}
