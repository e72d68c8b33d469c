//! `terrapn-onboard labels`: the self-supervised labels computed on real recordings.

use crate::cli::LabelsArgs;
use crate::labels::{borealtc, carmen};
use std::path::Path;
use terrapn_core::config::{load_toml, LabelsConfig};

pub fn run(config_dir: &Path, args: LabelsArgs) -> anyhow::Result<()> {
    let cfg: LabelsConfig = load_toml(&config_dir.join("labels.toml"))?;
    match (&args.imu_csv, &args.carmen) {
        (Some(imu), None) => {
            let labels = borealtc::imu_labels(
                imu,
                args.wheel_csv.as_deref(),
                cfg.imu_window as usize,
                cfg.min_moving_speed,
            )?;
            if args.json {
                println!("{}", serde_json::to_string(&labels)?);
            } else {
                println!(
                    "{}: {} windows of {} samples, {} moving; median σ_PC1 {:.4}, σ_PC2 {:.4}",
                    imu.display(),
                    labels.windows.len(),
                    cfg.imu_window,
                    labels.moving_windows,
                    labels.median_pc1,
                    labels.median_pc2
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

#[cfg(test)]
mod tests {
    use crate::labels::{borealtc, carmen};
    use std::path::{Path, PathBuf};

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// Runs of one surface: the shipped fixtures, plus every run in ../shared/data when present.
    fn runs(surface: &str) -> Vec<(PathBuf, PathBuf)> {
        let mut out = Vec::new();
        for base in [
            root().join("fixtures/imu-borealtc"),
            root().join("../shared/data/imu-borealtc"),
        ] {
            let dir = base.join(surface);
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
            files.sort();
            for imu in files.iter().filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("imu_"))
            }) {
                let pro = imu.with_file_name(
                    imu.file_name()
                        .map_or_else(String::new, |n| n.to_string_lossy().replace("imu_", "pro_")),
                );
                out.push((imu.clone(), pro));
            }
        }
        out
    }

    #[test]
    fn asphalt_shakes_a_husky_more_than_indoor_flooring() {
        let median = |(imu, pro): &(PathBuf, PathBuf)| {
            let l = borealtc::imu_labels(imu, Some(pro), 150, 0.05).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                l.moving_windows > 5,
                "{}: only {} moving windows",
                imu.display(),
                l.moving_windows
            );
            l.median_pc1
        };
        let asphalt: Vec<f64> = runs("ASPHALT").iter().map(median).collect();
        let flooring: Vec<f64> = runs("FLOORING").iter().map(median).collect();
        assert!(!asphalt.is_empty() && !flooring.is_empty());
        let lowest_asphalt = asphalt.iter().copied().fold(f64::INFINITY, f64::min);
        let highest_flooring = flooring.iter().copied().fold(0.0, f64::max);
        assert!(
            lowest_asphalt > highest_flooring,
            "asphalt median σ_PC1 {asphalt:?} vs flooring {flooring:?}"
        );
    }

    #[test]
    fn carmen_odometry_errors_are_small_but_not_zero() {
        let mut logs = vec![root().join("fixtures/lidar-carmen/intel-corrected.log.gz")];
        if let Ok(entries) = std::fs::read_dir(root().join("../shared/data/lidar-carmen")) {
            logs.extend(
                entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.to_string_lossy().ends_with(".log.gz")),
            );
        }
        for log in logs {
            let l = carmen::odometry_labels(&log).unwrap_or_else(|e| panic!("{e}"));
            assert!(l.intervals > 100, "{}: {} intervals", log.display(), l.intervals);
            // Raw odometry drifts from the scan-matched poses, but by centimetres per scan, not metres.
            assert!(
                l.median_abs_d_error > 0.0 && l.median_abs_d_error < 0.2,
                "{}: {l:?}",
                log.display()
            );
            assert!(l.median_abs_theta_error < 0.2, "{}: {l:?}", log.display());
        }
    }
}
