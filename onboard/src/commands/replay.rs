//! `replay`: the robot's runtime on a recorded log, with fixed weights or live ones from a trainer.

use crate::cli::ReplayArgs;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_onboard::link::TrainerLink;
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};

pub fn run(config_dir: &Path, args: ReplayArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let goal = args.goal.as_deref().map(super::parse_goal).transpose()?;
    let trainer = args.connect.as_deref().map(|connect| TrainerLink {
        connect,
        spool: args.spool.clone(),
        spool_suffix: "-replay",
        zenoh_config: args.zenoh_config.clone(),
        allow_dev_key: args.allow_dev_key,
    });
    let (link, model) = super::link_and_model(&config, config_dir, trainer, args.weights.as_deref())?;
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
