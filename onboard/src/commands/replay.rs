//! `replay`: the robot's runtime on a recorded log, with fixed weights or live ones from a trainer.

use crate::cli::ReplayArgs;
use std::path::Path;
use std::time::Duration;
use terrapn_core::config::ConfigSet;
use terrapn_onboard::link::{start_link, LinkPaths};
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};
use terrapn_onboard::runtime::FixedModel;

/// `X,Y` → (x, y) and the default goal tolerance (0.5 m).
fn parse_goal(s: &str) -> anyhow::Result<[f64; 3]> {
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("--goal `{s}`: {e} (expected X,Y in metres)"))?;
    match parts.as_slice() {
        [x, y] if x.is_finite() && y.is_finite() => Ok([*x, *y, 0.5]),
        _ => anyhow::bail!("--goal `{s}`: expected X,Y in metres"),
    }
}

pub fn run(config_dir: &Path, args: ReplayArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let goal = args.goal.as_deref().map(parse_goal).transpose()?;
    let fixed = args
        .weights
        .as_deref()
        .map(|p| terrapn_onboard::runtime::load_verified(&config, p))
        .transpose()?;
    let link = match &args.connect {
        Some(connect) => Some(start_link(
            &config,
            config_dir,
            &LinkPaths {
                spool: args
                    .spool
                    .clone()
                    .unwrap_or_else(|| format!("out/spool-{}-replay", config.link.robot_id).into()),
                weights_file: None,
                connect: Some(connect.clone()),
                zenoh_config: args.zenoh_config.clone(),
            },
            terrapn_protocol::PROTOCOL_VERSION,
        )?),
        None => None,
    };
    let fixed_source = FixedModel(fixed.clone());
    let models: &dyn terrapn_onboard::runtime::ModelSource = match (&fixed, &link) {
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
    let mut out = serde_json::to_value(&outcome)?;
    if let Some(link) = link {
        // What the trainer has not acked stays in the spool for the next run.
        out["samples_unacked"] = link.drain(Duration::from_secs(10)).into();
        link.shutdown();
    }
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
