use crate::cli::CollectArgs;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_onboard::link::{start_link, LinkPaths};
use terrapn_onboard::sim_collect;
use terrapn_robot::CollectOptions;

pub fn run(config_dir: &Path, args: CollectArgs) -> anyhow::Result<()> {
    let mut config = ConfigSet::load(config_dir)?;
    if let Some(id) = &args.robot_id {
        config.link.robot_id = id.clone();
    }
    terrapn_protocol::keys::validate_robot_id(&config.link.robot_id)?;
    let world_path = args
        .world
        .clone()
        .unwrap_or_else(|| ConfigSet::training_world(&config.dir));
    let world = WorldConfig::load(&world_path, &config.surfaces)?;
    let spool_dir = args
        .spool
        .clone()
        .unwrap_or_else(|| config.link.default_spool(&config.dir, ""));
    let link = start_link(
        &config,
        config_dir,
        &LinkPaths {
            spool: spool_dir.clone(),
            weights_file: args.weights_file.clone(),
            connect: args.connect.clone(),
            zenoh_config: args.zenoh_config.clone(),
            allow_dev_key: args.allow_dev_key,
        },
        args.protocol_version,
    )?;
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
    if let Some(cov) = &summary.coverage {
        eprintln!("{}", cov.table());
        if let Some(path) = &args.coverage_png {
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
    let unacked = link.drain(Duration::from_secs_f64(args.drain_timeout));
    let (acked, dropped, written, epoch) = link
        .spool
        .lock()
        .map_or((0, 0, 0, 0), |s| (s.acked(), s.dropped(), s.written(), s.epoch()));
    let stats = link.stats.clone();
    tracing::info!(unacked, "collection over: {unacked} samples remain unacked");
    link.shutdown();
    let mut out = serde_json::to_value(&summary)?;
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
    println!("{out}");
    Ok(())
}
