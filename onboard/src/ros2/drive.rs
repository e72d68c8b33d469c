//! The robot's runtime on a live ROS 2 graph: sensors from the graph in, `cmd_vel`, the terrain
//! cost map and the camera cost image out, going to a goal in the odometry frame (re-targeted by
//! `/goal_pose`), or watching while a person drives it (teleoperation: no `cmd_vel` at all).
//! Samples go to the trainer when a link is given.

use super::camera_info::{self, CameraSource};
use super::outputs::{
    Commands, CommandsOut, CostImageObserver, PublishingCostmap, Ros2OutputStats, Ros2Outputs,
};
use super::source::{Ros2InputStats, Ros2Source};
use super::Ros2Node;
use crate::link::Link;
use crate::ros2msg::events::{CameraInput, DecodeContext};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_core::geometry::Pose2;
use terrapn_robot::Method;
use terrapn_robot::ModelSource;
use terrapn_robot::{
    Behaviour, ControlLoop, GoalTarget, GroundSource, LoopParts, LoopStats, RunEnd, RunIo, Stack,
};

pub struct DriveOptions<'a> {
    pub ros2: &'a Ros2Config,
    /// The Zenoh session that joins the ROS 2 graph (rmw_zenoh's: a peer of the host's router).
    pub session: zenoh::Config,
    pub mode: DriveMode,
    pub method: Method,
    pub models: &'a dyn ModelSource,
    pub link: Option<&'a Link>,
    /// Set from outside (a signal, a time limit) to stop after the current cycle (or while waiting
    /// on a paused simulator's clock).
    pub stop: &'a Arc<AtomicBool>,
}

/// Who drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveMode {
    /// The robot, to (x, y, tolerance) in the odometry frame.
    ToGoal([f64; 3]),
    /// A person (teleoperation): the robot labels, maps and learns, and publishes no `cmd_vel`.
    Teleop,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct DriveOutcome {
    pub method: String,
    /// A person drove; no command was published.
    pub teleop: bool,
    /// The goal was reached (`false`: stopped from outside).
    pub finished: bool,
    pub stats: LoopStats,
    pub inputs: Ros2InputStats,
    pub outputs: Ros2OutputStats,
    /// The node's Zenoh id, as its liveliness tokens carry it.
    pub zid: String,
    /// Labelled samples handed to the link's spool (0 without a link).
    pub samples_written: u64,
    /// The camera model the run used, and where it came from.
    pub camera: CameraSource,
}

/// Whether a run needs the camera: to price ground (TerraPN) or to label what it drives over (a
/// person driving it, or a trainer to stream samples to).
pub fn needs_camera(teleop: bool, method: Method, with_trainer: bool) -> bool {
    teleop || method == Method::Terrapn || with_trainer
}

pub fn drive(config: &ConfigSet, opts: DriveOptions) -> anyhow::Result<DriveOutcome> {
    let node = Ros2Node::open(opts.session, opts.ros2)?;
    let camera_needed = needs_camera(opts.mode == DriveMode::Teleop, opts.method, opts.link.is_some());
    let (config, camera) = graph_camera(config, &node, opts.ros2, camera_needed)?;
    let config = &config;
    let mut source = Ros2Source::subscribe(
        &node,
        opts.ros2,
        DecodeContext {
            track_width: config.robot.track_width,
            odom_frame: opts.ros2.frames.odom.clone(),
            camera: CameraInput::new(
                opts.ros2.camera_transport,
                (config.camera.width, config.camera.height),
            ),
        },
        (config.camera.width, config.camera.height),
    )?
    .with_stop(opts.stop.clone());
    let commands = match opts.mode {
        DriveMode::ToGoal(_) => Commands::Publish,
        DriveMode::Teleop => Commands::Withheld,
    };
    let outputs = Ros2Outputs::declare(&node, opts.ros2, commands, source.epoch())?;
    tracing::info!(
        zid = %node.info().zid,
        node = %opts.ros2.node_name,
        domain = opts.ros2.domain_id,
        teleop = opts.mode == DriveMode::Teleop,
        use_sim_time = opts.ros2.use_sim_time,
        "on the ROS 2 graph"
    );
    let parts = LoopParts::new(opts.models, GroundSource::for_method(opts.method)).with_uplink(opts.link);
    let (mut lp, mut driver) = stack(config, opts.mode, parts)?;
    let mut behaviour = PublishingCostmap {
        inner: driver.as_mut(),
        outputs: &outputs,
    };
    let end = terrapn_robot::run_loop(
        &mut lp,
        &mut behaviour,
        RunIo {
            source: &mut source,
            sink: &mut CommandsOut(&outputs),
            observer: &mut CostImageObserver(&outputs),
            stop: Some(opts.stop.as_ref()),
        },
    )?;
    let mut samples_written = 0;
    if let (Some(r), Some(link)) = (lp.labeller_mut(), opts.link) {
        r.finish(link);
        samples_written = r.written;
    }
    let outcome = DriveOutcome {
        method: format!("{:?}", opts.method).to_lowercase(),
        teleop: opts.mode == DriveMode::Teleop,
        finished: end == RunEnd::Finished,
        stats: lp.stats.clone(),
        inputs: source.stats(),
        outputs: outputs.counts.snapshot(),
        zid: node.info().zid.clone(),
        samples_written,
        camera,
    };
    drop(outputs);
    node.close();
    Ok(outcome)
}

/// The loop and its behaviour for `mode`: the drive to the goal, or watching a person drive.
fn stack<'a>(
    config: &ConfigSet,
    mode: DriveMode,
    parts: LoopParts<'a>,
) -> anyhow::Result<(ControlLoop<'a>, Box<dyn Behaviour>)> {
    Ok(match mode {
        DriveMode::ToGoal(goal) => {
            let target = GoalTarget {
                goal: (goal[0], goal[1]),
                tolerance: goal[2],
                // The rolling map re-centres on the robot once odometry arrives.
                start: Pose2::default(),
            };
            let Stack { control, behaviour } = Stack::to_goal(config, &target, parts)?;
            (control, Box::new(behaviour))
        }
        DriveMode::Teleop => {
            let Stack { control, behaviour } = Stack::watching(config, parts)?;
            (control, Box::new(behaviour))
        }
    })
}

/// The config with the graph's `camera_info` over camera.toml's camera, when the robot needs the
/// camera and one comes within `camera_info_wait_s`; a distorted or uncalibrated one is an error.
fn graph_camera(
    config: &ConfigSet,
    node: &Ros2Node,
    ros2: &Ros2Config,
    needed: bool,
) -> anyhow::Result<(ConfigSet, CameraSource)> {
    let mut config = config.clone();
    let topic = &ros2.topics.camera_info;
    if !needed || ros2.camera_info_wait_s <= 0.0 {
        let source = CameraSource::of("camera.toml", &config.camera);
        return Ok((config, source));
    }
    let wait = Duration::from_secs_f64(ros2.camera_info_wait_s);
    let Some(info) = camera_info::wait_for(node, topic, wait)? else {
        tracing::info!(
            "no camera_info on {topic} within {} s: the camera model is camera.toml's",
            ros2.camera_info_wait_s
        );
        let source = CameraSource::of("camera.toml", &config.camera);
        return Ok((config, source));
    };
    let (camera, changed) = camera_info::apply(&info, topic, &config.camera, ros2)?;
    if changed.is_empty() {
        tracing::info!("camera model from {topic}: the same as camera.toml's");
    } else {
        tracing::warn!(
            "camera model from {topic}, not camera.toml: {}",
            changed.join("; ")
        );
    }
    config.camera = camera;
    let source = CameraSource::of(topic, &config.camera);
    Ok((config, source))
}
