//! The planner's numbers: the robot's limits and footprint, the window's sampling, and the judged
//! arc every candidate's ground is laid on. The critics' weights and settings are their own
//! sections ([`CriticParams`]), read by the critics alone.

use super::critics::CriticParams;
use super::obstacles::Footprint;
use terrapn_core::config::{NavigationConfig, RobotConfig};

/// The window, limits and sampling of the planner, and the critics' sections beside them.
#[derive(Debug, Clone)]
pub struct DwaParams {
    pub v_max: f64,
    pub omega_max: f64,
    pub accel_max: f64,
    pub omega_accel_max: f64,
    pub half_length: f64,
    pub half_width: f64,
    /// Half the distance between the wheel tracks (m): a candidate's ground is read under each.
    pub track_half: f64,
    pub margin: f64,
    pub s_num: u32,
    pub dt: f64,
    pub v_samples: u32,
    pub omega_samples: u32,
    /// How far along the global layer's route the heading critic aims (m; 0: at the goal).
    pub heading_lookahead: f64,
    /// Time over which a command must be reachable (the control period).
    pub period: f64,
    /// Free distance along an arc the planner measures, and at which `dist` saturates (m).
    pub clearance_horizon: f64,
    /// Braking the admissibility test counts on, as a fraction of the acceleration limits.
    pub braking_fraction: f64,
    /// Cost of ground no layer knows, in [0, π/2], for τ's mean cost.
    pub out_of_image_cost: f64,
    /// Read each candidate's ground at its own speed (beyond the paper), not at the measured one.
    pub velocity_conditioned: bool,
    /// Smallest τ: at τ = 0 a robot standing on costly ground could never start again.
    pub tau_min: f64,
    /// Within this distance of the goal the top speed falls with the distance (m).
    pub goal_slowdown_m: f64,
    /// Cap the window's top speed by the ground ahead of the wheels ([`super::ground_speed`]).
    pub ground_speed_limit: bool,
    /// The limit's floor, a fraction of v_max.
    pub ground_speed_floor: f64,
    /// Each critic's weight and settings.
    pub critics: CriticParams,
}

impl DwaParams {
    pub fn new(robot: &RobotConfig, nav: &NavigationConfig) -> Self {
        Self {
            v_max: robot.v_max,
            omega_max: robot.omega_max,
            accel_max: robot.accel_max,
            omega_accel_max: robot.omega_accel_max,
            half_length: robot.footprint.length / 2.0,
            half_width: robot.footprint.width / 2.0,
            track_half: robot.track_width / 2.0,
            margin: nav.safety_margin,
            s_num: nav.s_num,
            dt: nav.dt,
            v_samples: nav.v_samples,
            omega_samples: nav.omega_samples,
            heading_lookahead: nav.heading_lookahead_m,
            period: 1.0 / nav.control_rate_hz,
            clearance_horizon: nav.clearance_horizon_m,
            braking_fraction: nav.braking_fraction,
            out_of_image_cost: nav.out_of_image_cost,
            velocity_conditioned: nav.velocity_conditioned_cost,
            tau_min: nav.tau_min,
            goal_slowdown_m: nav.goal_slowdown_m,
            ground_speed_limit: nav.ground_speed_limit,
            ground_speed_floor: nav.ground_speed_floor,
            critics: CriticParams::new(robot, nav),
        }
    }

    /// The footprint inflated by the safety margin.
    pub fn footprint(&self) -> Footprint {
        Footprint {
            half_length: self.half_length + self.margin,
            half_width: self.half_width + self.margin,
        }
    }

    /// The braking (linear, angular) the admissibility test counts on: `braking_fraction` of the
    /// acceleration limits. One place, so the planner and the back-up recovery judge alike.
    pub fn braking_decel(&self) -> (f64, f64) {
        (
            self.braking_fraction * self.accel_max,
            self.braking_fraction * self.omega_accel_max,
        )
    }

    /// Length of the ground arc every candidate is judged on: what the full-speed trajectory covers.
    pub fn arc_length(&self) -> f64 {
        self.v_max * f64::from(self.s_num) * self.dt
    }
}
