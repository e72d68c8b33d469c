//! `replay`: the robot's runtime on a recorded log, with fixed weights or live ones from a trainer.

use crate::cli::ReplayArgs;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_onboard::link::{start_link, LinkPaths};
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};
use terrapn_robot::FixedModel;

pub fn run(config_dir: &Path, args: ReplayArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let goal = args.goal.as_deref().map(super::parse_goal).transpose()?;
    let fixed = args
        .weights
        .as_deref()
        .map(|p| terrapn_robot::load_verified(&config, p))
        .transpose()?;
    let link = match &args.connect {
        Some(connect) => Some(start_link(
            &config,
            config_dir,
            &LinkPaths {
                spool: args
                    .spool
                    .clone()
                    .unwrap_or_else(|| config.link.default_spool(&config.dir, "-replay")),
                weights_file: None,
                connect: Some(connect.clone()),
                zenoh_config: args.zenoh_config.clone(),
                allow_dev_key: args.allow_dev_key,
            },
            terrapn_protocol::PROTOCOL_VERSION,
        )?),
        None => None,
    };
    if let (Some(model), Some(link), Some(path)) = (&fixed, &link, &args.weights) {
        terrapn_onboard::link::refuse_rollback(model, path, link)?;
    }
    let fixed_source = FixedModel(fixed.clone());
    let models: &dyn terrapn_robot::ModelSource = match (&fixed, &link) {
        (None, Some(l)) => l.weights.as_ref(),
        _ => &fixed_source,
    };
    let outcome = replay(
        &config,
        &ReplayOptions {
            log: &args.log,
            method: args.method.as_deref(),
            goal,
            models,
            link: link.as_ref(),
            paced: args.realtime,
        },
    )?;
    super::report(&outcome, link, args.json)
}
