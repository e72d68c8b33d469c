//! DWA over exact unicycle arcs: plain DWA (the paper's G1 = α·head + β·dist + γ·vel, fixed
//! acceleration limits) and TerraPN (Algorithm 1: G2 = G1 − δ·sur, acceleration limits scaled by
//! τ = cos C̄) from the same loop. The scoring terms are critics ([`super::critics`]); this file is the
//! window, the candidates and the choice.
//!
//! A candidate is admissible when the robot, commanding it for one period and then braking, stops
//! before its footprint touches a scan point (Fox et al. 1997), not when its whole time-sampled
//! trajectory is clear: that made standing still the only way to be "safe" near any obstacle.

use super::critics::{self, surface, Candidate, CostToGo, Scene};
use super::ground::{FlatGround, GroundCost};
use super::obstacles::{Footprint, ObstacleField};
use std::f64::consts::FRAC_PI_2;
use terrapn_core::config::{NavigationConfig, RobotConfig};
use terrapn_core::geometry::Pose2;

/// The robot limits, sampling and critic weights of the planner: every number it uses.
#[derive(Debug, Clone)]
pub struct DwaParams {
    pub v_max: f64,
    pub omega_max: f64,
    pub accel_max: f64,
    pub omega_accel_max: f64,
    pub half_length: f64,
    pub half_width: f64,
    /// Half the distance between the wheel tracks (m): `sur` is read under each.
    pub track_half: f64,
    pub margin: f64,
    pub s_num: u32,
    pub dt: f64,
    pub v_samples: u32,
    pub omega_samples: u32,
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    /// Weight δ of `sur` (TerraPN only).
    pub delta: f64,
    /// Weight of the path-to-goal critic.
    pub path_weight: f64,
    /// How far along the global layer's route the heading critic aims (m; 0: at the goal).
    pub heading_lookahead: f64,
    /// The global layer's unknown-ground cost (rad), for the arc's own cost.
    pub path_unknown_cost: f64,
    /// Time over which a command must be reachable (the control period).
    pub period: f64,
    /// Free distance along an arc at which `dist` saturates (m).
    pub clearance_horizon: f64,
    /// Extra growth of the footprint for the second half of `dist` (m).
    pub clearance_buffer: f64,
    /// Braking the admissibility test counts on, as a fraction of the acceleration limits.
    pub braking_fraction: f64,
    /// Cost of ground no layer knows, in [0, π/2].
    pub out_of_image_cost: f64,
    /// Score each candidate's ground at its own speed (beyond the paper).
    pub velocity_conditioned: bool,
    /// Smallest τ: at τ = 0 a robot standing on costly ground could never start again.
    pub tau_min: f64,
    /// Within this distance of the goal the top speed falls with the distance (m).
    pub goal_slowdown_m: f64,
}

/// Where the goal is, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Bearing (rad) the heading critic aims at: the goal's, or that of a point along the route to it
    /// ([`super::navigator::Navigator::plan`]).
    pub direction: f64,
    /// Distance (m); `f64::INFINITY` for a direction only.
    pub distance: f64,
}

impl Goal {
    pub fn toward(direction: f64) -> Self {
        Self {
            direction,
            distance: f64::INFINITY,
        }
    }

    /// The goal at robot-frame point (x, y).
    pub fn at(x: f64, y: f64) -> Self {
        Self {
            direction: y.atan2(x),
            distance: x.hypot(y),
        }
    }
}

/// Which planner: TerraPN (G2, τ-scaled window) or plain DWA (G1, δ = 0, fixed limits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Terrapn,
    Dwa,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "terrapn" => Ok(Self::Terrapn),
            "dwa" => Ok(Self::Dwa),
            other => Err(format!("unknown method `{other}` (terrapn or dwa)")),
        }
    }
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
            track_half: robot.track_width / 2.0,
            margin: nav.safety_margin,
            s_num: nav.s_num,
            dt: nav.dt,
            v_samples: nav.v_samples,
            omega_samples: nav.omega_samples,
            alpha: nav.alpha,
            beta: nav.beta,
            gamma: nav.gamma,
            delta: nav.delta,
            path_weight: nav.path_weight,
            heading_lookahead: nav.heading_lookahead_m,
            path_unknown_cost: nav.rolling_map.unknown_cost,
            period: 1.0 / nav.control_rate_hz,
            clearance_horizon: nav.clearance_horizon_m,
            clearance_buffer: nav.clearance_buffer_m,
            braking_fraction: nav.braking_fraction,
            out_of_image_cost: nav.out_of_image_cost,
            velocity_conditioned: nav.velocity_conditioned_cost,
            tau_min: nav.tau_min,
            goal_slowdown_m: nav.goal_slowdown_m,
        }
    }

    /// The footprint inflated by the safety margin.
    pub fn footprint(&self) -> Footprint {
        Footprint {
            half_length: self.half_length + self.margin,
            half_width: self.half_width + self.margin,
        }
    }

    /// The braking (linear, angular) the admissibility test counts on: `braking_fraction` of the
    /// acceleration limits. One place, so the planner and the back-up recovery judge alike.
    pub fn braking_decel(&self) -> (f64, f64) {
        (
            self.braking_fraction * self.accel_max,
            self.braking_fraction * self.omega_accel_max,
        )
    }

    /// Length of the ground arc every candidate is judged on: what the full-speed trajectory covers.
    pub fn arc_length(&self) -> f64 {
        self.v_max * f64::from(self.s_num) * self.dt
    }
}

/// One planning request: the robot's state and what it knows of the world this cycle.
pub struct PlanRequest<'a> {
    pub method: Method,
    /// Measured velocities.
    pub v: f64,
    pub omega: f64,
    pub goal: Goal,
    /// Scan points in the robot frame.
    pub points: &'a [(f64, f64)],
    pub ground: &'a dyn GroundCost,
    /// The global layer's cost-to-go, when there is one.
    pub path: Option<&'a dyn CostToGo>,
}

/// Mean cost of trajectory points `traj[from..]` (unknown points cost `out_of_image`).
fn mean_cost(traj: &[Pose2], from: usize, v: f64, ground: &dyn GroundCost, out_of_image: f64) -> f64 {
    let part = &traj[from.min(traj.len().saturating_sub(1))..];
    let sum: f64 = part
        .iter()
        .map(|p| ground.cost(p.x, p.y, v).unwrap_or(out_of_image))
        .sum();
    sum / part.len().max(1) as f64
}

/// Curvature of the arc a candidate is judged on: ω / v, with v floored at half of v_max, so
/// slowing down is no cheaper way to turn toward good ground, or away from an obstacle, than turning.
pub fn judged_curvature(v: f64, omega: f64, p: &DwaParams) -> f64 {
    omega / v.max(0.5 * p.v_max)
}

/// The ground a candidate is judged on: its arc ([`judged_curvature`]) over [`DwaParams::arc_length`],
/// cut at `limit` metres (the goal: ground beyond it is never driven on). Judging the time-sampled
/// trajectory instead would let a slow or stopped candidate avoid costly ground by not moving.
pub fn ground_arc(v: f64, omega: f64, limit: f64, p: &DwaParams) -> Vec<Pose2> {
    let length = p.arc_length();
    let kappa = judged_curvature(v, omega, p);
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
    obstacles.free_distance(0.0, p.clearance_horizon, 0.05) < 0.5 * p.clearance_horizon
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

/// The trajectory of (v, ω): s_num + 1 poses from the robot's origin, Δt apart, on the exact arc.
pub fn rollout(v: f64, omega: f64, s_num: u32, dt: f64) -> Vec<Pose2> {
    (0..=s_num)
        .map(|i| Pose2::default().advance_arc(v, omega, f64::from(i) * dt))
        .collect()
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
/// planner and its explanation share this loop, so what is explained is what was planned.
fn score_window(
    req: &PlanRequest,
    tau: f64,
    p: &DwaParams,
    mut visit: impl FnMut(Candidate, &[f64], f64),
) -> Vec<critics::Weighted> {
    let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window_scaled(req.v, req.omega, tau, p);
    let v_hi = v_hi.min(approach_speed(&req.goal, p).max(v_lo));
    let footprint = p.footprint();
    let reach =
        p.clearance_horizon.max(p.arc_length()) + footprint.circumscribed() + p.clearance_buffer + 0.5;
    let obstacles = ObstacleField::new(req.points, footprint, reach);
    let wide = ObstacleField::new(
        req.points,
        Footprint {
            half_length: footprint.half_length + p.clearance_buffer,
            half_width: footprint.half_width + p.clearance_buffer,
        },
        reach,
    );
    let scene = Scene {
        goal: req.goal,
        ground: req.ground,
        path: req.path,
        v_now: req.v,
    };
    let critics = critics::critics_for(req.method, p);
    let decel = p.braking_decel();
    let mut scores = vec![0.0; critics.len()];
    let boxed = boxed_in(&obstacles, p);
    // Free distances depend on the arc alone, and every candidate slower than v_max / 2 is judged on
    // the arc of its ω (`judged_curvature`): about half the candidates share one with another.
    let mut free: Vec<(f64, f64, f64)> = Vec::new();
    for &cv in &samples(v_lo, v_hi, p.v_samples) {
        for &cw in &samples(w_lo, w_hi, p.omega_samples) {
            if !obstacles.admissible(cv, cw, p.period, decel) {
                continue;
            }
            let (arc, free_distance, free_distance_wide) = if boxed && turns_in_place(cv, cw) {
                let heading = turned_heading(cw, p);
                (
                    turned_ground_arc(heading, req.goal.distance, p),
                    obstacles.free_distance_after_turn(heading, p.clearance_horizon, 0.05),
                    wide.free_distance_after_turn(heading, p.clearance_horizon, 0.05),
                )
            } else {
                let kappa = judged_curvature(cv, cw, p);
                let (d, w) = match free.iter().find(|f| f.0 == kappa) {
                    Some(&(_, d, w)) => (d, w),
                    None => {
                        let d = obstacles.free_distance(kappa, p.clearance_horizon, 0.05);
                        let w = wide.free_distance(kappa, p.clearance_horizon, 0.05);
                        free.push((kappa, d, w));
                        (d, w)
                    }
                };
                (ground_arc(cv, cw, req.goal.distance, p), d, w)
            };
            let candidate = Candidate {
                v: cv,
                omega: cw,
                trajectory: rollout(cv, cw, p.s_num, p.dt),
                arc,
                free_distance,
                free_distance_wide,
            };
            for (s, c) in scores.iter_mut().zip(&critics) {
                *s = c.critic.score(&candidate, &scene, p);
            }
            let total = scores.iter().zip(&critics).map(|(s, c)| c.weight * s).sum();
            visit(candidate, &scores, total);
        }
    }
    critics
}

/// V_s ∩ V_a ∩ V_d' at a given τ (the window is what the lemma's comparison holds fixed): the limits,
/// the admissible candidates, the (τ-scaled for TerraPN) dynamic window; the best by the method's
/// critics. `sur` is reported for both methods, so the two can be compared.
pub fn plan_in_window(req: &PlanRequest, tau: f64, p: &DwaParams) -> Option<Choice> {
    // The best candidate and its score; `sur` is reported for the winner only (the hot path scores
    // 231 candidates at 10 Hz, and the surface critic already read their ground).
    let mut best: Option<(Candidate, f64)> = None;
    score_window(req, tau, p, |candidate, _, total| {
        if best.as_ref().is_none_or(|(_, b)| total > *b) {
            best = Some((candidate, total));
        }
    });
    let scene = Scene {
        goal: req.goal,
        ground: req.ground,
        path: req.path,
        v_now: req.v,
    };
    best.map(|(c, score)| Choice {
        v: c.v,
        omega: c.omega,
        score,
        free_distance: c.free_distance,
        sur: surface::sur(&c, &scene, p),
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
                .map(|(w, s)| (w.critic.name(), s, w.weight))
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
