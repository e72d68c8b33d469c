//! The robot's runtime on a live ROS 2 graph: sensors from the graph in, `cmd_vel`, the terrain
//! cost map and the camera cost image out, going to a goal in the odometry frame (re-targeted by
//! `/goal_pose`). Samples go to the trainer when a link is given.

use super::outputs::{CommandsOut, CostImageObserver, PublishingCostmap, Ros2OutputStats, Ros2Outputs};
use super::source::{Ros2InputStats, Ros2Source};
use super::Ros2Node;
use crate::link::Link;
use crate::ros2msg::events::DecodeContext;
use std::sync::atomic::AtomicBool;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_core::geometry::Pose2;
use terrapn_robot::Method;
use terrapn_robot::ModelSource;
use terrapn_robot::{GoalTarget, GroundSource, LoopParts, LoopStats, RunEnd, RunIo, Stack};

pub struct DriveOptions<'a> {
    pub ros2: &'a Ros2Config,
    /// The Zenoh session that joins the ROS 2 graph (rmw_zenoh's: a peer of the host's router).
    pub session: zenoh::Config,
    /// (x, y, tolerance) in the odometry frame.
    pub goal: [f64; 3],
    pub method: Method,
    pub models: &'a dyn ModelSource,
    pub link: Option<&'a Link>,
    /// Set from outside (a signal, a time limit) to stop after the current cycle.
    pub stop: &'a AtomicBool,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct DriveOutcome {
    pub method: String,
    /// The goal was reached (`false`: stopped from outside).
    pub finished: bool,
    pub stats: LoopStats,
    pub inputs: Ros2InputStats,
    pub outputs: Ros2OutputStats,
    /// The node's Zenoh id, as its liveliness tokens carry it.
    pub zid: String,
    /// Labelled samples handed to the link's spool (0 without a link).
    pub samples_written: u64,
}

pub fn drive(config: &ConfigSet, opts: DriveOptions) -> anyhow::Result<DriveOutcome> {
    let node = Ros2Node::open(opts.session, opts.ros2)?;
    let mut source = Ros2Source::subscribe(
        &node,
        opts.ros2,
        DecodeContext {
            track_width: config.robot.track_width,
            odom_frame: opts.ros2.frames.odom.clone(),
        },
    )?;
    let outputs = Ros2Outputs::declare(&node, opts.ros2)?;
    tracing::info!(
        zid = %node.info().zid,
        node = %opts.ros2.node_name,
        domain = opts.ros2.domain_id,
        "on the ROS 2 graph"
    );
    let target = GoalTarget {
        goal: (opts.goal[0], opts.goal[1]),
        tolerance: opts.goal[2],
        // The rolling map re-centres on the robot once odometry arrives.
        start: Pose2::default(),
    };
    let parts = LoopParts::new(opts.models, GroundSource::for_method(opts.method)).with_uplink(opts.link);
    let Stack {
        control: mut lp,
        behaviour: mut goal_to_goal,
    } = Stack::to_goal(config, &target, parts)?;
    let mut behaviour = PublishingCostmap {
        inner: &mut goal_to_goal,
        outputs: &outputs,
    };
    let end = terrapn_robot::run_loop(
        &mut lp,
        &mut behaviour,
        RunIo {
            source: &mut source,
            sink: &mut CommandsOut(&outputs),
            observer: &mut CostImageObserver(&outputs),
            stop: Some(opts.stop),
        },
    )?;
    let mut samples_written = 0;
    if let (Some(r), Some(link)) = (lp.labeller_mut(), opts.link) {
        r.finish(link);
        samples_written = r.written;
    }
    let outcome = DriveOutcome {
        method: format!("{:?}", opts.method).to_lowercase(),
        finished: end == RunEnd::Finished,
        stats: lp.stats.clone(),
        inputs: source.stats(),
        outputs: outputs.counts.snapshot(),
        zid: node.info().zid.clone(),
        samples_written,
    };
    drop(outputs);
    node.close();
    Ok(outcome)
}
