//! IMU labels from a real recording in the BorealTC format: `imu_XX.csv` (`time,wx,wy,wz,ax,ay,az`,
//! 100 Hz) and optionally `pro_XX.csv` (`time,curL,curR,velL,velR`, wheel speeds in m/s).

use super::pca::{principal_variances, ImuVector};
use super::LabelError;
use std::path::Path;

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

/// Non-overlapping windows of `window` IMU samples. A window is "moving" when the mean wheel speed
/// over its time span reaches `min_speed`; without wheel speeds every window counts as moving.
pub fn imu_labels(
    imu_csv: &Path,
    wheel_csv: Option<&Path>,
    window: usize,
    min_speed: f64,
) -> Result<ImuLabels, LabelError> {
    let imu = read_columns(imu_csv, &["time", "ax", "ay", "az", "wx", "wy", "wz"])?;
    let wheels = wheel_csv
        .map(|p| read_columns(p, &["time", "velL", "velR"]))
        .transpose()?;
    let mut windows = Vec::new();
    for chunk in imu.chunks_exact(window.max(2)) {
        let samples: Vec<ImuVector> = chunk
            .iter()
            .map(|r| [r[1], r[2], r[3], r[4], r[5], r[6]])
            .collect();
        let (pc1, pc2) = principal_variances(&samples);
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
    Ok(ImuLabels {
        median_pc1: crate::commands::median(&mut pc1),
        median_pc2: crate::commands::median(&mut pc2),
        moving_windows,
        windows,
    })
}
