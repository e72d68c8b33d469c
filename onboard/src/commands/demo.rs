//! `demo`: the main job. The trainer and the simulated robot run as two processes over Zenoh on
//! localhost; the robot collects data in the training world while the trainer trains online and
//! pushes weights back; then the robot drives scenarios 1–5 with TerraPN, plain DWA and the oracle,
//! and a report folder gets the Table-I-style results, the pictures, the weights and the store.

use super::collect::{start_link, LinkPaths};
use super::drive::{default_threads, trials_with_paths, TrialPlan};
use crate::cli::DemoArgs;
use crate::collect::{self, CollectOptions};
use crate::costmap::{picture, CostMapper, Sampling};
use crate::evaluation::metrics::{summarise, PathPoint};
use crate::evaluation::report::{self, CurveSample, Results};
use crate::evaluation::trial::EvalMethod;
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_protocol::costnet::CostModel;
use terrapn_sim::{SimOptions, Simulator};

/// One trial's true path, with the method that drove it.
type MethodPath = (String, Vec<PathPoint>);

/// The trainer process; stopped (SIGTERM, so it checkpoints) when dropped.
struct TrainerProcess(Child);

impl Drop for TrainerProcess {
    fn drop(&mut self) {
        // SAFETY: kill(2) with a pid we own; a stale pid at worst returns an error.
        unsafe {
            libc::kill(self.0.id() as i32, libc::SIGTERM);
        }
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(15) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl TrainerProcess {
    /// An error with the end of the trainer's log if it has exited (a bad config, a port in use):
    /// the main job must not collect for minutes into a link nobody listens on.
    fn ensure_running(&mut self, log: &Path) -> anyhow::Result<()> {
        match self.0.try_wait() {
            Ok(Some(status)) => {
                let text = std::fs::read_to_string(log).unwrap_or_default();
                let tail: Vec<&str> = text.lines().rev().take(5).collect();
                anyhow::bail!(
                    "the trainer exited ({status}); the end of {}:\n{}",
                    log.display(),
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                )
            }
            Ok(None) => Ok(()),
            Err(e) => anyhow::bail!("checking the trainer process: {e}"),
        }
    }
}

/// `terrapn-trainer` beside this binary; built first when run under cargo and missing.
fn trainer_binary() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating this binary")?;
    let path = exe.with_file_name("terrapn-trainer");
    if let Ok(cargo) = std::env::var("CARGO") {
        eprintln!("[demo] building terrapn-trainer (cargo build --release -p terrapn-offboard) ...");
        let status = Command::new(cargo)
            .args([
                "build",
                "--release",
                "-p",
                "terrapn-offboard",
                "--bin",
                "terrapn-trainer",
            ])
            .status()
            .context("running cargo to build the trainer")?;
        if !status.success() {
            anyhow::bail!("building terrapn-trainer failed");
        }
    }
    if !path.exists() {
        anyhow::bail!(
            "{} not found: build it with `cargo build --release -p terrapn-offboard`",
            path.display()
        );
    }
    Ok(path)
}

fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// Weights versions as they reach the robot: time, and a cost-map picture of a reference frame.
struct VersionWatch {
    arrivals: Vec<(u64, u64)>,
}

/// Where the version watch writes: one cost-map picture per version, and a copy of the first
/// version's weights file (the learning's starting point, which the report and the end-to-end test
/// compare the final weights against).
struct WatchOutputs<'a> {
    costmaps: &'a Path,
    /// The robot's persisted weights file (the link writes it before it swaps a model in).
    robot_weights: &'a Path,
    first_weights: &'a Path,
}

fn watch_versions(
    link: &crate::link::Link,
    reference: &image::RgbImage,
    mapper: &CostMapper,
    out: &WatchOutputs,
    state: &Mutex<VersionWatch>,
    stop: &AtomicBool,
) {
    let mut seen = 0u64;
    while !stop.load(Ordering::Relaxed) {
        if let Some(w) = link.weights.current() {
            if w.body.version != seen {
                if seen == 0 {
                    // The file holds this version or a newer one (written before the swap); the
                    // copy's own version is what `run.json` reports.
                    if let Err(e) = std::fs::copy(out.robot_weights, out.first_weights) {
                        eprintln!("[demo] cannot keep the first weights: {e}");
                    }
                }
                seen = w.body.version;
                let now = terrapn_protocol::wire::now_unix_ms();
                eprintln!(
                    "[demo] weights v{seen} reached the robot (step {}, validation loss {:.4})",
                    w.body.metrics.step, w.body.metrics.val_loss
                );
                let map = mapper.build(
                    reference,
                    Sampling::NonUniform,
                    Some(w.model.clone()),
                    &[[0.4, 0.0]; 25],
                );
                let pic = picture::overlay(
                    reference,
                    &map,
                    &format!("weights v{seen}, step {}", w.body.metrics.step),
                );
                let _ = pic.save(out.costmaps.join(format!("costmap-v{seen:03}.png")));
                if let Ok(mut s) = state.lock() {
                    s.arrivals.push((seen, now));
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A camera frame with several surfaces in view: the training world seen from its start, turned
/// toward the asphalt/grass corner.
fn reference_frame(config: &ConfigSet) -> anyhow::Result<image::RgbImage> {
    let world = WorldConfig::load(&config.dir.join("worlds/training.toml"), &config.surfaces)?;
    let sim = Simulator::new(
        config,
        &world,
        SimOptions {
            start: Some(terrapn_core::geometry::Pose2::new(10.5, 10.5, 0.6)),
            ..Default::default()
        },
    )?;
    Ok(sim.render_camera())
}

pub fn run(config_dir: &Path, args: DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let config = ConfigSet::load(config_dir)?;
    let out = args.out.clone();
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    // A previous run's files must not leak in: the robot would load its persisted weights and then
    // refuse the new trainer's lower versions as not newer.
    for stale in [
        "store.sqlite",
        "store.sqlite-wal",
        "store.sqlite-shm",
        "robot-weights.tpn",
        "weights-first.tpn",
        "weights.tpn",
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    for stale in ["checkpoint", "spool", "costmaps"] {
        let _ = std::fs::remove_dir_all(out.join(stale));
    }
    let quick = args.quick;
    let trials = args.trials.unwrap_or(if quick { 2 } else { 5 });
    let minutes = args.collect_minutes.unwrap_or(if quick { 4.0 } else { 6.0 });
    let train_after_s = args.train_after_s.unwrap_or(if quick { 45.0 } else { 150.0 });
    let scenarios: Vec<u32> = match &args.scenarios {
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

    // 1. The trainer, as its own process.
    let trainer_bin = trainer_binary()?;
    let port = match args.trainer_port {
        Some(p) => p,
        None => free_port()?,
    };
    let listen = format!("tcp/127.0.0.1:{port}");
    let connect = args.connect.clone().unwrap_or_else(|| listen.clone());
    let log = std::fs::File::create(out.join("trainer.log")).context("trainer.log")?;
    eprintln!(
        "[demo] trainer: {} serve --listen {listen} (log: {}/trainer.log)",
        trainer_bin.display(),
        out.display()
    );
    let child = Command::new(&trainer_bin)
        .arg("--config-dir")
        .arg(config_dir)
        .args(["serve", "--listen", &listen, "--store"])
        .arg(out.join("store.sqlite"))
        .arg("--checkpoint")
        .arg(out.join("checkpoint"))
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .context("starting the trainer")?;
    let mut trainer = TrainerProcess(child);
    // A trainer that cannot start (bad config, port taken) exits at once.
    std::thread::sleep(Duration::from_millis(1500));
    trainer.ensure_running(&out.join("trainer.log"))?;

    // 2. The robot: link, collection, live weights.
    let link = start_link(
        &config,
        config_dir,
        &LinkPaths {
            spool: out.join("spool"),
            weights_file: Some(out.join("robot-weights.tpn")),
            connect: Some(connect.clone()),
            zenoh_config: None,
        },
        terrapn_protocol::PROTOCOL_VERSION,
    )?;
    let costmaps = out.join("costmaps");
    std::fs::create_dir_all(&costmaps)?;
    let mapper = CostMapper::from_config(&config.perception);
    let reference = reference_frame(&config)?;
    let watch = Mutex::new(VersionWatch { arrivals: Vec::new() });
    let stop_watch = AtomicBool::new(false);
    let world = WorldConfig::load(&config_dir.join("worlds/training.toml"), &config.surfaces)?;
    let stop = Arc::new(AtomicBool::new(false));
    let watch_outputs = WatchOutputs {
        costmaps: &costmaps,
        robot_weights: &out.join("robot-weights.tpn"),
        first_weights: &out.join("weights-first.tpn"),
    };
    let (collected, unacked) = std::thread::scope(|s| -> anyhow::Result<_> {
        s.spawn(|| watch_versions(&link, &reference, &mapper, &watch_outputs, &watch, &stop_watch));
        eprintln!(
            "[demo] collecting {minutes} simulated minutes in the training world (trainer trains online) ..."
        );
        let summary = collect::run(
            &config,
            &world,
            &link,
            &CollectOptions {
                minutes,
                samples_file: None,
                maneuver_s: 30.0,
                realtime: false,
                seed: 1,
            },
            &stop,
        )?;
        eprintln!(
            "[demo] collection done: {} samples labelled; waiting for the trainer to ack them ...",
            summary.samples_written
        );
        trainer.ensure_running(&out.join("trainer.log"))?;
        let unacked = link.drain(Duration::from_secs(60));
        eprintln!("[demo] {unacked} unacked; training on for {train_after_s:.0} s more ...");
        let until = Instant::now() + Duration::from_secs_f64(train_after_s);
        while Instant::now() < until {
            std::thread::sleep(Duration::from_millis(500));
        }
        wait_for_first_weights(&link, FIRST_WEIGHTS_GRACE);
        stop_watch.store(true, Ordering::Relaxed);
        Ok((summary, unacked))
    })?;
    let active = link.weights.current();
    link.shutdown();
    drop(trainer); // SIGTERM: the trainer checkpoints its state (the training curve) and exits.
    let arrivals = watch.into_inner().map(|w| w.arrivals).unwrap_or_default();
    let model: Option<Arc<CostModel>> = active.as_ref().map(|w| w.model.clone());
    if let Some(w) = &active {
        std::fs::copy(out.join("robot-weights.tpn"), out.join("weights.tpn")).context("weights.tpn")?;
        eprintln!(
            "[demo] final weights v{} ({} versions reached the robot)",
            w.body.version,
            arrivals.len()
        );
    } else {
        eprintln!("[demo] no weights reached the robot: TerraPN runs with a blank cost map");
    }

    // 3. The scenarios.
    let methods = [EvalMethod::Terrapn, EvalMethod::Dwa, EvalMethod::Oracle];
    let mut results = Results::new();
    let mut paths_by_scenario: Vec<(u32, Vec<MethodPath>)> = Vec::new();
    for &n in &scenarios {
        let file = config_dir.join(format!("scenarios/scenario-{n}.toml"));
        let world = WorldConfig::load(&file, &config.surfaces)?;
        let mut paths = Vec::new();
        for method in methods {
            let plan = TrialPlan {
                method,
                model: model.clone(),
                count: trials,
                seed: 100,
                time_limit_s: args.time_limit,
                threads: default_threads(),
            };
            let runs = trials_with_paths(&config, &world, &plan, &|i, m| {
                eprintln!(
                    "[demo] scenario {n} {:<7} trial {}/{trials}: {} ({:.1} s, {:.1} m)",
                    method.name(),
                    i + 1,
                    if m.success { "goal" } else { "failed" },
                    m.time_s,
                    m.traj_length_m
                );
            })?;
            let metrics: Vec<_> = runs.iter().map(|(m, _)| m.clone()).collect();
            results
                .entry(n.to_string())
                .or_default()
                .insert(method.name().to_string(), summarise(&metrics));
            paths.extend(runs.into_iter().map(|(_, p)| (method.name().to_string(), p)));
        }
        paths_by_scenario.push((n, paths));
        // Fig. 5: the scenario's start frame beside its cost map.
        let sim = Simulator::new(&config, &world, SimOptions::default())?;
        let frame = sim.render_camera();
        let map = mapper.build(&frame, Sampling::NonUniform, model.clone(), &[[0.4, 0.0]; 25]);
        let caption = format!("scenario {n}, weights v{}", map.model_version());
        picture::side_by_side(&frame, &picture::overlay(&frame, &map, &caption))
            .save(out.join(format!("costmap-scenario-{n}.png")))?;
    }

    // 4. The report.
    for (n, paths) in &paths_by_scenario {
        let file = config_dir.join(format!("scenarios/scenario-{n}.toml"));
        let world = WorldConfig::load(&file, &config.surfaces)?;
        crate::evaluation::pictures::trajectories(&config, &world, paths)?
            .save(out.join(format!("trajectories-scenario-{n}.png")))?;
    }
    let curve = read_curve(&out.join("checkpoint/state.json"));
    let t0 = curve.first().map_or(0, |c| c.0);
    let samples: Vec<CurveSample> = curve
        .iter()
        .map(|(ms, train, val, published)| CurveSample {
            t_s: ms.saturating_sub(t0) as f64 / 1e3,
            train_loss: *train,
            val_loss: *val,
            published: *published,
        })
        .collect();
    let marks: Vec<(u64, f64)> = arrivals
        .iter()
        .map(|(v, ms)| (*v, ms.saturating_sub(t0) as f64 / 1e3))
        .collect();
    report::training_curve(&samples, &marks).save(out.join("training-curve.png"))?;
    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    std::fs::write(out.join("results.json"), serde_json::to_string_pretty(&results)?)?;
    let table = report::text_table(&results, &names);
    println!("{table}");
    let md = format!(
        "# TerraPN-rs main job\n\n{} trials per scenario and method; {} simulated minutes of collection; \
         {} weights versions reached the robot (final v{}); {:.0} s in all.\n\n{}\n\n\
         ![training curve](training-curve.png)\n\n\
         Labelled samples per surface and speed at the crossing:\n\n{}\n{}\n",
        trials,
        minutes,
        arrivals.len(),
        active.as_ref().map_or(0, |w| w.body.version),
        started.elapsed().as_secs_f64(),
        report::markdown_table(&results, &names),
        collected.label_coverage.as_ref().map_or_else(String::new, |c| c.table()),
        paths_by_scenario
            .iter()
            .map(|(n, _)| format!(
                "## Scenario {n}\n\n![trajectories](trajectories-scenario-{n}.png)\n\n![cost map](costmap-scenario-{n}.png)\n"
            ))
            .collect::<Vec<_>>()
            .join("\n")
    );
    std::fs::write(out.join("report.md"), md)?;
    let first_version = first_weights_version(&config, &out.join("weights-first.tpn"));
    let summary = serde_json::json!({
        "samples_labelled": collected.samples_written,
        "label_coverage": collected.label_coverage,
        "unacked": unacked,
        "weights_versions": arrivals.iter().map(|(v, _)| v).collect::<Vec<_>>(),
        "first_weights_version": first_version,
        "final_weights_version": active.as_ref().map(|w| w.body.version),
        "seconds": started.elapsed().as_secs_f64(),
        "out": out.display().to_string(),
    });
    std::fs::write(out.join("run.json"), serde_json::to_string_pretty(&summary)?)?;
    eprintln!(
        "[demo] done in {:.0} s: {}/report.md",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// How long the main job keeps training past `--train-after-s` when no weights have reached the
/// robot yet (a slow machine): evaluating TerraPN without a model would measure nothing.
const FIRST_WEIGHTS_GRACE: Duration = Duration::from_secs(600);

/// Wait until a weights version has reached the robot, at most `grace`; progress every 30 s.
fn wait_for_first_weights(link: &crate::link::Link, grace: Duration) {
    let start = Instant::now();
    let mut said = Duration::ZERO;
    while link.weights.current().is_none() && start.elapsed() < grace {
        if start.elapsed() >= said {
            eprintln!(
                "[demo] no weights have reached the robot yet: training on ({:.0} s of at most {:.0} s) ...",
                start.elapsed().as_secs_f64(),
                grace.as_secs_f64()
            );
            said += Duration::from_secs(30);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// The version of the kept first weights file (verified like any weights file), if there is one.
fn first_weights_version(config: &ConfigSet, path: &Path) -> Option<u64> {
    if !path.exists() {
        return None;
    }
    let trusted = terrapn_protocol::TrustedKeys::from_hex(&config.link.trusted_keys).ok()?;
    match terrapn_protocol::weights_file::load(path, &trusted) {
        Ok(model) => Some(model.version),
        Err(e) => {
            eprintln!("[demo] {e}");
            None
        }
    }
}

/// (unix ms, train loss, val loss, published version) from the trainer's checkpoint state.
fn read_curve(path: &Path) -> Vec<(u64, f64, f64, u64)> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v["curve"]
        .as_array()
        .map(|c| {
            c.iter()
                .map(|p| {
                    (
                        p["unix_ms"].as_u64().unwrap_or(0),
                        p["train_loss"].as_f64().unwrap_or(f64::NAN),
                        p["val_loss"].as_f64().unwrap_or(f64::NAN),
                        p["published"].as_u64().unwrap_or(0),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}
