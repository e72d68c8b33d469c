//! Data collection as a behaviour of the robot's runtime: the [`Driver`]'s maneuvers, and the (v, ω)
//! grid they cover. The same control loop that drives to a goal drives this.

use super::maneuvers::{Boundary, Coverage, Driver, Mode};
use crate::runtime::{Behaviour, CycleState, Decision};
use terrapn_core::geometry::Pose2;
use terrapn_core::robot_io::{CommandReason, StopReason};

pub struct Collect {
    pub driver: Driver,
    pub coverage: Coverage,
    /// Cycles in which the planner steered around an obstacle instead of the maneuver.
    pub avoiding_cycles: u64,
    /// Why the collection would not start (the robot stood outside its area); the run ends at once.
    pub refused: Option<String>,
    /// The first pose has been checked against the area.
    checked_start: bool,
}

impl Collect {
    pub fn new(driver: Driver, coverage: Coverage) -> Self {
        Self {
            driver,
            coverage,
            avoiding_cycles: 0,
            refused: None,
            checked_start: false,
        }
    }

    /// Maneuvers cut short at the operator's area's edge (0 in a simulated world).
    pub fn maneuvers_cut_short(&self) -> u64 {
        match self.driver.boundary() {
            Boundary::Area(keeper) => keeper.cut_short,
            Boundary::World { .. } => 0,
        }
    }

    /// A robot whose centre is outside the operator's area would have to cross its edge to begin:
    /// refused, so that nothing drives over ground the operator did not give. (A centre inside
    /// with a corner over the edge is turned back in by the area's keeper.)
    fn refuse_start(&self, pose: &Pose2) -> Option<String> {
        let Boundary::Area(keeper) = self.driver.boundary() else {
            return None;
        };
        let area = keeper.area();
        (!area.contains(pose.x, pose.y)).then(|| {
            let corners: Vec<String> = area
                .vertices()
                .iter()
                .map(|v| format!("{},{}", v[0], v[1]))
                .collect();
            format!(
                "the robot is at ({:.2}, {:.2}) in the odometry frame, {:.2} m outside --area \"{}\": \
                 drive it into the area first, or give the area where it stands",
                pose.x,
                pose.y,
                -area.clearance(pose.x, pose.y),
                corners.join(";")
            )
        })
    }
}

impl Behaviour for Collect {
    fn done(&self, _pose: &Pose2) -> bool {
        self.refused.is_some()
    }

    fn decide(&mut self, s: &CycleState) -> Decision {
        if !self.checked_start {
            self.checked_start = true;
            self.refused = self.refuse_start(&s.pose);
            if self.refused.is_some() {
                return Decision::Stop(StopReason::Shutdown);
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collect::area::Area;
    use crate::collect::area_collection_behaviour;
    use terrapn_core::config::ConfigSet;
    use terrapn_core::sensors::WheelOdometry;

    fn decide_at(collect: &mut Collect, x: f64, y: f64) -> Decision {
        let config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("config");
        let camera = terrapn_core::geometry::CameraModel::from_config(&config.camera);
        let pose = Pose2 { x, y, theta: 0.0 };
        let odom = WheelOdometry {
            t: 1.0,
            pose,
            v: 0.0,
            omega: 0.0,
            wheel_speeds: [0.0, 0.0],
        };
        collect.decide(&CycleState {
            t: 1.0,
            pose,
            odom: &odom,
            points: &[],
            view: None,
            fresh_view: false,
            camera: &camera,
        })
    }

    fn in_square() -> Collect {
        let config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("config");
        let area = Area::parse("0,0;6,0;6,6;0,6").expect("square");
        area_collection_behaviour(&config, area, 8.0, 1).expect("room")
    }

    /// Standing at (8, 3), 2 m right of the square's edge x = 6: refused before anything is
    /// driven, the message naming where the robot is and how far out; inside, it drives.
    #[test]
    fn a_robot_outside_its_area_is_refused_and_one_inside_collects() {
        let mut outside = in_square();
        assert_eq!(
            decide_at(&mut outside, 8.0, 3.0),
            Decision::Stop(StopReason::Shutdown)
        );
        assert!(outside.done(&Pose2::default()), "the run must end");
        let why = outside.refused.clone().expect("refused");
        assert!(
            why.contains("(8.00, 3.00)") && why.contains("2.00 m outside") && why.contains("0,0;6,0;6,6;0,6"),
            "{why}"
        );
        let mut inside = in_square();
        assert!(matches!(decide_at(&mut inside, 3.0, 3.0), Decision::Drive { .. }));
        assert!(!inside.done(&Pose2::default()));
        // Checked once: a robot that later stands over the edge is turned back in, not refused.
        assert!(matches!(decide_at(&mut inside, 8.0, 3.0), Decision::Drive { .. }));
        assert!(inside.refused.is_none());
    }
}
