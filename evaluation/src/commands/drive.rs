//! `run` (one drive to a scenario's goal) and `eval` (K trials of one method, the paper's metrics).

use crate::cli::{EvalArgs, RunArgs};
use anyhow::Context;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;
use terrapn_evaluation::metrics::{summarise, PathPoint, Summary, TrialMetrics};
use terrapn_evaluation::trial::{run_trial, EvalMethod, FixedModel, ModelSource, Trial, TrialOptions};
use terrapn_onboard::link::{RunModel, TrainerLink};

/// Optional weights (`--weights`): see [`terrapn_robot::load_verified`].
pub fn load_model(config: &ConfigSet, path: Option<&Path>) -> anyhow::Result<Option<Arc<CostModel>>> {
    path.map(|p| terrapn_robot::load_verified(config, p)).transpose()
}

fn parse_method(s: &str) -> anyhow::Result<EvalMethod> {
    s.parse::<EvalMethod>()
        .map_err(|e| anyhow::anyhow!("--method: {e}"))
}

pub fn run(config_dir: &Path, args: RunArgs) -> anyhow::Result<()> {
    let mut config = ConfigSet::load(config_dir)?;
    if let Some(id) = &args.robot_id {
        config.link.robot_id = id.clone();
    }
    let world = WorldConfig::load(&args.scenario, &config.surfaces)?;
    let method = parse_method(&args.method)?;
    let fixed = load_model(&config, args.weights.as_deref())?;
    let opts = TrialOptions {
        method,
        seed: args.seed,
        jitter: args.jitter,
        time_limit_s: args.time_limit,
        realtime: args.realtime,
        frame_every: 0,
        keep_frames: 0,
        record: args.record.clone(),
        clock_start_s: 0.0,
    };
    let trial = match &args.connect {
        Some(connect) => {
            let link = TrainerLink {
                connect,
                spool: args.spool.clone(),
                spool_suffix: "",
                zenoh_config: args.zenoh_config.clone(),
                allow_dev_key: args.allow_dev_key,
            }
            .start(&config, config_dir)?;
            // Fixed weights win; otherwise whatever the trainer pushes (applied between frames).
            let fixed = fixed.zip(args.weights.as_deref());
            let model = RunModel::choose(fixed, Some(&link))?;
            let trial = run_trial(&config, &world, model.source(Some(&link)), Some(&link), &opts)?;
            link.drain(Duration::from_secs(10));
            link.shutdown();
            trial
        }
        None => run_trial(&config, &world, &FixedModel(fixed), None, &opts)?,
    };
    if let Some(path) = &args.picture {
        let pic = terrapn_evaluation::pictures::trajectories(
            &config,
            &world,
            &[(method.name().to_string(), trial.path.clone())],
        )?;
        pic.save(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    report_run(&trial, args.json)
}

fn report_run(trial: &Trial, json: bool) -> anyhow::Result<()> {
    let mut perception = trial.perception_ms.clone();
    let mut planning = trial.planning_ms.clone();
    let out = serde_json::json!({
        "metrics": trial.metrics,
        "cycles": trial.cycles,
        "late_cycles": trial.late_cycles,
        "perception_ms_median": super::median(&mut perception),
        "planning_ms_median": super::median(&mut planning),
        "watchdog_stops": trial.watchdog_stops.iter().map(|(s, n)| (s.to_string(), *n)).collect::<std::collections::BTreeMap<_, _>>(),
        "model_versions": trial.model_versions,
        "samples_written": trial.samples_written,
        "recorded": trial.recorded,
    });
    if json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// What [`trials`] runs: `count` trials with seeds seed + i and jittered starts.
pub struct TrialPlan {
    pub method: EvalMethod,
    pub model: Option<Arc<CostModel>>,
    pub count: usize,
    pub seed: u64,
    pub time_limit_s: f64,
    pub threads: usize,
    /// Record each trial to `<dir>/<world>-<method>-<i>.mcap`.
    pub record_dir: Option<std::path::PathBuf>,
}

/// Run a plan's trials over its threads; results in trial order.
pub fn trials(
    config: &ConfigSet,
    world: &WorldConfig,
    plan: &TrialPlan,
    progress: &(dyn Fn(usize, &TrialMetrics) + Sync),
) -> anyhow::Result<Vec<TrialMetrics>> {
    Ok(trials_with_paths(config, world, plan, progress)?
        .into_iter()
        .map(|(m, _)| m)
        .collect())
}

/// [`trials`], keeping each trial's true path (for pictures).
pub fn trials_with_paths(
    config: &ConfigSet,
    world: &WorldConfig,
    plan: &TrialPlan,
    progress: &(dyn Fn(usize, &TrialMetrics) + Sync),
) -> anyhow::Result<Vec<(TrialMetrics, Vec<PathPoint>)>> {
    let TrialPlan {
        method,
        ref model,
        count,
        seed,
        time_limit_s,
        threads,
        ref record_dir,
    } = *plan;
    terrapn_evaluation::pool::run_indexed(
        count,
        threads,
        || FixedModel(model.clone()),
        |source, i| {
            let opts = TrialOptions {
                method,
                seed: seed + i as u64,
                jitter: true,
                time_limit_s,
                realtime: false,
                frame_every: 0,
                keep_frames: 0,
                record: record_dir
                    .as_ref()
                    .map(|d| d.join(format!("{}-{}-{}.mcap", world.name, method.name(), i + 1))),
                clock_start_s: 0.0,
            };
            let r = run_trial(config, world, &*source as &dyn ModelSource, None, &opts)
                .map(|t| (t.metrics, t.path));
            if let Ok((m, _)) = &r {
                progress(i, m);
            }
            r
        },
    )
}

pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get())
}

pub fn eval(config_dir: &Path, args: EvalArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let world = WorldConfig::load(&args.scenario, &config.surfaces)?;
    let method = parse_method(&args.method)?;
    if args.trials == 0 {
        anyhow::bail!("--trials must be at least 1");
    }
    let model = load_model(&config, args.weights.as_deref())?;
    if method == EvalMethod::Terrapn && model.is_none() {
        tracing::warn!("terrapn without --weights: no model, so all ground costs the unknown cost (rolling_map.unknown_cost)");
    }
    let name = world.name.clone();
    let plan = TrialPlan {
        method,
        model,
        count: args.trials,
        seed: args.seed,
        time_limit_s: args.time_limit,
        threads: args.threads.unwrap_or_else(default_threads),
        record_dir: args.record.clone(),
    };
    if let Some(dir) = &plan.record_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let results = trials(&config, &world, &plan, &|i, m| {
        eprintln!(
            "{name} {} trial {}: {} in {:.1} s, {:.1} m, vibration {:.3}",
            method.name(),
            i + 1,
            if m.success { "reached the goal" } else { "failed" },
            m.time_s,
            m.traj_length_m,
            m.vibration_cost
        )
    })
    .context("evaluation")?;
    let summary: Summary = summarise(&results);
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
