//! `replay-scans`: the planner on every scan of a real CARMEN log ([`terrapn_evaluation::datasets::scan_replay`]).

use crate::cli::ReplayScansArgs;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_evaluation::datasets::scan_replay::replay;
use terrapn_robot::Method;

pub fn run(config_dir: &Path, args: ReplayScansArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let method = args
        .method
        .parse::<Method>()
        .map_err(|e| anyhow::anyhow!("--method: {e}"))?;
    let report = replay(&config, &args.carmen, args.every, method)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
