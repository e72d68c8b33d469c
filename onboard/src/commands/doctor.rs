//! `doctor --source ros2`: the bring-up check, printed as a table a person reads at the robot (or
//! as JSON), exit status 1 when the robot could not drive with what was heard.

use crate::cli::{DoctorArgs, SourceKind};
use std::path::Path;
use std::time::Duration;
use terrapn_core::config::{ConfigSet, Ros2Config};
use terrapn_onboard::ros2::doctor::{examine, DoctorOptions, DoctorReport};
use terrapn_robot::Method;

pub fn run(config_dir: &Path, args: DoctorArgs) -> anyhow::Result<()> {
    let SourceKind::Ros2 = args.source;
    anyhow::ensure!(
        args.seconds.is_finite() && (0.5..=600.0).contains(&args.seconds),
        "--seconds {}: between 0.5 and 600",
        args.seconds
    );
    let method: Method = args
        .method
        .parse()
        .map_err(|e| anyhow::anyhow!("--method {}: {e}", args.method))?;
    let config = ConfigSet::load(config_dir)?;
    let ros2 = Ros2Config::load(config_dir)?;
    let session = super::graph_session(config_dir, args.zenoh_config.as_deref(), args.connect.as_deref())?;
    eprintln!("listening to the robot's inputs for {} s ...", args.seconds);
    let report = examine(
        &config,
        DoctorOptions {
            ros2: &ros2,
            session,
            listen: Duration::from_secs_f64(args.seconds),
            camera_needed: method == Method::Terrapn,
        },
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&report, &mut std::io::stdout().lock())?;
    }
    let blocking = report.blocking().count();
    anyhow::ensure!(
        report.can_drive,
        "the robot could not drive with what it heard: {blocking} problem(s) above"
    );
    Ok(())
}

/// The report as a table into `out` (stdout for `doctor`, stderr for `run --check`, whose stdout
/// may be JSON).
pub(crate) fn print_table(report: &DoctorReport, out: &mut impl std::io::Write) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<26} {:<20} {:>6} {:>8} {:<12} {:>9}  type",
        "input", "topic", "heard", "rate Hz", "frame", "stamp Δ s"
    )?;
    for r in &report.inputs {
        let rate = r.rate_hz.map_or("-".into(), |v| format!("{v:.1}"));
        let offset = r.stamp_offset_s.map_or("-".into(), |v| format!("{v:+.2}"));
        let mut ty = r.dds_type.clone().unwrap_or_else(|| "-".into());
        if let Some((encoding, w, h)) = &r.image {
            ty = format!("{ty} {encoding} {w}×{h}");
        }
        writeln!(
            out,
            "{:<26} {:<20} {:>6} {:>8} {:<12} {:>9}  {ty}",
            format!("{}{}", r.input, if r.required { "" } else { " (optional)" }),
            r.topic,
            r.heard,
            rate,
            r.frame_id.as_deref().unwrap_or("-"),
            offset
        )?;
        for p in &r.problems {
            let mark = if p.blocks_driving { "✗" } else { "!" };
            writeln!(out, "    {mark} {}\n      fix: {}", p.what, p.fix)?;
        }
    }
    writeln!(out, "camera model: {}", report.camera_model)?;
    writeln!(out, "robot clock: {}", report.robot_clock)?;
    if let Some(hint) = &report.hint {
        writeln!(out, "{hint}")?;
    }
    writeln!(
        out,
        "{}",
        if report.can_drive {
            "the robot can drive with what it heard"
        } else {
            "the robot could NOT drive with what it heard (✗ above)"
        }
    )?;
    Ok(())
}
