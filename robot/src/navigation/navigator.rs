//! One planning step with memory: the rolling cost map the robot has fused so far, the global layer
//! computed over it this cycle, and the planner reading both. The simulator trials, and any other
//! loop, call [`Navigator::observe`] when a new view of the ground arrives and [`Navigator::plan`]
//! once per cycle.

use super::dwa::{explain, plan, Choice, DwaParams, Goal, Method, PlanRequest, ScoredCandidate};
use super::global_layer::{GlobalLayer, LayerInputs};
use super::ground::{FlatGround, GroundCost, Layered};
use super::rolling_map::RollingCostMap;
use terrapn_core::config::{RecoveryConfig, RollingMapConfig};
use terrapn_core::geometry::{CameraModel, Pose2};

/// What one cycle plans from. Poses and the goal are in the odometry frame (the estimator's), the
/// scan points in the robot frame.
pub struct NavInputs<'a> {
    /// Robot time (s): how old the remembered obstacles are.
    pub t: f64,
    pub method: Method,
    pub pose: Pose2,
    /// Measured velocities.
    pub v: f64,
    pub omega: f64,
    pub goal: (f64, f64),
    pub points: &'a [(f64, f64)],
    /// The current view of the ground (the camera's cost map, or the oracle's truth where the camera
    /// sees); `None` when there is none this cycle.
    pub view: Option<&'a dyn GroundCost>,
}

/// Spots a recovery marked costly that the navigator keeps (the oldest is dropped beyond this).
const MAX_AVOIDED: usize = 16;

pub struct Navigator {
    cfg: RollingMapConfig,
    params: DwaParams,
    map: RollingCostMap,
    /// Spots where the robot froze and recovered, costly for the global layer (odometry frame).
    avoided: Vec<(f64, f64)>,
    avoid_radius: f64,
    /// Whether the ground's cost matters (TerraPN, the oracle) or only obstacles do (plain DWA).
    surface_aware: bool,
}

impl Navigator {
    pub fn new(cfg: &RollingMapConfig, params: DwaParams, start: Pose2, surface_aware: bool) -> Self {
        Self {
            cfg: cfg.clone(),
            params,
            map: RollingCostMap::new(cfg, (start.x, start.y)),
            avoided: Vec::new(),
            avoid_radius: RecoveryConfig::default().avoid_radius_m,
            surface_aware,
        }
    }

    /// Fuse a new view of the ground, seen from `pose` at time `t`.
    /// The planner's parameters (footprint, margin, braking), for whatever else judges motion.
    pub fn params(&self) -> &DwaParams {
        &self.params
    }

    /// The rolling cost map fused so far.
    pub fn map(&self) -> &RollingCostMap {
        &self.map
    }

    pub fn observe(
        &mut self,
        pose: &Pose2,
        view: &dyn GroundCost,
        camera: &CameraModel,
        v: f64,
        t: f64,
    ) -> usize {
        if !self.surface_aware {
            return 0;
        }
        self.map.fuse_view(pose, view, camera, v, t)
    }

    /// The radius of the spots [`Self::avoid`] marks (m).
    pub fn with_avoid_radius(mut self, radius: f64) -> Self {
        self.avoid_radius = radius;
        self
    }

    /// Mark a spot costly for the global layer from now on (a recovery's last resort there).
    pub fn avoid(&mut self, spot: (f64, f64)) {
        if self.avoided.len() >= MAX_AVOIDED {
            self.avoided.remove(0);
        }
        self.avoided.push(spot);
    }

    /// The bearing, in the robot frame (rad), of the point `heading_lookahead` metres (at least a
    /// metre) along the global layer's route; `None` when the route is unknown.
    pub fn route_bearing(&self, inputs: &NavInputs) -> Option<f64> {
        let layer = self.layer(inputs);
        let (ax, ay) = layer.lookahead(
            (inputs.pose.x, inputs.pose.y),
            self.params.heading_lookahead.max(1.0),
        )?;
        let (rx, ry) = inputs.pose.inverse_transform_point(ax, ay);
        (rx.hypot(ry) > 1e-6).then(|| ry.atan2(rx))
    }

    /// The global layer for this cycle: cost-to-goal over the window, around the current scan.
    pub fn layer(&self, inputs: &NavInputs) -> GlobalLayer {
        let mut world_points: Vec<(f64, f64)> = inputs
            .points
            .iter()
            .map(|&(x, y)| inputs.pose.transform_point(x, y))
            .collect();
        world_points.extend(
            self.map
                .remembered_obstacles(inputs.t, self.cfg.obstacle_memory_s),
        );
        GlobalLayer::compute(
            &LayerInputs {
                map: &self.map,
                goal: inputs.goal,
                robot: (inputs.pose.x, inputs.pose.y),
                obstacles: &world_points,
                inflation: self.params.half_width + self.params.margin,
                costly_spots: &self.avoided,
                costly_radius: self.avoid_radius,
                surface_aware: self.surface_aware,
                tau_floor: self.params.tau_min,
                // The critics read the layer at the robot and at arc ends; the bilinear read
                // takes the next cell too.
                needed_radius: self.params.arc_length() + 2.0 * self.map.resolution(),
            },
            &self.cfg,
        )
    }

    /// Plan one cycle; `None` when no candidate is admissible.
    pub fn plan(&mut self, inputs: &NavInputs) -> Option<Choice> {
        self.map.follow(inputs.pose.x, inputs.pose.y);
        self.map.mark_obstacles(&inputs.pose, inputs.points, inputs.t);
        self.with_request(inputs, plan)
    }

    /// The `k` best candidates of this cycle with each critic's score (see [`explain`]).
    pub fn explain(&mut self, inputs: &NavInputs, k: usize) -> Vec<ScoredCandidate> {
        self.with_request(inputs, |req, p| explain(req, p, k))
    }

    /// Build this cycle's planning request (the map following the robot, the global layer, the
    /// ground seen and remembered, the goal's direction along the route) and hand it to `f`.
    fn with_request<R>(&mut self, inputs: &NavInputs, f: impl FnOnce(&PlanRequest, &DwaParams) -> R) -> R {
        self.map.follow(inputs.pose.x, inputs.pose.y);
        let layer = self.layer(inputs);
        let path = layer.around(&inputs.pose);
        let remembered = self.map.around(&inputs.pose);
        let layered;
        let ground: &dyn GroundCost = match (self.surface_aware, inputs.view) {
            (false, _) => &FlatGround,
            (true, Some(view)) => {
                layered = Layered {
                    top: view,
                    below: &remembered,
                };
                &layered
            }
            (true, None) => &remembered,
        };
        let (gx, gy) = inputs.pose.inverse_transform_point(inputs.goal.0, inputs.goal.1);
        let mut goal = Goal::at(gx, gy);
        if self.params.heading_lookahead > 0.0 {
            if let Some((ax, ay)) =
                layer.lookahead((inputs.pose.x, inputs.pose.y), self.params.heading_lookahead)
            {
                let (rx, ry) = inputs.pose.inverse_transform_point(ax, ay);
                if rx.hypot(ry) > 1e-6 {
                    goal.direction = ry.atan2(rx);
                }
            }
        }
        f(
            &PlanRequest {
                method: inputs.method,
                v: inputs.v,
                omega: inputs.omega,
                goal,
                points: inputs.points,
                ground,
                path: Some(&path),
            },
            &self.params,
        )
    }
}
