//! The simulated collection run: the simulator behind the runtime's seam, the collection behaviour
//! deciding each cycle, the samples streamed over the link.

use crate::link::Link;
use crate::record::recorder::McapRecorder;
use crate::record::run_info::RunInfo;
use crate::sim_adapter::{drive_simulated, SimSurfaceTruth};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_robot::SampleRecorder;
use terrapn_robot::{collection_behaviour, CollectOptions, CollectRun, CollectSummary};
use terrapn_robot::{ControlLoop, CycleObserver, GroundSource, LoopParts, NoObserver};
use terrapn_sim::{SimOptions, SimRobot, Simulator};

/// Drive the simulated robot through the robot's runtime with the collection behaviour: the same
/// control loop as every other run, the maneuvers deciding each cycle's command.
pub fn run(
    config: &ConfigSet,
    world: &WorldConfig,
    link: &Link,
    opts: &CollectOptions,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<CollectSummary> {
    let sim = Simulator::new(
        config,
        world,
        SimOptions {
            seed: opts.seed,
            render_camera: true,
            ..Default::default()
        },
    )?;
    let shared = SimRobot::new(sim, opts.minutes * 60.0, opts.realtime).shared();
    let local = opts
        .samples_file
        .as_ref()
        .map(|p| {
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))
        })
        .transpose()?;
    let surface_truth = SimSurfaceTruth(shared.clone());
    let parts = LoopParts {
        surface_truth: Some(&surface_truth),
        ..LoopParts::new(link.weights.as_ref(), GroundSource::Blind).with_uplink(Some(link))
    };
    // Collection brings its own behaviour (the maneuvers), so the loop alone, not a goal's stack.
    let mut lp = ControlLoop::new(config, parts)?;
    let labeller = SampleRecorder::new(config, lp.camera(), local)?;
    lp = lp.with_labeller(labeller);
    let (mut behaviour, maneuver_s) = collection_behaviour(config, world, opts);
    let mut recorder = open_recording(config, world, opts)?;
    let mut none = NoObserver;
    let observer: &mut dyn CycleObserver = match recorder.as_mut() {
        Some(r) => r,
        None => &mut none,
    };
    drive_simulated(&mut lp, &mut behaviour, &shared, observer, Some(stop.as_ref()))?;
    if let Some(r) = recorder {
        let written = r.finish()?;
        tracing::info!(
            messages = written.messages,
            dropped = written.dropped,
            "recording closed"
        );
    }
    let seconds = shared.borrow().truth().t;
    let stats = lp.stats.clone();
    let recorder = lp
        .labeller_mut()
        .ok_or_else(|| anyhow::anyhow!("the collection's labeller is gone"))?;
    recorder.finish(link);
    Ok(CollectSummary::of_run(CollectRun {
        robot_id: &config.link.robot_id,
        seconds,
        stats: &stats,
        labeller: recorder,
        behaviour: &behaviour,
        maneuver_s,
    }))
}

/// The collection's recording (`--record`), when asked for.
fn open_recording(
    config: &ConfigSet,
    world: &WorldConfig,
    opts: &CollectOptions,
) -> anyhow::Result<Option<McapRecorder>> {
    let Some(path) = &opts.record else {
        return Ok(None);
    };
    let info = RunInfo {
        method: "collect".into(),
        goal: None,
        start: [world.start.x, world.start.y, world.start.theta_deg.to_radians()],
        robot_id: config.link.robot_id.clone(),
        cycle_records: true,
    };
    Ok(Some(McapRecorder::create(
        path,
        &info,
        1.0 / config.sensors.lidar.rate_hz,
        !opts.realtime,
    )?))
}
