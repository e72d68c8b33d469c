//! `collect`: the collection's maneuvers, on a robot on a ROS 2 graph inside the operator's area
//! (`--source ros2 --area ...`), or in a simulated world (built with `--features sim`); the labelled
//! samples go through the spool to the trainer, drained at the end.

use crate::cli::{CollectArgs, SourceKind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_onboard::link::{start_link, Link, LinkPaths, LinkStats};
use terrapn_onboard::ros2::collect::{collect, CollectOnGraph};
use terrapn_robot::{area_collection_behaviour, Area, CollectSummary};

pub fn run(config_dir: &Path, args: CollectArgs) -> anyhow::Result<()> {
    let config = load_config(config_dir, &args)?;
    match args.source {
        Some(SourceKind::Ros2) => on_robot(&config, config_dir, &args),
        None => in_simulator(&config, config_dir, &args),
    }
}

/// On a robot: the maneuvers inside `--area` on the ROS 2 graph. Everything the command line can
/// get wrong is refused before the bring-up check, the spool and the link open.
fn on_robot(config: &ConfigSet, config_dir: &Path, args: &CollectArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.minutes.is_finite() && args.minutes > 0.0 && args.minutes <= 24.0 * 60.0,
        "--minutes {}: more than 0, at most a day (1440)",
        args.minutes
    );
    anyhow::ensure!(
        args.maneuver_s.is_finite() && (2.0..=600.0).contains(&args.maneuver_s),
        "--maneuver-s {}: between 2 and 600 seconds per fast maneuver",
        args.maneuver_s
    );
    anyhow::ensure!(
        args.check == 0.0 || (args.check.is_finite() && args.check > 0.0),
        "--check {}: seconds of the bring-up check (0: none)",
        args.check
    );
    let area = Area::parse(args.area.as_deref().unwrap_or_default())?;
    let behaviour = area_collection_behaviour(config, area, args.maneuver_s, args.seed)?;
    let ros2 = Ros2Config::load(config_dir)?;
    let session = super::graph_session(config_dir, args.zenoh_config.as_deref(), args.connect.as_deref())?;
    if args.check > 0.0 {
        super::run::check_before_driving(config, &ros2, session.clone(), args.check, true)?;
    }
    let link = open_link(
        config,
        args,
        config_dir,
        (args.trainer.clone(), args.trainer_zenoh_config.clone()),
    )?;
    let stop = Arc::new(AtomicBool::new(false));
    link.stop_on_signal(stop.clone());
    let outcome = collect(
        config,
        CollectOnGraph {
            ros2: &ros2,
            session,
            behaviour,
            minutes: args.minutes,
            maneuver_s: args.maneuver_s,
            label_surface: args.label_surface.clone(),
            models: link.weights.as_ref(),
            link: &link,
            stop: &stop,
        },
    );
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            // Whatever was labelled before the error stays in the spool for the next run.
            link.shutdown();
            return Err(e);
        }
    };
    report_coverage(&outcome.summary, args.coverage_png.as_deref())?;
    let end = close_link(link, args.drain_timeout);
    println!("{}", summary_json(&outcome, &stop, &end)?);
    Ok(())
}

/// In the simulator: a tour of the world's surfaces, the maneuvers at each stop.
#[cfg(feature = "sim")]
fn in_simulator(config: &ConfigSet, config_dir: &Path, args: &CollectArgs) -> anyhow::Result<()> {
    use terrapn_core::config::WorldConfig;
    use terrapn_robot::CollectOptions;
    let world_path = args
        .world
        .clone()
        .unwrap_or_else(|| ConfigSet::training_world(&config.dir));
    let world = WorldConfig::load(&world_path, &config.surfaces)?;
    // In the simulator --connect and --zenoh-config name the trainer, as they always have.
    anyhow::ensure!(
        args.trainer.is_none() || args.connect.is_none(),
        "--trainer and --connect both given: in the simulator both name the trainer; give one"
    );
    anyhow::ensure!(
        args.trainer_zenoh_config.is_none() || args.zenoh_config.is_none(),
        "--trainer-zenoh-config and --zenoh-config both given: in the simulator both name the \
         trainer's session file; give one"
    );
    let link = open_link(
        config,
        args,
        config_dir,
        (
            args.trainer.clone().or_else(|| args.connect.clone()),
            args.trainer_zenoh_config
                .clone()
                .or_else(|| args.zenoh_config.clone()),
        ),
    )?;
    let stop = Arc::new(AtomicBool::new(false));
    link.stop_on_signal(stop.clone());
    let summary = terrapn_onboard::sim_collect::run(
        config,
        &world,
        &link,
        &CollectOptions {
            minutes: args.minutes,
            maneuver_s: args.maneuver_s,
            samples_file: args.samples_file.clone(),
            realtime: args.realtime,
            seed: args.seed,
            record: args.record.clone(),
            transit_speeds: args.transit_speeds.clone(),
        },
        &stop,
    )?;
    report_coverage(&summary, args.coverage_png.as_deref())?;
    let end = close_link(link, args.drain_timeout);
    println!("{}", summary_json(&summary, &stop, &end)?);
    Ok(())
}

#[cfg(not(feature = "sim"))]
fn in_simulator(_config: &ConfigSet, _config_dir: &Path, _args: &CollectArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "collect without --source collects in the simulator, which this build of terrapn-onboard \
         leaves out (built without --features sim). On a robot: collect --source ros2 --area \
         \"x1,y1;x2,y2;x3,y3\" --trainer ENDPOINT"
    )
}

/// The configuration with `--robot-id` applied, the id checked before anything is opened in its
/// name.
fn load_config(config_dir: &Path, args: &CollectArgs) -> anyhow::Result<ConfigSet> {
    let mut config = ConfigSet::load(config_dir)?;
    if let Some(id) = &args.robot_id {
        config.link.robot_id = id.clone();
    }
    terrapn_protocol::keys::validate_robot_id(&config.link.robot_id)?;
    Ok(config)
}

/// The trainer link at `trainer` (endpoint, session file) on the spool of `--spool` (else the
/// robot's default one).
fn open_link(
    config: &ConfigSet,
    args: &CollectArgs,
    config_dir: &Path,
    trainer: (Option<String>, Option<std::path::PathBuf>),
) -> anyhow::Result<Link> {
    let spool_dir = args
        .spool
        .clone()
        .unwrap_or_else(|| config.link.default_spool(&config.dir, ""));
    start_link(
        config,
        config_dir,
        &LinkPaths {
            spool: spool_dir,
            weights_file: args.weights_file.clone(),
            connect: trainer.0,
            zenoh_config: trainer.1,
            allow_dev_key: args.allow_dev_key,
        },
        args.protocol_version,
    )
}

/// The (v, ω) coverage table (and its picture when asked for) and the labelled samples per
/// surface and speed, with a warning per empty speed bin: what tells the operator to drive more.
fn report_coverage(summary: &CollectSummary, coverage_png: Option<&Path>) -> anyhow::Result<()> {
    if let Some(cov) = &summary.coverage {
        eprintln!("{}", cov.table());
        if let Some(path) = coverage_png {
            cov.picture()
                .save(path)
                .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
        }
    }
    if let Some(labels) = &summary.label_coverage {
        eprintln!(
            "labelled samples per surface and speed (m/s, at the crossing):\n{}",
            labels.table()
        );
        for surface in labels.gaps() {
            tracing::warn!(surface, "a speed bin of this surface got no labelled sample");
        }
    }
    Ok(())
}

/// Where the spool and the link stood when the collection closed them.
struct LinkEnd {
    unacked: u64,
    acked: u64,
    dropped: u64,
    written: u64,
    epoch: u64,
    stats: Arc<LinkStats>,
}

/// Drains the spool to the trainer (up to `drain_timeout_s`), reads where it stands and shuts the
/// link down: the summary reports what reached the trainer, not what was merely written.
fn close_link(link: Link, drain_timeout_s: f64) -> LinkEnd {
    let unacked = link.drain(Duration::from_secs_f64(drain_timeout_s));
    let (acked, dropped, written, epoch) = link
        .spool
        .lock()
        .map_or((0, 0, 0, 0), |s| (s.acked(), s.dropped(), s.written(), s.epoch()));
    let stats = link.stats.clone();
    tracing::info!(unacked, "collection over: {unacked} samples remain unacked");
    link.shutdown();
    LinkEnd {
        unacked,
        acked,
        dropped,
        written,
        epoch,
        stats,
    }
}

/// The run's summary with whether a signal stopped it, the link's end state and its weights
/// statistics added, printed as one JSON object.
fn summary_json(
    summary: &impl serde::Serialize,
    stop: &AtomicBool,
    end: &LinkEnd,
) -> anyhow::Result<serde_json::Value> {
    let LinkEnd {
        unacked,
        acked,
        dropped,
        written,
        epoch,
        ref stats,
    } = *end;
    let mut out = serde_json::to_value(summary)?;
    if let Some(map) = out.as_object_mut() {
        map.insert("interrupted".into(), stop.load(Ordering::Relaxed).into());
        map.insert("last_seq".into(), written.into());
        map.insert("spool_epoch".into(), format!("{epoch:016x}").into());
        map.insert("acked_seq".into(), acked.into());
        map.insert("unacked".into(), unacked.into());
        map.insert("dropped".into(), dropped.into());
        map.insert("weights_applied".into(), serde_json::to_value(stats.applied())?);
        map.insert(
            "weights_latency_ms".into(),
            serde_json::to_value(stats.latencies_ms())?,
        );
        map.insert("weights_rejected".into(), serde_json::to_value(stats.rejected())?);
        map.insert(
            "decode_errors".into(),
            serde_json::to_value(stats.decode_errors())?,
        );
        map.insert("trainer_heartbeats".into(), stats.trainer_heartbeats().into());
        map.insert("fast_resends".into(), stats.fast_resends().into());
    }
    Ok(out)
}
