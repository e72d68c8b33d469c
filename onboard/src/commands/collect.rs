use crate::cli::CollectArgs;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_onboard::link::{start_link, Link, LinkPaths, LinkStats};
use terrapn_onboard::sim_collect;
use terrapn_robot::{CollectOptions, CollectSummary};

pub fn run(config_dir: &Path, args: CollectArgs) -> anyhow::Result<()> {
    let config = load_config(config_dir, &args)?;
    let world_path = args
        .world
        .clone()
        .unwrap_or_else(|| ConfigSet::training_world(&config.dir));
    let world = WorldConfig::load(&world_path, &config.surfaces)?;
    let link = open_link(&config, config_dir, &args)?;
    let stop = Arc::new(AtomicBool::new(false));
    link.stop_on_signal(stop.clone());
    let summary = sim_collect::run(
        &config,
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
    let out = summary_json(&summary, &stop, &end)?;
    println!("{out}");
    Ok(())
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

/// The trainer link on the spool of `--spool` (else the robot's default one).
fn open_link(config: &ConfigSet, config_dir: &Path, args: &CollectArgs) -> anyhow::Result<Link> {
    let spool_dir = args
        .spool
        .clone()
        .unwrap_or_else(|| config.link.default_spool(&config.dir, ""));
    start_link(
        config,
        config_dir,
        &LinkPaths {
            spool: spool_dir.clone(),
            weights_file: args.weights_file.clone(),
            connect: args.connect.clone(),
            zenoh_config: args.zenoh_config.clone(),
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
    summary: &CollectSummary,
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
