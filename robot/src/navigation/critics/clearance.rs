//! Clearance (the paper's `dist`): the free distance along the candidate's arc over `horizon`,
//! capped at 1. It is taken along the arc's curvature, not along the time-sampled trajectory, so it
//! does not depend on speed: a slow candidate covers less ground in the horizon, and scoring that as
//! "clearer" made standing still the safest choice near any obstacle (Fox et al. 1997 define `dist`
//! on the curvature for this reason). Half of the score is the free distance of the footprint grown
//! by `buffer`, so an arc that grazes an obstacle scores below one that passes it wide: along the arc
//! alone both are "free" and the fastest graze wins.
//!
//! The grown footprint's obstacle field is built once per cycle ([`Critic::prepare`]) and its free
//! distance once per course: every candidate slower than v_max / 2 shares its arc with another.

use super::{Candidate, Course, Critic, Scene};
use crate::navigation::obstacles::{Footprint, ObstacleField, FREE_DISTANCE_STEP};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceParams {
    /// Weight β.
    pub weight: f64,
    /// Free distance at which each half of the score saturates (m).
    pub horizon: f64,
    /// How much the footprint grows for the second half (m).
    pub buffer: f64,
    /// The footprint inflated by the safety margin.
    pub footprint: Footprint,
    /// Length of the judged ground arc (m): how far the field must reach.
    pub arc_length: f64,
}

impl ClearanceParams {
    /// How far from the robot a scan point can matter to the planner's or this critic's questions.
    pub fn reach(&self) -> f64 {
        self.horizon.max(self.arc_length) + self.footprint.circumscribed() + self.buffer + 0.5
    }
}

pub struct Clearance {
    p: ClearanceParams,
    /// The scan against the grown footprint, this cycle.
    wide: Option<ObstacleField>,
    /// The grown footprint's free distance of each course met this cycle.
    seen: Vec<(Course, f64)>,
}

impl Clearance {
    pub fn new(p: ClearanceParams) -> Self {
        Self {
            p,
            wide: None,
            seen: Vec::new(),
        }
    }

    fn wide_free_distance(&mut self, course: Course) -> f64 {
        if let Some(&(_, d)) = self.seen.iter().find(|(c, _)| *c == course) {
            return d;
        }
        let Some(wide) = &self.wide else { return 0.0 };
        let d = match course {
            Course::Arc { curvature } => wide.free_distance(curvature, self.p.horizon, FREE_DISTANCE_STEP),
            Course::TurnThenStraight { heading } => {
                wide.free_distance_after_turn(heading, self.p.horizon, FREE_DISTANCE_STEP)
            }
        };
        self.seen.push((course, d));
        d
    }
}

impl<'a> Critic<'a> for Clearance {
    fn name(&self) -> &'static str {
        "clearance"
    }

    fn prepare(&mut self, scene: &Scene<'a>) {
        let grown = Footprint {
            half_length: self.p.footprint.half_length + self.p.buffer,
            half_width: self.p.footprint.half_width + self.p.buffer,
        };
        self.wide = Some(ObstacleField::new(scene.points, grown, self.p.reach()));
        self.seen.clear();
    }

    fn score(&mut self, c: &Candidate) -> f64 {
        let wide = self.wide_free_distance(c.course);
        let part = |d: f64| (d / self.p.horizon).clamp(0.0, 1.0);
        0.5 * (part(c.free_distance) + part(wide))
    }
}
