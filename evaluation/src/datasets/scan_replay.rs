//! Planning on real scans (the `replay-scans` command): plan on every laser scan of a real CARMEN log toward a goal 3 m straight ahead,
//! with the robot's limits and footprint from config. The velocity the planner starts from is the
//! one it chose on the previous scan (from rest on the first).
//!
//! The commands are never executed (the log's robot drove its own path), so "collisions" here is a
//! check of each choice against the scan it was made on, by geometry the planner does not use: the
//! true footprint polygon along the path the choice commits the robot to (one period, then braking)
//! against the scan's surfaces, neighbouring returns joined into segments. The planner tests the
//! inflated footprint against the points alone, so a choice that slips between two returns of one
//! wall, or through the margin, counts here.

use crate::datasets::carmen::read_log;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_core::geometry::Pose2;
use terrapn_robot::FlatGround;
use terrapn_robot::{plan, DwaParams, Goal, Method, PlanRequest};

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
    /// Scans whose surfaces already cross the footprint where the log's robot stood (a smaller robot
    /// than ours fitted there): no command can be judged on them, so they are not counted as collisions.
    pub footprint_does_not_fit: usize,
    pub skipped_lines: usize,
}

pub fn replay(config: &ConfigSet, path: &Path, every: usize, method: Method) -> anyhow::Result<ReplayReport> {
    let (scans, skipped) = read_log(path)?;
    let mut params = DwaParams::new(&config.robot, &config.navigation);
    params.critics.surface.weight = 0.0;
    let (mut v, mut w) = (0.0, 0.0);
    let mut report = ReplayReport {
        scans: 0,
        collisions: 0,
        moving_fraction: 0.0,
        min_clearance_m: f64::INFINITY,
        no_trajectory: 0,
        footprint_does_not_fit: 0,
        skipped_lines: skipped,
    };
    let mut moving = 0usize;
    for scan in scans.iter().step_by(every.max(1)) {
        let points = scan_points(&scan.ranges);
        let walls = scan_segments(&scan.ranges);
        report.scans += 1;
        let fits = !footprint_crosses(&Pose2::default(), &params, &walls);
        report.footprint_does_not_fit += usize::from(!fits);
        let request = PlanRequest {
            method,
            v,
            omega: w,
            goal: Goal::at(GOAL_AHEAD_M, 0.0),
            points: &points,
            ground: &FlatGround,
            path: None,
        };
        match plan(&request, &params) {
            Some(c) => {
                let swept = stopping_path(c.v, c.omega, &params);
                if fits {
                    if swept.iter().any(|pose| footprint_crosses(pose, &params, &walls)) {
                        report.collisions += 1;
                    }
                    let clearance = swept
                        .iter()
                        .map(|pose| footprint_gap(pose, &params, &points))
                        .fold(f64::INFINITY, f64::min);
                    report.min_clearance_m = report.min_clearance_m.min(clearance);
                }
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

/// The poses the robot passes if it commands (v, ω) for one period and then brakes as the planner
/// counts on: the path its choice commits it to.
fn stopping_path(v: f64, omega: f64, p: &DwaParams) -> Vec<Pose2> {
    let braking =
        (v / (p.braking_fraction * p.accel_max)).max(omega.abs() / (p.braking_fraction * p.omega_accel_max));
    let t_stop = p.period + 0.5 * braking;
    (0..=20)
        .map(|k| Pose2::default().advance_arc(v, omega, t_stop * f64::from(k) / 20.0))
        .collect()
}

/// A straight piece of a scanned surface, between two returns.
type Segment = ((f64, f64), (f64, f64));

/// The scan as surfaces: segments between neighbouring returns less than 0.3 m apart (a wall between
/// two beams is still a wall, which the planner's point test does not know).
fn scan_segments(ranges: &[f32]) -> Vec<Segment> {
    let n = ranges.len().max(1);
    let step = std::f64::consts::PI / n as f64;
    let point = |i: usize| {
        let r = ranges[i];
        (r.is_finite() && r > 0.01 && r < NO_RETURN_M).then(|| {
            let a = -std::f64::consts::FRAC_PI_2 + (i as f64 + 0.5) * step;
            (f64::from(r) * a.cos(), f64::from(r) * a.sin())
        })
    };
    (1..ranges.len())
        .filter_map(|i| match (point(i - 1), point(i)) {
            (Some(a), Some(b)) if (a.0 - b.0).hypot(a.1 - b.1) < 0.3 => Some((a, b)),
            (Some(a), _) => Some((a, a)),
            _ => None,
        })
        .collect()
}

/// The true footprint's corners at `pose`, counter-clockwise.
fn corners(pose: &Pose2, p: &DwaParams) -> [(f64, f64); 4] {
    let (l, w) = (p.half_length, p.half_width);
    [(l, w), (-l, w), (-l, -w), (l, -w)].map(|(x, y)| pose.transform_point(x, y))
}

fn cross(o: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
}

fn segments_cross(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> bool {
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0) && !(d1 == 0.0 && d2 == 0.0 && d3 == 0.0 && d4 == 0.0)
}

/// Whether a scan surface enters the footprint polygon at `pose`: it crosses an edge, or lies inside.
fn footprint_crosses(pose: &Pose2, p: &DwaParams, walls: &[Segment]) -> bool {
    let c = corners(pose, p);
    let inside = |q: (f64, f64)| (0..4).all(|k| cross(c[k], c[(k + 1) % 4], q) >= 0.0);
    walls
        .iter()
        .any(|&(a, b)| inside(a) || inside(b) || (0..4).any(|k| segments_cross(a, b, c[k], c[(k + 1) % 4])))
}

/// Smallest gap between the true footprint at `pose` and any scan point (the closest point of the
/// rectangle, by clamping in its frame; negative never: inside reads 0).
fn footprint_gap(pose: &Pose2, p: &DwaParams, points: &[(f64, f64)]) -> f64 {
    points
        .iter()
        .map(|&(x, y)| {
            let (lx, ly) = pose.inverse_transform_point(x, y);
            let q = (
                lx.clamp(-p.half_length, p.half_length),
                ly.clamp(-p.half_width, p.half_width),
            );
            (lx - q.0).hypot(ly - q.1)
        })
        .fold(f64::INFINITY, f64::min)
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
        // A planner that stands still never collides: it must drive most of the time.
        assert!(r.moving_fraction > 0.8, "{r:?}");
    }

    #[test]
    fn the_independent_check_sees_a_wall_between_two_returns() {
        let config =
            ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")).expect("config");
        let p = DwaParams::new(&config.robot, &config.navigation);
        // A wall across x = front edge + 0.1, its two returns 1 m to either side: neither return is
        // near the footprint, the wall between them is.
        let x = p.half_length + 0.1;
        let wall = [((x, -1.0), (x, 1.0))];
        let ends = [(x, -1.0), (x, 1.0)];
        assert!(!footprint_crosses(&Pose2::default(), &p, &wall));
        let ahead = Pose2::new(0.15, 0.0, 0.0);
        assert!(footprint_crosses(&ahead, &p, &wall));
        assert!(footprint_gap(&ahead, &p, &ends) > 0.5);
        // Neighbouring returns of one wall are joined; returns of two far-apart objects are not.
        let mut ranges = vec![50.0f32; 180];
        ranges[90] = 2.0;
        ranges[91] = 2.01;
        ranges[120] = 5.0;
        let segments = scan_segments(&ranges);
        let joined = segments.iter().filter(|(a, b)| a != b).count();
        assert_eq!(joined, 1, "{segments:?}");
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
