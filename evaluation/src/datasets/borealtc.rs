//! IMU labels from a real recording in the BorealTC format: `imu_XX.csv` (`time,wx,wy,wz,ax,ay,az`,
//! 100 Hz) and optionally `pro_XX.csv` (`time,curL,curR,velL,velR`, wheel speeds in m/s).

use super::LabelError;
use std::path::Path;
use terrapn_robot::{high_pass, high_pass_width};
use terrapn_robot::{principal_variances, ImuVector};

#[derive(Debug, Clone, serde::Serialize)]
pub struct ImuWindow {
    pub t_start: f64,
    pub t_end: f64,
    pub sigma_pc1: f64,
    pub sigma_pc2: f64,
    /// Mean |wheel speed| over the window (m/s), when wheel speeds were given.
    pub wheel_speed: Option<f64>,
    pub moving: bool,
}

#[derive(Debug, serde::Serialize)]
pub struct ImuLabels {
    pub windows: Vec<ImuWindow>,
    pub moving_windows: usize,
    pub median_pc1: f64,
    pub median_pc2: f64,
    /// k of σ_PC1 ∝ v^k over the moving windows (least squares in log-log against the mean wheel
    /// speed); `None` without wheel speeds or when they span less than 10 %. The simulator's is
    /// compared with it (`terrapn-eval sim-vibration`, `docs/simulator.md`).
    pub speed_exponent: Option<f64>,
}

/// Rows of a CSV with a header whose columns include `names`, as f64 in that order.
fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>, LabelError> {
    let file = path.display().to_string();
    let err = |reason: String| LabelError::Input {
        file: file.clone(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| err("empty file".into()))?
        .split(',')
        .map(str::trim)
        .collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .ok_or_else(|| err(format!("no column `{n}` in header {header:?}")))
        })
        .collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let row = idx
            .iter()
            .map(|&k| {
                cells
                    .get(k)
                    .and_then(|c| c.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite())
            })
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| err(format!("line {}: expected numbers in columns {names:?}", i + 2)))?;
        rows.push(row);
    }
    Ok(rows)
}

/// How a recording is cut into labels.
#[derive(Debug, Clone, Copy)]
pub struct WindowOptions {
    /// IMU samples per window (non-overlapping).
    pub window: usize,
    /// A window is "moving" when the mean wheel speed over its span reaches this (m/s).
    pub min_speed: f64,
    /// Cut-off of the vibration high-pass (Hz; 0: the raw IMU). Its width in samples follows from
    /// the recording's own rate.
    pub highpass_hz: f64,
}

/// Non-overlapping windows of the recording's vibration. Without wheel speeds every window counts as
/// moving.
pub fn imu_labels(
    imu_csv: &Path,
    wheel_csv: Option<&Path>,
    opts: WindowOptions,
) -> Result<ImuLabels, LabelError> {
    let WindowOptions {
        window,
        min_speed,
        highpass_hz,
    } = opts;
    let imu = read_columns(imu_csv, &["time", "ax", "ay", "az", "wx", "wy", "wz"])?;
    let all: Vec<ImuVector> = imu.iter().map(|r| [r[1], r[2], r[3], r[4], r[5], r[6]]).collect();
    let rate = match (imu.first(), imu.last()) {
        (Some(a), Some(b)) if b[0] > a[0] => (imu.len() - 1) as f64 / (b[0] - a[0]),
        _ => 0.0,
    };
    let vibration = high_pass(&all, high_pass_width(rate, highpass_hz));
    let wheels = wheel_csv
        .map(|p| read_columns(p, &["time", "velL", "velR"]))
        .transpose()?;
    let mut windows = Vec::new();
    for (chunk, samples) in imu
        .chunks_exact(window.max(2))
        .zip(vibration.chunks_exact(window.max(2)))
    {
        let (pc1, pc2) = principal_variances(samples);
        let (t0, t1) = (chunk[0][0], chunk[chunk.len() - 1][0]);
        let wheel_speed = wheels.as_ref().map(|w| {
            let inside: Vec<f64> = w
                .iter()
                .filter(|r| r[0] >= t0 && r[0] <= t1)
                .map(|r| (r[1].abs() + r[2].abs()) / 2.0)
                .collect();
            if inside.is_empty() {
                // Wheel speeds are slower than the window: take the nearest reading.
                w.iter()
                    .min_by(|a, b| (a[0] - t0).abs().total_cmp(&(b[0] - t0).abs()))
                    .map_or(0.0, |r| (r[1].abs() + r[2].abs()) / 2.0)
            } else {
                inside.iter().sum::<f64>() / inside.len() as f64
            }
        });
        let moving = wheel_speed.is_none_or(|s| s >= min_speed);
        windows.push(ImuWindow {
            t_start: t0,
            t_end: t1,
            sigma_pc1: pc1,
            sigma_pc2: pc2,
            wheel_speed,
            moving,
        });
    }
    let mut pc1: Vec<f64> = windows.iter().filter(|w| w.moving).map(|w| w.sigma_pc1).collect();
    let mut pc2: Vec<f64> = windows.iter().filter(|w| w.moving).map(|w| w.sigma_pc2).collect();
    let moving_windows = pc1.len();
    let (speeds, sigmas): (Vec<f64>, Vec<f64>) = windows
        .iter()
        .filter(|w| w.moving)
        .filter_map(|w| Some((w.wheel_speed?, w.sigma_pc1)))
        .unzip();
    Ok(ImuLabels {
        speed_exponent: terrapn_core::stats::log_log_slope(&speeds, &sigmas),
        median_pc1: terrapn_core::stats::median(&mut pc1),
        median_pc2: terrapn_core::stats::median(&mut pc2),
        moving_windows,
        windows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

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
            let Ok(entries) = std::fs::read_dir(base.join(surface)) else {
                continue;
            };
            let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
            files.sort();
            for imu in files.iter().filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("imu_"))
            }) {
                let name = imu
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().replace("imu_", "pro_"));
                out.push((imu.clone(), imu.with_file_name(name)));
            }
        }
        out
    }

    /// Median σ_PC1 of every run of a surface.
    fn medians(surface: &str, highpass_hz: f64) -> Vec<f64> {
        let opts = WindowOptions {
            window: 150,
            min_speed: 0.05,
            highpass_hz,
        };
        runs(surface)
            .iter()
            .map(|(imu, pro)| {
                let l = imu_labels(imu, Some(pro), opts).unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    l.moving_windows > 5,
                    "{}: only {} moving windows",
                    imu.display(),
                    l.moving_windows
                );
                l.median_pc1
            })
            .collect()
    }

    /// Lowest asphalt median over highest flooring median: above 1 when every run ranks them.
    fn separation(highpass_hz: f64) -> f64 {
        let (asphalt, flooring) = (medians("ASPHALT", highpass_hz), medians("FLOORING", highpass_hz));
        assert!(!asphalt.is_empty() && !flooring.is_empty());
        let lowest_asphalt = asphalt.iter().copied().fold(f64::INFINITY, f64::min);
        let highest_flooring = flooring.iter().copied().fold(0.0, f64::max);
        println!("high-pass {highpass_hz} Hz: asphalt {asphalt:?} flooring {flooring:?}");
        lowest_asphalt / highest_flooring
    }

    #[test]
    fn asphalt_shakes_a_husky_more_than_indoor_flooring_in_every_run_raw_and_as_vibration() {
        let raw = separation(0.0);
        assert!(raw > 1.0, "raw windows: separation {raw}");
        let config: terrapn_core::config::LabelsConfig =
            terrapn_core::config::load_toml(&root().join("config/labels.toml"))
                .unwrap_or_else(|e| panic!("{e}"));
        // The robot's labels use the configured high-pass: every real run must still rank. (The
        // separation itself is reported in docs/training.md, raw beside filtered.)
        let vibration = separation(config.vibration_highpass_hz);
        assert!(vibration > 1.0, "vibration separation {vibration} (raw {raw})");
    }
}
