//! Odometry-error labels from a real CARMEN log: `FLASER` lines carry the scan-matched pose, `ODOM`
//! lines the raw wheel odometry. Each consecutive pair of laser scans is one interval; the odometry at a
//! scan is the last `ODOM` line before it in the file (file order, because some logs print timestamps
//! with too few digits to align by time).

use super::LabelError;
use std::io::BufRead;
use std::path::Path;
use terrapn_core::geometry::Pose2;
use terrapn_robot::odometry_error;

#[derive(Debug, serde::Serialize)]
pub struct OdometryLabels {
    pub intervals: usize,
    pub median_abs_d_error: f64,
    pub median_abs_theta_error: f64,
    pub mean_d_error: f64,
}

/// A laser scan of a CARMEN log with its scan-matched pose and the raw odometry at that moment.
#[derive(Debug, Clone)]
pub struct CarmenScan {
    pub ranges: Vec<f32>,
    pub pose: Pose2,
    pub odom: Option<Pose2>,
}

/// Read a CARMEN log (plain or gzip). Malformed lines are skipped and counted.
pub fn read_log(path: &Path) -> Result<(Vec<CarmenScan>, usize), LabelError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| LabelError::Input {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    let reader: Box<dyn BufRead> = if path.extension().is_some_and(|e| e == "gz") {
        Box::new(std::io::BufReader::new(flate2::read::GzDecoder::new(f)))
    } else {
        Box::new(std::io::BufReader::new(f))
    };
    let mut scans = Vec::new();
    let mut odom = None;
    let mut skipped = 0;
    for line in reader.lines() {
        let line = line.map_err(|e| LabelError::Input {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("ODOM") => {
                let v: Vec<f64> = it.take(3).filter_map(|x| x.parse().ok()).collect();
                if v.len() == 3 && v.iter().all(|x| x.is_finite()) {
                    odom = Some(Pose2::new(v[0], v[1], v[2]));
                } else {
                    skipped += 1;
                }
            }
            Some("FLASER") => {
                let rest: Vec<&str> = it.collect();
                let n = rest.first().and_then(|n| n.parse::<usize>().ok());
                let parsed = n.filter(|&n| n <= 10_000 && rest.len() >= n + 4).and_then(|n| {
                    let ranges: Option<Vec<f32>> = rest[1..=n].iter().map(|r| r.parse().ok()).collect();
                    let p: Option<Vec<f64>> = rest[n + 1..n + 4].iter().map(|r| r.parse().ok()).collect();
                    Some((ranges?, p?))
                });
                match parsed {
                    Some((ranges, p)) if p.iter().all(|x| x.is_finite()) => scans.push(CarmenScan {
                        ranges,
                        pose: Pose2::new(p[0], p[1], p[2]),
                        odom,
                    }),
                    _ => skipped += 1,
                }
            }
            _ => {}
        }
    }
    Ok((scans, skipped))
}

pub fn odometry_labels(path: &Path) -> Result<OdometryLabels, LabelError> {
    let (scans, _) = read_log(path)?;
    let mut d = Vec::new();
    let mut t = Vec::new();
    let mut sum = 0.0;
    for w in scans.windows(2) {
        if let (Some(o0), Some(o1)) = (w[0].odom, w[1].odom) {
            let (de, te) = odometry_error((w[0].pose, w[1].pose), (o0, o1));
            sum += de;
            d.push(de.abs());
            t.push(te.abs());
        }
    }
    if d.is_empty() {
        return Err(LabelError::Input {
            file: path.display().to_string(),
            reason: "no pair of laser scans with odometry".into(),
        });
    }
    let n = d.len();
    Ok(OdometryLabels {
        intervals: n,
        median_abs_d_error: terrapn_core::stats::median(&mut d),
        median_abs_theta_error: terrapn_core::stats::median(&mut t),
        mean_d_error: sum / n as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carmen_odometry_errors_are_small_but_not_zero() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut logs = vec![root.join("fixtures/lidar-carmen/intel-corrected.log.gz")];
        if let Ok(entries) = std::fs::read_dir(root.join("../shared/data/lidar-carmen")) {
            logs.extend(
                entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.to_string_lossy().ends_with(".log.gz")),
            );
        }
        for log in logs {
            let l = odometry_labels(&log).unwrap_or_else(|e| panic!("{e}"));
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
