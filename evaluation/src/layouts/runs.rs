//! Every method once on every layout, over a pool of threads: the figures `terrapn-eval layouts`
//! reports and its test checks.

use crate::metrics::{PathPoint, TrialMetrics};
use crate::trial::{run_trial, EvalMethod, FixedModel, ModelSource, TrialOptions};
use serde::Serialize;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;

/// How the layouts are driven.
pub struct RunPlan<'a> {
    pub methods: &'a [EvalMethod],
    /// TerraPN's weights (without them it sees every patch at the unknown-ground cost).
    pub model: Option<Arc<CostModel>>,
    pub threads: usize,
    /// A fixed time limit (s); `None`: [`time_limit`] of each layout's straight-line distance.
    pub time_limit_s: Option<f64>,
    pub seed: u64,
}

/// One method's drive of one layout.
#[derive(Debug, Clone, Serialize)]
pub struct LayoutRun {
    pub layout: usize,
    pub method: EvalMethod,
    pub success: bool,
    pub collisions: u32,
    pub stuck: bool,
    pub time_s: f64,
    pub closest_to_goal_m: f64,
    pub time_limit_s: f64,
    #[serde(skip)]
    pub path: Vec<PathPoint>,
}

/// 30 s plus 4 s per metre of straight line: at a quarter of a 0.6 m/s top speed the robot still
/// arrives, so only a robot that stalls or wanders runs out of time.
pub fn time_limit(straight_m: f64) -> f64 {
    30.0 + 4.0 * straight_m
}

fn straight_line(world: &WorldConfig) -> f64 {
    world
        .goal
        .map_or(0.0, |g| (g.x - world.start.x).hypot(g.y - world.start.y))
}

/// Drive each layout with each method once (trial seed `plan.seed`), `progress` told of each run as
/// it ends; results ordered by layout, then method.
pub fn run_layouts(
    config: &ConfigSet,
    layouts: &[WorldConfig],
    plan: &RunPlan,
    progress: &(dyn Fn(&LayoutRun) + Sync),
) -> anyhow::Result<Vec<LayoutRun>> {
    let jobs: Vec<(usize, EvalMethod)> = (0..layouts.len())
        .flat_map(|l| plan.methods.iter().map(move |&m| (l, m)))
        .collect();
    crate::pool::run_indexed(
        jobs.len(),
        plan.threads,
        || FixedModel(plan.model.clone()),
        |source, k| {
            let (layout, method) = jobs[k];
            let run = drive(config, &layouts[layout], layout, method, &*source, plan)?;
            progress(&run);
            Ok(run)
        },
    )
}

fn drive(
    config: &ConfigSet,
    world: &WorldConfig,
    layout: usize,
    method: EvalMethod,
    source: &dyn ModelSource,
    plan: &RunPlan,
) -> anyhow::Result<LayoutRun> {
    let limit = plan
        .time_limit_s
        .unwrap_or_else(|| time_limit(straight_line(world)));
    let opts = TrialOptions {
        method,
        seed: plan.seed,
        jitter: false,
        time_limit_s: limit,
        realtime: false,
        frame_every: 0,
        keep_frames: 0,
        record: None,
    };
    let trial = run_trial(config, world, source, None, &opts)
        .map_err(|e| anyhow::anyhow!("{} with {}: {e:#}", world.name, method.name()))?;
    let m: &TrialMetrics = &trial.metrics;
    Ok(LayoutRun {
        layout,
        method,
        success: m.success,
        collisions: m.collisions,
        stuck: m.stuck,
        time_s: m.time_s,
        closest_to_goal_m: m.closest_to_goal_m,
        time_limit_s: limit,
        path: trial.path,
    })
}

/// One method's figures over all layouts.
#[derive(Debug, Clone, Serialize)]
pub struct MethodSummary {
    pub method: EvalMethod,
    pub layouts: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Runs with at least one collision, and collisions in all.
    pub runs_with_collisions: usize,
    pub collisions: u32,
    pub stuck: usize,
    /// Median time of the successful runs (s).
    pub median_time_to_goal_s: Option<f64>,
}

pub fn summarise(method: EvalMethod, runs: &[LayoutRun]) -> MethodSummary {
    let mine: Vec<&LayoutRun> = runs.iter().filter(|r| r.method == method).collect();
    let successes = mine.iter().filter(|r| r.success).count();
    let mut times: Vec<f64> = mine.iter().filter(|r| r.success).map(|r| r.time_s).collect();
    MethodSummary {
        method,
        layouts: mine.len(),
        successes,
        success_rate: successes as f64 / mine.len().max(1) as f64,
        runs_with_collisions: mine.iter().filter(|r| r.collisions > 0).count(),
        collisions: mine.iter().map(|r| r.collisions).sum(),
        stuck: mine.iter().filter(|r| r.stuck).count(),
        median_time_to_goal_s: (!times.is_empty()).then(|| terrapn_core::stats::median(&mut times)),
    }
}
