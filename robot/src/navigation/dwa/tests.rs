//! The planner against hand-derived windows and arcs, the paper's lemma, and closed-loop drives whose
//! collisions are judged by independent geometry: the true footprint rectangle against the true
//! obstacle shapes, never the planner's own scan-point test.

use super::*;
use crate::navigation::arcs::{curvature_arc, judged_curvature};
use crate::navigation::critics::clearance::ClearanceParams;
use crate::navigation::critics::heading::HeadingParams;
use crate::navigation::critics::path::PathParams;
use crate::navigation::critics::speed::SpeedParams;
use crate::navigation::critics::surface::SurfaceParams;
use crate::navigation::critics::CriticParams;
use crate::navigation::obstacles::Footprint;
use rand::{Rng, SeedableRng};
use std::f64::consts::FRAC_PI_4;

pub(crate) fn params() -> DwaParams {
    let footprint = Footprint {
        half_length: 0.495 + 0.05,
        half_width: 0.335 + 0.05,
    };
    DwaParams {
        v_max: 0.6,
        omega_max: 1.0,
        accel_max: 1.0,
        omega_accel_max: 2.0,
        half_length: 0.495,
        half_width: 0.335,
        track_half: 0.28,
        margin: 0.05,
        s_num: 15,
        dt: 0.25,
        v_samples: 11,
        omega_samples: 21,
        period: 0.1,
        clearance_horizon: 2.0,
        braking_fraction: 0.5,
        out_of_image_cost: 1.0,
        velocity_conditioned: false,
        tau_min: 0.1,
        goal_slowdown_m: 2.0,
        ground_speed_limit: false,
        ground_speed_floor: 0.1,
        heading_lookahead: 0.0,
        critics: CriticParams {
            heading: HeadingParams { weight: 2.4 },
            clearance: ClearanceParams {
                weight: 3.2,
                horizon: 2.0,
                buffer: 0.25,
                footprint,
                arc_length: 0.6 * 15.0 * 0.25,
            },
            speed: SpeedParams {
                weight: 0.1,
                v_max: 0.6,
            },
            path: PathParams {
                weight: 4.0,
                unknown_cost: 0.6,
                tau_min: 0.1,
            },
            surface: SurfaceParams {
                weight: 50.0,
                unknown_cost: 1.0,
            },
            goal_distance: crate::navigation::critics::goal_distance::GoalDistanceParams {
                weight: 0.0,
                range: 2.0,
            },
        },
    }
}

fn request<'a>(
    method: Method,
    v: f64,
    w: f64,
    goal: Goal,
    points: &'a [(f64, f64)],
    ground: &'a dyn GroundCost,
) -> PlanRequest<'a> {
    PlanRequest {
        method,
        v,
        omega: w,
        goal,
        points,
        ground,
        path: None,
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
    let mut last = 1.0;
    for c in [0.0, 0.4, 0.8, 1.2, FRAC_PI_2] {
        let p = DwaParams {
            out_of_image_cost: c,
            ..params()
        };
        let t = tau(0.5, 0.0, &Split { left: c, right: c }, &p);
        assert!((0.0..=1.0).contains(&t) && t <= last + 1e-12, "{t}");
        last = t;
    }
    let p = params();
    assert!((tau(0.5, 0.0, &FlatGround, &p) - 1.0).abs() < 1e-12);
    let one = Split {
        left: 1.0,
        right: 1.0,
    };
    assert!((tau(0.5, 0.0, &one, &p) - 1.0f64.cos()).abs() < 1e-12);
    let worst = Split {
        left: FRAC_PI_2,
        right: FRAC_PI_2,
    };
    let p = DwaParams {
        out_of_image_cost: FRAC_PI_2,
        ..params()
    };
    assert_eq!(tau(0.5, 0.0, &worst, &p), p.tau_min);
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
    let s = samples(-0.2, 0.2, 5);
    assert!(
        s.iter()
            .zip([-0.2, -0.1, 0.0, 0.1, 0.2])
            .all(|(a, b)| (a - b).abs() < 1e-12),
        "{s:?}"
    );
    assert_eq!(samples(0.3, 0.3, 11), vec![0.3]);
    assert_eq!(dynamic_window(0.0, 0.0, &params()), ((0.0, 0.1), (-0.2, 0.2)));
    // The ground arc: 15 steps of 0.15 m (v_max · dt); cut at a goal 1 m ahead after 6 of them.
    let p = params();
    let arc = curvature_arc(judged_curvature(0.3, 0.0, &p), f64::INFINITY, &p);
    assert_eq!(arc.len(), 16);
    assert!((arc[15].x - 2.25).abs() < 1e-9);
    let cut = curvature_arc(judged_curvature(0.3, 0.0, &p), 1.0, &p);
    assert_eq!(cut.len(), 7);
    assert!((cut[6].x - 0.9).abs() < 1e-9);
}

/// Circular obstacles: the truth a closed-loop test drives among.
#[derive(Debug, Clone, Copy)]
struct Disc {
    x: f64,
    y: f64,
    r: f64,
}

/// A 360-beam scan of the discs from `pose`, in the robot frame (ray–circle intersection).
fn scan(pose: &Pose2, discs: &[Disc]) -> Vec<(f64, f64)> {
    (0..360)
        .filter_map(|i| {
            let a = f64::from(i).to_radians();
            let (dx, dy) = ((pose.theta + a).cos(), (pose.theta + a).sin());
            let range = discs
                .iter()
                .filter_map(|d| {
                    let (ox, oy) = (pose.x - d.x, pose.y - d.y);
                    let b = ox * dx + oy * dy;
                    let c = ox * ox + oy * oy - d.r * d.r;
                    let disc = b * b - c;
                    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|t| *t > 0.0)
                })
                .fold(f64::INFINITY, f64::min);
            (range < 10.0).then(|| (range * a.cos(), range * a.sin()))
        })
        .collect()
}

/// Whether the true (uninflated) footprint at `pose` overlaps a disc: the rectangle's closest point to
/// the centre, clamped in the rectangle's own frame.
fn footprint_hits(pose: &Pose2, p: &DwaParams, d: &Disc) -> bool {
    let (s, c) = pose.theta.sin_cos();
    let (ex, ey) = (d.x - pose.x, d.y - pose.y);
    let (lx, ly) = (c * ex + s * ey, -s * ex + c * ey);
    let (qx, qy) = (
        lx.clamp(-p.half_length, p.half_length),
        ly.clamp(-p.half_width, p.half_width),
    );
    (lx - qx).hypot(ly - qy) < d.r
}

struct Drive {
    reached: bool,
    collided: bool,
    distance: f64,
    cycles: u32,
}

/// Plan at 10 Hz with plain DWA and its obstacles-only global layer, backing up as the runtime's
/// `GoToGoal` does when there is no way forward, and follow each command exactly (unicycle, the window
/// keeps it reachable) toward a goal in the world frame, for up to `seconds`. Each scan is one period
/// old, as a lidar's at 10 Hz can be.
fn drive(start: Pose2, goal: (f64, f64), discs: &[Disc], seconds: f64) -> Drive {
    let p = params();
    drive_in(
        &Trip::new(start, goal, seconds),
        |pose| scan(pose, discs),
        |pose| discs.iter().any(|d| footprint_hits(pose, &p, d)),
    )
}

/// Where a closed-loop drive starts and ends, how long it may take, and how it backs out.
struct Trip {
    start: Pose2,
    goal: (f64, f64),
    seconds: f64,
    recovery: terrapn_core::config::RecoveryConfig,
}

impl Trip {
    /// With the shipped recovery.
    fn new(start: Pose2, goal: (f64, f64), seconds: f64) -> Self {
        Self {
            start,
            goal,
            seconds,
            recovery: Default::default(),
        }
    }
}

/// [`drive`] in any world: `scan` gives the scan points (robot frame) at a true pose, `hits` whether
/// the true footprint at a pose overlaps an obstacle.
fn drive_in(
    trip: &Trip,
    mut scan: impl FnMut(&Pose2) -> Vec<(f64, f64)>,
    hits: impl Fn(&Pose2) -> bool,
) -> Drive {
    let p = params();
    let (start, goal) = (trip.start, trip.goal);
    let map_cfg = terrapn_core::config::RollingMapConfig {
        resolution_m: 0.15,
        size_m: 21.0,
        fuse_range_m: 6.0,
        max_observations: 8,
        unknown_cost: 0.6,
        obstacle_memory_s: 0.0,
        route_clearance_m: 0.0,
        route_clearance_weight: 0.0,
    };
    let mut nav = crate::navigation::navigator::Navigator::new(&map_cfg, p.clone(), start, false);
    let mut recovery = crate::navigation::recovery::Recovery::new(&trip.recovery);
    let (mut pose, mut v, mut w) = (start, 0.0, 0.0);
    let mut scanned_at = start;
    let mut out = Drive {
        reached: false,
        collided: false,
        distance: 0.0,
        cycles: 0,
    };
    for _ in 0..(trip.seconds / p.period) as usize {
        if pose.distance_to(goal.0, goal.1) < 0.3 {
            out.reached = true;
            break;
        }
        let points = scan(&scanned_at);
        scanned_at = pose;
        let t = out.cycles as f64 * p.period;
        out.cycles += 1;
        let recovering = crate::navigation::recovery::RecoveryInputs {
            t,
            pose,
            points: &points,
            route_bearing: &|| None,
        };
        (v, w) = match recovery.step(&recovering, &p) {
            Some(back) => back,
            None => nav
                .plan(&crate::navigation::navigator::NavInputs {
                    t,
                    method: Method::Dwa,
                    pose,
                    v,
                    omega: w,
                    goal,
                    points: &points,
                    view: None,
                })
                .map_or((0.0, 0.0), |c| (c.v, c.omega)),
        };
        let next = pose.advance_arc(v, w, p.period);
        out.distance += next.distance_to(pose.x, pose.y);
        pose = next;
        out.collided |= hits(&pose);
    }
    out
}

#[test]
fn a_post_beside_the_start_line_does_not_stop_the_robot() {
    // The post is 0.9 m beside the footprint's side, 1.5 m ahead; the goal 12 m straight on.
    let post = [Disc {
        x: 1.5,
        y: 0.335 + 0.9 + 0.1,
        r: 0.1,
    }];
    let d = drive(Pose2::default(), (12.0, 0.0), &post, 60.0);
    assert!(
        d.reached && !d.collided,
        "reached {} collided {}",
        d.reached,
        d.collided
    );
    // Nearly straight: the post is no reason to detour.
    assert!(d.distance < 12.0 * 1.05, "{}", d.distance);
}

#[test]
fn a_wall_ahead_is_driven_around_without_touching_it() {
    // A wall of discs across the straight line, open on the left; the goal behind it.
    let wall: Vec<Disc> = (-10..=4)
        .map(|i| Disc {
            x: 3.0,
            y: f64::from(i) * 0.15,
            r: 0.1,
        })
        .collect();
    let d = drive(Pose2::default(), (6.0, 0.0), &wall, 90.0);
    assert!(!d.collided);
    assert!(d.reached, "never got around the wall ({} m driven)", d.distance);
}

#[test]
fn no_closed_loop_drive_collides_in_random_obstacle_fields() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let p = params();
    let mut moved = 0;
    for case in 0..40 {
        let discs: Vec<Disc> = (0..rng.gen_range(3..10))
            .map(|_| Disc {
                x: rng.gen_range(1.5..8.0),
                y: rng.gen_range(-3.0..3.0),
                r: rng.gen_range(0.1..0.5),
            })
            .collect();
        let start = Pose2::new(0.0, 0.0, rng.gen_range(-0.5..0.5));
        if discs
            .iter()
            .any(|d| footprint_hits(&start, &p, &Disc { r: d.r + 0.3, ..*d }))
        {
            continue;
        }
        let d = drive(start, (9.5, rng.gen_range(-2.0..2.0)), &discs, 40.0);
        assert!(!d.collided, "case {case}: {discs:?}");
        moved += usize::from(d.distance > 1.0);
    }
    // A planner that never moves never collides either.
    assert!(moved >= 30, "only {moved} of the drives moved");
}

fn random_scan(rng: &mut rand::rngs::StdRng) -> Vec<(f64, f64)> {
    let discs: Vec<Disc> = (0..rng.gen_range(0..6))
        .map(|_| Disc {
            x: rng.gen_range(0.9..4.0),
            y: rng.gen_range(-2.0..2.0),
            r: rng.gen_range(0.1..0.5),
        })
        .collect();
    scan(&Pose2::default(), &discs)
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
        let goal = Goal::toward(rng.gen_range(-1.5..1.5));
        let t = tau(v, w, &ground, &p);
        let a = plan_in_window(&request(Method::Terrapn, v, w, goal, &scan, &ground), t, &p);
        let b = plan_in_window(&request(Method::Dwa, v, w, goal, &scan, &ground), t, &p);
        match (a, b) {
            (Some(a), Some(b)) => assert!(a.sur <= b.sur + 1e-12, "case {case}: {a:?} vs {b:?}"),
            (None, None) => {}
            other => panic!("case {case}: the two disagree on feasibility: {other:?}"),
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
    // In a full window (τ = 1): on this ground τ itself would leave only a sliver of turn rate.
    let c = plan_in_window(
        &request(Method::Terrapn, 0.4, 0.0, Goal::toward(0.0), &[], &ground),
        1.0,
        &p,
    )
    .expect("free space");
    assert!(c.omega < -0.05, "{c:?}");
    let d = plan(
        &request(Method::Dwa, 0.4, 0.0, Goal::toward(0.0), &[], &ground),
        &p,
    )
    .expect("free space");
    assert!(d.omega.abs() < 1e-9 && d.tau == 1.0, "{d:?}");
}

/// Cheap ground up to x = 1.1, costly beyond; cheap everywhere to the right (y < −0.6).
struct CostlyBeyond;
impl GroundCost for CostlyBeyond {
    fn cost(&self, x: f64, y: f64, _v: f64) -> Option<f64> {
        Some(if x <= 1.1 || y < -0.6 { 0.05 } else { 1.5 })
    }
}

#[test]
fn ground_beyond_the_goal_does_not_turn_the_robot_away_from_it() {
    let p = params();
    // The goal 1 m ahead: only the ground up to it counts, so the robot drives straight on.
    let near = plan(
        &request(Method::Terrapn, 0.3, 0.0, Goal::at(1.0, 0.0), &[], &CostlyBeyond),
        &p,
    )
    .expect("free");
    assert!(near.omega.abs() < 0.15 && near.v > 0.0, "{near:?}");
    // The same ground with the goal far ahead: the costly band is on the way, and it turns off.
    let far = plan(
        &request(Method::Terrapn, 0.3, 0.0, Goal::at(30.0, 0.0), &[], &CostlyBeyond),
        &p,
    )
    .expect("free");
    assert!(far.omega < -0.15, "{far:?}");
    // Near the goal the top speed falls with the distance: a quarter of v_max at the goal.
    assert!((approach_speed(&Goal::at(0.2, 0.0), &p) - 0.15).abs() < 1e-12);
    assert!((approach_speed(&Goal::at(1.0, 0.0), &p) - 0.3).abs() < 1e-12);
    assert_eq!(approach_speed(&Goal::toward(0.0), &p), p.v_max);
}

/// A rectangular obstacle: a bar like scenario 5's, whose ends are corners the beams rarely hit.
#[derive(Debug, Clone, Copy)]
struct Bar {
    x: f64,
    y: f64,
    half_length: f64,
    half_width: f64,
    yaw: f64,
}

impl Bar {
    /// Range along the unit ray from (ox, oy) to the bar: the slab method in the bar's own frame.
    fn ray(&self, (ox, oy): (f64, f64), (dx, dy): (f64, f64)) -> Option<f64> {
        let (s, c) = self.yaw.sin_cos();
        let (px, py) = (ox - self.x, oy - self.y);
        let slabs = [
            (c * px + s * py, c * dx + s * dy, self.half_length),
            (c * py - s * px, c * dy - s * dx, self.half_width),
        ];
        let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
        for (o, d, h) in slabs {
            if d.abs() < 1e-12 {
                if o.abs() > h {
                    return None;
                }
                continue;
            }
            let (a, b) = ((-h - o) / d, (h - o) / d);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        (near <= far && near > 0.0).then_some(near)
    }

    /// Whether the true footprint at `pose` overlaps the bar: the separating-axis test over the four
    /// edge directions of the two rectangles.
    fn overlaps(&self, pose: &Pose2, p: &DwaParams) -> bool {
        let rects = [
            (pose.x, pose.y, pose.theta, p.half_length, p.half_width),
            (self.x, self.y, self.yaw, self.half_length, self.half_width),
        ];
        let reach = |(_, _, t, hl, hw): (f64, f64, f64, f64, f64), (ax, ay): (f64, f64)| {
            hl * (t.cos() * ax + t.sin() * ay).abs() + hw * (t.cos() * ay - t.sin() * ax).abs()
        };
        rects.iter().all(|&(_, _, theta, _, _)| {
            [theta, theta + FRAC_PI_2].iter().all(|a| {
                let axis = (a.cos(), a.sin());
                let gap = ((rects[1].0 - rects[0].0) * axis.0 + (rects[1].1 - rects[0].1) * axis.1).abs();
                gap <= reach(rects[0], axis) + reach(rects[1], axis)
            })
        })
    }
}

/// A 360-beam scan of the bars from `pose` (robot frame), each range with Gaussian noise of `sigma`:
/// the simulated lidar's noise model.
fn noisy_scan(pose: &Pose2, bars: &[Bar], sigma: f64, rng: &mut rand::rngs::StdRng) -> Vec<(f64, f64)> {
    let noise = rand_distr::Normal::new(0.0, sigma).expect("a valid sigma");
    (0..360)
        .filter_map(|i| {
            let a = f64::from(i).to_radians();
            let dir = ((pose.theta + a).cos(), (pose.theta + a).sin());
            let range = bars
                .iter()
                .filter_map(|b| b.ray((pose.x, pose.y), dir))
                .fold(f64::INFINITY, f64::min);
            let r = range + rand_distr::Distribution::sample(&noise, rng);
            (range < 10.0).then(|| (r * a.cos(), r * a.sin()))
        })
        .collect()
}

#[test]
fn noisy_scans_of_a_thin_bar_across_the_way_never_let_the_robot_creep_into_it() {
    // Scenario 5 had the robot press a footprint corner against a bar's end for a minute: each cycle
    // re-measured how deep it already stood inside the margin, with fresh noise, and let it go that
    // deep. The bars here lie across the way to the goal at random angles; the ranges are as noisy as
    // the simulated lidar's (1 cm).
    let p = params();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut collided = Vec::new();
    let mut reached = 0;
    for case in 0..24 {
        let bar = Bar {
            x: rng.gen_range(1.8..2.6),
            y: rng.gen_range(-0.8..0.8),
            half_length: rng.gen_range(0.6..1.0),
            half_width: 0.075,
            yaw: rng.gen_range(-1.2..1.2),
        };
        let start = Pose2::new(0.0, 0.0, rng.gen_range(-0.4..0.4));
        let goal = (5.0, rng.gen_range(-1.0..1.0));
        let mut noise = rand::rngs::StdRng::seed_from_u64(100 + case);
        let d = drive_in(
            &Trip::new(start, goal, 40.0),
            |pose| noisy_scan(pose, &[bar], 0.01, &mut noise),
            |pose| bar.overlaps(pose, &p),
        );
        if d.collided {
            collided.push((case, bar));
        }
        reached += usize::from(d.reached);
    }
    assert!(
        collided.is_empty(),
        "{} drives touched the bar: {collided:?}",
        collided.len()
    );
    // A planner that stands still never touches anything either.
    assert!(reached >= 18, "only {reached} of 24 drives reached the goal");
}

#[test]
fn a_bar_end_just_ahead_of_a_corner_is_never_touched_whatever_the_noise() {
    // The trap scenario 5 set: the goal lies ahead and to the left, the end of a bar 6 cm ahead of
    // the footprint's front edge, on its right half. Driving on, or turning left, sweeps that part
    // of the front edge into the bar, and the planner cannot reverse: it must hold the margin, with
    // fresh noise every scan, until the recovery backs it out and it goes round.
    let p = params();
    let bar = Bar {
        x: p.half_length + 0.06 + 0.075,
        y: -0.25 - 0.8,
        half_length: 0.8,
        half_width: 0.075,
        yaw: -FRAC_PI_2,
    };
    assert!(
        !bar.overlaps(&Pose2::new(0.059, 0.0, 0.0), &p) && bar.overlaps(&Pose2::new(0.061, 0.0, 0.0), &p)
    );
    for seed in 0..6 {
        // Without the recovery the robot can only hold its ground: for a minute, every scan noisy.
        let mut held = Trip::new(Pose2::default(), (3.0, 1.0), 60.0);
        held.recovery.no_progress_s = 0.0;
        let mut noise = rand::rngs::StdRng::seed_from_u64(seed);
        let d = drive_in(
            &held,
            |pose| noisy_scan(pose, &[bar], 0.01, &mut noise),
            |pose| bar.overlaps(pose, &p),
        );
        assert!(
            !d.collided,
            "seed {seed}: the robot crept into the bar ({} m driven)",
            d.distance
        );
        // With it, the robot backs out and goes round.
        let d = drive_in(
            &Trip::new(Pose2::default(), (3.0, 1.0), 60.0),
            |pose| noisy_scan(pose, &[bar], 0.01, &mut noise),
            |pose| bar.overlaps(pose, &p),
        );
        assert!(!d.collided, "seed {seed}: touched the bar on the way round");
        assert!(
            d.reached,
            "seed {seed}: still in the trap after 60 s ({} m driven)",
            d.distance
        );
    }
}

#[test]
fn the_bar_truth_agrees_with_hand_worked_cases() {
    let p = params();
    let bar = Bar {
        x: 2.0,
        y: 0.0,
        half_length: 0.5,
        half_width: 0.1,
        yaw: FRAC_PI_2,
    };
    // Across the x axis: the near face is at x = 1.9.
    assert!((bar.ray((0.0, 0.0), (1.0, 0.0)).expect("hit") - 1.9).abs() < 1e-12);
    assert!(bar.ray((0.0, 0.0), (0.0, 1.0)).is_none());
    // The footprint's front edge (half length 0.495) reaches x = 1.9 when the centre is at 1.405.
    assert!(!bar.overlaps(&Pose2::new(1.40, 0.0, 0.0), &p));
    assert!(bar.overlaps(&Pose2::new(1.41, 0.0, 0.0), &p));
    // Turned 45° the corner leads: it sits 0.495·cos45 + 0.335·sin45 = 0.587 ahead of the centre.
    let ahead = 0.495 * FRAC_PI_4.cos() + 0.335 * FRAC_PI_4.sin();
    assert!(!bar.overlaps(&Pose2::new(1.9 - ahead - 0.005, 0.0, FRAC_PI_4), &p));
    assert!(bar.overlaps(&Pose2::new(1.9 - ahead + 0.005, 0.0, FRAC_PI_4), &p));
}

/// Mud (π/2) where x > `from_x` and y > `from_y`, cheap ground (0.05) elsewhere.
struct Mud {
    from_x: f64,
    from_y: f64,
}
impl GroundCost for Mud {
    fn cost(&self, x: f64, y: f64, _v: f64) -> Option<f64> {
        Some(if x > self.from_x && y > self.from_y {
            FRAC_PI_2
        } else {
            0.05
        })
    }
}

/// Mud across the way from x = 0.2 m on: within the 0.42 m the robot needs to stop.
const MUD_AHEAD: Mud = Mud {
    from_x: 0.2,
    from_y: f64::NEG_INFINITY,
};

#[test]
fn at_full_speed_before_mud_the_limited_planner_brakes_and_the_paper_s_does_not() {
    // τ scales only speeding up: at v_max the paper's window keeps [0.5, 0.6], and the planner
    // stays near the top of it. With the ground limit only the window's slowest speed
    // (v − v̇·T = 0.5) is left.
    let mut p = params();
    let req = request(Method::Terrapn, 0.6, 0.0, Goal::toward(0.0), &[], &MUD_AHEAD);
    let paper = plan(&req, &p).expect("free space");
    assert!(paper.v > 0.55, "{paper:?}");
    p.ground_speed_limit = true;
    let limited = plan(&req, &p).expect("free space");
    assert!((limited.v - 0.5).abs() < 1e-9, "{limited:?}");
    // On the mud, already slow: it stays at the limit, the floor (0.1 · v_max).
    let on_mud = request(Method::Terrapn, 0.06, 0.0, Goal::toward(0.0), &[], &MUD_AHEAD);
    let crawl = plan(&on_mud, &p).expect("free space");
    assert!(crawl.v <= 0.06 + 1e-9, "{crawl:?}");
}

/// Mud to the left beyond y = 0.5 m, off the robot's straight course.
const MUD_TO_THE_LEFT: Mud = Mud {
    from_x: f64::NEG_INFINITY,
    from_y: 0.5,
};

#[test]
fn ground_off_the_course_sets_no_limit_so_no_direction_pays_for_speed() {
    // One limit for the window, from the course the robot is on: the mud beside it changes nothing,
    // where a limit per candidate made every arc toward the mud slower and so worse for the speed
    // critic alone.
    let mut p = params();
    let req = request(
        Method::Terrapn,
        0.4,
        0.0,
        Goal::toward(0.3),
        &[],
        &MUD_TO_THE_LEFT,
    );
    let paper = plan(&req, &p).expect("free space");
    p.ground_speed_limit = true;
    let limited = plan(&req, &p).expect("free space");
    assert_eq!(paper, limited);
}
