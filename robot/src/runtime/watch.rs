//! Teaching by driving: a person drives the robot (teleoperation) and the robot only watches. The
//! loop still senses, labels what the wheels cross (the velocity history comes from the wheel
//! odometry's twist, whoever commands it) and maps the ground ahead, so the operator can watch the
//! terrain cost map improve as new weights arrive. The behaviour never asks to move; the adapter
//! that runs it publishes no command at all.

use super::behaviour::{Behaviour, CycleState, Decision};
use crate::navigation::rolling_map::RollingCostMap;
use terrapn_core::config::RollingMapConfig;
use terrapn_core::geometry::Pose2;
use terrapn_core::robot_io::StopReason;

pub struct Watch {
    map: RollingCostMap,
}

impl Watch {
    pub fn new(cfg: &RollingMapConfig, start: Pose2) -> Self {
        Self {
            map: RollingCostMap::new(cfg, (start.x, start.y)),
        }
    }
}

impl Behaviour for Watch {
    fn decide(&mut self, s: &CycleState) -> Decision {
        if let (true, Some(view)) = (s.fresh_view, s.view) {
            self.map.fuse_view(&s.pose, view, s.camera, s.odom.v, s.t);
        }
        Decision::Stop(StopReason::Teleop)
    }

    fn rolling_map(&self) -> Option<&RollingCostMap> {
        Some(&self.map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::ground::GroundCost;
    use terrapn_core::config::ConfigSet;
    use terrapn_core::sensors::WheelOdometry;

    /// Ground of one cost everywhere.
    struct Uniform(f64);
    impl GroundCost for Uniform {
        fn cost(&self, _x: f64, _y: f64, _v: f64) -> Option<f64> {
            Some(self.0)
        }
    }

    #[test]
    fn watching_never_asks_to_move_and_maps_only_fresh_views() {
        let config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("config");
        let camera = terrapn_core::geometry::CameraModel::from_config(&config.camera);
        let mut watch = Watch::new(&config.navigation.rolling_map, Pose2::default());
        let odom = WheelOdometry {
            t: 1.0,
            pose: Pose2::default(),
            v: 0.5,
            omega: 0.0,
            wheel_speeds: [0.5, 0.5],
        };
        let ground = Uniform(0.7);
        let mut state = CycleState {
            t: 1.0,
            pose: Pose2::default(),
            odom: &odom,
            points: &[],
            view: Some(&ground),
            fresh_view: false,
            camera: &camera,
        };
        let known = |w: &Watch| w.map.cells().iter().filter(|c| c.count > 0).count();
        assert_eq!(watch.decide(&state), Decision::Stop(StopReason::Teleop));
        assert_eq!(known(&watch), 0, "a view seen before is not fused again");
        state.fresh_view = true;
        assert_eq!(watch.decide(&state), Decision::Stop(StopReason::Teleop));
        let cells = watch.map.cells();
        let seen: Vec<f32> = cells.iter().filter(|c| c.count > 0).map(|c| c.cost).collect();
        assert!(seen.len() > 10, "{} cells mapped", seen.len());
        // Every mapped cell holds the one cost the view showed (the first observation of a cell is
        // taken as it is).
        assert!(
            seen.iter().all(|&c| (f64::from(c) - 0.7).abs() < 1e-6),
            "{seen:?}"
        );
    }
}
