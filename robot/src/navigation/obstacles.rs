//! The scan points around the robot, bucketed so the planner can ask "does the footprint at this pose
//! touch anything?" thousands of times per cycle without testing every point each time.
//!
//! Distances are from a point to the footprint rectangle inflated by the safety margin: positive
//! outside, negative inside.
//!
//! A point already inside the margin (the robot was pushed, or a scan point came in) may not come
//! any closer, and every other point may not enter it: each point has its own floor. One floor for
//! all points, the nearest point's depth, let the robot approach every other point to that depth;
//! with fresh range noise every scan the nearest point was a different low reading each cycle, and
//! the robot crept through the margin into a bar it faced (scenario 5, 186 contacts in one trial).

use terrapn_core::geometry::Pose2;

/// The step (m) along an arc at which the planner and the clearance critic test free distances.
pub const FREE_DISTANCE_STEP: f64 = 0.05;

/// The inflated footprint: half length and half width (m), margin included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub half_length: f64,
    pub half_width: f64,
}

impl Footprint {
    /// Radius of the circle around the centre that holds the whole rectangle.
    pub fn circumscribed(&self) -> f64 {
        self.half_length.hypot(self.half_width)
    }

    /// Signed distance from a robot-frame point to the rectangle.
    pub fn distance(&self, lx: f64, ly: f64) -> f64 {
        let dx = lx.abs() - self.half_length;
        let dy = ly.abs() - self.half_width;
        if dx <= 0.0 && dy <= 0.0 {
            dx.max(dy)
        } else {
            dx.max(0.0).hypot(dy.max(0.0))
        }
    }

    /// `distance(lx, ly) < threshold`, without the square root: the planner asks this of every scan
    /// point near every pose it tries.
    pub fn closer_than(&self, lx: f64, ly: f64, threshold: f64) -> bool {
        let dx = lx.abs() - self.half_length;
        let dy = ly.abs() - self.half_width;
        if dx <= 0.0 && dy <= 0.0 {
            dx.max(dy) < threshold
        } else {
            let (ox, oy) = (dx.max(0.0), dy.max(0.0));
            threshold > 0.0 && ox * ox + oy * oy < threshold * threshold
        }
    }
}

/// A scan point (robot frame) and how close the footprint may come to it: 0 (the margin's edge), or
/// its depth inside the margin now when it is already there, so that moving away stays possible and
/// moving closer does not.
#[derive(Debug, Clone, Copy, Default)]
struct Point {
    x: f64,
    y: f64,
    floor: f64,
}

/// Scan points (robot frame) in square buckets.
pub struct ObstacleField {
    footprint: Footprint,
    cell: f64,
    min: (f64, f64),
    dims: (usize, usize),
    /// Bucket b holds `points[starts[b]..starts[b + 1]]`.
    starts: Vec<u32>,
    points: Vec<Point>,
}

impl ObstacleField {
    /// Points farther than `reach` from the robot are dropped: no pose the planner asks about can touch
    /// them (the caller adds the footprint's size to its look-ahead).
    pub fn new(points: &[(f64, f64)], footprint: Footprint, reach: f64) -> Self {
        let near: Vec<Point> = points
            .iter()
            .filter(|&&(x, y)| x.is_finite() && y.is_finite() && x.hypot(y) <= reach)
            .map(|&(x, y)| Point {
                x,
                y,
                floor: footprint.distance(x, y).min(0.0),
            })
            .collect();
        let cell = 0.25;
        let min = (-reach, -reach);
        let side = ((2.0 * reach / cell).ceil() as usize).clamp(1, 4096);
        let dims = (side, side);
        let bucket_of = |p: &Point| {
            let i = (((p.x - min.0) / cell) as usize).min(side - 1);
            let j = (((p.y - min.1) / cell) as usize).min(side - 1);
            j * side + i
        };
        let mut counts = vec![0u32; side * side + 1];
        for p in &near {
            counts[bucket_of(p) + 1] += 1;
        }
        for b in 1..counts.len() {
            counts[b] += counts[b - 1];
        }
        let mut fill = counts.clone();
        let mut sorted = vec![Point::default(); near.len()];
        for p in &near {
            let b = bucket_of(p);
            sorted[fill[b] as usize] = *p;
            fill[b] += 1;
        }
        Self {
            footprint,
            cell,
            min,
            dims,
            starts: counts,
            points: sorted,
        }
    }

    /// The points in the buckets that overlap the square of half side `radius` around (cx, cy).
    fn near(&self, cx: f64, cy: f64, radius: f64) -> impl Iterator<Item = &Point> + '_ {
        let range = |c: f64, m: f64, n: usize| {
            let lo = (((c - radius - m) / self.cell).floor().max(0.0) as usize).min(n);
            let hi = (((c + radius - m) / self.cell).floor() + 1.0).clamp(0.0, n as f64) as usize;
            lo..hi
        };
        let (nx, ny) = self.dims;
        let cols = range(cx, self.min.0, nx);
        range(cy, self.min.1, ny).flat_map(move |j| {
            let (a, b) = (j * nx + cols.start, j * nx + cols.end);
            let (from, to) = if a < b {
                (self.starts[a] as usize, self.starts[b] as usize)
            } else {
                (0, 0)
            };
            // Buckets a..b of one row are contiguous in `points`.
            self.points[from..to].iter()
        })
    }

    /// [`Self::near`] the centre of `pose`, each point in the pose's frame with its floor:
    /// `Pose2::inverse_transform_point` with the rotation taken once per pose, not per point.
    fn near_in_frame(&self, pose: &Pose2, radius: f64) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        let (s, c) = pose.theta.sin_cos();
        let (px, py) = (pose.x, pose.y);
        self.near(px, py, radius).map(move |p| {
            let (dx, dy) = (p.x - px, p.y - py);
            (c * dx + s * dy, c * dy - s * dx, p.floor)
        })
    }

    /// Whether the footprint at `pose` has a point closer than `threshold` (≤ 0: inside the margin),
    /// floors aside: a plain geometric test.
    pub fn touches(&self, pose: &Pose2, threshold: f64) -> bool {
        let r = self.footprint.circumscribed() + threshold.max(0.0);
        self.near_in_frame(pose, r)
            .any(|(lx, ly, _)| self.footprint.closer_than(lx, ly, threshold))
    }

    /// How much closer the footprint at `pose` could come to its nearest point before it breaks that
    /// point's floor (negative: broken), exact below `limit` and `limit` when nothing is nearer.
    fn slack(&self, pose: &Pose2, limit: f64) -> f64 {
        self.near_in_frame(pose, self.footprint.circumscribed() + limit)
            .map(|(lx, ly, floor)| self.footprint.distance(lx, ly) - floor)
            .fold(limit, f64::min)
    }

    /// The first of the poses `pose(1) … pose(n)` whose footprint breaks a point's floor.
    /// Consecutive poses move the footprint by at most `per_step` (no point of it moves farther): a
    /// pose with slack d rules out the next ⌊d / per_step⌋ poses without testing them, so open ground
    /// costs a few queries, not one per pose.
    fn first_touch(&self, n: usize, per_step: f64, pose: impl Fn(usize) -> Pose2) -> Option<usize> {
        let mut k = 1;
        while k <= n {
            let d = self.slack(&pose(k), SKIP_LOOKOUT);
            if d < 0.0 {
                return Some(k);
            }
            let safe = (d - 1e-9) / per_step.max(1e-12);
            k += 1 + safe.clamp(0.0, n as f64) as usize;
        }
        None
    }

    /// How far the robot can drive along the arc of curvature `curvature` before the footprint touches
    /// a point, up to `horizon` (m), in steps of `step`. It depends on the arc, not on the speed it is
    /// driven at: a slow candidate is no safer than a fast one on the same arc (Fox et al. 1997).
    pub fn free_distance(&self, curvature: f64, horizon: f64, step: f64) -> f64 {
        let n = (horizon / step).ceil().max(1.0) as usize;
        let s = |k: usize| (k as f64 * step).min(horizon);
        // The centre moves `step` along the arc and turns by curvature · step.
        let per_step = step * (1.0 + self.footprint.circumscribed() * curvature.abs());
        let first = self.first_touch(n, per_step, |k| {
            Pose2::default().advance_arc(1.0, curvature, s(k))
        });
        match first {
            Some(k) => (s(k) - step).max(0.0),
            None => horizon,
        }
    }

    /// How far the robot can drive straight ahead after turning on the spot by `heading` (rad), up
    /// to `horizon` (m): 0 when the turn itself would touch a point. This is how a candidate that
    /// turns in place is judged: by where it leaves the robot pointing.
    pub fn free_distance_after_turn(&self, heading: f64, horizon: f64, step: f64) -> f64 {
        let turns = ((heading.abs() / TURN_STEP_RAD).ceil() as usize).max(1);
        let per_turn = self.footprint.circumscribed() * heading.abs() / turns as f64;
        let turned = |k: usize| Pose2::new(0.0, 0.0, heading * k as f64 / turns as f64);
        if self.first_touch(turns, per_turn, turned).is_some() {
            return 0.0;
        }
        let n = (horizon / step).ceil().max(1.0) as usize;
        let s = |k: usize| (k as f64 * step).min(horizon);
        let start = Pose2::new(0.0, 0.0, heading);
        match self.first_touch(n, step, |k| start.advance_arc(1.0, 0.0, s(k))) {
            Some(k) => (s(k) - step).max(0.0),
            None => horizon,
        }
    }

    /// Whether the robot, commanding (v, ω) for `period` and then braking at (`decel`, `omega_decel`),
    /// stops before the footprint touches a point. Braking both proportionally keeps the arc, so the
    /// poses are those of constant (v, ω) up to the stopping time.
    pub fn admissible(&self, v: f64, omega: f64, period: f64, decel: (f64, f64)) -> bool {
        let braking = (v.abs() / decel.0.max(1e-9)).max(omega.abs() / decel.1.max(1e-9));
        let t_stop = period + 0.5 * braking;
        let n = ((v.abs() * t_stop / 0.05).max(omega.abs() * t_stop / 0.1).ceil() as usize).max(1);
        let dt = t_stop / n as f64;
        let per_step = dt * (v.abs() + self.footprint.circumscribed() * omega.abs());
        let pose = |k: usize| Pose2::default().advance_arc(v, omega, t_stop * k as f64 / n as f64);
        self.first_touch(n, per_step, pose).is_none()
    }
}

/// How far beyond the footprint [`ObstacleField::first_touch`] looks for the nearest point: farther
/// lets it skip more poses in the open, at more points per query.
const SKIP_LOOKOUT: f64 = 0.3;

/// Heading step at which a turn on the spot is checked (rad).
const TURN_STEP_RAD: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    const FOOT: Footprint = Footprint {
        half_length: 0.545,
        half_width: 0.385,
    };

    #[test]
    fn bucketed_queries_agree_with_testing_every_point() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for _ in 0..200 {
            let points: Vec<(f64, f64)> = (0..rng.gen_range(0..80))
                .map(|_| (rng.gen_range(-4.0..4.0), rng.gen_range(-4.0..4.0)))
                .collect();
            let field = ObstacleField::new(&points, FOOT, 6.0);
            let pose = Pose2::new(
                rng.gen_range(-2.0..2.0),
                rng.gen_range(-2.0..2.0),
                rng.gen_range(-3.0..3.0),
            );
            let threshold = rng.gen_range(-0.2..0.2);
            let brute = brute_touch(&points, &pose, threshold);
            assert_eq!(field.touches(&pose, threshold), brute, "{pose:?} {threshold}");
        }
    }

    #[test]
    fn closer_than_agrees_with_the_signed_distance() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..100_000 {
            let (x, y) = (rng.gen_range(-1.5..1.5), rng.gen_range(-1.5..1.5));
            let t = rng.gen_range(-0.4..0.4);
            let d = FOOT.distance(x, y);
            if (d - t).abs() > 1e-12 {
                assert_eq!(FOOT.closer_than(x, y, t), d < t, "({x}, {y}) d {d} t {t}");
            }
        }
    }

    /// The footprint at `pose` touches one of `points`, testing every point (no buckets, no skipping).
    fn brute_touch(points: &[(f64, f64)], pose: &Pose2, threshold: f64) -> bool {
        points.iter().any(|&(x, y)| {
            let (lx, ly) = pose.inverse_transform_point(x, y);
            FOOT.distance(lx, ly) < threshold
        })
    }

    /// The footprint at `pose` comes closer to some point than the floor rule allows: closer than 0,
    /// or, for a point inside the margin at the origin, closer than it is there. Every point, no
    /// buckets, no skipping.
    fn brute_breaks_a_floor(points: &[(f64, f64)], pose: &Pose2) -> bool {
        points.iter().any(|&(x, y)| {
            let (lx, ly) = pose.inverse_transform_point(x, y);
            FOOT.distance(lx, ly) < FOOT.distance(x, y).min(0.0)
        })
    }

    #[test]
    fn skipping_ahead_finds_the_same_first_touch_as_testing_every_pose() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(19);
        for _ in 0..300 {
            // Sparse and cluttered scenes, walls and posts, some inside the margin already.
            let points: Vec<(f64, f64)> = (0..rng.gen_range(0..120))
                .map(|_| (rng.gen_range(-3.5..3.5), rng.gen_range(-3.5..3.5)))
                .collect();
            let field = ObstacleField::new(&points, FOOT, 6.0);
            let (kappa, horizon, step): (f64, f64, f64) =
                (rng.gen_range(-3.0..3.0), rng.gen_range(0.2..2.5), 0.05);
            let n = (horizon / step).ceil() as usize;
            let expected = (1..=n)
                .map(|k| (k as f64 * step).min(horizon))
                .find(|&s| brute_breaks_a_floor(&points, &Pose2::default().advance_arc(1.0, kappa, s)))
                .map_or(horizon, |s| (s - step).max(0.0));
            let got = field.free_distance(kappa, horizon, step);
            assert!((got - expected).abs() < 1e-12, "κ {kappa}: {got} vs {expected}");
            let (v, w): (f64, f64) = (rng.gen_range(-0.3..1.0), rng.gen_range(-1.5..1.5));
            let t_stop = 0.1 + 0.5 * (v.abs() / 0.5).max(w.abs() / 1.0);
            let m = ((v.abs() * t_stop / 0.05).max(w.abs() * t_stop / 0.1).ceil() as usize).max(1);
            let stops = (1..=m).all(|k| {
                let pose = Pose2::default().advance_arc(v, w, t_stop * k as f64 / m as f64);
                !brute_breaks_a_floor(&points, &pose)
            });
            assert_eq!(field.admissible(v, w, 0.1, (0.5, 1.0)), stops, "({v}, {w})");
        }
    }

    #[test]
    fn free_distance_straight_at_a_wall_is_the_gap_to_the_front_edge() {
        // A wall across x = 2: the front edge (0.545 ahead of the centre) reaches it after 1.455 m.
        let wall: Vec<(f64, f64)> = (-40..=40).map(|i| (2.0, f64::from(i) * 0.05)).collect();
        let field = ObstacleField::new(&wall, FOOT, 6.0);
        let d = field.free_distance(0.0, 3.0, 0.01);
        assert!((d - 1.455).abs() <= 0.011, "{d}");
        // The same arc at any speed: curvature 0 is curvature 0, and nothing on a turn that avoids it.
        assert_eq!(field.free_distance(0.0, 1.0, 0.01), 1.0);
        // A post beside the line, 0.9 m from the footprint's side: the straight arc is free.
        let post = vec![(1.5, 0.385 + 0.9)];
        let field = ObstacleField::new(&post, FOOT, 6.0);
        assert_eq!(field.free_distance(0.0, 3.0, 0.05), 3.0);
    }

    #[test]
    fn a_candidate_is_admissible_only_if_it_can_stop_before_the_wall() {
        let wall: Vec<(f64, f64)> = (-40..=40).map(|i| (1.0, f64::from(i) * 0.05)).collect();
        let field = ObstacleField::new(&wall, FOOT, 6.0);
        // Gap 0.455 m. At 0.3 m/s, 0.1 s then braking at 0.5 m/s²: 0.03 + 0.09 = 0.12 m: stops in time.
        assert!(field.admissible(0.3, 0.0, 0.1, (0.5, 1.0)));
        // At 0.6 m/s: 0.06 + 0.36 = 0.42 m < 0.455: still; at 0.5 m/s² braking from 0.7: 0.07 + 0.49.
        assert!(field.admissible(0.6, 0.0, 0.1, (0.5, 1.0)));
        assert!(!field.admissible(0.7, 0.0, 0.1, (0.5, 1.0)));
        // Standing still is always admissible when nothing touches the footprint now.
        assert!(field.admissible(0.0, 0.0, 0.1, (0.5, 1.0)));
    }
}
