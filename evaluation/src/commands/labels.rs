//! `terrapn-eval labels`: the self-supervised labels computed on real recordings.

use crate::cli::LabelsArgs;
use std::path::Path;
use terrapn_core::config::{load_toml, LabelsConfig};
use terrapn_evaluation::datasets::{borealtc, carmen};

pub fn run(config_dir: &Path, args: LabelsArgs) -> anyhow::Result<()> {
    let cfg: LabelsConfig = load_toml(&config_dir.join("labels.toml"))?;
    match (&args.imu_csv, &args.carmen) {
        (Some(imu), None) => {
            let opts = borealtc::WindowOptions {
                window: cfg.imu_window as usize,
                min_speed: cfg.min_moving_speed,
                highpass_hz: cfg.vibration_highpass_hz,
            };
            let labels = borealtc::imu_labels(imu, args.wheel_csv.as_deref(), opts)?;
            if args.json {
                println!("{}", serde_json::to_string(&labels)?);
            } else {
                println!(
                    "{}: {} windows of {} samples, {} moving; median σ_PC1 {:.4}, σ_PC2 {:.4}; σ_PC1 ∝ v^{}",
                    imu.display(),
                    labels.windows.len(),
                    cfg.imu_window,
                    labels.moving_windows,
                    labels.median_pc1,
                    labels.median_pc2,
                    labels
                        .speed_exponent
                        .map_or("? (no wheel speeds, or too narrow a spread)".into(), |k| format!(
                            "{k:.2}"
                        ))
                );
            }
        }
        (None, Some(log)) => {
            let labels = carmen::odometry_labels(log)?;
            if args.json {
                println!("{}", serde_json::to_string(&labels)?);
            } else {
                println!(
                    "{}: {} intervals; median |d_error| {:.4} m, median |θ_error| {:.4} rad",
                    log.display(),
                    labels.intervals,
                    labels.median_abs_d_error,
                    labels.median_abs_theta_error
                );
            }
        }
        _ => anyhow::bail!("give either --imu-csv FILE [--wheel-csv FILE] or --carmen FILE"),
    }
    Ok(())
}
