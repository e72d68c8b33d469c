use super::{Check, ConfigError, Validate};
use serde::Deserialize;
use std::f64::consts::FRAC_PI_2;

/// `navigation.toml`: the DWA / TerraPN planner and the control loop.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavigationConfig {
    /// Control-loop rate (Hz): image → cost map → DWA → command.
    pub control_rate_hz: f64,
    /// Trajectory steps s_num.
    pub s_num: u32,
    /// Step Δt between trajectory points (s).
    pub dt: f64,
    /// Weight α of the heading term.
    pub alpha: f64,
    /// Weight β of the obstacle-distance term.
    pub beta: f64,
    /// Weight γ of the velocity term.
    pub gamma: f64,
    /// Weight δ of the surface-cost term (0 turns TerraPN into plain DWA's objective).
    pub delta: f64,
    /// Velocity samples across the dynamic window.
    pub v_samples: u32,
    pub omega_samples: u32,
    /// Cost given to trajectory points outside the image, in [0, π/2].
    pub out_of_image_cost: f64,
    /// Score each candidate's surface cost at that candidate's own speed (beyond the paper).
    pub velocity_conditioned_cost: bool,
    /// Smallest τ = cos C̄ (0 would let costly ground pin a stopped robot for good).
    pub tau_min: f64,
    /// Within this distance of the goal the top speed falls with the distance, to a quarter of v_max
    /// (m; 0 turns the slowdown off), so the robot can turn tightly enough to stop on the goal.
    pub goal_slowdown_m: f64,
    /// Cap the window's top speed by the ground the wheels reach before the robot could stop, along
    /// its current course: v_max · cos C, C the costliest reading under either wheel track within the
    /// stopping distance from v_max (beyond the paper, like nav2's speed filter). τ limits how fast
    /// the robot speeds up on costly ground, not how fast it goes there: a robot that met mud at
    /// speed kept it and sank. Config folders without the key get it on.
    #[serde(default = "default_ground_speed_limit")]
    pub ground_speed_limit: bool,
    /// The ground limit's floor, as a fraction of v_max: the speed on the costliest ground (crawling
    /// at τ_min · v_max crossed a patch of rocks too slowly to arrive at all).
    #[serde(default = "default_ground_speed_floor")]
    pub ground_speed_floor: f64,
    /// Free distance along a candidate's arc at which the clearance critic saturates (m).
    pub clearance_horizon_m: f64,
    /// Half of the clearance critic is the free distance of the footprint grown by this much more (m):
    /// an arc that grazes an obstacle scores lower than one that passes it wide (nav2's inflation).
    pub clearance_buffer_m: f64,
    /// Deceleration the planner counts on to stop, as a fraction of `robot.accel_max`: a candidate is
    /// admissible only if the robot can stop on its arc before the footprint touches an obstacle
    /// (Fox et al. 1997). Below 1 because low-traction ground brakes slower.
    pub braking_fraction: f64,
    /// Weight of the path-to-goal critic (the global layer's cost-to-go).
    pub path_weight: f64,
    /// Weight of the goal-distance critic on the final approach (within `goal_slowdown_m`): how close
    /// each trajectory's end comes to the goal. Without it standing still beside the goal scored as
    /// well as driving onto it.
    pub goal_distance_weight: f64,
    /// The heading critic aims at the point this far along the global layer's route (m), not at the
    /// goal itself (nav2's lookahead on the path): aimed at the goal, it pulls the robot straight at
    /// costly ground the path critic routes around, and the two can hold it circling in front of it.
    /// 0 aims at the goal (the paper).
    pub heading_lookahead_m: f64,
    /// The remembered cost map and the global layer over it.
    pub rolling_map: RollingMapConfig,
    /// The state estimator the planner, the goal test and the labels read.
    pub localisation: LocalisationConfig,
    /// Extra clearance kept around the footprint (m).
    pub safety_margin: f64,
    /// A sensor older than this many control periods makes the watchdog stop the robot.
    pub stale_after_periods: f64,
    /// Backing out of a dead end (older config folders without the table get the defaults).
    #[serde(default)]
    pub recovery: RecoveryConfig,
}

impl Validate for NavigationConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range_open_low("control_rate_hz", self.control_rate_hz, 0.0, 100.0)?;
        c.int_range("s_num", self.s_num.into(), 2, 200)?;
        c.range_open_low("dt", self.dt, 0.0, 2.0)?;
        c.range("alpha", self.alpha, 0.0, 1e3)?;
        c.range("beta", self.beta, 0.0, 1e3)?;
        c.range("gamma", self.gamma, 0.0, 1e3)?;
        c.range("delta", self.delta, 0.0, 1e4)?;
        c.int_range("v_samples", self.v_samples.into(), 2, 200)?;
        c.int_range("omega_samples", self.omega_samples.into(), 2, 400)?;
        c.range("out_of_image_cost", self.out_of_image_cost, 0.0, FRAC_PI_2)?;
        c.range("safety_margin", self.safety_margin, 0.0, 2.0)?;
        c.range("tau_min", self.tau_min, 0.0, 1.0)?;
        c.range("goal_slowdown_m", self.goal_slowdown_m, 0.0, 100.0)?;
        c.range("ground_speed_floor", self.ground_speed_floor, 0.0, 1.0)?;
        c.range_open_low("clearance_horizon_m", self.clearance_horizon_m, 0.0, 50.0)?;
        c.range("clearance_buffer_m", self.clearance_buffer_m, 0.0, 5.0)?;
        c.range_open_low("braking_fraction", self.braking_fraction, 0.0, 1.0)?;
        c.range("path_weight", self.path_weight, 0.0, 1e3)?;
        c.range("goal_distance_weight", self.goal_distance_weight, 0.0, 1e3)?;
        c.range("heading_lookahead_m", self.heading_lookahead_m, 0.0, 100.0)?;
        self.rolling_map.validate(c)?;
        self.localisation.validate(c)?;
        self.recovery.validate(c)?;
        c.range("stale_after_periods", self.stale_after_periods, 1.0, 100.0)
    }
}

fn default_ground_speed_limit() -> bool {
    true
}

fn default_ground_speed_floor() -> f64 {
    1.0 / 3.0
}

/// `[recovery]`: recoveries that escalate, as nav2's behaviour tree does. The planner samples
/// forward speeds only (the paper's window), so a robot whose every forward arc is blocked, such as
/// a bar's end just ahead of a front corner, would stand still until its time ran out. After
/// `no_progress_s` within `progress_m` of one spot it recovers, each time at the same spot with the
/// next of: back up `backup_m` at `backup_speed`; spin toward the global layer's route at
/// `spin_speed`; wait `wait_s`; mark the spot costly (`avoid_radius_m`) for the global layer, then
/// hand back to the planner. Every motion is checked against the scan like the planner's arcs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoveryConfig {
    /// Seconds without progress before the robot backs up (0: never).
    pub no_progress_s: f64,
    /// Moving this far from where the wait began counts as progress (m).
    pub progress_m: f64,
    /// How far one back-up reverses (m).
    pub backup_m: f64,
    /// Reversing speed (m/s).
    pub backup_speed: f64,
    /// Turning speed of the spin toward the route (rad/s).
    #[serde(default = "default_spin_speed")]
    pub spin_speed: f64,
    /// How long the wait recovery stands (s): a person or a vehicle in the way may leave.
    #[serde(default = "default_wait_s")]
    pub wait_s: f64,
    /// Radius of the spot the last recovery marks costly for the global layer (m).
    #[serde(default = "default_avoid_radius_m")]
    pub avoid_radius_m: f64,
}

fn default_spin_speed() -> f64 {
    0.5
}

fn default_wait_s() -> f64 {
    3.0
}

fn default_avoid_radius_m() -> f64 {
    0.6
}

impl Default for RecoveryConfig {
    fn default() -> Self {
        Self {
            no_progress_s: 6.0,
            progress_m: 0.15,
            backup_m: 0.3,
            backup_speed: 0.1,
            spin_speed: default_spin_speed(),
            wait_s: default_wait_s(),
            avoid_radius_m: default_avoid_radius_m(),
        }
    }
}

impl RecoveryConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range("recovery.no_progress_s", self.no_progress_s, 0.0, 600.0)?;
        c.range_open_low("recovery.progress_m", self.progress_m, 0.0, 10.0)?;
        c.range("recovery.backup_m", self.backup_m, 0.0, 5.0)?;
        c.range_open_low("recovery.backup_speed", self.backup_speed, 0.0, 2.0)?;
        c.range_open_low("recovery.spin_speed", self.spin_speed, 0.0, 10.0)?;
        c.range("recovery.wait_s", self.wait_s, 0.0, 600.0)?;
        c.range("recovery.avoid_radius_m", self.avoid_radius_m, 0.0, 10.0)
    }
}

/// `[rolling_map]`: a grid in the odometry frame that moves with the robot (nav2 `costmap_2d`'s rolling
/// window), fused from every cost map the robot projected onto the ground, and the shortest-path
/// cost-to-goal over it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollingMapConfig {
    /// Cell size (m).
    pub resolution_m: f64,
    /// Side of the square window (m).
    pub size_m: f64,
    /// Ground farther than this from the robot is not fused (m): far patches are a few pixels tall.
    pub fuse_range_m: f64,
    /// A cell's estimate is the mean of its last this-many observations (older ones fade out).
    pub max_observations: u32,
    /// Cost of ground never seen, for the global layer (rad, in [0, π/2]).
    pub unknown_cost: f64,
    /// How long a cell where the lidar hit something stays an obstacle for the global layer (s; 0:
    /// the current scan only). A wall seen end-on or at a grazing angle comes back with gaps wider
    /// than the robot between its points; the route must not run through them.
    #[serde(default = "default_obstacle_memory_s")]
    pub obstacle_memory_s: f64,
    /// Beyond the footprint's half width, the route pays extra for passing within this distance of
    /// an obstacle (m, nav2's inflation radius): a route that hugs a corner leaves no room to turn a
    /// rectangular robot round it.
    #[serde(default = "default_route_clearance_m")]
    pub route_clearance_m: f64,
    /// The extra per-metre cost right at the footprint's edge, falling linearly to 0 at
    /// `route_clearance_m` (0: routes may hug obstacles).
    #[serde(default = "default_route_clearance_weight")]
    pub route_clearance_weight: f64,
}

fn default_obstacle_memory_s() -> f64 {
    20.0
}

fn default_route_clearance_m() -> f64 {
    0.6
}

fn default_route_clearance_weight() -> f64 {
    6.0
}

impl RollingMapConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range_open_low("rolling_map.resolution_m", self.resolution_m, 0.01, 2.0)?;
        c.range_open_low("rolling_map.size_m", self.size_m, 1.0, 500.0)?;
        c.rule(
            "rolling_map.size_m",
            self.size_m,
            self.size_m / self.resolution_m <= 2000.0,
            "at most 2000 cells per side (size_m / resolution_m)",
        )?;
        c.range_open_low("rolling_map.fuse_range_m", self.fuse_range_m, 0.0, 100.0)?;
        c.int_range(
            "rolling_map.max_observations",
            self.max_observations.into(),
            1,
            1000,
        )?;
        c.range("rolling_map.unknown_cost", self.unknown_cost, 0.0, FRAC_PI_2)?;
        c.range(
            "rolling_map.obstacle_memory_s",
            self.obstacle_memory_s,
            0.0,
            600.0,
        )?;
        c.range("rolling_map.route_clearance_m", self.route_clearance_m, 0.0, 10.0)?;
        c.range(
            "rolling_map.route_clearance_weight",
            self.route_clearance_weight,
            0.0,
            100.0,
        )
    }
}

/// `[localisation]`: an EKF over wheel odometry, the IMU gyro and lidar odometry (when present).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalisationConfig {
    /// Fuse lidar odometry when the robot has it.
    pub use_lidar_odometry: bool,
    /// Take the yaw rate from the gyro (bias estimated while standing) instead of the wheels.
    pub use_gyro: bool,
    /// Standard deviation of the wheels' travel, per metre driven (slip, sinkage).
    pub wheel_distance_noise: f64,
    /// Standard deviation of the yaw rate (rad/s): the gyro's noise, or the wheels' turn slip.
    pub yaw_rate_noise: f64,
    /// Random walk of the gyro bias (rad/s per √s).
    pub gyro_bias_walk: f64,
    /// Standard deviation of lidar odometry's position and heading, per reading (m, rad).
    pub lidar_position_noise: f64,
    pub lidar_heading_noise: f64,
}

impl LocalisationConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.range_open_low(
            "localisation.wheel_distance_noise",
            self.wheel_distance_noise,
            0.0,
            1.0,
        )?;
        c.range_open_low("localisation.yaw_rate_noise", self.yaw_rate_noise, 0.0, 10.0)?;
        c.range_open_low("localisation.gyro_bias_walk", self.gyro_bias_walk, 0.0, 1.0)?;
        c.range_open_low(
            "localisation.lidar_position_noise",
            self.lidar_position_noise,
            0.0,
            10.0,
        )?;
        c.range_open_low(
            "localisation.lidar_heading_noise",
            self.lidar_heading_noise,
            0.0,
            10.0,
        )
    }
}
