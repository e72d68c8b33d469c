//! Data collection as a behaviour of the robot's runtime: the [`Driver`]'s maneuvers, and the (v, ω)
//! grid they cover. The same control loop that drives to a goal drives this.

use super::maneuvers::{Coverage, Driver, Mode};
use crate::runtime::{Behaviour, CycleState, Decision};
use terrapn_core::robot_io::CommandReason;

pub struct Collect {
    pub driver: Driver,
    pub coverage: Coverage,
    /// Cycles in which the planner steered around an obstacle instead of the maneuver.
    pub avoiding_cycles: u64,
}

impl Behaviour for Collect {
    fn decide(&mut self, s: &CycleState) -> Decision {
        let (v, omega, mode) = self
            .driver
            .command(s.t, &s.pose, (s.odom.v, s.odom.omega), s.points);
        if matches!(mode, Mode::Avoiding) {
            self.avoiding_cycles += 1;
        }
        self.coverage.add(v, omega);
        Decision::Drive {
            v,
            omega,
            reason: CommandReason::Maneuver,
        }
    }
}
