//! The fleet's commands: `provision`, `add-robots`, `revoke`, and a site's `router`.

use super::{runtime, stop_on_signal};
use crate::cli::{AddRobotsArgs, ProvisionArgs, RevokeArgs, RouterArgs};
use std::path::Path;
use terrapn_offboard::provision::{self, amend, FleetSpec};

const RESTART: &str = "restart the trainer (or the site router) to apply the new policy";

pub fn provision(base_config: &Path, args: ProvisionArgs) -> anyhow::Result<()> {
    let p = provision::provision(&FleetSpec {
        fleet: args.fleet,
        robots: args.robots,
        out: args.out,
        base_config: base_config.to_path_buf(),
        trainer_hosts: args.trainer_hosts,
        listen: args.listen,
        connect: args.connect,
        router: args.router,
    })?;
    println!("{}", serde_json::to_string_pretty(&p)?);
    Ok(())
}

pub fn add_robots(base_config: &Path, args: &AddRobotsArgs) -> anyhow::Result<()> {
    let added = amend::add_robots(&args.out, base_config, &args.robots)?;
    println!("{}", serde_json::json!({ "added": added }));
    eprintln!("{RESTART}");
    Ok(())
}

pub fn revoke(args: &RevokeArgs) -> anyhow::Result<()> {
    amend::revoke(&args.out, &args.robots)?;
    println!("{}", serde_json::json!({ "revoked": args.robots }));
    eprintln!("{RESTART}");
    Ok(())
}

/// Until SIGINT or SIGTERM.
pub fn router(config_dir: &Path, args: RouterArgs) -> anyhow::Result<()> {
    let file = config_dir.join("zenoh/router.json5");
    runtime()?.block_on(async {
        terrapn_offboard::router::run(&file, args.listen.as_deref(), stop_on_signal()).await
    })
}
