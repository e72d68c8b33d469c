//! The ground each candidate is judged on, as geometry: the arc of its (floored) curvature at a
//! fixed length, or for a turn on the spot the straight line from the heading it turns to, and the
//! time-sampled trajectory the heading critic reads. Judging ground this way, not along where a
//! slow candidate would be after the horizon, keeps "not moving" from looking cheap or clear.

use super::obstacles::{ObstacleField, FREE_DISTANCE_STEP};
use super::params::DwaParams;
use terrapn_core::geometry::Pose2;

/// Curvature of the arc a candidate is judged on: ω / v, with v floored at half of v_max, so
/// slowing down is no cheaper way to turn toward good ground, or away from an obstacle, than turning.
pub fn judged_curvature(v: f64, omega: f64, p: &DwaParams) -> f64 {
    omega / v.max(0.5 * p.v_max)
}

/// The ground a candidate is judged on: the arc of its curvature ([`judged_curvature`]) over
/// [`DwaParams::arc_length`], cut at `limit` metres (the goal: ground beyond it is never driven on).
/// Judging the time-sampled trajectory instead would let a slow or stopped candidate avoid costly
/// ground by not moving.
pub fn curvature_arc(kappa: f64, limit: f64, p: &DwaParams) -> Vec<Pose2> {
    let length = p.arc_length();
    let step = length / f64::from(p.s_num.max(1));
    let mut arc = vec![Pose2::default()];
    for i in 1..=p.s_num {
        let s = f64::from(i) * step;
        if s > limit {
            break;
        }
        arc.push(Pose2::default().advance_arc(1.0, kappa, s));
    }
    arc
}

/// Whether (v, ω) turns on the spot.
pub fn turns_in_place(v: f64, omega: f64) -> bool {
    v.abs() < 1e-9 && omega.abs() > 1e-9
}

/// Whether the way straight ahead is blocked within half the clearance horizon. Then a candidate
/// that turns on the spot is judged by the heading it turns to ([`turned_ground_arc`]): judged on
/// a forward arc it never drives, blocked like every other, it scored no better than standing, and
/// the robot stood nose-on to a wall with a free way beside it. In the open it keeps the forward
/// arc's judgement, which does not credit turning on the spot over driving round.
pub fn boxed_in(obstacles: &ObstacleField, p: &DwaParams) -> bool {
    obstacles.free_distance(0.0, p.clearance_horizon, FREE_DISTANCE_STEP) < 0.5 * p.clearance_horizon
}

/// The heading (rad) a candidate turning on the spot at ω reaches over the trajectory's duration.
pub fn turned_heading(omega: f64, p: &DwaParams) -> f64 {
    omega * f64::from(p.s_num) * p.dt
}

/// The ground a turn on the spot leads to: a straight line of [`DwaParams::arc_length`] from the
/// robot at the heading it turns to, cut at `limit` metres.
pub fn turned_ground_arc(heading: f64, limit: f64, p: &DwaParams) -> Vec<Pose2> {
    let start = Pose2::new(0.0, 0.0, heading);
    let step = p.arc_length() / f64::from(p.s_num.max(1));
    let mut arc = vec![start];
    for i in 1..=p.s_num {
        let s = f64::from(i) * step;
        if s > limit {
            break;
        }
        arc.push(start.advance_arc(1.0, 0.0, s));
    }
    arc
}

/// The trajectory of (v, ω): s_num + 1 poses from the robot's origin, Δt apart, on the exact arc.
pub fn rollout(v: f64, omega: f64, s_num: u32, dt: f64) -> Vec<Pose2> {
    (0..=s_num)
        .map(|i| Pose2::default().advance_arc(v, omega, f64::from(i) * dt))
        .collect()
}
