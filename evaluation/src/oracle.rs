//! The oracle's ground costs: the simulator's true surfaces under the true pose, mapped to [0, π/2].
//!
//! A surface's true cost grows with the logarithm of its roughness, from 0 at the smoothest surface
//! to π/2 at the roughest; a surface that can trap the robot (stuck_time > 0 with deformability ≥
//! 0.5, i.e. mud) costs π/2 too. This is the upper bound a learned map can reach.

use std::cell::Ref;
use std::f64::consts::FRAC_PI_2;
use terrapn_core::config::SurfaceConfig;
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_robot::GroundProvider;
use terrapn_robot::{GroundCost, Visible};
use terrapn_sim::world::World;
use terrapn_sim::{SharedSim, SimRobot};

/// True cost of every surface, indexed like the world's surfaces.
pub fn surface_costs(surfaces: &[SurfaceConfig]) -> Vec<f64> {
    let r: Vec<f64> = surfaces.iter().map(|s| s.roughness_gd.max(1e-12)).collect();
    let lo = r.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = r.iter().copied().fold(0.0, f64::max);
    let span = (hi / lo).ln().max(1e-9);
    surfaces
        .iter()
        .zip(&r)
        .map(|(s, r)| {
            if s.stuck_time > 0.0 && s.deformability >= 0.5 {
                FRAC_PI_2
            } else {
                FRAC_PI_2 * ((r / lo).ln() / span).clamp(0.0, 1.0)
            }
        })
        .collect()
}

pub struct OracleGround<'a> {
    pub world: &'a World,
    pub pose: Pose2,
    pub costs: &'a [f64],
}

impl GroundCost for OracleGround<'_> {
    fn cost(&self, x: f64, y: f64, _v: f64) -> Option<f64> {
        let (wx, wy) = self.pose.transform_point(x, y);
        self.costs
            .get(usize::from(self.world.surface_at(wx, wy)))
            .copied()
    }
}

/// The true costs of the surfaces where the camera would see them, around the true pose.
pub struct OracleProvider {
    pub sim: SharedSim,
    /// True cost of each surface, indexed like the world's surfaces.
    pub costs: Vec<f64>,
    pub camera: CameraModel,
}

struct OracleView<'a> {
    robot: Ref<'a, SimRobot>,
    costs: &'a [f64],
    camera: &'a CameraModel,
}

impl GroundCost for OracleView<'_> {
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64> {
        Visible {
            ground: OracleGround {
                world: self.robot.simulator().world(),
                pose: self.robot.truth().pose,
                costs: self.costs,
            },
            camera: self.camera,
        }
        .cost(x, y, v)
    }
}

impl GroundProvider for OracleProvider {
    fn view(&self) -> Box<dyn GroundCost + '_> {
        Box::new(OracleView {
            robot: self.sim.borrow(),
            costs: &self.costs,
            camera: &self.camera,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn true_costs_rise_with_roughness_and_mud_is_the_worst() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = terrapn_core::config::ConfigSet::load(&dir).expect("config");
        let costs = surface_costs(&config.surfaces.surfaces);
        let by_name = |n: &str| {
            let i = config
                .surfaces
                .surfaces
                .iter()
                .position(|s| s.name == n)
                .expect(n);
            costs[i]
        };
        assert_eq!(by_name("concrete"), 0.0);
        assert!(by_name("asphalt") < by_name("grass") && by_name("grass") < by_name("rocks"));
        assert_eq!(by_name("rocks"), FRAC_PI_2);
        assert_eq!(by_name("mud"), FRAC_PI_2);
    }
}
