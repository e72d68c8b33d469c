//! The robot's stack, set up one way for every sensor source: the control loop on its ground, and
//! the drive to a goal with the planner that ground asks for (or, when a person drives, watching).
//! A live ROS 2 graph, a recorded log and the evaluation's simulated trials all build it here, so
//! they cannot drift apart on which planner, which ground or whether the plan is surface-aware.

use super::{ControlLoop, GoToGoal, GoalSpec, LoopParts, Watch};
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

/// The control loop and its behaviour: a drive to a goal, or watching a person drive ([`Watch`]).
pub struct Stack<'a, B = GoToGoal> {
    pub control: ControlLoop<'a>,
    pub behaviour: B,
}

impl<'a> Stack<'a, GoToGoal> {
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

impl<'a> Stack<'a, Watch> {
    /// The loop on `parts`, watching: a person drives, the robot labels what it crosses and maps
    /// what it sees, from wherever odometry puts it.
    pub fn watching(config: &ConfigSet, parts: LoopParts<'a>) -> anyhow::Result<Self> {
        Ok(Self {
            control: ControlLoop::new(config, parts)?,
            behaviour: Watch::new(&config.navigation.rolling_map, Pose2::default()),
        })
    }
}
