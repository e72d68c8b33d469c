//! The robot's stack, set up one way for every sensor source: the control loop on its ground, and
//! the drive to a goal with the planner that ground asks for. A live ROS 2 graph, a recorded log and
//! the evaluation's simulated trials all build it here, so they cannot drift apart on which planner,
//! which ground or whether the plan is surface-aware.

use super::{ControlLoop, GoToGoal, GoalSpec, LoopParts};
use crate::navigation::dwa::DwaParams;
use terrapn_core::config::ConfigSet;
use terrapn_core::geometry::Pose2;

/// Where the drive goes, in the odometry frame.
#[derive(Debug, Clone, Copy)]
pub struct GoalTarget {
    pub goal: (f64, f64),
    /// The goal area's radius (m).
    pub tolerance: f64,
    /// Where the robot starts (the rolling map's first centre; it re-centres on odometry).
    pub start: Pose2,
}

/// The control loop and its behaviour, a drive to a goal.
pub struct Stack<'a> {
    pub control: ControlLoop<'a>,
    pub behaviour: GoToGoal,
}

impl<'a> Stack<'a> {
    /// The loop on `parts` and a drive to `target` with the planner `parts.ground` asks for
    /// ([`super::GroundSource::method`]), surface-aware unless the ground is blind.
    pub fn to_goal(config: &ConfigSet, target: &GoalTarget, parts: LoopParts<'a>) -> anyhow::Result<Self> {
        let spec = GoalSpec {
            goal: target.goal,
            tolerance: target.tolerance,
            method: parts.ground.method(),
            surface_aware: parts.ground.surface_aware(),
            start: target.start,
        };
        let behaviour = GoToGoal::new(
            &spec,
            &config.navigation,
            DwaParams::new(&config.robot, &config.navigation),
        );
        Ok(Self {
            control: ControlLoop::new(config, parts)?,
            behaviour,
        })
    }
}
