//! The top speed the ground allows (beyond the paper, like nav2's speed filter): v_max · cos C,
//! floored at `ground_speed_floor` · v_max, where C is the costliest reading under either wheel track
//! over the distance the robot needs to stop from v_max (one period, then braking), along the course
//! it is on.
//!
//! Why: τ limits how fast the robot may speed up on costly ground, not how fast it may go there, and
//! a robot that met mud at full speed kept that speed and sank (the oracle itself, skirting mud with
//! one wheel in it, in 11 of the 42 generated layouts it failed). Why the course it is on and not
//! each candidate's: a limit per candidate priced speed by direction, and the speed critic then
//! preferred turning away at speed on cheap ground to driving on slowly; the robot orbited beside
//! the costly ground it had to cross. One limit for the whole window, like τ from the current
//! trajectory, only slows the robot down.
//!
//! Ground no layer knows sets no limit: the cost map prices unfamiliar ground, and no map at all
//! (the start, under the camera's blind zone) is not a reason to crawl.

use super::arcs::{curvature_arc, judged_curvature};
use super::candidates::read_tracks;
use super::params::DwaParams;
use super::request::PlanRequest;
use std::f64::consts::FRAC_PI_2;
use terrapn_core::geometry::Pose2;

/// The distance the robot needs to stop from v_max: one period at v_max, then braking at the
/// deceleration the planner counts on.
pub fn stopping_distance(p: &DwaParams) -> f64 {
    let braking = p.braking_decel().0.max(1e-6);
    p.v_max * p.period + p.v_max * p.v_max / (2.0 * braking)
}

/// The limit over the ground read under the (left, right) wheel tracks at each pose of `arc`: the
/// costliest reading within [`stopping_distance`] along it.
pub fn limit_over(arc: &[Pose2], tracks: &[[Option<f64>; 2]], p: &DwaParams) -> f64 {
    let reach = stopping_distance(p);
    let mut travelled = 0.0;
    let mut costliest: Option<f64> = None;
    for (k, readings) in tracks.iter().enumerate().take(arc.len()) {
        if k > 0 {
            let (a, b) = (&arc[k - 1], &arc[k]);
            travelled += (b.x - a.x).hypot(b.y - a.y);
            if travelled > reach + 1e-9 {
                break;
            }
        }
        for &cost in readings.iter().flatten() {
            costliest = Some(costliest.map_or(cost, |m| m.max(cost)));
        }
    }
    let Some(cost) = costliest else {
        return p.v_max;
    };
    let fraction = cost
        .clamp(0.0, FRAC_PI_2)
        .cos()
        .max(p.ground_speed_floor.clamp(0.0, 1.0));
    p.v_max * fraction
}

/// The limit for this cycle's window: the ground ahead on the robot's current course (the arc of
/// its measured (v, ω), judged like a candidate's), read at the measured speed.
pub fn window_limit(req: &PlanRequest, p: &DwaParams) -> f64 {
    let arc = curvature_arc(judged_curvature(req.v, req.omega, p), stopping_distance(p), p);
    let tracks = read_tracks(&arc, req.ground, req.v, p.track_half);
    limit_over(&arc, &tracks, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::dwa::tests::params;

    /// A straight arc with one reading per 0.15 m, as `params()` lays arcs out.
    fn straight(n: usize) -> Vec<Pose2> {
        (0..n).map(|i| Pose2::new(0.15 * i as f64, 0.0, 0.0)).collect()
    }

    #[test]
    fn the_limit_reads_the_costliest_wheel_within_the_stopping_distance() {
        // params(): v_max 0.6, period 0.1, braking 0.5 × 1.0 m/s²: the robot needs 0.6 × 0.1 + 0.36 / 1.0
        // = 0.42 m to stop from v_max, so the readings at 0, 0.15 and 0.30 m count, the one at 0.45 m not.
        let p = params();
        assert!((stopping_distance(&p) - 0.42).abs() < 1e-12);
        let arc = straight(16);
        let cheap = [Some(0.05), Some(0.05)];
        let mut tracks = vec![cheap; 16];
        tracks[2] = [Some(FRAC_PI_2), Some(0.05)];
        let mud_in_reach = limit_over(&arc, &tracks, &p);
        assert!(
            (mud_in_reach - 0.6 * 0.1).abs() < 1e-12,
            "{mud_in_reach}: the floor, 0.1 · v_max"
        );
        tracks[2] = cheap;
        tracks[3] = [Some(0.05), Some(FRAC_PI_2)];
        let mud_beyond = limit_over(&arc, &tracks, &p);
        assert!((mud_beyond - 0.6 * 0.05f64.cos()).abs() < 1e-12, "{mud_beyond}");
        tracks[0] = [None, Some(1.0)];
        let rough_under = limit_over(&arc, &tracks, &p);
        assert!((rough_under - 0.6 * 1.0f64.cos()).abs() < 1e-12, "{rough_under}");
        let unknown = limit_over(&arc, &[[None, None]; 16], &p);
        assert_eq!(unknown, 0.6, "no reading sets no limit");
    }
}
