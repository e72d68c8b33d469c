//! `serve`: the trainer's side of the link (store and ack samples, serve the latest weights) and,
//! unless `--no-train`, online training that publishes each better model.

use super::{runtime, stop_on_signal, ConfigFolder};
use crate::cli::ServeArgs;
use std::path::{Path, PathBuf};
use std::time::Duration;
use terrapn_offboard::serve::{self, ServeOptions};
use terrapn_offboard::training::issuer::WeightsIssuer;
use terrapn_offboard::training::online::OnlineOptions;
use terrapn_offboard::training::robot_facts::RobotFacts;
use terrapn_protocol::TrustedKeys;

pub fn run(ctx: &ConfigFolder, args: ServeArgs) -> anyhow::Result<()> {
    let mut config = ctx.load()?;
    if let Some(seed) = args.seed {
        config.trainer.seed = seed;
    }
    let trusted = TrustedKeys::from_hex(&config.link.trusted_keys)?;
    let training = if args.no_train {
        None
    } else {
        Some(OnlineOptions {
            checkpoint_dir: args.checkpoint.unwrap_or_else(|| default_checkpoint(&args.store)),
            store: args.store.clone(),
            config: config.trainer.clone(),
            robot: RobotFacts::from_config(&config),
            issuer: WeightsIssuer::from_config(&ctx.dir, &config)?,
            protocol_version: args.protocol_version,
        })
    };
    let opts = ServeOptions {
        zenoh_config: args
            .zenoh_config
            .unwrap_or_else(|| ctx.dir.join("zenoh/trainer.json5")),
        listen: args.listen,
        store: args.store,
        trusted,
        fleet_id: config.link.fleet_id.clone(),
        protocol_version: args.protocol_version,
        heartbeat_period: Duration::from_secs_f64(config.link.heartbeat_period_s),
        max_robots: config.trainer.max_robots as usize,
        max_samples_per_robot: config.trainer.max_samples_per_robot,
        training,
    };
    runtime()?.block_on(async { serve::run(opts, stop_on_signal()).await })
}

/// `<store>.checkpoint` beside the store.
fn default_checkpoint(store: &Path) -> PathBuf {
    let mut name = store.file_name().unwrap_or_default().to_os_string();
    name.push(".checkpoint");
    store.with_file_name(name)
}
