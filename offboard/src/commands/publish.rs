//! `publish`: a signed weights file to one robot, through a running trainer.

use super::{runtime, ConfigFolder};
use crate::cli::PublishArgs;
use anyhow::Context;
use std::path::Path;
use terrapn_offboard::serve;

pub fn run(ctx: &ConfigFolder, args: PublishArgs) -> anyhow::Result<()> {
    let config = ctx.load()?;
    let weights = &args.weights;
    let bytes = terrapn_protocol::wire::read_message_file(weights, terrapn_protocol::wire::Kind::Weights)
        .with_context(|| format!("reading {}", weights.display()))?;
    let robot = args.robot_id.unwrap_or(config.link.robot_id);
    let connect = args
        .connect
        .or_else(|| listen_endpoint(&ctx.dir.join("zenoh/trainer.json5")));
    // A provisioned trainer folder has its tools' own client session (its certificate).
    let file = args.zenoh_config.unwrap_or_else(|| {
        let tools = ctx.dir.join("zenoh/client.json5");
        if tools.exists() {
            tools
        } else {
            ctx.dir.join("zenoh/robot.json5")
        }
    });
    runtime()?.block_on(serve::publish(&file, connect.as_deref(), &robot, bytes))?;
    println!("published {} to {robot}", weights.display());
    Ok(())
}

/// The first listen endpoint of a trainer session file, to connect a publisher to.
fn listen_endpoint(file: &Path) -> Option<String> {
    let config = zenoh::Config::from_file(file).ok()?;
    let v = config.get_json("listen/endpoints").ok()?;
    let eps: Vec<String> = serde_json::from_str(&v).ok()?;
    eps.into_iter().next()
}
