//! Data collection on a robot on a live ROS 2 graph (`collect --source ros2 --area ...`): the
//! simulator's maneuvers, at the same spread of speeds, inside the polygon the operator gives in the
//! odometry frame, for `--minutes` on the robot's clock. Every camera frame is labelled and handed to
//! the link's spool, as in every other run; the command's end drains the spool to the trainer.
//!
//! The same loop as `run` keeps the watchdog (a stale sensor stops the robot within a cycle) and
//! the planner's obstacle check (the driver hands over to DWA near an obstacle); the area's keeper
//! cuts short a maneuver that would take the footprint over the edge ([`terrapn_robot::AreaKeeper`]).

use super::drive::{join, leave, Joining};
use super::outputs::{Commands, CommandsOut, CostImageObserver};
use crate::link::Link;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_robot::{
    Both, Boundary, Collect, CollectRun, CollectSummary, ControlLoop, CycleObserver, CycleOutput,
    GroundSource, LoopParts, ModelSource, RunIo, SurfaceTruth,
};

/// How often progress is logged (s of robot time).
const PROGRESS_EVERY_S: f64 = 10.0;

pub struct CollectOnGraph<'a> {
    pub ros2: &'a Ros2Config,
    pub session: zenoh::Config,
    /// The maneuvers inside the operator's area ([`terrapn_robot::area_collection_behaviour`]),
    /// built before anything is opened, so a bad area is refused first.
    pub behaviour: Collect,
    pub minutes: f64,
    /// Seconds per fast maneuver (slow ones twice that), for the summary.
    pub maneuver_s: f64,
    /// The operator's name for the surface the area covers: kept with each sample for reports,
    /// never a training input.
    pub label_surface: Option<String>,
    pub models: &'a dyn ModelSource,
    pub link: &'a Link,
    pub stop: &'a Arc<AtomicBool>,
}

/// What the collection did, and what the graph gave it.
#[derive(Debug, serde::Serialize)]
pub struct Ros2CollectOutcome {
    #[serde(flatten)]
    pub summary: CollectSummary,
    pub area: Vec<[f64; 2]>,
    pub label_surface: Option<String>,
    pub inputs: super::source::Ros2InputStats,
    pub outputs: super::outputs::Ros2OutputStats,
    pub zid: String,
    pub camera: super::camera_info::CameraSource,
}

/// The operator's surface name under every patch: the area is one surface.
struct OperatorLabel(String);

impl SurfaceTruth for OperatorLabel {
    fn surface_under(&self, _x: f64, _y: f64) -> Option<String> {
        Some(self.0.clone())
    }
}

/// Collect inside the area for `minutes`, or until stopped; an error when the robot stands
/// outside the area (nothing is driven then).
pub fn collect(config: &ConfigSet, opts: CollectOnGraph) -> anyhow::Result<Ros2CollectOutcome> {
    let CollectOnGraph {
        mut behaviour,
        minutes,
        ..
    } = opts;
    let graph = join(
        config,
        Joining {
            ros2: opts.ros2,
            session: opts.session,
            commands: Commands::Publish,
            camera_needed: true,
            stop: opts.stop,
        },
    )?;
    let label = opts.label_surface.clone().map(OperatorLabel);
    let parts = LoopParts {
        surface_truth: label.as_ref().map(|l| l as &dyn SurfaceTruth),
        ..LoopParts::new(opts.models, GroundSource::Blind).with_uplink(Some(opts.link))
    };
    let mut lp = ControlLoop::new(&graph.config, parts)?;
    let limit_s = minutes * 60.0;
    let mut source = graph.source.with_time_limit(limit_s);
    let mut progress = Progress::new(limit_s);
    terrapn_robot::run_loop(
        &mut lp,
        &mut behaviour,
        RunIo {
            source: &mut source,
            sink: &mut CommandsOut(&graph.outputs),
            observer: &mut Both(&mut CostImageObserver(&graph.outputs), &mut progress),
            stop: Some(opts.stop.as_ref()),
        },
    )?;
    if let Some(why) = &behaviour.refused {
        anyhow::bail!("not collecting: {why}");
    }
    let stats = lp.stats.clone();
    let recorder = lp
        .labeller_mut()
        .ok_or_else(|| anyhow::anyhow!("the collection's labeller is gone"))?;
    recorder.finish(opts.link);
    let summary = CollectSummary::of_run(CollectRun {
        robot_id: &graph.config.link.robot_id,
        seconds: progress.last_t,
        stats: &stats,
        labeller: recorder,
        behaviour: &behaviour,
        maneuver_s: opts.maneuver_s,
    });
    let area = match behaviour.driver.boundary() {
        Boundary::Area(keeper) => keeper.area().vertices().to_vec(),
        Boundary::World { .. } => Vec::new(),
    };
    let outcome = Ros2CollectOutcome {
        summary,
        area,
        label_surface: opts.label_surface,
        inputs: source.stats(),
        outputs: graph.outputs.counts.snapshot(),
        zid: graph.node.info().zid.clone(),
        camera: graph.camera,
    };
    leave(graph.outputs, graph.node);
    Ok(outcome)
}

/// Logs, every [`PROGRESS_EVERY_S`] of robot time, the samples labelled per speed bin and the time
/// left: what tells the operator whether the area still needs driving.
struct Progress {
    limit_s: f64,
    next_s: f64,
    last_t: f64,
}

impl Progress {
    fn new(limit_s: f64) -> Self {
        Self {
            limit_s,
            next_s: PROGRESS_EVERY_S,
            last_t: 0.0,
        }
    }
}

impl CycleObserver for Progress {
    fn after_cycle(&mut self, _cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        let t = output.command.t;
        self.last_t = t;
        if t < self.next_s {
            return;
        }
        self.next_s = t + PROGRESS_EVERY_S;
        let Some(labeller) = lp.labeller() else {
            return;
        };
        let coverage = &labeller.coverage;
        let mut per_bin = vec![0u64; coverage.bins];
        for row in coverage.counts.values() {
            for (total, c) in per_bin.iter_mut().zip(row) {
                *total += c;
            }
        }
        let bins = terrapn_core::speed_bins::SpeedBins::new(coverage.v_max, coverage.bins);
        let by_bin: Vec<String> = per_bin
            .iter()
            .enumerate()
            .map(|(b, c)| {
                let (lo, hi) = bins.edges(b);
                format!("{lo:.2}–{hi:.2} m/s: {c}")
            })
            .collect();
        tracing::info!(
            "collecting: {:.0} s of {:.0} s, {:.0} s left; {} samples labelled ({})",
            t,
            self.limit_s,
            (self.limit_s - t).max(0.0),
            per_bin.iter().sum::<u64>(),
            by_bin.join(", ")
        );
    }
}
