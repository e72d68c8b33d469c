//! `run --source ros2`: the robot's runtime on a live ROS 2 graph, going to a goal, or watching a
//! person drive it (`--teleop`).

use crate::cli::{RunArgs, SourceKind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_onboard::link::TrainerLink;
use terrapn_onboard::ros2::doctor::{examine, DoctorOptions};
use terrapn_onboard::ros2::{drive, needs_camera, DriveMode, DriveOptions};
use terrapn_robot::Method;

pub fn run(config_dir: &Path, args: RunArgs) -> anyhow::Result<()> {
    let SourceKind::Ros2 = args.source;
    let config = ConfigSet::load(config_dir)?;
    let ros2 = Ros2Config::load(config_dir)?;
    let mode = match (&args.goal, args.teleop) {
        (_, true) => DriveMode::Teleop,
        (Some(goal), false) => DriveMode::ToGoal(super::parse_goal(goal)?),
        (None, false) => anyhow::bail!("--goal X,Y is needed unless a person drives (--teleop)"),
    };
    let method: Method = args
        .method
        .parse()
        .map_err(|e| anyhow::anyhow!("--method {}: {e}", args.method))?;
    anyhow::ensure!(
        !(args.teleop && method == Method::Dwa),
        "--teleop with --method dwa: plain DWA reads no ground cost, so there would be no terrain cost \
         map to watch; leave --method at terrapn"
    );
    let session = super::graph_session(config_dir, args.zenoh_config.as_deref(), args.connect.as_deref())?;
    if args.check > 0.0 {
        let camera_needed = needs_camera(args.teleop, method, args.trainer.is_some());
        check_before_driving(&config, &ros2, session.clone(), args.check, camera_needed)?;
    }
    let trainer = args.trainer.as_deref().map(|connect| TrainerLink {
        connect,
        spool: args.spool.clone(),
        spool_suffix: "",
        zenoh_config: args.trainer_zenoh_config.clone(),
        allow_dev_key: args.allow_dev_key,
    });
    let (link, model) = super::link_and_model(&config, config_dir, trainer, args.weights.as_deref())?;
    let models = model.source(link.as_ref());
    let stop = Arc::new(AtomicBool::new(false));
    terrapn_onboard::shutdown::stop_on_signal(stop.clone())?;
    if let Some(s) = args.duration {
        anyhow::ensure!(
            s.is_finite() && s > 0.0,
            "--duration {s}: a positive number of seconds"
        );
        let stop = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(s));
            stop.store(true, Ordering::Relaxed);
        });
    }
    let outcome = drive(
        &config,
        DriveOptions {
            ros2: &ros2,
            session,
            mode,
            method,
            models,
            link: link.as_ref(),
            stop: &stop,
        },
    )?;
    super::report(&outcome, link, args.json)
}

/// `run --check S`: the bring-up check for `seconds`, its table on stderr (stdout may be JSON);
/// an error naming the problems when one blocks driving, so nothing is commanded on a bad graph.
pub(super) fn check_before_driving(
    config: &ConfigSet,
    ros2: &Ros2Config,
    session: zenoh::Config,
    seconds: f64,
    camera_needed: bool,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        seconds.is_finite() && (0.5..=600.0).contains(&seconds),
        "--check {seconds}: between 0.5 and 600 seconds (0: no check)"
    );
    eprintln!("bring-up check: listening to the robot's inputs for {seconds} s ...");
    let report = examine(
        config,
        DoctorOptions {
            ros2,
            session,
            listen: Duration::from_secs_f64(seconds),
            camera_needed,
        },
    )?;
    super::doctor::print_table(&report, &mut std::io::stderr().lock())?;
    let blocking: Vec<&str> = report.blocking().map(|p| p.what.as_str()).collect();
    anyhow::ensure!(
        report.can_drive,
        "not driving: the bring-up check found {} problem(s) that block driving: {}",
        blocking.len(),
        blocking.join("; ")
    );
    Ok(())
}
