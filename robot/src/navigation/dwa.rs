//! DWA over exact unicycle arcs: plain DWA (the paper's G1 = α·head + β·dist + γ·vel, fixed
//! acceleration limits) and TerraPN (Algorithm 1: G2 = G1 − δ·sur, acceleration limits scaled by
//! τ = cos C̄) from the same loop. The scoring terms are critics ([`super::critics`]), each candidate's
//! geometry is worked out once per cycle ([`super::candidates`]); this file is the window and the
//! choice.
//!
//! A candidate is admissible when the robot, commanding it for one period and then braking, stops
//! before its footprint touches a scan point (Fox et al. 1997), not when its whole time-sampled
//! trajectory is clear: that made standing still the only way to be "safe" near any obstacle.

use super::candidates::Candidates;
use super::critics::{self, surface, Candidate, Scene};
use super::ground::{FlatGround, GroundCost};
use super::ground_speed;
use std::f64::consts::FRAC_PI_2;
use terrapn_core::geometry::Pose2;

// The planner's vocabulary, where its callers have always found it.
pub use super::arcs::rollout;
pub use super::goal::Goal;
pub use super::method::Method;
pub use super::params::DwaParams;
pub use super::request::PlanRequest;

/// Mean cost of trajectory points `traj[from..]` (unknown points cost `out_of_image`).
fn mean_cost(traj: &[Pose2], from: usize, v: f64, ground: &dyn GroundCost, out_of_image: f64) -> f64 {
    let part = &traj[from.min(traj.len().saturating_sub(1))..];
    let sum: f64 = part
        .iter()
        .map(|p| ground.cost(p.x, p.y, v).unwrap_or(out_of_image))
        .sum();
    sum / part.len().max(1) as f64
}

/// τ = cos(C̄), C̄ the mean cost over the second half of the current trajectory; in [tau_min, 1].
pub fn tau(v: f64, omega: f64, ground: &dyn GroundCost, p: &DwaParams) -> f64 {
    let traj = rollout(v, omega, p.s_num, p.dt);
    let c_bar = mean_cost(&traj, traj.len() / 2, v, ground, p.out_of_image_cost).clamp(0.0, FRAC_PI_2);
    c_bar.cos().clamp(p.tau_min.clamp(0.0, 1.0), 1.0)
}

/// The dynamic window with the upper acceleration limits scaled by τ: speeding up (in v, or in |ω|)
/// is limited to τ·v̇_max and τ·ω̇_max; slowing down never is.
pub fn dynamic_window_scaled(v: f64, omega: f64, tau: f64, p: &DwaParams) -> ((f64, f64), (f64, f64)) {
    let tau = tau.clamp(0.0, 1.0);
    let (dv, dw) = (p.accel_max * p.period, p.omega_accel_max * p.period);
    let v_lo = (v - dv).max(0.0);
    let v_hi = (v + tau * dv).min(p.v_max).max(v_lo);
    // Toward zero |ω| falls (free); past zero, or away from it, |ω| grows (scaled).
    let (w_lo, w_hi) = if omega >= 0.0 {
        ((omega - dw).max(-tau * dw), omega + tau * dw)
    } else {
        (omega - tau * dw, (omega + dw).min(tau * dw))
    };
    let w_lo = w_lo.max(-p.omega_max);
    let w_hi = w_hi.min(p.omega_max).max(w_lo);
    ((v_lo.min(p.v_max), v_hi), (w_lo, w_hi))
}

/// The dynamic window around the current velocity, intersected with the limits (plain DWA: τ = 1).
/// The planner calls the scaled form; this is the tests' plain-DWA reference.
#[cfg(test)]
pub fn dynamic_window(v: f64, omega: f64, p: &DwaParams) -> ((f64, f64), (f64, f64)) {
    dynamic_window_scaled(v, omega, 1.0, p)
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
    /// Free distance along the chosen arc (m).
    pub free_distance: f64,
    /// Normalised surface term of the chosen trajectory, in [0, 1].
    pub sur: f64,
    /// τ the window was scaled with (1 for plain DWA).
    pub tau: f64,
}

/// Best admissible (v, ω) toward `goal_direction` (radians in the robot frame) with plain DWA on flat
/// ground and no global layer; `None` when no sample is admissible (the caller should stop).
pub fn plan_dwa(
    v: f64,
    omega: f64,
    goal_direction: f64,
    points: &[(f64, f64)],
    p: &DwaParams,
) -> Option<Choice> {
    plan(
        &PlanRequest {
            method: Method::Dwa,
            v,
            omega,
            goal: Goal::toward(goal_direction),
            points,
            ground: &FlatGround,
            path: None,
        },
        p,
    )
}

/// Algorithm 1 for the request's method: τ from the current trajectory's ground (TerraPN), then
/// [`plan_in_window`].
pub fn plan(req: &PlanRequest, p: &DwaParams) -> Option<Choice> {
    plan_in_window(req, window_tau(req, p), p)
}

/// The τ the method scales its window with: TerraPN's from the current trajectory's ground, 1 for
/// plain DWA.
fn window_tau(req: &PlanRequest, p: &DwaParams) -> f64 {
    match req.method {
        Method::Terrapn => tau(req.v, req.omega, req.ground, p),
        Method::Dwa => 1.0,
    }
}

/// The top speed near the goal: within `goal_slowdown_m` it falls with the distance (to a quarter of
/// v_max), so the robot can turn tightly enough to stop on the goal instead of circling it.
pub fn approach_speed(goal: &Goal, p: &DwaParams) -> f64 {
    if p.goal_slowdown_m > 0.0 {
        p.v_max * (goal.distance / p.goal_slowdown_m).clamp(0.25, 1.0)
    } else {
        p.v_max
    }
}

/// One candidate as the critics saw it: what [`explain_in_window`] reports for the best few.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScoredCandidate {
    pub v: f64,
    pub omega: f64,
    /// The weighted sum the planner maximises.
    pub total: f64,
    /// Each critic's name, its unweighted score in [0, 1] and its weight.
    pub critics: Vec<(&'static str, f64, f64)>,
    pub free_distance: f64,
}

/// Score every admissible candidate of the window at `tau`, handing each to `visit` with the
/// critics' unweighted scores (in [`critics::critics_for`]'s order) and the weighted total. The
/// planner and its explanation share this loop, so what is explained is what was planned. Returns
/// the critics' names and weights.
fn score_window(
    req: &PlanRequest,
    tau: f64,
    p: &DwaParams,
    mut visit: impl FnMut(Candidate, &[f64], f64),
) -> Vec<(&'static str, f64)> {
    let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window_scaled(req.v, req.omega, tau, p);
    let v_hi = v_hi.min(approach_speed(&req.goal, p).max(v_lo));
    // Slowing down is never limited: the window keeps its slowest speed whatever the ground.
    let v_hi = if p.ground_speed_limit {
        v_hi.min(ground_speed::window_limit(req, p).max(v_lo))
    } else {
        v_hi
    };
    let scene = Scene {
        goal: req.goal,
        points: req.points,
        path: req.path,
    };
    let mut critics = critics::critics_for(req.method, &p.critics);
    for c in &mut critics {
        c.critic.prepare(&scene);
    }
    let mut candidates = Candidates::new(req, p);
    let mut scores = vec![0.0; critics.len()];
    for &cv in &samples(v_lo, v_hi, p.v_samples) {
        for &cw in &samples(w_lo, w_hi, p.omega_samples) {
            let Some(candidate) = candidates.candidate(cv, cw) else {
                continue;
            };
            for (s, c) in scores.iter_mut().zip(&mut critics) {
                *s = c.critic.score(&candidate);
            }
            let total = scores.iter().zip(&critics).map(|(s, c)| c.weight * s).sum();
            visit(candidate, &scores, total);
        }
    }
    critics.iter().map(|c| (c.critic.name(), c.weight)).collect()
}

/// V_s ∩ V_a ∩ V_d' at a given τ (the window is what the lemma's comparison holds fixed): the limits,
/// the admissible candidates, the (τ-scaled for TerraPN) dynamic window; the best by the method's
/// critics. `sur` is reported for both methods, so the two can be compared: the mean of the
/// winner's track ground, which the candidate already carries.
pub fn plan_in_window(req: &PlanRequest, tau: f64, p: &DwaParams) -> Option<Choice> {
    let mut best: Option<(Candidate, f64)> = None;
    score_window(req, tau, p, |candidate, _, total| {
        if best.as_ref().is_none_or(|(_, b)| total > *b) {
            best = Some((candidate, total));
        }
    });
    best.map(|(c, score)| Choice {
        v: c.v,
        omega: c.omega,
        score,
        free_distance: c.free_distance,
        sur: surface::sur(&c.tracks, p.critics.surface.unknown_cost),
        tau,
    })
}

/// The `k` best candidates of the window with every critic's score: why the planner chose what it
/// chose (a robot standing still beside an obstacle says which critic held it there).
pub fn explain_in_window(req: &PlanRequest, tau: f64, p: &DwaParams, k: usize) -> Vec<ScoredCandidate> {
    let mut all: Vec<(Candidate, Vec<f64>, f64)> = Vec::new();
    let critics = score_window(req, tau, p, |c, scores, total| {
        all.push((c, scores.to_vec(), total))
    });
    all.sort_by(|a, b| b.2.total_cmp(&a.2));
    all.into_iter()
        .take(k)
        .map(|(c, scores, total)| ScoredCandidate {
            v: c.v,
            omega: c.omega,
            total,
            critics: critics
                .iter()
                .zip(scores)
                .map(|(&(name, weight), s)| (name, s, weight))
                .collect(),
            free_distance: c.free_distance,
        })
        .collect()
}

/// [`explain_in_window`] at the window [`plan`] would use.
pub fn explain(req: &PlanRequest, p: &DwaParams, k: usize) -> Vec<ScoredCandidate> {
    explain_in_window(req, window_tau(req, p), p, k)
}

#[cfg(test)]
pub(crate) mod tests;
