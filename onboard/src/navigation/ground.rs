//! The surface cost of ground points for the planner, from the camera's cost map: a robot-frame point
//! is projected into the image (H_cam_rob, then the intrinsics) and looked up in the map.
//!
//! With `velocity_levels`, the map is re-scored (head only) at a few constant speeds and a candidate
//! trajectory's points are looked up at the level nearest its own speed.

use super::dwa::GroundCost;
use crate::costmap::CostMap;
use terrapn_core::geometry::CameraModel;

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
                let history = vec![[v as f32, 0.0]; terrapn_protocol::costnet::VELOCITIES];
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
