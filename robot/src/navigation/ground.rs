//! The surface cost of ground points for the planner's critics, in the robot frame.
//!
//! [`CameraGround`] reads the current camera cost map: a robot-frame point is projected into the image
//! (H_cam_rob, then the intrinsics) and looked up in the map. With `velocity_levels`, the map is
//! re-scored (head only) at a few constant speeds and a point is looked up at the level nearest the
//! candidate's speed. [`Layered`] puts the current view over the remembered map, so ground that has
//! fallen into the blind zone under the camera, or behind, keeps the cost it was seen with.

use crate::costmap::CostMap;
use std::f64::consts::FRAC_PI_2;
use terrapn_core::geometry::CameraModel;

/// The surface cost of ground the robot may drive on.
pub trait GroundCost {
    /// Cost in [0, π/2] of the ground at (x, y) in the robot frame, driven over at speed `v`;
    /// `None` where it is not known.
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64>;
}

/// What driving a metre over ground of cost `cost` (rad) costs, in metres of free ground: 1 / τ with
/// TerraPN's τ = cos(cost), floored at `tau_floor`. τ scales how hard the robot may accelerate there, so
/// 1 / τ is the slowdown it pays; ground of cost π/2 (rocks, mud that traps) costs 1 / `tau_floor`.
pub fn metre_cost(cost: f64, tau_floor: f64) -> f64 {
    let c = if cost.is_finite() {
        cost.clamp(0.0, FRAC_PI_2)
    } else {
        FRAC_PI_2
    };
    1.0 / c.cos().max(tau_floor.clamp(1e-3, 1.0))
}

/// No surface knowledge: every point costs 0 (plain DWA's world).
pub struct FlatGround;

impl GroundCost for FlatGround {
    fn cost(&self, _x: f64, _y: f64, _v: f64) -> Option<f64> {
        Some(0.0)
    }
}

/// Every point at one cost: the configured unknown cost, while no verified model prices the ground.
pub struct UniformGround(pub f64);

impl GroundCost for UniformGround {
    fn cost(&self, _x: f64, _y: f64, _v: f64) -> Option<f64> {
        Some(self.0)
    }
}

/// The first layer that knows a point answers for it.
pub struct Layered<'a> {
    pub top: &'a dyn GroundCost,
    pub below: &'a dyn GroundCost,
}

impl GroundCost for Layered<'_> {
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64> {
        self.top.cost(x, y, v).or_else(|| self.below.cost(x, y, v))
    }
}

/// Ground known only where the camera sees it: what a perfect perceiver would know. The oracle's true
/// costs go through this, so its upper bound sees no more ground than TerraPN's camera.
pub struct Visible<'a, G: GroundCost> {
    pub ground: G,
    pub camera: &'a CameraModel,
}

impl<G: GroundCost> GroundCost for Visible<'_, G> {
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64> {
        let (u, px_v) = self.camera.ground_to_pixel(x, y)?;
        if !self.camera.in_image(u, px_v) {
            return None;
        }
        self.ground.cost(x, y, v)
    }
}

pub struct CameraGround<'a> {
    map: &'a CostMap,
    camera: &'a CameraModel,
    /// (speed, per-box costs at a constant history of that speed), ascending speed.
    levels: Vec<(f64, Vec<f32>)>,
}

impl<'a> CameraGround<'a> {
    /// `velocity_levels`: speeds to re-score the map at (empty: the map's own costs for every speed).
    pub fn new(map: &'a CostMap, camera: &'a CameraModel, velocity_levels: &[f64]) -> Self {
        let levels = velocity_levels
            .iter()
            .filter_map(|&v| {
                let history = vec![[v as f32, 0.0]; terrapn_costnet::VELOCITIES];
                map.costs_at(&history).map(|c| (v, c))
            })
            .collect();
        Self { map, camera, levels }
    }

    fn costs_for(&self, v: f64) -> &[f32] {
        self.levels
            .iter()
            .min_by(|a, b| (a.0 - v).abs().total_cmp(&(b.0 - v).abs()))
            .map_or(&self.map.costs, |(_, c)| c)
    }
}

impl GroundCost for CameraGround<'_> {
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64> {
        let (u, px_v) = self.camera.ground_to_pixel(x, y)?;
        self.map.lookup(self.costs_for(v), u, px_v).map(f64::from)
    }
}
