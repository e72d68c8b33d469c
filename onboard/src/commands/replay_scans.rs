//! `replay-scans`: plan on every laser scan of a real CARMEN log toward a goal 3 m straight ahead,
//! with the robot's limits and footprint from config. The velocity the planner starts from is the
//! one it chose on the previous scan (from rest on the first).

use crate::cli::ReplayScansArgs;
use crate::labels::carmen::read_log;
use crate::navigation::dwa::{plan_with, rollout, trajectory_clearance, DwaParams, FlatGround, Goal, Method};
use std::path::Path;
use terrapn_core::config::ConfigSet;

/// CARMEN FLASER: ranges over 180° from −90°, one per reading; longer ranges are "no return".
const NO_RETURN_M: f32 = 40.0;
/// The goal: this far straight ahead of every scan.
const GOAL_AHEAD_M: f64 = 3.0;

pub fn scan_points(ranges: &[f32]) -> Vec<(f64, f64)> {
    let n = ranges.len().max(1);
    let step = std::f64::consts::PI / n as f64;
    ranges
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_finite() && **r > 0.01 && **r < NO_RETURN_M)
        .map(|(i, &r)| {
            let a = -std::f64::consts::FRAC_PI_2 + (i as f64 + 0.5) * step;
            (f64::from(r) * a.cos(), f64::from(r) * a.sin())
        })
        .collect()
}

#[derive(Debug, serde::Serialize)]
pub struct ReplayReport {
    pub scans: usize,
    pub collisions: usize,
    pub moving_fraction: f64,
    pub min_clearance_m: f64,
    /// Scans on which every candidate collided (the robot stops).
    pub no_trajectory: usize,
    pub skipped_lines: usize,
}

pub fn replay(config: &ConfigSet, path: &Path, every: usize, method: Method) -> anyhow::Result<ReplayReport> {
    let (scans, skipped) = read_log(path)?;
    let mut params = DwaParams::new(&config.robot, &config.navigation);
    let footprint_only = DwaParams {
        margin: 0.0,
        ..params.clone()
    };
    params.delta = 0.0;
    let (mut v, mut w) = (0.0, 0.0);
    let mut report = ReplayReport {
        scans: 0,
        collisions: 0,
        moving_fraction: 0.0,
        min_clearance_m: f64::INFINITY,
        no_trajectory: 0,
        skipped_lines: skipped,
    };
    let mut moving = 0usize;
    for scan in scans.iter().step_by(every.max(1)) {
        let points = scan_points(&scan.ranges);
        report.scans += 1;
        match plan_with(
            method,
            v,
            w,
            Goal {
                direction: 0.0,
                distance: GOAL_AHEAD_M,
            },
            &points,
            &FlatGround,
            0.0,
            &params,
        ) {
            Some(c) => {
                let traj = rollout(c.v, c.omega, params.s_num, params.dt);
                let clearance = trajectory_clearance(&traj, &points, &footprint_only);
                if clearance <= 0.0 {
                    report.collisions += 1;
                }
                report.min_clearance_m = report.min_clearance_m.min(clearance);
                if c.v > 1e-3 {
                    moving += 1;
                }
                (v, w) = (c.v, c.omega);
            }
            None => {
                report.no_trajectory += 1;
                (v, w) = (0.0, 0.0);
            }
        }
    }
    report.moving_fraction = moving as f64 / report.scans.max(1) as f64;
    Ok(report)
}

pub fn run(config_dir: &Path, args: ReplayScansArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let method = args
        .method
        .parse::<Method>()
        .map_err(|e| anyhow::anyhow!("--method: {e}"))?;
    let report = replay(&config, &args.carmen, args.every, method)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chosen_trajectories_never_touch_a_real_scan() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let config = ConfigSet::load(&dir.join("config")).expect("config");
        let log = dir.join("fixtures/lidar-carmen/intel-corrected.log.gz");
        let r = replay(&config, &log, 5, Method::Dwa).expect("replay");
        assert!(r.scans > 150, "{r:?}");
        assert_eq!(r.collisions, 0, "{r:?}");
        assert!(r.min_clearance_m > 0.0);
    }

    #[test]
    fn a_scan_straight_ahead_lies_on_the_x_axis() {
        let mut ranges = vec![50.0f32; 180];
        ranges[90] = 2.0;
        let p = scan_points(&ranges);
        assert_eq!(p.len(), 1);
        assert!((p[0].0 - 2.0).abs() < 1e-3 && p[0].1.abs() < 0.02);
    }
}
