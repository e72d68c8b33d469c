//! Plain DWA (the paper's G1 = α·head + β·dist + γ·vel) over exact unicycle arcs, with the robot's
//! rectangular footprint checked against every lidar point.
//!
//! Normalisation, so the paper's weights mean the same at any speed: `head` is 1 − |heading error|/π of
//! the trajectory's end point toward the goal direction, `dist` is the clearance along the trajectory
//! divided by `max_clearance` (capped at 1), `vel` is v / v_max. All three lie in [0, 1].

use terrapn_core::config::{NavigationConfig, RobotConfig};
use terrapn_core::geometry::{normalize_angle, Pose2};

/// The robot limits and sampling a DWA needs.
#[derive(Debug, Clone)]
pub struct DwaParams {
    pub v_max: f64,
    pub omega_max: f64,
    pub accel_max: f64,
    pub omega_accel_max: f64,
    pub half_length: f64,
    pub half_width: f64,
    pub margin: f64,
    pub s_num: u32,
    pub dt: f64,
    pub v_samples: u32,
    pub omega_samples: u32,
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    /// Time over which a command must be reachable (the control period).
    pub period: f64,
    /// Clearance at which `dist` saturates (m).
    pub max_clearance: f64,
}

impl DwaParams {
    pub fn new(robot: &RobotConfig, nav: &NavigationConfig) -> Self {
        Self {
            v_max: robot.v_max,
            omega_max: robot.omega_max,
            accel_max: robot.accel_max,
            omega_accel_max: robot.omega_accel_max,
            half_length: robot.footprint.length / 2.0,
            half_width: robot.footprint.width / 2.0,
            margin: nav.safety_margin,
            s_num: nav.s_num,
            dt: nav.dt,
            v_samples: nav.v_samples,
            omega_samples: nav.omega_samples,
            alpha: nav.alpha,
            beta: nav.beta,
            gamma: nav.gamma,
            period: 1.0 / nav.control_rate_hz,
            max_clearance: 2.0,
        }
    }
}

/// The trajectory of (v, ω): s_num + 1 poses from the robot's origin, Δt apart, on the exact arc.
pub fn rollout(v: f64, omega: f64, s_num: u32, dt: f64) -> Vec<Pose2> {
    (0..=s_num)
        .map(|i| Pose2::default().advance_arc(v, omega, f64::from(i) * dt))
        .collect()
}

/// Smallest distance from scan points (robot frame) to the inflated footprint along a trajectory;
/// negative when a point is inside.
pub fn trajectory_clearance(traj: &[Pose2], points: &[(f64, f64)], p: &DwaParams) -> f64 {
    let (hl, hw) = (p.half_length + p.margin, p.half_width + p.margin);
    let mut best = f64::INFINITY;
    for pose in traj {
        for &(x, y) in points {
            let (lx, ly) = pose.inverse_transform_point(x, y);
            let dx = lx.abs() - hl;
            let dy = ly.abs() - hw;
            let d = if dx <= 0.0 && dy <= 0.0 {
                dx.max(dy)
            } else {
                dx.max(0.0).hypot(dy.max(0.0))
            };
            best = best.min(d);
        }
    }
    best
}

/// The dynamic window around the current velocity, intersected with the limits.
pub fn dynamic_window(v: f64, omega: f64, p: &DwaParams) -> ((f64, f64), (f64, f64)) {
    let v_lo = (v - p.accel_max * p.period).max(0.0);
    let v_hi = (v + p.accel_max * p.period).min(p.v_max);
    let w_lo = (omega - p.omega_accel_max * p.period).max(-p.omega_max);
    let w_hi = (omega + p.omega_accel_max * p.period).min(p.omega_max);
    ((v_lo, v_hi.max(v_lo)), (w_lo, w_hi.max(w_lo)))
}

/// Evenly spaced samples of [lo, hi] (just `lo` when the interval is empty).
pub fn samples(lo: f64, hi: f64, n: u32) -> Vec<f64> {
    if hi - lo < 1e-12 || n < 2 {
        return vec![lo];
    }
    (0..n)
        .map(|i| lo + (hi - lo) * f64::from(i) / f64::from(n - 1))
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    pub v: f64,
    pub omega: f64,
    pub score: f64,
    pub clearance: f64,
}

/// Best collision-free (v, ω) toward `goal_direction` (radians in the robot frame); `None` when every
/// sample collides (the caller should stop).
pub fn plan(v: f64, omega: f64, goal_direction: f64, points: &[(f64, f64)], p: &DwaParams) -> Option<Choice> {
    let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window(v, omega, p);
    let mut best: Option<Choice> = None;
    for &cv in &samples(v_lo, v_hi, p.v_samples) {
        for &cw in &samples(w_lo, w_hi, p.omega_samples) {
            let traj = rollout(cv, cw, p.s_num, p.dt);
            let clearance = trajectory_clearance(&traj, points, p);
            if clearance <= 0.0 {
                continue;
            }
            let end = traj.last().copied().unwrap_or_default();
            let heading_error = normalize_angle(goal_direction - end.theta).abs();
            let head = 1.0 - heading_error / std::f64::consts::PI;
            let dist = (clearance / p.max_clearance).min(1.0);
            let vel = cv / p.v_max;
            let score = p.alpha * head + p.beta * dist + p.gamma * vel;
            if best.is_none_or(|b| score > b.score) {
                best = Some(Choice {
                    v: cv,
                    omega: cw,
                    score,
                    clearance,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> DwaParams {
        DwaParams {
            v_max: 0.6,
            omega_max: 1.0,
            accel_max: 1.0,
            omega_accel_max: 2.0,
            half_length: 0.495,
            half_width: 0.335,
            margin: 0.05,
            s_num: 15,
            dt: 0.1,
            v_samples: 11,
            omega_samples: 21,
            alpha: 2.4,
            beta: 3.2,
            gamma: 0.1,
            period: 0.1,
            max_clearance: 2.0,
        }
    }

    #[test]
    fn dynamic_window_is_reachable_in_one_period() {
        let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window(0.3, 0.0, &params());
        assert!((v_lo - 0.2).abs() < 1e-12 && (v_hi - 0.4).abs() < 1e-12);
        assert!((w_lo + 0.2).abs() < 1e-12 && (w_hi - 0.2).abs() < 1e-12);
        let ((v_lo, _), (_, w_hi)) = dynamic_window(0.0, 0.95, &params());
        assert_eq!(v_lo, 0.0);
        assert_eq!(w_hi, 1.0);
    }

    #[test]
    fn rollout_follows_the_arc() {
        let t = rollout(0.5, 0.0, 15, 0.1);
        assert_eq!(t.len(), 16);
        assert!((t[15].x - 0.75).abs() < 1e-12 && t[15].y.abs() < 1e-12);
        assert_eq!(samples(0.0, 1.0, 5), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    }

    #[test]
    fn a_wall_ahead_is_avoided() {
        let wall: Vec<(f64, f64)> = (-20..=20).map(|i| (1.2, f64::from(i) * 0.05)).collect();
        let c = plan(0.4, 0.0, 0.0, &wall, &params()).expect("some escape");
        let traj = rollout(c.v, c.omega, 15, 0.1);
        assert!(trajectory_clearance(&traj, &wall, &params()) > 0.0);
        assert!(c.v < 0.4 || c.omega.abs() > 0.0);
    }
}
