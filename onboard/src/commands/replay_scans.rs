//! `replay-scans`: the planner on every scan of a real CARMEN log ([`crate::navigation::scan_replay`]).

use crate::cli::ReplayScansArgs;
use crate::navigation::dwa::Method;
use crate::navigation::scan_replay::replay;
use std::path::Path;
use terrapn_core::config::ConfigSet;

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
