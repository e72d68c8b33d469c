//! One cycle's candidates, each with the geometry every critic reads, worked out once: the scan
//! against the footprint (admissibility, free distance along the judged arc, whether the robot is
//! boxed in) and the ground under the wheel tracks. Every candidate slower than v_max / 2 is judged
//! on the arc of its ω ([`judged_curvature`]), so about half of them share a course with another:
//! a course's arc, free distance and ground are computed the first time it is met.

use super::arcs::{
    boxed_in, curvature_arc, judged_curvature, rollout, turned_ground_arc, turned_heading, turns_in_place,
};
use super::critics::{Candidate, Course};
use super::ground::GroundCost;
use super::obstacles::{ObstacleField, FREE_DISTANCE_STEP};
use super::params::DwaParams;
use super::request::PlanRequest;
use terrapn_core::geometry::Pose2;

/// Ground under the (left, right) wheel track at each point of an arc.
pub type Tracks = Vec<[Option<f64>; 2]>;

/// A course met this cycle: its arc, its free distance, and its ground at each speed read so far.
struct CourseGeometry {
    course: Course,
    arc: Vec<Pose2>,
    free_distance: f64,
    ground: Vec<(f64, Tracks)>,
}

/// Makes the candidates of one cycle, sharing what candidates of one course share.
pub struct Candidates<'a> {
    p: &'a DwaParams,
    obstacles: ObstacleField,
    boxed: bool,
    decel: (f64, f64),
    ground: &'a dyn GroundCost,
    /// The goal's distance: judged ground stops there.
    limit: f64,
    /// The measured speed, at which ground is read unless `velocity_conditioned`.
    v_now: f64,
    courses: Vec<CourseGeometry>,
}

impl<'a> Candidates<'a> {
    pub fn new(req: &PlanRequest<'a>, p: &'a DwaParams) -> Self {
        let obstacles = ObstacleField::new(req.points, p.footprint(), p.critics.clearance.reach());
        Self {
            boxed: boxed_in(&obstacles, p),
            obstacles,
            p,
            decel: p.braking_decel(),
            ground: req.ground,
            limit: req.goal.distance,
            v_now: req.v,
            courses: Vec::new(),
        }
    }

    /// The candidate (v, ω), or `None` when it is not admissible: commanded for one period and then
    /// braking, the footprint would touch a scan point.
    pub fn candidate(&mut self, v: f64, omega: f64) -> Option<Candidate> {
        let p = self.p;
        if !self.obstacles.admissible(v, omega, p.period, self.decel) {
            return None;
        }
        let course = if self.boxed && turns_in_place(v, omega) {
            Course::TurnThenStraight {
                heading: turned_heading(omega, p),
            }
        } else {
            Course::Arc {
                curvature: judged_curvature(v, omega, p),
            }
        };
        let speed = if p.velocity_conditioned { v } else { self.v_now };
        let k = self.course_index(course);
        let tracks = self.tracks(k, speed);
        let geometry = &self.courses[k];
        Some(Candidate {
            v,
            omega,
            trajectory: rollout(v, omega, p.s_num, p.dt),
            course,
            arc: geometry.arc.clone(),
            tracks,
            free_distance: geometry.free_distance,
            blocked: geometry.free_distance < p.clearance_horizon - 1e-9,
        })
    }

    /// Index of `course` in `courses`, its arc and free distance computed if it is new.
    fn course_index(&mut self, course: Course) -> usize {
        if let Some(k) = self.courses.iter().position(|g| g.course == course) {
            return k;
        }
        let p = self.p;
        let horizon = p.clearance_horizon;
        let (arc, free_distance) = match course {
            Course::Arc { curvature } => (
                curvature_arc(curvature, self.limit, p),
                self.obstacles
                    .free_distance(curvature, horizon, FREE_DISTANCE_STEP),
            ),
            Course::TurnThenStraight { heading } => (
                turned_ground_arc(heading, self.limit, p),
                self.obstacles
                    .free_distance_after_turn(heading, horizon, FREE_DISTANCE_STEP),
            ),
        };
        self.courses.push(CourseGeometry {
            course,
            arc,
            free_distance,
            ground: Vec::new(),
        });
        self.courses.len() - 1
    }

    /// The ground under course `k`'s tracks read at `speed`, read the first time it is asked for.
    fn tracks(&mut self, k: usize, speed: f64) -> Tracks {
        let geometry = &mut self.courses[k];
        if let Some((_, tracks)) = geometry.ground.iter().find(|(s, _)| *s == speed) {
            return tracks.clone();
        }
        let tracks = read_tracks(&geometry.arc, self.ground, speed, self.p.track_half);
        geometry.ground.push((speed, tracks.clone()));
        tracks
    }
}

/// The ground under the (left, right) wheel track, `half` either side of each pose of `arc`, read at
/// `speed`: what the critics judge a candidate on and the ground speed limit reads ahead.
pub fn read_tracks(arc: &[Pose2], ground: &dyn GroundCost, speed: f64, half: f64) -> Tracks {
    arc.iter()
        .map(|pose| {
            [half, -half].map(|side| {
                let (x, y) = pose.transform_point(0.0, side);
                ground.cost(x, y, speed)
            })
        })
        .collect()
}
