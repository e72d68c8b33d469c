//! `field`: learning in the field. A main job's trainer resumes (its store and checkpoint), the
//! robot starts on the job's weights, and drives one scenario K times with the link on: it streams
//! what it labels (a stuck robot too, `labels/stuck.rs`), the trainer keeps training, and the robot
//! takes each new version live, during a trial and between trials. Every trial starts at the
//! scenario's start (jittered, as `eval` does) with the newest weights the robot accepted.
//!
//! Its parts: [`seed`] (the job's files copied in, the link set up), [`surfaces`] (each scenario
//! surface's cost at a trial's start), [`pictures`] (trials by index, cost against version), [`kept`]
//! (the weights each trial started on, kept as files).
//! The figures are a benchmark, not a test: the trainer's speed decides how much it learns per trial.

mod kept;
mod pictures;
mod seed;
mod surfaces;

use super::demo::trainer;
use crate::cli::FieldArgs;
use anyhow::Context;
use serde::Serialize;
use std::path::Path;
use std::time::{Duration, Instant};
use surfaces::{ScenarioSurfaces, SurfaceAtStart};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_evaluation::metrics::{PathPoint, TrialMetrics};
use terrapn_evaluation::trial::{run_trial, EvalMethod, TrialOptions};
use terrapn_onboard::link::Link;
use terrapn_robot::AlignerStats;

/// One field trial, as the report lists it.
#[derive(Debug, Clone, Serialize)]
pub struct FieldTrial {
    pub index: usize,
    pub metrics: TrialMetrics,
    /// Weights version the trial started and ended on (0: none).
    pub version_at_start: u64,
    pub version_at_end: u64,
    /// Wall seconds from the first trial's start to this one's start.
    pub wall_start_s: f64,
    pub samples_written: u64,
    /// The labeller's counts over the trial (samples emitted, skipped and why, stuck episodes and
    /// the patches they labelled, skipped or dropped), so a stuck trial that taught nothing says why.
    pub labels: AlignerStats,
    /// Each scenario surface's cost and novelty at the trial's start.
    pub surfaces: Vec<SurfaceAtStart>,
    /// The weights file the trial started on, kept ([`kept`]); `None` beyond the bound.
    pub kept_weights: Option<std::path::PathBuf>,
}

#[derive(Debug, Serialize)]
struct FieldReport<'a> {
    scenario: &'a str,
    from: String,
    trials: &'a [FieldTrial],
    /// Success over trials 6–K (the "after learning"), and over all.
    late_success_rate: Option<f64>,
    success_rate: f64,
    /// The wall time from the first trial's start to the start of the first trial that reached
    /// the goal, and that trial's weights version.
    time_to_first_success_s: Option<f64>,
    first_success_version: Option<u64>,
    wall_s: f64,
}

pub fn run(config_dir: &Path, args: FieldArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let config = ConfigSet::load(config_dir)?;
    let world = WorldConfig::load(&args.scenario, &config.surfaces)?;
    if args.trials == 0 {
        anyhow::bail!("--trials must be at least 1");
    }
    let out = args.out.clone();
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let setup = seed::from_job(config_dir, &args.from, args.weights.as_deref(), &out)?;
    let mut trainer = trainer::start(
        &setup.trainer_dir,
        setup.signing_key.as_deref(),
        &out,
        &setup.listen,
        Some(args.seed),
    )?;
    let (_robot, link) = setup.start_robot_link(&out, &setup.connect)?;
    // The trials run on the config folder given (its labels, planner, world); the fleet's copy
    // only identifies the robot on the link.
    let scenario_surfaces = ScenarioSurfaces::render(&config, &world, args.views)?;
    let driven = FieldRun {
        config: &config,
        world: &world,
        link: &link,
        scenario_surfaces: &scenario_surfaces,
        args: &args,
        out: &out,
    }
    .drive_trials(&mut trainer);
    link.drain(Duration::from_secs(30));
    link.shutdown();
    drop(trainer); // SIGTERM: the trainer checkpoints and exits.
    let (trials, paths) = driven?;
    write_outputs(
        &config,
        &world,
        &args,
        &trials,
        &paths,
        started.elapsed().as_secs_f64(),
    )
}

/// What every field trial shares: the configuration, the world, the robot's link, the surfaces
/// scored at each trial's start and the command's arguments.
struct FieldRun<'a> {
    config: &'a ConfigSet,
    world: &'a WorldConfig,
    link: &'a Link,
    scenario_surfaces: &'a ScenarioSurfaces,
    args: &'a FieldArgs,
    out: &'a Path,
}

impl FieldRun<'_> {
    /// The K trials, one after another, on the link's newest weights; progress on stderr. A
    /// trainer that died between trials stops the run with its log (no trial learns silently
    /// from nobody).
    fn drive_trials(
        &self,
        trainer: &mut trainer::TrainerProcess,
    ) -> anyhow::Result<(Vec<FieldTrial>, Vec<Vec<PathPoint>>)> {
        let Self {
            config,
            world,
            link,
            scenario_surfaces,
            args,
            out,
        } = *self;
        let first = Instant::now();
        let (mut trials, mut paths) = (Vec::new(), Vec::new());
        // One robot's clock runs on from trial to trial, as a real robot's does when it is driven
        // back to its start ([`terrapn_sim::Simulator::with_clock_at`]).
        let mut clock = 0.0;
        for index in 1..=args.trials {
            trainer.ensure_running(&out.join("trainer.log"))?;
            let wall_start_s = first.elapsed().as_secs_f64();
            let at_start = link.weights.current();
            let kept_weights = kept::keep(&out.join(seed::ROBOT_WEIGHTS), out, index);
            let surfaces = at_start
                .as_ref()
                .map(|w| scenario_surfaces.score(&w.model))
                .unwrap_or_default();
            let opts = TrialOptions {
                method: EvalMethod::Terrapn,
                seed: args.seed + index as u64,
                jitter: true,
                time_limit_s: args.time_limit,
                realtime: false,
                frame_every: 0,
                keep_frames: 0,
                record: None,
                clock_start_s: clock,
            };
            let trial = run_trial(config, world, link.weights.as_ref(), Some(link), &opts)
                .with_context(|| format!("field trial {index}"))?;
            let record = FieldTrial {
                index,
                version_at_start: at_start.map_or(0, |w| w.body.version),
                version_at_end: link.weights.version(),
                wall_start_s,
                samples_written: trial.samples_written,
                labels: trial.label_stats.unwrap_or_default(),
                metrics: trial.metrics,
                surfaces,
                kept_weights,
            };
            eprintln!("[field] {}", progress_line(&record));
            clock = trial.path.last().map_or(clock + args.time_limit, |p| p.t);
            paths.push(trial.path);
            trials.push(record);
        }
        Ok((trials, paths))
    }
}

fn progress_line(t: &FieldTrial) -> String {
    let costs: Vec<String> = t
        .surfaces
        .iter()
        .map(|s| {
            format!(
                "{} {:.2}{}",
                s.surface,
                s.median_cost,
                if s.familiar_share < 0.5 { "*" } else { "" }
            )
        })
        .collect();
    format!(
        "trial {}: {} in {:.1} s, vibration {:.3}, weights v{} → v{}, {} samples ({} stuck and {} lead-in in {} episodes); costs at start: {} (* unfamiliar)",
        t.index,
        if t.metrics.success { "goal" } else if t.metrics.stuck { "stuck" } else { "failed" },
        t.metrics.time_s,
        t.metrics.vibration_cost,
        t.version_at_start,
        t.version_at_end,
        t.samples_written,
        t.labels.stuck_labelled,
        t.labels.stuck_relabelled,
        t.labels.stuck_episodes,
        costs.join(", ")
    )
}

/// The share of successes among `trials` (None for none).
fn success_rate(trials: &[FieldTrial]) -> Option<f64> {
    (!trials.is_empty())
        .then(|| trials.iter().filter(|t| t.metrics.success).count() as f64 / trials.len() as f64)
}

/// field.json (or stdout with --json), trajectories-by-trial.png, cost-by-version.png.
fn write_outputs(
    config: &ConfigSet,
    world: &WorldConfig,
    args: &FieldArgs,
    trials: &[FieldTrial],
    paths: &[Vec<PathPoint>],
    wall_s: f64,
) -> anyhow::Result<()> {
    let first_success = trials.iter().find(|t| t.metrics.success);
    let report = FieldReport {
        scenario: &world.name,
        from: args.from.display().to_string(),
        trials,
        late_success_rate: success_rate(trials.get(5..).unwrap_or_default()),
        success_rate: success_rate(trials).unwrap_or(0.0),
        time_to_first_success_s: first_success.map(|t| t.wall_start_s),
        first_success_version: first_success.map(|t| t.version_at_start),
        wall_s,
    };
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(args.out.join("field.json"), &json).context("field.json")?;
    pictures::trials_by_index(config, world, paths)?
        .save(args.out.join("trajectories-by-trial.png"))
        .context("trajectories-by-trial.png")?;
    pictures::cost_by_version(trials, config.navigation.rolling_map.unknown_cost)
        .save(args.out.join("cost-by-version.png"))
        .context("cost-by-version.png")?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    eprintln!(
        "[field] {}: success {:.0} %{}, first success {}; {}/field.json",
        world.name,
        report.success_rate * 100.0,
        report.late_success_rate.map_or(String::new(), |r| format!(
            " (trials 6–{}: {:.0} %)",
            trials.len(),
            r * 100.0
        )),
        report
            .time_to_first_success_s
            .map_or("never".to_string(), |s| format!(
                "{s:.0} s after the first trial started (v{})",
                report.first_success_version.unwrap_or(0)
            )),
        args.out.display()
    );
    Ok(())
}
