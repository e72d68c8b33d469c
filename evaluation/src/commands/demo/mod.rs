//! `demo`: the main job. The trainer and the simulated robot run as two processes over Zenoh on
//! localhost; the robot collects data in the training world while the trainer trains online and
//! pushes weights back; then the robot drives scenarios 1–5 with TerraPN, plain DWA and the oracle,
//! and a report folder gets the Table-I-style results, the pictures, the weights and the store.
//!
//! Its steps, one file each: [`fleet`] (fresh credentials for the link), [`trainer`] (the trainer process), [`watch`] (weights as they arrive),
//! [`scenarios`] (the trials), [`report`] (the report folder).

mod best;
pub(crate) mod fleet;
mod report;
mod scenarios;
pub(crate) mod trainer;
mod unseen;
mod watch;

use crate::cli::DemoArgs;
use anyhow::Context;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_onboard::link::weights::ActiveWeights;
use terrapn_onboard::link::Link;
use terrapn_onboard::sim_collect;
use terrapn_robot::CostMapper;
use terrapn_robot::{CollectOptions, CollectSummary};
pub use watch::reference_frame;
use watch::{VersionRecorder, VersionWatch, WatchOutputs};

/// The main job's size, from the command line (`--quick` halves it).
struct DemoPlan {
    trials: usize,
    minutes: f64,
    train_after_s: f64,
    scenarios: Vec<u32>,
    /// Record the collection and every trial into this folder (MCAP).
    record: Option<std::path::PathBuf>,
    /// The collection drive's seed ([`COLLECTION_SEED`] unless `--seed`).
    seed: u64,
}

impl DemoPlan {
    fn from_args(args: &DemoArgs) -> anyhow::Result<Self> {
        let quick = args.quick;
        let scenarios = match &args.scenarios {
            Some(list) => list
                .split(',')
                .map(|s| {
                    s.trim()
                        .parse::<u32>()
                        .map_err(|e| anyhow::anyhow!("--scenarios `{s}`: {e}"))
                })
                .collect::<anyhow::Result<_>>()?,
            None => (1..=5).collect(),
        };
        Ok(Self {
            trials: args.trials.unwrap_or(if quick { 2 } else { 5 }),
            minutes: args.collect_minutes.unwrap_or(if quick { 4.0 } else { 6.0 }),
            train_after_s: args.train_after_s.unwrap_or(if quick { 45.0 } else { 150.0 }),
            scenarios,
            record: args.record.clone(),
            seed: args.seed.unwrap_or(COLLECTION_SEED),
        })
    }
}

pub fn run(config_dir: &Path, args: DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let config = ConfigSet::load(config_dir)?;
    let out = args.out.clone();
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    remove_stale_outputs(&out);
    let plan = DemoPlan::from_args(&args)?;
    if let Some(dir) = &plan.record {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let job = Job {
        config: &config,
        config_dir,
        out: &out,
        plan: &plan,
    };
    // 1–2. The trainer, the robot's link, the collection while it trains, the weights shipped.
    let learnt = learn(&job, &args)?;
    // 3. The scenarios.
    let (results, paths_by_scenario) = scenarios::drive(&scenarios::ScenarioRuns {
        config: &config,
        config_dir,
        scenarios: &plan.scenarios,
        model: learnt.shipped.model.clone(),
        trials: plan.trials,
        time_limit_s: args.time_limit,
        out: &out,
        record_dir: plan.record.as_deref(),
    })?;
    // 4. The trainer's own figures for the final weights, and a drive they never trained on.
    let (learned, unseen) = held_out_figures(&job, &learnt);
    // 5. The report.
    report::write(&report::ReportInputs {
        learned: &learned,
        unseen: &unseen,
        config: &config,
        config_dir,
        robot_dir: &learnt.setup.robot_dir,
        secure_link: learnt.setup.secure,
        out: &out,
        trials: plan.trials,
        minutes: plan.minutes,
        seed: plan.seed,
        collected: &learnt.learning.collected,
        unacked: learnt.learning.unacked,
        arrivals: &learnt.learning.versions.arrivals,
        final_version: learnt.shipped.version,
        last_version: learnt.last_version,
        version_scores: &learnt.shipped.scores,
        results: &results,
        paths_by_scenario: &paths_by_scenario,
        seconds: started.elapsed().as_secs_f64(),
    })?;
    eprintln!(
        "[demo] done in {:.0} s: {}/report.md",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// What every stage of the job reads.
struct Job<'a> {
    config: &'a ConfigSet,
    config_dir: &'a Path,
    out: &'a Path,
    plan: &'a DemoPlan,
}

/// What the learning stage leaves for the rest of the job.
struct Learnt {
    setup: fleet::LinkSetup,
    robot_config: ConfigSet,
    learning: Learning,
    shipped: Shipped,
    /// The version the robot ran when its link shut.
    last_version: Option<u64>,
}

/// The trainer as its own process, the robot's link (a fresh fleet unless `--plain-link`), the
/// collection while the trainer learns online, then the best version shipped as `weights.tpn`.
fn learn(job: &Job, args: &DemoArgs) -> anyhow::Result<Learnt> {
    let (config, out) = (job.config, job.out);
    let port = match args.trainer_port {
        Some(p) => p,
        None => trainer::free_port()?,
    };
    let setup = if args.plain_link {
        fleet::LinkSetup::plain(job.config_dir, port)?
    } else {
        fleet::LinkSetup::provision(job.config_dir, out, &config.link.robot_id, port)?
    };
    let mut trainer = trainer::start(
        &setup.trainer_dir,
        setup.signing_key.as_deref(),
        out,
        &setup.listen,
        args.seed,
    )?;
    let connect = args.connect.clone().unwrap_or_else(|| setup.connect.clone());
    let (robot_config, link) = setup.start_robot_link(out, &connect)?;
    let costmaps = out.join("costmaps");
    std::fs::create_dir_all(&costmaps)?;
    let recorder = VersionRecorder {
        reference: watch::reference_frame(config)?,
        mapper: CostMapper::from_config(&config.perception),
        out: WatchOutputs {
            costmaps: &costmaps,
            robot_weights: &out.join(fleet::ROBOT_WEIGHTS),
            first_weights: &out.join("weights-first.tpn"),
            report: out,
        },
    };
    let mut learning = collect_while_training(
        config,
        job.config_dir,
        out,
        job.plan,
        &link,
        &mut trainer,
        &recorder,
    )?;
    // Shut the link first, then read the model it runs: no version can arrive after the one the
    // report names as final, and the last arrival is recorded even if the watcher missed it.
    let weights = link.weights.clone();
    link.shutdown();
    let active = weights.current();
    if let Some(w) = &active {
        recorder.note(w, &mut learning.versions);
    }
    drop(trainer); // SIGTERM: the trainer checkpoints its state (the training curve) and exits.
    let shipped = ship_best_weights(
        &setup.robot_dir,
        out,
        active.as_deref(),
        learning.versions.arrivals.len(),
    )?;
    Ok(Learnt {
        last_version: active.as_ref().map(|w| w.body.version),
        setup,
        robot_config,
        learning,
        shipped,
    })
}

/// The trainer's figures for the final weights on the held-out samples, and on a drive they never
/// trained on; either may fail without failing the job (the report says why).
fn held_out_figures(
    job: &Job,
    learnt: &Learnt,
) -> (
    Result<serde_json::Value, String>,
    Result<serde_json::Value, String>,
) {
    let learned = trainer::eval_figures(
        &learnt.setup.robot_dir,
        &job.out.join("store.sqlite"),
        &job.out.join("weights.tpn"),
        false,
    )
    .map_err(|e| format!("{e:#}"));
    if let Err(e) = &learned {
        eprintln!("[demo] no learned-cost figures for the report: {e}");
    }
    let unseen = unseen::figures(&unseen::UnseenDrive {
        config: job.config,
        config_dir: job.config_dir,
        robot_dir: &learnt.setup.robot_dir,
        robot_config: &learnt.robot_config,
        allow_dev_key: !learnt.setup.secure,
        out: job.out,
        minutes: job.plan.minutes,
        seed: unseen::unseen_seed(job.plan.seed),
    })
    .map_err(|e| format!("{e:#}"));
    if let Err(e) = &unseen {
        eprintln!("[demo] no unseen-drive figures for the report: {e}");
    }
    (learned, unseen)
}

/// A previous run's files must not leak in: the robot would load its persisted weights and then
/// refuse the new trainer's lower versions as not newer.
fn remove_stale_outputs(out: &Path) {
    for stale in [
        "store.sqlite",
        "store.sqlite-wal",
        "store.sqlite-shm",
        fleet::ROBOT_WEIGHTS,
        "weights-first.tpn",
        "weights.tpn",
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    for stale in [
        "checkpoint",
        "spool",
        "costmaps",
        "fleet",
        unseen::UNSEEN_DIR,
        best::VERSIONS_DIR,
    ] {
        let _ = std::fs::remove_dir_all(out.join(stale));
    }
}

/// What the collection and the online training left.
struct Learning {
    collected: CollectSummary,
    unacked: u64,
    /// Each weights version as it reached the robot.
    versions: VersionWatch,
}

/// The collection drive's seed without `--seed`.
pub const COLLECTION_SEED: u64 = 1;

/// The main job's collection drive: `minutes` at `seed`, with the maneuvers `collect` ships. The
/// unseen drive (`unseen.rs`) is the same drive at another seed, so the two differ only in where
/// and by which draws the robot drove.
fn collection_drive(minutes: f64, seed: u64) -> CollectOptions {
    CollectOptions {
        minutes,
        samples_file: None,
        maneuver_s: 30.0,
        realtime: false,
        seed,
        record: None,
        transit_speeds: Vec::new(),
    }
}

/// Step 2: collect in the training world while the trainer trains online, wait for the acks, train
/// on for `train_after_s`, and (on a slow machine) until the first weights have reached the robot.
fn collect_while_training(
    config: &ConfigSet,
    config_dir: &Path,
    out: &Path,
    plan: &DemoPlan,
    link: &Link,
    trainer: &mut trainer::TrainerProcess,
    recorder: &VersionRecorder,
) -> anyhow::Result<Learning> {
    let versions = Mutex::new(VersionWatch { arrivals: Vec::new() });
    let log = out.join("trainer.log");
    let stop_watch = AtomicBool::new(false);
    let world = WorldConfig::load(&ConfigSet::training_world(config_dir), &config.surfaces)?;
    let stop = Arc::new(AtomicBool::new(false));
    let (collected, unacked) = std::thread::scope(|s| -> anyhow::Result<_> {
        s.spawn(|| watch::watch_versions(link, recorder, &versions, &stop_watch));
        eprintln!(
            "[demo] collecting {} simulated minutes in the training world (trainer trains online) ...",
            plan.minutes
        );
        let collect_opts = CollectOptions {
            record: plan.record.as_ref().map(|d| d.join("collect.mcap")),
            ..collection_drive(plan.minutes, plan.seed)
        };
        let summary = sim_collect::run(config, &world, link, &collect_opts, &stop);
        // The watcher must stop on every path out of the scope, or the scope never ends.
        let finished = summary.and_then(|summary| {
            eprintln!(
                "[demo] collection done: {} samples labelled; waiting for the trainer to ack them ...",
                summary.samples_written
            );
            trainer.ensure_running(&log)?;
            let unacked = link.drain(Duration::from_secs(60));
            eprintln!(
                "[demo] {unacked} unacked; training on for {:.0} s more ...",
                plan.train_after_s
            );
            std::thread::sleep(Duration::from_secs_f64(plan.train_after_s));
            watch::wait_for_first_weights(link, watch::FIRST_WEIGHTS_GRACE);
            Ok((summary, unacked))
        });
        stop_watch.store(true, Ordering::Relaxed);
        finished
    })?;
    let versions = versions
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    Ok(Learning {
        collected,
        unacked,
        versions,
    })
}

/// The weights the job ships and evaluates, and how every kept version scored.
struct Shipped {
    model: Option<Arc<terrapn_costnet::CostModel>>,
    version: Option<u64>,
    scores: Vec<best::VersionScore>,
}

/// Ship the kept version of lowest held-out loss as `weights.tpn` ([`best`]); the robot's last
/// version when none could be scored.
fn ship_best_weights(
    robot_dir: &Path,
    out: &Path,
    active: Option<&ActiveWeights>,
    versions: usize,
) -> anyhow::Result<Shipped> {
    let Some(last) = active else {
        eprintln!("[demo] no weights reached the robot: TerraPN runs with a blank cost map");
        return Ok(Shipped {
            model: None,
            version: None,
            scores: Vec::new(),
        });
    };
    let scores = best::score_versions(robot_dir, &out.join("store.sqlite"), out).unwrap_or_else(|e| {
        eprintln!("[demo] the kept versions could not be scored ({e:#}): shipping the last one");
        Vec::new()
    });
    let target = out.join("weights.tpn");
    if let Some(best) = best::best_of(&scores).map(|i| &scores[i]) {
        std::fs::copy(&best.file, &target).context("weights.tpn")?;
        let robot = ConfigSet::load(robot_dir)?;
        let model = terrapn_robot::load_verified(&robot, &target)?;
        eprintln!(
            "[demo] shipping v{} (held-out loss {:.4}, the lowest of {} scored; the robot's last was v{}, {versions} versions reached it)",
            best.version,
            best.held_out_loss,
            scores.len(),
            last.body.version
        );
        return Ok(Shipped {
            version: Some(model.version),
            model: Some(model),
            scores,
        });
    }
    std::fs::copy(out.join(fleet::ROBOT_WEIGHTS), &target).context("weights.tpn")?;
    eprintln!(
        "[demo] final weights v{} ({versions} versions reached the robot)",
        last.body.version
    );
    Ok(Shipped {
        model: Some(last.model.clone()),
        version: Some(last.body.version),
        scores,
    })
}
