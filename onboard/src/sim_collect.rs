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
use terrapn_robot::{collection_behaviour, CollectOptions, CollectSummary};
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
    let stats = lp.stats.clone();
    let recorder = lp
        .labeller_mut()
        .ok_or_else(|| anyhow::anyhow!("the collection's labeller is gone"))?;
    recorder.finish(link);
    let seconds = shared.borrow().truth().t;
    Ok(CollectSummary {
        robot_id: config.link.robot_id.clone(),
        seconds,
        samples_written: recorder.written,
        cycles: stats.cycles,
        late_cycles: stats.late_cycles,
        max_cycle_ms: stats.max_cycle_ms,
        samples_lost_busy_spool: recorder.lost_busy_spool,
        model_versions_seen: stats.model_versions,
        avoiding_cycles: behaviour.avoiding_cycles,
        maneuvers_cut_short: 0,
        transits_abandoned: behaviour.driver.transits_abandoned,
        maneuver_s,
        coverage_fraction: behaviour.coverage.fraction_covered(5),
        coverage: Some(behaviour.coverage),
        labels: recorder.stats(),
        label_coverage: Some(recorder.coverage.clone()),
    })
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
