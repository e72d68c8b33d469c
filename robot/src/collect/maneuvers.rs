//! Autonomous data-collection maneuvers, per the paper: rectangles, serpentines and random motion,
//! each in a slow range ([0, v_max/2] × [−ω_max/2, ω_max/2]) and a fast one ([0, v_max] × [−ω_max, ω_max]).
//! Near an obstacle the driver hands over to DWA until the maneuver's own path is free again; near the
//! world's edge it turns back toward the middle. With waypoints (one per surface of the world) it
//! drives to the next one every `maneuvers_per_stop` maneuvers, so every surface gets data.

use super::area::AreaKeeper;
use crate::navigation::dwa::{self, DwaParams};
use crate::navigation::obstacles::{Footprint, ObstacleField};
use rand::{Rng, SeedableRng};
use std::f64::consts::{FRAC_PI_2, TAU};
use terrapn_core::config::Bounds;
use terrapn_core::geometry::{normalize_angle, Pose2};

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Kind {
    Rectangle,
    Serpentine,
    Random,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Range {
    Slow,
    Fast,
}

/// What the driver is doing this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    Maneuver(Kind, Range),
    Avoiding,
    ReturningInside,
    /// Driving to the next surface's waypoint.
    Transit,
}

/// Where the maneuvers may take the robot.
#[derive(Debug, Clone)]
pub enum Boundary {
    /// The simulated world's rectangle: the robot turns back toward its middle once its centre is
    /// within `margin` of the edge (the world's edge is a wall the simulator would stop it at).
    World { bounds: Bounds, margin: f64 },
    /// The operator's area on a robot: the footprint never leaves it ([`AreaKeeper`]).
    Area(AreaKeeper),
}

/// The six maneuvers in turn, `duration` seconds each (slow ones [`SLOW_DURATION_FACTOR`] times
/// that), then again with new random parameters.
pub struct Driver {
    rng: rand::rngs::StdRng,
    v_max: f64,
    omega_max: f64,
    duration: f64,
    started: f64,
    index: usize,
    /// Current leg: (v, ω, ends at).
    leg: (f64, f64, f64),
    rectangle_turning: bool,
    serpentine: (f64, f64, f64),
    dwa: DwaParams,
    boundary: Boundary,
    waypoints: Vec<(f64, f64)>,
    next_waypoint: usize,
    maneuvers_per_stop: usize,
    maneuvers_here: usize,
    transit: Option<(f64, f64)>,
    transit_since: f64,
    /// Transit speeds as fractions of v_max, each held for [`TRANSIT_SPEED_LEG_M`] in turn.
    transit_speeds: Vec<f64>,
    /// Distance driven in transits so far (picks the speed, [`TRANSIT_SPEED_LEG_M`]), and where the
    /// last transit cycle was (`None` between transits, so maneuvering is not counted).
    transit_travelled: f64,
    transit_last: Option<(f64, f64)>,
    /// Transits given up because the stop was not reached within [`TRANSIT_TIMEOUT_S`].
    pub transits_abandoned: u64,
}

/// Slow maneuvers last this many times as long as fast ones. Their speeds are half the fast range's,
/// and a label needs the robot to drive over the patch's ground: in equal time the slow range drives
/// half the distance and labels half the patches, so with equal durations the slowest speed bin got
/// a tenth of the samples.
pub const SLOW_DURATION_FACTOR: f64 = 2.0;

/// A stop not reached within this long (blocked, or the way round too long) is skipped: the tour goes
/// on instead of steering at it for the rest of the collection. This is for transits at
/// [`TIMEOUT_TRANSIT_SPEED`]; slower ones get proportionally longer.
pub const TRANSIT_TIMEOUT_S: f64 = 90.0;

/// The transit speed (fraction of v_max) [`TRANSIT_TIMEOUT_S`] is for: 0.45 m/s at v_max 0.6, the
/// default single speed.
pub const TIMEOUT_TRANSIT_SPEED: f64 = 0.75;

/// The transit speeds (fractions of v_max) when `collect --transit-speeds` names none other: one.
/// Three (0.75, 0.25, 0.5) give every speed bin straight, steady driving on every surface a transit
/// crosses, but are not the default yet (`docs/labels.md`, "Transits at three speeds").
pub const DEFAULT_TRANSIT_SPEEDS: [f64; 1] = [TIMEOUT_TRANSIT_SPEED];

/// Transit speeds (fractions of v_max) are checked against this range: above v_max the driver could
/// not follow, and at 0 a transit would never arrive.
pub const TRANSIT_SPEED_RANGE: (f64, f64) = (0.05, 1.0);

/// Travel at one transit speed before the next (m): equal distance labels about as many patches at
/// each speed, and a stretch this long holds several IMU windows at a steady speed.
pub const TRANSIT_SPEED_LEG_M: f64 = 1.5;

/// The transits' average speed (m/s) while heading at their stop: with equal distance at each of
/// `fractions` (of v_max, clamped into [`TRANSIT_SPEED_RANGE`] as the driver clamps them), their
/// harmonic mean.
pub fn mean_transit_speed(v_max: f64, fractions: &[f64]) -> f64 {
    if fractions.is_empty() {
        return mean_transit_speed(v_max, &DEFAULT_TRANSIT_SPEEDS);
    }
    let n = fractions.len() as f64;
    v_max * n
        / fractions
            .iter()
            .map(|f| 1.0 / f.clamp(TRANSIT_SPEED_RANGE.0, TRANSIT_SPEED_RANGE.1))
            .sum::<f64>()
}

/// Each kind slow, then fast: with two maneuvers per stop of a surface tour, every surface gets both
/// speed ranges at every visit (a fixed order of all slow ones, then all fast ones, gave one surface
/// only fast maneuvers and the next only slow ones: vibration from speed passed for roughness).
const PROGRAM: [(Kind, Range); 6] = [
    (Kind::Rectangle, Range::Slow),
    (Kind::Rectangle, Range::Fast),
    (Kind::Serpentine, Range::Slow),
    (Kind::Serpentine, Range::Fast),
    (Kind::Random, Range::Slow),
    (Kind::Random, Range::Fast),
];

impl Driver {
    /// In a simulated world whose edge is the rectangle `bounds`.
    pub fn new(dwa: DwaParams, bounds: Bounds, duration: f64, seed: u64) -> Self {
        Self::inside(dwa, Boundary::World { bounds, margin: 2.5 }, duration, seed)
    }

    /// On a robot, inside the operator's area.
    pub fn in_area(dwa: DwaParams, keeper: AreaKeeper, duration: f64, seed: u64) -> Self {
        Self::inside(dwa, Boundary::Area(keeper), duration, seed)
    }

    fn inside(dwa: DwaParams, boundary: Boundary, duration: f64, seed: u64) -> Self {
        Self {
            rng: rand::rngs::StdRng::seed_from_u64(seed),
            v_max: dwa.v_max,
            omega_max: dwa.omega_max,
            duration,
            started: 0.0,
            index: 0,
            leg: (0.0, 0.0, 0.0),
            rectangle_turning: false,
            serpentine: (0.0, 0.0, 0.0),
            dwa,
            boundary,
            waypoints: Vec::new(),
            next_waypoint: 0,
            maneuvers_per_stop: 2,
            maneuvers_here: 0,
            transit: None,
            transit_since: 0.0,
            transit_speeds: DEFAULT_TRANSIT_SPEEDS.to_vec(),
            transit_travelled: 0.0,
            transit_last: None,
            transits_abandoned: 0,
        }
    }

    /// Drive transits at these speeds (fractions of v_max, each in [`TRANSIT_SPEED_RANGE`]), each
    /// held for [`TRANSIT_SPEED_LEG_M`] of travel in turn. Transits are the collection's long straight
    /// drives at a held speed, its cleanest labels; at the one default speed they fill the fast bin
    /// alone, and the slower bins get only the maneuvers' turning, speed-changing samples. Changing
    /// by distance, not by transit, gives every surface a transit crosses every speed (a speed per
    /// transit gave each stretch of ground one). Empty keeps the default; each is clamped into the
    /// range, so the speeds driven are the ones the tour was planned with.
    pub fn with_transit_speeds(mut self, fractions: &[f64]) -> Self {
        if !fractions.is_empty() {
            let (lo, hi) = TRANSIT_SPEED_RANGE;
            self.transit_speeds = fractions.iter().map(|f| f.clamp(lo, hi)).collect();
        }
        self
    }

    pub fn boundary(&self) -> &Boundary {
        &self.boundary
    }

    /// Tour `waypoints` in order (and again), `maneuvers_per_stop` maneuvers at each.
    pub fn with_waypoints(mut self, waypoints: Vec<(f64, f64)>, maneuvers_per_stop: usize) -> Self {
        self.waypoints = waypoints;
        self.maneuvers_per_stop = maneuvers_per_stop.max(1);
        self
    }

    /// Steer to the transit waypoint; `None` once there (within 1 m) or once it has taken too long.
    fn transit_command(&mut self, t: f64, pose: &Pose2) -> Option<(f64, f64)> {
        let (x, y) = self.transit?;
        if pose.distance_to(x, y) < 1.0 {
            self.transit = None;
            self.transit_last = None;
            return None;
        }
        let fraction = self.transit_speed_fraction(pose);
        let mean = mean_transit_speed(1.0, &self.transit_speeds);
        if t - self.transit_since > TRANSIT_TIMEOUT_S * TIMEOUT_TRANSIT_SPEED / mean {
            self.transit = None;
            self.transit_last = None;
            self.transits_abandoned += 1;
            return None;
        }
        let err = normalize_angle((y - pose.y).atan2(x - pose.x) - pose.theta);
        let v = if err.abs() < 0.4 {
            fraction * self.v_max
        } else {
            0.05
        };
        Some((
            v.min(self.v_max),
            (1.5 * err).clamp(-self.omega_max, self.omega_max),
        ))
    }

    /// Advance the transit odometer to `pose`; the speed fraction of the leg it is now in.
    fn transit_speed_fraction(&mut self, pose: &Pose2) -> f64 {
        if let Some((x, y)) = self.transit_last {
            self.transit_travelled += pose.distance_to(x, y);
        }
        self.transit_last = Some((pose.x, pose.y));
        let leg = (self.transit_travelled / TRANSIT_SPEED_LEG_M) as usize;
        self.transit_speeds
            .get(leg % self.transit_speeds.len().max(1))
            .copied()
            .unwrap_or(TIMEOUT_TRANSIT_SPEED)
    }

    fn limits(&self, range: Range) -> (f64, f64) {
        match range {
            Range::Slow => (self.v_max / 2.0, self.omega_max / 2.0),
            Range::Fast => (self.v_max, self.omega_max),
        }
    }

    /// What the current maneuver asks for at time `t`.
    fn maneuver(&mut self, t: f64) -> (f64, f64, Mode) {
        let (_, current_range) = PROGRAM[self.index];
        let duration = match current_range {
            Range::Slow => self.duration * SLOW_DURATION_FACTOR,
            Range::Fast => self.duration,
        };
        if t - self.started >= duration {
            self.maneuvers_here += 1;
            if !self.waypoints.is_empty() && self.maneuvers_here >= self.maneuvers_per_stop {
                self.maneuvers_here = 0;
                self.transit = Some(self.waypoints[self.next_waypoint % self.waypoints.len()]);
                self.transit_since = t;
                self.next_waypoint += 1;
            }
            self.index = (self.index + 1) % PROGRAM.len();
            self.started = t;
            self.leg.2 = t;
            self.rectangle_turning = false;
        }
        let (kind, range) = PROGRAM[self.index];
        let (vr, wr) = self.limits(range);
        let mode = Mode::Maneuver(kind, range);
        match kind {
            Kind::Rectangle => {
                if t >= self.leg.2 {
                    self.rectangle_turning = !self.rectangle_turning;
                    if self.rectangle_turning {
                        // A 90° corner: anything from turning in place to a wide arc.
                        let w = wr
                            * self.rng.gen_range(0.4..=1.0)
                            * if self.rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                        self.leg = (vr * self.rng.gen_range(0.0..0.6), w, t + FRAC_PI_2 / w.abs());
                    } else {
                        let v = vr * self.rng.gen_range(0.3..=1.0);
                        self.leg = (v, 0.0, t + self.rng.gen_range(2.0..4.0_f64.max(8.0 * v)).min(8.0));
                    }
                }
                (self.leg.0, self.leg.1, mode)
            }
            Kind::Serpentine => {
                if t >= self.leg.2 {
                    self.serpentine = (
                        vr * self.rng.gen_range(0.3..=1.0),
                        wr * self.rng.gen_range(0.5..=1.0),
                        self.rng.gen_range(4.0..8.0),
                    );
                    self.leg.2 = t + self.serpentine.2 * 2.0;
                }
                let (v, amp, period) = self.serpentine;
                (v, amp * (TAU * (t - self.started) / period).sin(), mode)
            }
            Kind::Random => {
                if t >= self.leg.2 {
                    self.leg = (
                        self.rng.gen_range(0.0..=vr),
                        self.rng.gen_range(-wr..=wr),
                        t + self.rng.gen_range(1.5..4.0),
                    );
                }
                (self.leg.0, self.leg.1, mode)
            }
        }
    }

    /// The command for this cycle, from the odometry pose, the current velocity and the scan points
    /// (robot frame).
    pub fn command(
        &mut self,
        t: f64,
        pose: &Pose2,
        current: (f64, f64),
        points: &[(f64, f64)],
    ) -> (f64, f64, Mode) {
        let (mut v, mut w, mut mode) = match self.transit_command(t, pose) {
            Some((v, w)) => {
                // The maneuver clock waits until the robot arrives.
                self.started = t;
                self.leg.2 = t;
                (v, w, Mode::Transit)
            }
            None => self.maneuver(t),
        };
        if let Some((rv, rw)) = self.keep_inside(pose, (v, w)) {
            (v, w, mode) = (rv, rw, Mode::ReturningInside);
        }
        // Hand over to DWA when the wanted path would come close to an obstacle.
        let wanted = dwa::rollout(v, w, self.dwa.s_num, self.dwa.dt);
        let inflated = Footprint {
            half_length: self.dwa.half_length + self.dwa.margin + 0.3,
            half_width: self.dwa.half_width + self.dwa.margin + 0.3,
        };
        let near = ObstacleField::new(points, inflated, 10.0 + inflated.circumscribed());
        if !points.is_empty() && wanted.iter().any(|q| near.touches(q, 0.0)) {
            let goal_direction = wanted.last().map_or(0.0, |p| p.y.atan2(p.x.max(1e-3)));
            return match dwa::plan_dwa(current.0, current.1, goal_direction, points, &self.dwa) {
                Some(c) if self.allowed_by_boundary(pose, c.v, c.omega) => (c.v, c.omega, Mode::Avoiding),
                // Nothing admissible (or only ways out of the area): brake if moving (spinning at
                // speed sweeps the corners into what is beside), turn away on the spot if standing
                // (turning in place never moves the footprint's disc toward the area's edge).
                _ if current.0.abs() > 0.05 => (0.0, 0.0, Mode::Avoiding),
                // On a robot the spin is checked against the scan too; blocked, it stands.
                _ if matches!(self.boundary, Boundary::Area(_))
                    && dwa::rollout(0.0, self.omega_max * 0.5, self.dwa.s_num, self.dwa.dt)
                        .iter()
                        .any(|q| near.touches(q, 0.0)) =>
                {
                    (0.0, 0.0, Mode::Avoiding)
                }
                _ => (0.0, self.omega_max * 0.5, Mode::Avoiding),
            };
        }
        (v, w, mode)
    }

    /// The command that turns the robot back inside its boundary when `wanted` would leave it
    /// (`None`: drive `wanted`).
    fn keep_inside(&mut self, pose: &Pose2, wanted: (f64, f64)) -> Option<(f64, f64)> {
        match &mut self.boundary {
            Boundary::World { bounds: b, margin: m } => {
                let (b, m) = (*b, *m);
                let outside = pose.x < b.min_x + m
                    || pose.x > b.max_x - m
                    || pose.y < b.min_y + m
                    || pose.y > b.max_y - m;
                outside.then(|| {
                    let to_centre =
                        ((b.min_y + b.max_y) / 2.0 - pose.y).atan2((b.min_x + b.max_x) / 2.0 - pose.x);
                    let err = normalize_angle(to_centre - pose.theta);
                    let v = if err.abs() < 0.5 { 0.3 } else { 0.05 };
                    (v, (1.5 * err).clamp(-self.omega_max, self.omega_max))
                })
            }
            Boundary::Area(keeper) => keeper.command(pose, wanted),
        }
    }

    /// Whether the planner's way round an obstacle stays inside the area (the world's rectangle
    /// allows anything: its edge is checked on the next cycle).
    fn allowed_by_boundary(&self, pose: &Pose2, v: f64, omega: f64) -> bool {
        match &self.boundary {
            Boundary::World { .. } => true,
            Boundary::Area(keeper) => keeper.keeps_inside(pose, v, omega),
        }
    }
}

/// Counts of commanded (v, ω) over a grid: the coverage of the velocity space.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Coverage {
    pub v_bins: usize,
    pub omega_bins: usize,
    pub v_max: f64,
    pub omega_max: f64,
    /// `counts[i][j]`: v bin i (slow to fast), ω bin j (right to left).
    pub counts: Vec<Vec<u64>>,
}

impl Coverage {
    pub fn new(v_bins: usize, omega_bins: usize, v_max: f64, omega_max: f64) -> Self {
        Self {
            v_bins,
            omega_bins,
            v_max,
            omega_max,
            counts: vec![vec![0; omega_bins]; v_bins],
        }
    }

    pub fn add(&mut self, v: f64, w: f64) {
        let i = ((v / self.v_max) * self.v_bins as f64)
            .floor()
            .clamp(0.0, self.v_bins as f64 - 1.0) as usize;
        let j = ((w + self.omega_max) / (2.0 * self.omega_max) * self.omega_bins as f64)
            .floor()
            .clamp(0.0, self.omega_bins as f64 - 1.0) as usize;
        self.counts[i][j] += 1;
    }

    /// Fraction of grid cells visited at least `min` times.
    pub fn fraction_covered(&self, min: u64) -> f64 {
        let covered = self.counts.iter().flatten().filter(|&&c| c >= min).count();
        covered as f64 / (self.v_bins * self.omega_bins) as f64
    }

    /// A text table, fast rows on top.
    pub fn table(&self) -> String {
        let mut s = format!("(v, ω) coverage: rows v bins of {:.2} m/s (fast on top), columns ω from −{:.1} to +{:.1} rad/s\n", self.v_max / self.v_bins as f64, self.omega_max, self.omega_max);
        for (i, row) in self.counts.iter().enumerate().rev() {
            let lo = self.v_max * i as f64 / self.v_bins as f64;
            s += &format!("v≥{lo:4.2} |");
            for c in row {
                s += &format!("{c:6}");
            }
            s += "\n";
        }
        s
    }

    /// A heat map of the grid.
    pub fn picture(&self) -> image::RgbImage {
        use terrapn_core::draw;
        let cell = 48i64;
        let (left, top) = (70i64, 30i64);
        let w = left + cell * self.omega_bins as i64 + 20;
        let h = top + cell * self.v_bins as i64 + 40;
        let mut img = image::RgbImage::from_pixel(w as u32, h as u32, image::Rgb([255, 255, 255]));
        let max = self.counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
        for (i, row) in self.counts.iter().enumerate() {
            for (j, &c) in row.iter().enumerate() {
                let x = left + j as i64 * cell;
                let y = top + (self.v_bins - 1 - i) as i64 * cell;
                let color = if c == 0 {
                    image::Rgb([230, 230, 230])
                } else {
                    draw::ramp((c as f64).ln_1p() / max.ln_1p())
                };
                draw::filled_rect(&mut img, x, y, cell - 2, cell - 2, color);
                draw::text(
                    &mut img,
                    x + 4,
                    y + cell / 2 - 4,
                    &format!("{c}"),
                    image::Rgb([0, 0, 0]),
                    1,
                );
            }
        }
        draw::text(
            &mut img,
            4,
            8,
            "commanded (v, w) during collection",
            image::Rgb([0, 0, 0]),
            1,
        );
        draw::text(
            &mut img,
            left,
            h - 24,
            &format!("w: -{:.1} .. +{:.1} rad/s", self.omega_max, self.omega_max),
            image::Rgb([0, 0, 0]),
            1,
        );
        draw::text(
            &mut img,
            4,
            top,
            &format!("v {:.1}", self.v_max),
            image::Rgb([0, 0, 0]),
            1,
        );
        draw::text(
            &mut img,
            4,
            top + cell * self.v_bins as i64 - 12,
            "v 0",
            image::Rgb([0, 0, 0]),
            1,
        );
        img
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn driver() -> Driver {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = terrapn_core::config::ConfigSet::load(&dir).expect("config");
        let bounds = Bounds {
            min_x: -100.0,
            max_x: 100.0,
            min_y: -100.0,
            max_y: 100.0,
        };
        Driver::new(DwaParams::new(&config.robot, &config.navigation), bounds, 8.0, 1)
            .with_waypoints(vec![(50.0, 0.0)], 1)
            .with_transit_speeds(&[0.75, 0.25, 0.5])
    }

    /// Driving straight at a stop 50 m ahead, the commanded speed steps through the fractions of
    /// v_max leg by leg: 0.75 for the first 1.5 m, then 0.25, 0.5, 0.75 again, ... (by hand from
    /// the distance driven, not from the driver's own odometer).
    #[test]
    fn a_transit_holds_each_speed_for_one_leg_in_turn() {
        let mut d = driver();
        d.transit = Some((50.0, 0.0));
        let v_max = d.v_max;
        let mut x = 0.0;
        let mut t = 0.0;
        let mut legs_seen = std::collections::BTreeSet::new();
        while x < 9.0 {
            let pose = Pose2 {
                x,
                y: 0.0,
                theta: 0.0,
            };
            let (v, w, mode) = d.command(t, &pose, (0.0, 0.0), &[]);
            assert_eq!(mode, Mode::Transit);
            assert!(w.abs() < 1e-9, "heading straight at the stop, yet ω = {w}");
            // Sample away from the leg boundaries, where the odometer's step decides the leg.
            let into_leg = x % 1.5;
            if (0.05..1.45).contains(&into_leg) {
                let leg = (x / 1.5) as usize;
                let wanted = [0.75, 0.25, 0.5][leg % 3] * v_max;
                assert!(
                    (v - wanted).abs() < 1e-9,
                    "at {x:.2} m: v = {v}, leg {leg} wants {wanted}"
                );
                legs_seen.insert(leg);
            }
            x += 0.02;
            t += 0.1;
        }
        assert_eq!(legs_seen.len(), 6, "legs {legs_seen:?}");
    }

    /// The time-average transit speed at equal distance per speed: by hand, 1.5 m at each of 0.45,
    /// 0.15 and 0.30 m/s takes 3.33 + 10 + 5 = 18.33 s for 4.5 m, 0.2455 m/s.
    #[test]
    fn the_mean_transit_speed_is_distance_over_time() {
        assert!(
            (mean_transit_speed(0.6, &[0.75, 0.25, 0.5]) - 4.5 / (1.5 / 0.45 + 1.5 / 0.15 + 1.5 / 0.30))
                .abs()
                < 1e-9
        );
    }
}
