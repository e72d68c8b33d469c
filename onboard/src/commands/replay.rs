//! `replay`: the robot's runtime on a recorded log, with fixed weights or live ones from a trainer.

use crate::cli::ReplayArgs;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_onboard::link::{RunModel, TrainerLink};
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};

pub fn run(config_dir: &Path, args: ReplayArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let goal = args.goal.as_deref().map(super::parse_goal).transpose()?;
    let link = match &args.connect {
        Some(connect) => Some(
            TrainerLink {
                connect,
                spool: args.spool.clone(),
                spool_suffix: "-replay",
                zenoh_config: args.zenoh_config.clone(),
                allow_dev_key: args.allow_dev_key,
            }
            .start(&config, config_dir)?,
        ),
        None => None,
    };
    let model = RunModel::choose(
        super::fixed_weights(&config, args.weights.as_deref())?,
        link.as_ref(),
    )?;
    let models = model.source(link.as_ref());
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
