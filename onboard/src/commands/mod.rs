//! One module per command of the robot's binary.

pub mod check_config;
pub mod collect;
pub mod doctor;
pub mod replay;
pub mod run;

/// The Zenoh session that joins the ROS 2 graph: `zenoh_config` (default
/// `<config-dir>/zenoh/ros2.json5`), its router overridden by `connect`.
fn graph_session(
    config_dir: &std::path::Path,
    zenoh_config: Option<&std::path::Path>,
    connect: Option<&str>,
) -> anyhow::Result<zenoh::Config> {
    let file = zenoh_config.map_or_else(
        || config_dir.join("zenoh/ros2.json5"),
        std::path::Path::to_path_buf,
    );
    Ok(terrapn_protocol::session::zenoh_config(
        &file,
        "connect/endpoints",
        connect,
    )?)
}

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

/// Print a run's outcome (one JSON line with `--json`, pretty otherwise), after giving the trainer
/// up to 10 s to ack what is still in the spool (the rest stays there for the next run).
fn report(
    outcome: &impl serde::Serialize,
    link: Option<terrapn_onboard::link::Link>,
    json: bool,
) -> anyhow::Result<()> {
    let mut out = serde_json::to_value(outcome)?;
    if let Some(link) = link {
        out["samples_unacked"] = link.drain(std::time::Duration::from_secs(10)).into();
        link.shutdown();
    }
    if json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// The trainer link when the command names one, and the model the loop reads: `--weights FILE`
/// (verified like weights from the network) wins over the link's, and is refused if older than
/// what the link has applied.
fn link_and_model(
    config: &terrapn_core::config::ConfigSet,
    config_dir: &std::path::Path,
    trainer: Option<terrapn_onboard::link::TrainerLink>,
    weights: Option<&std::path::Path>,
) -> anyhow::Result<(
    Option<terrapn_onboard::link::Link>,
    terrapn_onboard::link::RunModel,
)> {
    // The file first: a bad one is refused before the link opens its spool.
    let fixed = weights
        .map(|p| Ok::<_, anyhow::Error>((terrapn_robot::load_verified(config, p)?, p)))
        .transpose()?;
    let link = trainer.map(|t| t.start(config, config_dir)).transpose()?;
    let model = terrapn_onboard::link::RunModel::choose(fixed, link.as_ref())?;
    Ok((link, model))
}
