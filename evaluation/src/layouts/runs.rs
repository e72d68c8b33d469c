//! Every method once on every layout, over a pool of threads: the figures `terrapn-eval layouts`
//! reports and its test checks.

use crate::metrics::{PathPoint, TrialMetrics};
use crate::trial::{run_trial, EvalMethod, FixedModel, ModelSource, TrialOptions};
use serde::{Deserialize, Serialize};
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
#[derive(Debug, Clone, Serialize, Deserialize)]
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

impl LayoutRun {
    /// Whether this run is one of a benchmark of `layouts` layouts and these methods: a journal may
    /// hold runs of a longer `--count` or of other methods.
    pub fn belongs_to(&self, layouts: usize, methods: &[EvalMethod]) -> bool {
        self.layout < layouts && methods.contains(&self.method)
    }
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
    run_layouts_resuming(config, layouts, plan, Vec::new(), progress)
}

/// [`run_layouts`], driving only the (layout, method) pairs `done` lacks: the runs of a journal a
/// killed benchmark left ([`super::journal`]). Runs in `done` of other layouts or methods are left
/// out; the result is ordered as [`run_layouts`]'s.
pub fn run_layouts_resuming(
    config: &ConfigSet,
    layouts: &[WorldConfig],
    plan: &RunPlan,
    done: Vec<LayoutRun>,
    progress: &(dyn Fn(&LayoutRun) + Sync),
) -> anyhow::Result<Vec<LayoutRun>> {
    let mut kept: Vec<LayoutRun> = done
        .into_iter()
        .filter(|r| r.belongs_to(layouts.len(), plan.methods))
        .collect();
    let driven: std::collections::HashSet<(usize, EvalMethod)> =
        kept.iter().map(|r| (r.layout, r.method)).collect();
    let jobs: Vec<(usize, EvalMethod)> = (0..layouts.len())
        .flat_map(|l| plan.methods.iter().map(move |&m| (l, m)))
        .filter(|job| !driven.contains(job))
        .collect();
    let new = crate::pool::run_indexed(
        jobs.len(),
        plan.threads,
        || FixedModel(plan.model.clone()),
        |source, k| {
            let (layout, method) = jobs[k];
            let run = drive(config, &layouts[layout], layout, method, &*source, plan)?;
            progress(&run);
            Ok(run)
        },
    )?;
    kept.extend(new);
    let order = |m: EvalMethod| plan.methods.iter().position(|&x| x == m).unwrap_or(usize::MAX);
    kept.sort_by_key(|r| (r.layout, order(r.method)));
    Ok(kept)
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
        clock_start_s: 0.0,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layouts::{generate, GeneratorSettings};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A benchmark killed with only its second layout driven, resumed, drives only the first, and
    /// ends with the runs an uninterrupted benchmark gives (every run is deterministic), in order;
    /// journaled runs of another method or of a layout beyond `--count` are left out.
    #[test]
    fn a_resumed_benchmark_drives_only_what_it_lacks_and_ends_as_an_uninterrupted_one() {
        let config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("config");
        let settings = GeneratorSettings::for_robot(&config);
        let layouts: Vec<WorldConfig> = (1..=2)
            .map(|i| generate(1, i, &settings).expect("layout").world)
            .collect();
        let methods = [EvalMethod::Oracle];
        let plan = RunPlan {
            methods: &methods,
            model: None,
            threads: 1,
            // Short trials: the test is of what is driven and kept, not of arriving.
            time_limit_s: Some(15.0),
            seed: 1,
        };
        let whole = run_layouts(&config, &layouts, &plan, &|_| {}).expect("uninterrupted");
        assert_eq!(whole.iter().map(|r| r.layout).collect::<Vec<_>>(), vec![0, 1]);
        let driven = AtomicUsize::new(0);
        let counted = |r: &LayoutRun| {
            assert_eq!(r.layout, 0, "layout {} was driven again", r.layout);
            driven.fetch_add(1, Ordering::Relaxed);
        };
        let other_method = LayoutRun {
            method: EvalMethod::Dwa,
            ..whole[1].clone()
        };
        let beyond_count = LayoutRun {
            layout: 5,
            ..whole[1].clone()
        };
        let journaled = vec![whole[1].clone(), other_method, beyond_count];
        let resumed = run_layouts_resuming(&config, &layouts, &plan, journaled, &counted).expect("resumed");
        assert_eq!(driven.load(Ordering::Relaxed), 1);
        let figures = |runs: &[LayoutRun]| -> Vec<(usize, EvalMethod, bool, u32, f64, f64)> {
            runs.iter()
                .map(|r| {
                    (
                        r.layout,
                        r.method,
                        r.success,
                        r.collisions,
                        r.time_s,
                        r.closest_to_goal_m,
                    )
                })
                .collect()
        };
        assert_eq!(figures(&resumed), figures(&whole));
    }
}
