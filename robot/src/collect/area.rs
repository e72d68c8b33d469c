//! The operator's collection area on a real robot: a simple polygon in the odometry frame
//! (`collect --area "x1,y1;x2,y2;x3,y3"`), and the rule that keeps the whole footprint inside it.
//!
//! A robot has no world map to bound its maneuvers, and its operator knows where it may drive: a
//! lawn, a gravel patch, a stretch of path. The maneuvers stay what they are in the simulator; the
//! [`AreaKeeper`] cuts one short when its next few seconds would take a disc around the robot (its
//! circumscribed circle plus the planner's margin: the footprint at any heading) past the edge, and
//! turns the robot back in. Turning in place never moves that disc, so it is always allowed; driving
//! on is allowed only along an arc that keeps the disc inside (or, when the robot is already too
//! close, brings it no closer).

use crate::navigation::dwa::{self, DwaParams};
use terrapn_core::geometry::{normalize_angle, point_in_polygon, segment_distance, Pose2};

/// Seconds of the wanted arc checked against the area: braking from v_max (0.6 s at 1 m/s²)
/// and a few cycles of delay, with room to spare.
pub const LOOK_AHEAD_S: f64 = 2.0;

/// Room the robot needs beyond its disc for a maneuver to be more than a turn in place (m).
pub const MANEUVER_ROOM_M: f64 = 0.5;

/// Speed at which the robot drives back in once it faces inward (fraction of v_max): slow, since
/// it is near the edge.
const RETURN_SPEED: f64 = 0.3;

/// Heading error (rad) below which the robot drives back in instead of turning on the spot.
const RETURN_ALIGNED_RAD: f64 = 0.3;

/// At most this many vertices: an operator's polygon, not a map.
pub const MAX_VERTICES: usize = 256;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AreaError {
    #[error("--area: vertex {index} `{vertex}` is not X,Y in metres (the area is \"x1,y1;x2,y2;x3,y3;...\" in the odometry frame)")]
    BadVertex { index: usize, vertex: String },
    #[error("--area: {count} vertices; a polygon needs 3 to {max} (\"x1,y1;x2,y2;x3,y3\", closed from the last back to the first)", max = MAX_VERTICES)]
    VertexCount { count: usize },
    #[error("--area: vertices {a} and {b} are the same point ({x}, {y}); give each corner once (the last may repeat the first)")]
    RepeatedVertex { a: usize, b: usize, x: f64, y: f64 },
    #[error("--area: edge {a} (from vertex {a}) and edge {b} (from vertex {b}) cross or touch: the polygon is not simple; list the corners in order round its edge")]
    NotSimple { a: usize, b: usize },
    #[error("--area: the robot needs a circle of radius {need:.2} m inside the area to turn and drive (its footprint's corners at any heading, the planner's margin and {room:.1} m to drive), and the widest circle in this one has radius {have:.2} m", room = MANEUVER_ROOM_M)]
    TooSmall { have: f64, need: f64 },
}

/// A simple polygon, vertices in order (either winding), closed from the last back to the first.
#[derive(Debug, Clone, PartialEq)]
pub struct Area {
    vertices: Vec<[f64; 2]>,
    /// The centre of the widest circle inside, and that circle's radius.
    pole: (f64, f64),
    pole_clearance: f64,
}

impl Area {
    /// `"x1,y1;x2,y2;..."`, as `--area` takes it; a last vertex equal to the first is dropped.
    pub fn parse(text: &str) -> Result<Self, AreaError> {
        let mut vertices = Vec::new();
        for (index, part) in text.split(';').map(str::trim).enumerate() {
            if part.is_empty() && index > 0 {
                continue; // a trailing ';'
            }
            let bad = || AreaError::BadVertex {
                index,
                vertex: part.to_string(),
            };
            let (x, y) = part.split_once(',').ok_or_else(bad)?;
            let x: f64 = x.trim().parse().map_err(|_| bad())?;
            let y: f64 = y.trim().parse().map_err(|_| bad())?;
            if !(x.is_finite() && y.is_finite()) {
                return Err(bad());
            }
            vertices.push([x, y]);
        }
        Self::new(vertices)
    }

    pub fn new(mut vertices: Vec<[f64; 2]>) -> Result<Self, AreaError> {
        if vertices.len() > 3 && vertices.first() == vertices.last() {
            vertices.pop();
        }
        if !(3..=MAX_VERTICES).contains(&vertices.len()) {
            return Err(AreaError::VertexCount {
                count: vertices.len(),
            });
        }
        check_distinct(&vertices)?;
        check_simple(&vertices)?;
        let mut area = Self {
            vertices,
            pole: (0.0, 0.0),
            pole_clearance: 0.0,
        };
        (area.pole, area.pole_clearance) = area.widest_inner_circle();
        Ok(area)
    }

    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// The centre of the widest circle inside the area, and its radius (m).
    pub fn pole(&self) -> ((f64, f64), f64) {
        (self.pole, self.pole_clearance)
    }

    pub fn contains(&self, x: f64, y: f64) -> bool {
        point_in_polygon(&self.vertices, x, y)
    }

    /// Signed distance from (x, y) to the area's edge: positive inside, negative outside.
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        let n = self.vertices.len();
        let d = (0..n)
            .map(|k| segment_distance((x, y), self.vertices[k], self.vertices[(k + 1) % n]))
            .fold(f64::INFINITY, f64::min);
        if self.contains(x, y) {
            d
        } else {
            -d
        }
    }

    /// The nearest point of the edge to (x, y).
    fn nearest_edge_point(&self, x: f64, y: f64) -> (f64, f64) {
        let n = self.vertices.len();
        let mut best = (f64::INFINITY, (x, y));
        for k in 0..n {
            let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = (((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            let p = (a[0] + t * dx, a[1] + t * dy);
            let d = (x - p.0).hypot(y - p.1);
            if d < best.0 {
                best = (d, p);
            }
        }
        best.1
    }

    /// The direction (rad, odometry frame) that leads from (x, y) back into the area: straight at
    /// the widest circle's centre when the way there keeps `floor` of clearance (it may not, in a
    /// concave area), else straight away from the nearest edge (toward it, from outside).
    pub fn inward_heading(&self, x: f64, y: f64, floor: f64) -> f64 {
        let (px, py) = self.pole;
        let length = (px - x).hypot(py - y);
        let steps = (length / 0.1).ceil().clamp(1.0, 500.0) as usize;
        let clear = (0..=steps).all(|i| {
            let s = i as f64 / steps as f64;
            self.clearance(x + s * (px - x), y + s * (py - y)) >= floor
        });
        if clear {
            return (py - y).atan2(px - x);
        }
        let (ex, ey) = self.nearest_edge_point(x, y);
        if self.contains(x, y) {
            (y - ey).atan2(x - ex)
        } else {
            (ey - y).atan2(ex - x)
        }
    }

    /// The centre and radius of the widest circle inside: a grid over the bounding box, then finer
    /// grids around the best point (a few millimetres is plenty for an operator's area).
    fn widest_inner_circle(&self) -> ((f64, f64), f64) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for v in &self.vertices {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let mut step = (hi[0] - lo[0]).max(hi[1] - lo[1]) / 64.0;
        let mut best = ((lo[0], lo[1]), f64::NEG_INFINITY);
        let search = |centre: (f64, f64), half_cells: i32, step: f64, best: &mut ((f64, f64), f64)| {
            for i in -half_cells..=half_cells {
                for j in -half_cells..=half_cells {
                    let p = (centre.0 + f64::from(i) * step, centre.1 + f64::from(j) * step);
                    let c = self.clearance(p.0, p.1);
                    if c > best.1 {
                        *best = (p, c);
                    }
                }
            }
        };
        let mid = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
        search(mid, 33, step, &mut best);
        for _ in 0..6 {
            let centre = best.0;
            search(centre, 4, step / 4.0, &mut best);
            step /= 4.0;
        }
        best
    }
}

fn check_distinct(vertices: &[[f64; 2]]) -> Result<(), AreaError> {
    for a in 0..vertices.len() {
        for b in a + 1..vertices.len() {
            if (vertices[a][0] - vertices[b][0]).hypot(vertices[a][1] - vertices[b][1]) < 1e-6 {
                return Err(AreaError::RepeatedVertex {
                    a,
                    b,
                    x: vertices[a][0],
                    y: vertices[a][1],
                });
            }
        }
    }
    Ok(())
}

/// Twice the signed area of triangle (a, b, c): its sign says on which side of a→b c lies.
fn orientation(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether segments p–q and r–s share a point (touching counts).
fn segments_meet(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let eps = 1e-12;
    let (d1, d2) = (orientation(r, s, p), orientation(r, s, q));
    let (d3, d4) = (orientation(p, q, r), orientation(p, q, s));
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: f64| {
        d.abs() <= eps
            && c[0] >= a[0].min(b[0]) - 1e-9
            && c[0] <= a[0].max(b[0]) + 1e-9
            && c[1] >= a[1].min(b[1]) - 1e-9
            && c[1] <= a[1].max(b[1]) + 1e-9
    };
    on(r, s, p, d1) || on(r, s, q, d2) || on(p, q, r, d3) || on(p, q, s, d4)
}

/// Edges that are not neighbours never meet; neighbours meet only at their shared corner (an edge
/// that doubles back along the one before overlaps it).
fn check_simple(v: &[[f64; 2]]) -> Result<(), AreaError> {
    let n = v.len();
    let edge = |k: usize| (v[k], v[(k + 1) % n]);
    for a in 0..n {
        for b in a + 1..n {
            let (p, q) = edge(a);
            let (r, s) = edge(b);
            let neighbours = b == a + 1 || (a == 0 && b == n - 1);
            let meet = if neighbours {
                // Shared corner: overlap only when the turn there is a full reversal.
                let (corner, before, after) = if b == a + 1 { (q, p, s) } else { (p, q, r) };
                let (u, w) = (
                    [before[0] - corner[0], before[1] - corner[1]],
                    [after[0] - corner[0], after[1] - corner[1]],
                );
                // The sine of the turn (scale-free, so far from the odometry origin too).
                let sine = (u[0] * w[1] - u[1] * w[0]) / (u[0].hypot(u[1]) * w[0].hypot(w[1]));
                sine.abs() < 1e-9 && u[0] * w[0] + u[1] * w[1] > 0.0
            } else {
                // Within a millimetre counts as touching: rounding far from the origin must not
                // decide whether a corner lies on another edge.
                let near = |pt: [f64; 2], a0: [f64; 2], a1: [f64; 2]| {
                    segment_distance((pt[0], pt[1]), a0, a1) < 1e-3
                };
                segments_meet(p, q, r, s) || near(p, r, s) || near(q, r, s) || near(r, p, q) || near(s, p, q)
            };
            if meet {
                return Err(AreaError::NotSimple { a, b });
            }
        }
    }
    Ok(())
}

/// Keeps the collection's footprint inside an [`Area`]: cuts a maneuver short when its next
/// [`LOOK_AHEAD_S`] would take the robot's disc past the edge, and turns the robot back in until it
/// is well inside again.
#[derive(Debug, Clone)]
pub struct AreaKeeper {
    area: Area,
    /// The footprint's circumscribed radius plus the planner's margin.
    radius: f64,
    /// Turning back in since a maneuver was cut short (or the robot stood too near the edge).
    returning: bool,
    /// Returning ends this far in (m), or earlier once the maneuver's own arc stays inside: in an
    /// arm of a concave area narrower than twice this, the robot could never get this far in.
    resume_at: f64,
    /// The look-ahead's steps and their spacing (s): the planner's Δt, over [`LOOK_AHEAD_S`].
    steps: u32,
    dt: f64,
    /// Speed of the drive back in (m/s) and the turn limit (rad/s).
    v_in: f64,
    omega_max: f64,
    /// Maneuvers cut short at the edge.
    pub cut_short: u64,
}

impl AreaKeeper {
    /// Refused when the area has no room for the robot to turn and drive.
    pub fn new(area: Area, dwa: &DwaParams) -> Result<Self, AreaError> {
        let radius = dwa.half_length.hypot(dwa.half_width) + dwa.margin;
        let (_, have) = area.pole();
        let need = radius + MANEUVER_ROOM_M;
        if have < need {
            return Err(AreaError::TooSmall { have, need });
        }
        let dt = dwa.dt.max(0.05);
        Ok(Self {
            resume_at: radius + (0.5 * (have - radius)).min(1.0),
            area,
            radius,
            returning: false,
            steps: (LOOK_AHEAD_S / dt).ceil() as u32,
            dt,
            v_in: RETURN_SPEED * dwa.v_max,
            omega_max: dwa.omega_max,
            cut_short: 0,
        })
    }

    pub fn area(&self) -> &Area {
        &self.area
    }

    /// The disc around the robot's centre that holds the footprint at any heading (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Whether the arc (v, ω) from `pose` keeps the disc inside for the look-ahead; from a pose
    /// already too close to the edge, whether it brings the disc no closer.
    pub fn keeps_inside(&self, pose: &Pose2, v: f64, omega: f64) -> bool {
        let floor = self.radius.min(self.area.clearance(pose.x, pose.y)) - 1e-6;
        dwa::rollout(v, omega, self.steps, self.dt).iter().all(|q| {
            let p = pose.compose(q);
            self.area.clearance(p.x, p.y) >= floor
        })
    }

    /// `None`: the `wanted` (v, ω) keeps the robot inside, drive it. `Some`: the command that
    /// turns the robot back in instead (on the spot until it faces inward, then slowly in). The
    /// pose is the robot's estimate in the odometry frame, the same one goals are taken in; a pose
    /// that is not finite stops the robot.
    pub fn command(&mut self, pose: &Pose2, wanted: (f64, f64)) -> Option<(f64, f64)> {
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            return Some((0.0, 0.0));
        }
        let here = self.area.clearance(pose.x, pose.y);
        if here < self.radius {
            // A corner may be over the edge (the start, or odometry's correction): back in first.
            self.returning = true;
        } else if self.returning && (here >= self.resume_at || self.keeps_inside(pose, wanted.0, wanted.1)) {
            self.returning = false;
        }
        if !self.returning {
            if self.keeps_inside(pose, wanted.0, wanted.1) {
                return None;
            }
            self.returning = true;
            self.cut_short += 1;
        }
        let heading = self.area.inward_heading(pose.x, pose.y, self.radius.min(here));
        let err = normalize_angle(heading - pose.theta);
        let omega = (1.5 * err).clamp(-self.omega_max, self.omega_max);
        if err.abs() < RETURN_ALIGNED_RAD && self.keeps_inside(pose, self.v_in, omega) {
            Some((self.v_in, omega))
        } else {
            Some((0.0, omega))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l_shape() -> Area {
        // 8 × 8 with the top-right 4 × 4 cut away.
        Area::parse("0,0; 8,0; 8,4; 4,4; 4,8; 0,8").expect("L")
    }

    #[test]
    fn areas_parse_and_bad_ones_say_why() {
        let a = Area::parse("0,0;4,0;4,3;0,3;0,0").expect("closed square");
        assert_eq!(a.vertices().len(), 4, "the repeated first vertex is dropped");
        assert!(matches!(
            Area::parse("0,0;4,0"),
            Err(AreaError::VertexCount { count: 2 })
        ));
        assert!(matches!(
            Area::parse("0,0;4,x;4,3"),
            Err(AreaError::BadVertex { index: 1, .. })
        ));
        assert!(matches!(
            Area::parse("0,0;4,0;nan,3"),
            Err(AreaError::BadVertex { .. })
        ));
        assert!(matches!(
            Area::parse("0,0;4,0;4,0;0,3"),
            Err(AreaError::RepeatedVertex { a: 1, b: 2, .. })
        ));
        // A bow tie: edges 0 (0,0→4,4) and 2 (4,0→0,4) cross at (2, 2).
        assert!(matches!(
            Area::parse("0,0;4,4;4,0;0,4"),
            Err(AreaError::NotSimple { a: 0, b: 2 })
        ));
        // A spike that doubles back along the edge before it.
        assert!(matches!(
            Area::parse("0,0;4,0;2,0;2,3"),
            Err(AreaError::NotSimple { .. })
        ));
        // Three points on a line enclose nothing: its edges overlap.
        assert!(Area::parse("0,0;1,0;2,0").is_err());
        let msg = Area::parse("0,0;1,1;1,0;0,1").expect_err("bow tie").to_string();
        assert!(msg.contains("not simple") && msg.contains("--area"), "{msg}");
    }

    /// By hand: in the L, (1, 2) is 1 m from the left edge x = 0; (6, 6) is outside, in the
    /// cut-away corner, 2 m from the inner edges x = 4 and y = 4; (5, 3) is 1 m below y = 4 and
    /// from the bottom edge 3 m; (−3, −4) is 5 m from the corner (0, 0).
    #[test]
    fn clearance_is_the_signed_distance_to_the_edge() {
        let a = l_shape();
        assert!((a.clearance(1.0, 2.0) - 1.0).abs() < 1e-12);
        assert!((a.clearance(6.0, 6.0) + 2.0).abs() < 1e-12);
        assert!((a.clearance(5.0, 3.0) - 1.0).abs() < 1e-12);
        assert!((a.clearance(-3.0, -4.0) + 5.0).abs() < 1e-12);
    }

    /// The L's widest circle: centred on the diagonal of its inner corner, tangent to the outer
    /// walls x = 0 and y = 0 and touching the inner corner (4, 4): centre (c, c) with
    /// c = √2·(4 − c), so c = 4√2 / (1 + √2) ≈ 2.343.
    #[test]
    fn the_widest_inner_circle_of_an_l_is_at_its_bend() {
        let ((x, y), r) = l_shape().pole();
        let c = 4.0 * 2f64.sqrt() / (1.0 + 2f64.sqrt());
        assert!((r - c).abs() < 0.01, "radius {r}, by hand {c}");
        assert!((x - c).abs() < 0.02 && (y - c).abs() < 0.02, "centre ({x}, {y})");
    }

    /// In the L, whose widest circle is centred at (c, c), c = 4√2 / (1 + √2) ≈ 2.343 (above): from
    /// the top of its upright arm, (2, 7.5), the way there is clear, so the heading is
    /// atan2(2.343 − 7.5, 2.343 − 2) ≈ −1.504 rad; from 1 m past the right edge of its foot, (9, 2),
    /// with that metre allowed, atan2(2.343 − 2, 2.343 − 9) ≈ 3.090 rad. By hand, to the circle
    /// search's centimetre.
    #[test]
    fn the_inward_heading_points_back_into_the_area() {
        let a = l_shape();
        let h = a.inward_heading(2.0, 7.5, 0.3);
        assert!((h - (-1.504)).abs() < 0.01, "{h}");
        let out = a.inward_heading(9.0, 2.0, -1.0);
        assert!((out - 3.090).abs() < 0.01, "{out}");
    }

    /// A U: a 8 × 4 m base and two arms 2.3 m wide (half width 1.15 m: the robot's disc, 0.648 m,
    /// plus 0.5 m) and 6 m long. From up an arm the base's widest circle, centred at (4, 2), is out of
    /// sight behind the inner corner.
    fn u_shape() -> Area {
        Area::parse("0,0; 8,0; 8,10; 5.7,10; 5.7,4; 2.3,4; 2.3,10; 0,10").expect("U")
    }

    /// In the U's left arm at (0.9, 8), asked for 1 m of clearance all the way (more than the
    /// 0.9 m it has), no straight way to the widest circle qualifies, so the robot heads away from
    /// the nearest edge: the left wall x = 0 (0.9 m off; the arm's right wall 1.4 m): along +x.
    /// With 0.6 m asked for, the way down the arm to the base's widest circle qualifies.
    #[test]
    fn without_a_clear_way_to_the_widest_circle_the_robot_heads_away_from_the_nearest_edge() {
        let u = u_shape();
        let h = u.inward_heading(0.9, 8.0, 1.0);
        assert!(h.abs() < 1e-9, "{h}");
        let ((px, py), _) = u.pole();
        let to_pole = u.inward_heading(0.9, 8.0, 0.6);
        assert!((to_pole - (py - 8.0).atan2(px - 0.9)).abs() < 1e-9, "{to_pole}");
    }

    /// What ten minutes of maneuvers did in an area.
    struct Drive {
        driven: f64,
        returning_share: f64,
        cut_short: u64,
        avoiding_cycles: u32,
    }

    /// Scan points (robot frame) of a round post (x, y, r) from `pose`: one every 0.5° of the side
    /// the lidar sees, out to 10 m.
    fn post_points(pose: &Pose2, post: [f64; 3]) -> Vec<(f64, f64)> {
        let [px, py, r] = post;
        if pose.distance_to(px, py) > 10.0 {
            return Vec::new();
        }
        (0..720)
            .filter_map(|i| {
                let a = f64::from(i) * std::f64::consts::TAU / 720.0;
                let (x, y) = (px + r * a.cos(), py + r * a.sin());
                // The side facing the robot only.
                let facing = (x - px) * (pose.x - px) + (y - py) * (pose.y - py) > 0.0;
                facing.then(|| pose.inverse_transform_point(x, y))
            })
            .collect()
    }

    /// Ten minutes of the collection's maneuvers in `area` from (x, y, θ), on a kinematic robot
    /// that follows each command within its acceleration limits one cycle late: every corner of the
    /// footprint inside at every step and no corner of the area inside the footprint (judged with
    /// the core's point-in-polygon test, not the keeper's clearance).
    fn ten_minutes_in(area: &Area, start: Pose2, post: Option<[f64; 3]>) -> Drive {
        use crate::collect::maneuvers::{Boundary, Driver, Mode};
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = terrapn_core::config::ConfigSet::load(&dir).expect("config");
        let dwa = DwaParams::new(&config.robot, &config.navigation);
        let keeper = AreaKeeper::new(area.clone(), &dwa).expect("room");
        let mut driver = Driver::in_area(dwa.clone(), keeper, 12.0, 7);
        let (hl, hw) = (dwa.half_length, dwa.half_width);
        let r = &config.robot;
        let mut pose = start;
        let (mut v, mut w, mut queued) = (0.0, 0.0, (0.0, 0.0));
        let (mut driven, mut returning, mut avoiding) = (0.0, 0u32, 0u32);
        for k in 0..6000 {
            let t = f64::from(k) * 0.1;
            let points = post.map(|p| post_points(&pose, p)).unwrap_or_default();
            let (cv, cw, mode) = driver.command(t, &pose, (v, w), &points);
            returning += u32::from(mode == Mode::ReturningInside);
            avoiding += u32::from(mode == Mode::Avoiding);
            // One cycle of delay, then the acceleration limits.
            let (tv, tw) = std::mem::replace(&mut queued, (cv, cw));
            v += (tv - v).clamp(-r.accel_max * 0.1, r.accel_max * 0.1);
            w += (tw - w).clamp(-r.omega_accel_max * 0.1, r.omega_accel_max * 0.1);
            for _ in 0..10 {
                pose = pose.advance_arc(v, w, 0.01);
                driven += v.abs() * 0.01;
                for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    let (cx, cy) = pose.transform_point(sx * hl, sy * hw);
                    assert!(
                        point_in_polygon(area.vertices(), cx, cy),
                        "t = {t:.1} s: corner ({cx:.3}, {cy:.3}) left the area, robot at {pose:?}"
                    );
                }
                for vertex in area.vertices() {
                    let (lx, ly) = pose.inverse_transform_point(vertex[0], vertex[1]);
                    assert!(
                        lx.abs() > hl || ly.abs() > hw,
                        "t = {t:.1} s: the area's corner {vertex:?} is inside the footprint at {pose:?}"
                    );
                }
                if let Some([px, py, pr]) = post {
                    let (lx, ly) = pose.inverse_transform_point(px, py);
                    let gap = (lx.abs() - hl).max(0.0).hypot((ly.abs() - hw).max(0.0));
                    assert!(
                        gap > pr,
                        "t = {t:.1} s: the footprint touches the post at {pose:?}"
                    );
                }
            }
        }
        let Boundary::Area(keeper) = driver.boundary() else {
            panic!("the driver lost its area");
        };
        Drive {
            driven,
            returning_share: f64::from(returning) / 6000.0,
            cut_short: keeper.cut_short,
            avoiding_cycles: avoiding,
        }
    }

    /// In the L with a 0.2 m post in its foot, and in the U starting up its left arm (where the
    /// widest circle is out of sight and an arm is narrower than the distance in that ends a
    /// return): the footprint stays inside and off the post, the edge is met, the planner takes
    /// over at the post, and the robot spends most of its time maneuvering, not turning back in.
    #[test]
    fn ten_minutes_of_maneuvers_keep_the_footprint_inside_an_l_and_a_u() {
        let l_start = Pose2 {
            x: 2.0,
            y: 2.0,
            theta: 0.3,
        };
        let u_start = Pose2 {
            x: 1.15,
            y: 8.0,
            theta: 1.2,
        };
        for (name, area, start, post) in [
            ("L", l_shape(), l_start, Some([6.0, 2.0, 0.2])),
            ("U", u_shape(), u_start, None),
        ] {
            let d = ten_minutes_in(&area, start, post);
            if post.is_some() {
                assert!(d.avoiding_cycles >= 1, "{name}: the post was never near");
            }
            assert!(d.cut_short >= 5, "{name}: the edge was met {} times", d.cut_short);
            assert!(d.driven >= 50.0, "{name}: only {:.1} m driven in 600 s", d.driven);
            assert!(
                d.returning_share < 0.5,
                "{name}: turning back in for {:.0} % of the time",
                100.0 * d.returning_share
            );
        }
    }

    #[test]
    fn an_area_too_small_for_the_robot_is_refused_with_both_radii() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = terrapn_core::config::ConfigSet::load(&dir).expect("config");
        let dwa = DwaParams::new(&config.robot, &config.navigation);
        // A 1.5 m square: its widest circle has radius 0.75 m; the robot's disc alone is wider
        // (0.99 × 0.67 m: half diagonal 0.598 m, plus the margin, plus 0.5 m of room).
        let err = AreaKeeper::new(Area::parse("0,0;1.5,0;1.5,1.5;0,1.5").expect("square"), &dwa)
            .expect_err("too small");
        let need = 0.495f64.hypot(0.335) + dwa.margin + MANEUVER_ROOM_M;
        match err {
            AreaError::TooSmall { have, need: n } => {
                assert!((have - 0.75).abs() < 0.005, "have {have}");
                assert!((n - need).abs() < 1e-9, "need {n}, by hand {need}");
            }
            other => panic!("{other}"),
        }
    }
}
