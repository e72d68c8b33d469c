//! The robot's runtime on a live ROS 2 graph: sensors from the graph in, `cmd_vel`, the terrain
//! cost map and the camera cost image out, going to a goal in the odometry frame (re-targeted by
//! `/goal_pose`), or watching while a person drives it (teleoperation: no `cmd_vel` at all).
//! Samples go to the trainer when a link is given.

use super::camera_info::{self, CameraSource};
use super::camera_mount::{self, Chain, MountSource, TfListener};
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

/// The robot on the graph: its node, the config with the graph's camera model and mount, the
/// sensor source and the publishers.
pub(crate) struct OnGraph {
    pub node: Ros2Node,
    pub config: ConfigSet,
    pub camera: CameraSource,
    pub source: Ros2Source,
    pub outputs: Ros2Outputs,
}

/// What joining the graph needs.
pub(crate) struct Joining<'a> {
    pub ros2: &'a Ros2Config,
    pub session: zenoh::Config,
    pub commands: Commands,
    pub camera_needed: bool,
    pub stop: &'a Arc<AtomicBool>,
}

/// Open the node, take the camera model and mount from the graph (when the camera is needed),
/// subscribe to the sensors and declare the publishers.
pub(crate) fn join(config: &ConfigSet, j: Joining) -> anyhow::Result<OnGraph> {
    let node = Ros2Node::open(j.session, j.ros2)?;
    let (config, camera) = graph_camera(config, &node, j.ros2, j.camera_needed)?;
    let source = Ros2Source::subscribe(
        &node,
        j.ros2,
        DecodeContext {
            track_width: config.robot.track_width,
            odom_frame: j.ros2.frames.odom.clone(),
            camera: CameraInput::new(
                j.ros2.camera_transport,
                (config.camera.width, config.camera.height),
            ),
        },
        (config.camera.width, config.camera.height),
    )?
    .with_stop(j.stop.clone());
    let outputs = Ros2Outputs::declare(&node, j.ros2, j.commands, source.epoch())?;
    tracing::info!(
        zid = %node.info().zid,
        node = %j.ros2.node_name,
        domain = j.ros2.domain_id,
        commands = ?j.commands,
        use_sim_time = j.ros2.use_sim_time,
        "on the ROS 2 graph"
    );
    Ok(OnGraph {
        node,
        config,
        camera,
        source,
        outputs,
    })
}

/// Leave the graph: the publishers first (their liveliness tokens go), then the node.
pub(crate) fn leave(outputs: Ros2Outputs, node: Ros2Node) {
    drop(outputs);
    node.close();
}

pub fn drive(config: &ConfigSet, opts: DriveOptions) -> anyhow::Result<DriveOutcome> {
    let teleop = opts.mode == DriveMode::Teleop;
    let OnGraph {
        node,
        config,
        camera,
        mut source,
        outputs,
    } = join(
        config,
        Joining {
            ros2: opts.ros2,
            session: opts.session,
            commands: if teleop {
                Commands::Withheld
            } else {
                Commands::Publish
            },
            camera_needed: needs_camera(teleop, opts.method, opts.link.is_some()),
            stop: opts.stop,
        },
    )?;
    let config = &config;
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
        teleop,
        finished: end == RunEnd::Finished,
        stats: lp.stats.clone(),
        inputs: source.stats(),
        outputs: outputs.counts.snapshot(),
        zid: node.info().zid.clone(),
        samples_written,
        camera,
    };
    leave(outputs, node);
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
/// Then the mount, from `/tf_static` ([`graph_mount`]).
fn graph_camera(
    config: &ConfigSet,
    node: &Ros2Node,
    ros2: &Ros2Config,
    needed: bool,
) -> anyhow::Result<(ConfigSet, CameraSource)> {
    let mut config = config.clone();
    let topic = &ros2.topics.camera_info;
    let frame = &ros2.frames.camera;
    if !needed {
        let source = CameraSource::of("camera.toml", frame, &config.camera);
        return Ok((config, source));
    }
    let tf = (ros2.tf_static_wait_s > 0.0)
        .then(|| TfListener::subscribe(node, &ros2.topics.tf_static))
        .transpose()?;
    let info = if ros2.camera_info_wait_s > 0.0 {
        let wait = Duration::from_secs_f64(ros2.camera_info_wait_s);
        camera_info::wait_for(node, topic, wait)?
    } else {
        None
    };
    let mut source = match info {
        None => {
            if ros2.camera_info_wait_s > 0.0 {
                tracing::info!(
                    "no camera_info on {topic} within {} s: the camera model is camera.toml's",
                    ros2.camera_info_wait_s
                );
            }
            CameraSource::of("camera.toml", frame, &config.camera)
        }
        Some(info) => {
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
            let frame = if info.frame_id.is_empty() {
                frame
            } else {
                &info.frame_id
            };
            CameraSource::of(topic, frame, &config.camera)
        }
    };
    if let Some(tf) = tf {
        if let Some(mount) = graph_mount(&mut config.camera, &tf, ros2, &source.frame_id)? {
            source.mount = mount;
        }
    }
    Ok((config, source))
}

/// camera.toml's mount replaced by the chain from `frames.base` to the camera's `frame` on
/// `/tf_static`, when one comes within `tf_static_wait_s` of subscribing (`None`: camera.toml's
/// stands); the robot says once how far apart they were.
fn graph_mount(
    camera: &mut terrapn_core::config::CameraConfig,
    tf: &TfListener,
    ros2: &Ros2Config,
    frame: &str,
) -> anyhow::Result<Option<MountSource>> {
    let chain = Chain {
        topic: &ros2.topics.tf_static,
        base: &ros2.frames.base,
        camera: frame,
    };
    let wait = Duration::from_secs_f64(ros2.tf_static_wait_s);
    let Some(pose) = tf.chain(&chain, wait)? else {
        tracing::info!(
            "no {} within {} s: the camera's mount is camera.toml's",
            chain.topic,
            ros2.tf_static_wait_s
        );
        return Ok(None);
    };
    if chain.base != "base_footprint" && tf.knows("base_footprint") {
        tracing::warn!(
            "the camera's mount is taken in `{}` (ros2.toml [frames] base), and /tf_static also has \
             `base_footprint`: if `{}` is not on the ground, set base = \"base_footprint\"",
            chain.base,
            chain.base
        );
    }
    let (with_mount, difference) = camera_mount::apply(&pose, &chain, camera)?;
    let from = chain.name();
    let m = with_mount.mount;
    let said = format!(
        "camera mount from {from}: {}",
        camera_mount::describe(&m, &difference)
    );
    if difference.worth_a_warning() {
        tracing::warn!("{said}");
    } else {
        tracing::info!("{said}");
    }
    let source = MountSource::of(&from, &m, &camera.mount);
    *camera = with_mount;
    Ok(Some(source))
}
