//! DWA over exact unicycle arcs, with the robot's rectangular footprint checked against every lidar
//! point: plain DWA (the paper's G1 = α·head + β·dist + γ·vel, fixed acceleration limits) and TerraPN
//! (Algorithm 1: G2 = G1 − δ·sur, acceleration limits scaled by τ = cos C̄) from the same code.
//!
//! Normalisation, so the paper's weights mean the same at any speed: `head` is 1 − |heading error|/π of
//! the trajectory's end point toward the goal direction, `dist` is the clearance along the trajectory
//! divided by `max_clearance` (capped at 1), `vel` is v / v_max, and `sur` is the mean surface cost of
//! s_num + 1 points divided by π/2 (the cost map summed along the trajectory, over its largest
//! possible sum). The points lie on the candidate's arc over a fixed length ([`ground_arc`]): the
//! paper sums along the time-sampled trajectory, which lets a stopped robot escape every cost. All four
//! lie in [0, 1]. Points the camera cannot see cost `out_of_image_cost`, not zero.

use std::f64::consts::FRAC_PI_2;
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
    /// Weight δ of `sur` (TerraPN only).
    pub delta: f64,
    /// Score each candidate's ground at its own speed (beyond the paper).
    pub velocity_conditioned: bool,
    /// Smallest τ: at τ = 0 a robot standing on costly ground could never start again.
    pub tau_min: f64,
    /// Within this distance of the goal δ fades linearly to 0: the robot must end on the goal's
    /// ground whatever it costs.
    pub goal_fade_m: f64,
}

/// Where the goal is, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Bearing (rad).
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

/// The surface cost of ground the robot may drive on.
pub trait GroundCost {
    /// Cost in [0, π/2] of the ground at (x, y) in the robot frame, driven over at speed `v`;
    /// `None` where it is not known (outside the camera's view).
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64>;
}

/// No surface knowledge: every point costs 0 (plain DWA's world).
pub struct FlatGround;

impl GroundCost for FlatGround {
    fn cost(&self, _x: f64, _y: f64, _v: f64) -> Option<f64> {
        Some(0.0)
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
            delta: nav.delta,
            velocity_conditioned: nav.velocity_conditioned_cost,
            tau_min: nav.tau_min,
            goal_fade_m: nav.goal_fade_m,
        }
    }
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

/// The ground a candidate is judged on: its own arc (curvature ω / v) over a fixed length, the
/// distance the full-speed trajectory covers. Judging the time-sampled trajectory instead would let a
/// slow or stopped candidate avoid costly ground by not moving, and the robot would stall wherever
/// every way forward costs something. Below half of v_max the curvature is taken at v_max / 2, so
/// slowing down is no cheaper way to turn toward good ground than turning.
pub fn ground_arc(v: f64, omega: f64, p: &DwaParams) -> Vec<Pose2> {
    let v_floor = 0.5 * p.v_max;
    let curvature = omega / v.max(v_floor);
    rollout(p.v_max, curvature * p.v_max, p.s_num, p.dt)
}

/// τ = cos(C̄), C̄ the mean cost over the second half of the current trajectory; in [tau_min, 1].
pub fn tau(v: f64, omega: f64, ground: &dyn GroundCost, out_of_image: f64, p: &DwaParams) -> f64 {
    let traj = rollout(v, omega, p.s_num, p.dt);
    let c_bar = mean_cost(&traj, traj.len() / 2, v, ground, out_of_image).clamp(0.0, FRAC_PI_2);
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

/// The dynamic window around the current velocity, intersected with the limits (plain DWA: τ = 1).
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
    pub clearance: f64,
    /// Normalised surface term of the chosen trajectory, in [0, 1].
    pub sur: f64,
    /// τ the window was scaled with (1 for plain DWA).
    pub tau: f64,
}

/// Best collision-free (v, ω) toward `goal_direction` (radians in the robot frame) with plain DWA;
/// `None` when every sample collides (the caller should stop).
pub fn plan(v: f64, omega: f64, goal_direction: f64, points: &[(f64, f64)], p: &DwaParams) -> Option<Choice> {
    plan_with(
        Method::Dwa,
        v,
        omega,
        Goal::toward(goal_direction),
        points,
        &FlatGround,
        0.0,
        p,
    )
}

/// Algorithm 1 for `method`. V_s is the limits, V_a the candidates whose footprint stays clear of
/// every scan point, V_d' the (τ-scaled for TerraPN) dynamic window; the best of V_s ∩ V_a ∩ V_d'
/// by G2 (TerraPN) or G1 (DWA). `sur` is reported for both, so the two can be compared.
#[allow(clippy::too_many_arguments)]
pub fn plan_with(
    method: Method,
    v: f64,
    omega: f64,
    goal: Goal,
    points: &[(f64, f64)],
    ground: &dyn GroundCost,
    out_of_image: f64,
    p: &DwaParams,
) -> Option<Choice> {
    let tau = match method {
        Method::Terrapn => tau(v, omega, ground, out_of_image, p),
        Method::Dwa => 1.0,
    };
    plan_in_window(method, v, omega, tau, goal, points, ground, out_of_image, p)
}

/// [`plan_with`] at a given τ (the window is what the lemma's comparison holds fixed).
#[allow(clippy::too_many_arguments)]
pub fn plan_in_window(
    method: Method,
    v: f64,
    omega: f64,
    tau: f64,
    goal: Goal,
    points: &[(f64, f64)],
    ground: &dyn GroundCost,
    out_of_image: f64,
    p: &DwaParams,
) -> Option<Choice> {
    let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window_scaled(v, omega, tau, p);
    // Approach: within goal_fade_m of the goal the top speed falls with the distance (to a quarter of
    // v_max), so the robot can turn tightly enough to stop on the goal instead of circling it.
    let approach = if p.goal_fade_m > 0.0 {
        p.v_max * (goal.distance / p.goal_fade_m).clamp(0.25, 1.0)
    } else {
        p.v_max
    };
    let v_hi = v_hi.min(approach.max(v_lo));
    let fade = if p.goal_fade_m > 0.0 {
        (goal.distance / p.goal_fade_m).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let delta = match method {
        Method::Terrapn => p.delta * fade,
        Method::Dwa => 0.0,
    };
    let mut best: Option<Choice> = None;
    for &cv in &samples(v_lo, v_hi, p.v_samples) {
        for &cw in &samples(w_lo, w_hi, p.omega_samples) {
            let traj = rollout(cv, cw, p.s_num, p.dt);
            let clearance = trajectory_clearance(&traj, points, p);
            if clearance <= 0.0 {
                continue;
            }
            let end = traj.last().copied().unwrap_or_default();
            let heading_error = normalize_angle(goal.direction - end.theta).abs();
            let head = 1.0 - heading_error / std::f64::consts::PI;
            let dist = (clearance / p.max_clearance).min(1.0);
            let vel = cv / p.v_max;
            let speed_for_cost = if p.velocity_conditioned { cv } else { v };
            let sur = mean_cost(&ground_arc(cv, cw, p), 0, speed_for_cost, ground, out_of_image) / FRAC_PI_2;
            let score = p.alpha * head + p.beta * dist + p.gamma * vel - delta * sur;
            if best.is_none_or(|b| score > b.score) {
                best = Some(Choice {
                    v: cv,
                    omega: cw,
                    score,
                    clearance,
                    sur,
                    tau,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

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
            delta: 50.0,
            velocity_conditioned: false,
            tau_min: 0.1,
            goal_fade_m: 2.0,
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

    /// Ground whose cost is a function of y: a left/right split, as TerraPN sees grass beside a path.
    struct Split {
        left: f64,
        right: f64,
    }
    impl GroundCost for Split {
        fn cost(&self, x: f64, y: f64, _v: f64) -> Option<f64> {
            (x > 0.3).then_some(if y > -0.01 { self.left } else { self.right })
        }
    }

    #[test]
    fn tau_scales_only_the_upper_limits() {
        let p = params();
        let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window_scaled(0.3, 0.0, 0.5, &p);
        // v̇ T = 0.1, ω̇ T = 0.2: up by τ·0.1, down by the full 0.1; |ω| grows by τ·0.2 either way.
        assert!((v_lo - 0.2).abs() < 1e-12 && (v_hi - 0.35).abs() < 1e-12);
        assert!((w_lo + 0.1).abs() < 1e-12 && (w_hi - 0.1).abs() < 1e-12);
        // Turning at 0.5 rad/s: slowing the turn is free (to 0.3), speeding it up is τ-limited.
        let (_, (w_lo, w_hi)) = dynamic_window_scaled(0.3, 0.5, 0.5, &p);
        assert!((w_lo - 0.3).abs() < 1e-12 && (w_hi - 0.6).abs() < 1e-12);
        let (_, (w_lo, w_hi)) = dynamic_window_scaled(0.3, -0.5, 0.5, &p);
        assert!((w_lo + 0.6).abs() < 1e-12 && (w_hi + 0.3).abs() < 1e-12);
    }

    #[test]
    fn tau_lies_in_its_range_and_falls_with_cost() {
        let p = params();
        let mut last = 1.0;
        for c in [0.0, 0.4, 0.8, 1.2, FRAC_PI_2] {
            let t = tau(0.5, 0.0, &Split { left: c, right: c }, c, &p);
            assert!((0.0..=1.0).contains(&t) && t <= last + 1e-12, "{t}");
            last = t;
        }
        assert!((tau(0.5, 0.0, &FlatGround, 0.0, &p) - 1.0).abs() < 1e-12);
        assert!(
            (tau(
                0.5,
                0.0,
                &Split {
                    left: 1.0,
                    right: 1.0
                },
                1.0,
                &p
            ) - 1.0f64.cos())
            .abs()
                < 1e-12
        );
        assert_eq!(
            tau(
                0.5,
                0.0,
                &Split {
                    left: FRAC_PI_2,
                    right: FRAC_PI_2
                },
                FRAC_PI_2,
                &p
            ),
            p.tau_min
        );
    }

    #[test]
    fn window_respects_the_acceleration_limits_for_random_states() {
        let p = params();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for _ in 0..2000 {
            let (v, w, t) = (
                rng.gen_range(0.0..p.v_max),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(0.0..1.0),
            );
            let ((v_lo, v_hi), (w_lo, w_hi)) = dynamic_window_scaled(v, w, t, &p);
            assert!(v_lo >= 0.0 && v_hi <= p.v_max && v_lo <= v_hi);
            assert!(v_hi - v <= t * p.accel_max * p.period + 1e-12);
            assert!(v - v_lo <= p.accel_max * p.period + 1e-12);
            assert!(w_lo >= -p.omega_max && w_hi <= p.omega_max && w_lo <= w_hi);
            assert!(w_hi.abs().max(w_lo.abs()) <= w.abs() + t * p.omega_accel_max * p.period + 1e-12);
        }
    }

    #[test]
    fn hand_computed_arc_and_samples() {
        // v = 0.5, ω = 0.5 for 1 s: radius 1, angle 0.5 rad → (sin 0.5, 1 − cos 0.5).
        let t = rollout(0.5, 0.5, 10, 0.1);
        let end = t[10];
        assert!((end.x - 0.5f64.sin()).abs() < 1e-12 && (end.y - (1.0 - 0.5f64.cos())).abs() < 1e-12);
        assert!((end.theta - 0.5).abs() < 1e-12);
        // Turning in place: no translation.
        let spin = rollout(0.0, 1.0, 15, 0.1);
        assert!(spin.iter().all(|q| q.x.abs() < 1e-12 && q.y.abs() < 1e-12));
        assert!((spin[15].theta - 1.5).abs() < 1e-12);
        // nav2 DWB-style: samples include both ends, evenly spaced; one value for an empty range.
        let s = samples(-0.2, 0.2, 5);
        assert!(
            s.iter()
                .zip([-0.2, -0.1, 0.0, 0.1, 0.2])
                .all(|(a, b)| (a - b).abs() < 1e-12),
            "{s:?}"
        );
        assert_eq!(samples(0.3, 0.3, 11), vec![0.3]);
        // Window at rest: v in [0, 0.1], ω in [−0.2, 0.2].
        assert_eq!(dynamic_window(0.0, 0.0, &params()), ((0.0, 0.1), (-0.2, 0.2)));
    }

    fn random_scan(rng: &mut rand::rngs::StdRng) -> Vec<(f64, f64)> {
        let obstacles = rng.gen_range(0..6);
        let mut points = Vec::new();
        for _ in 0..obstacles {
            let (cx, cy, r) = (
                rng.gen_range(0.9..4.0),
                rng.gen_range(-2.0..2.0),
                rng.gen_range(0.1..0.5),
            );
            for k in 0..24 {
                let a = f64::from(k) * std::f64::consts::TAU / 24.0;
                points.push((cx + r * a.cos(), cy + r * a.sin()));
            }
        }
        points
    }

    #[test]
    fn the_lemma_terrapn_never_picks_costlier_ground_than_dwa_in_the_same_window() {
        let p = params();
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..300 {
            let ground = Split {
                left: rng.gen_range(0.0..FRAC_PI_2),
                right: rng.gen_range(0.0..FRAC_PI_2),
            };
            let scan = random_scan(&mut rng);
            let (v, w) = (rng.gen_range(0.0..0.6), rng.gen_range(-0.8..0.8));
            let goal = rng.gen_range(-1.5..1.5);
            let t = tau(v, w, &ground, 1.0, &p);
            let a = plan_in_window(
                Method::Terrapn,
                v,
                w,
                t,
                Goal::toward(goal),
                &scan,
                &ground,
                1.0,
                &p,
            );
            let b = plan_in_window(Method::Dwa, v, w, t, Goal::toward(goal), &scan, &ground, 1.0, &p);
            match (a, b) {
                (Some(a), Some(b)) => assert!(a.sur <= b.sur + 1e-12, "case {case}: {a:?} vs {b:?}"),
                (None, None) => {}
                other => panic!("case {case}: the two disagree on feasibility: {other:?}"),
            }
        }
    }

    #[test]
    fn no_chosen_trajectory_collides_in_random_obstacle_fields() {
        let p = params();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..300 {
            let scan = random_scan(&mut rng);
            let (v, w) = (rng.gen_range(0.0..0.6), rng.gen_range(-0.8..0.8));
            let ground = Split {
                left: 0.3,
                right: 1.2,
            };
            for method in [Method::Terrapn, Method::Dwa] {
                if let Some(c) = plan_with(
                    method,
                    v,
                    w,
                    Goal::toward(rng.gen_range(-1.5..1.5)),
                    &scan,
                    &ground,
                    1.0,
                    &p,
                ) {
                    let traj = rollout(c.v, c.omega, p.s_num, p.dt);
                    assert!(trajectory_clearance(&traj, &scan, &p) > 0.0);
                }
            }
        }
    }

    #[test]
    fn terrapn_steers_toward_the_cheaper_side() {
        let p = params();
        let ground = Split {
            left: 1.4,
            right: 0.1,
        };
        let c = plan_with(
            Method::Terrapn,
            0.4,
            0.0,
            Goal::toward(0.0),
            &[],
            &ground,
            1.0,
            &p,
        )
        .expect("free space");
        assert!(c.omega < 0.0, "{c:?}");
        let d =
            plan_with(Method::Dwa, 0.4, 0.0, Goal::toward(0.0), &[], &ground, 1.0, &p).expect("free space");
        assert!(d.omega.abs() < 1e-9 && d.tau == 1.0, "{d:?}");
    }
}
