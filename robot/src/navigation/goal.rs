//! Where the planner is heading this cycle, in the robot frame: what the heading critic aims at and
//! where the judged ground stops.

/// Where the goal is, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// Bearing (rad) the heading critic aims at: the goal's, or that of a point along the route to it
    /// ([`super::navigator::Navigator::plan`]).
    pub direction: f64,
    /// Distance (m); `f64::INFINITY` for a direction only.
    pub distance: f64,
    /// The goal itself in the robot frame (`None` for a direction only), for the final approach
    /// ([`crate::navigation::critics::goal_distance`]).
    pub point: Option<(f64, f64)>,
}

impl Goal {
    pub fn toward(direction: f64) -> Self {
        Self {
            direction,
            distance: f64::INFINITY,
            point: None,
        }
    }

    /// The goal at robot-frame point (x, y).
    pub fn at(x: f64, y: f64) -> Self {
        Self {
            direction: y.atan2(x),
            distance: x.hypot(y),
            point: Some((x, y)),
        }
    }
}
