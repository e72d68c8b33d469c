//! The planner's objective as a sum of critics, as nav2's DWB builds it: each critic is prepared
//! once per cycle with what every candidate shares ([`Critic::prepare`]), then scores each candidate
//! in [0, 1] (higher is better); the planner picks the largest weighted sum. Each critic owns its
//! parameters ([`CriticParams`] holds one section per critic), so a critic never sees the window's
//! limits and sampling. Adding a critic is a new file here, a section in [`CriticParams`] and a
//! line in [`critics_for`]; the planning loop does not change.
//!
//! With the paper's terms: G1 = α·head + β·dist + γ·vel ([`heading`], [`clearance`], [`speed`]);
//! TerraPN's G2 = G1 − δ·sur is here G1 + δ·(1 − sur) ([`surface`]), the same argmax. Beyond the
//! paper, [`path`] scores progress along the global layer's cost-to-go, so the robot routes around
//! costly ground it has seen but can no longer reach with one arc.

pub mod clearance;
pub mod goal_distance;
pub mod heading;
pub mod path;
pub mod speed;
pub mod surface;

use super::goal::Goal;
use super::method::Method;
use super::obstacles::Footprint;
use terrapn_core::config::{NavigationConfig, RobotConfig};
use terrapn_core::geometry::Pose2;

/// How a candidate's judged ground is laid out: along an arc of fixed curvature, or, for a turn on
/// the spot when the way ahead is blocked, straight from the heading it turns to. Candidates with
/// the same course share their ground and their free distances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Course {
    Arc { curvature: f64 },
    TurnThenStraight { heading: f64 },
}

/// One (v, ω) sample and the geometry every critic reads, computed once by the planner.
pub struct Candidate {
    pub v: f64,
    pub omega: f64,
    /// The time-sampled trajectory: s_num + 1 poses, Δt apart.
    pub trajectory: Vec<Pose2>,
    pub course: Course,
    /// The ground the candidate heads over, laid out by its course over the judged arc length, cut
    /// at the goal.
    pub arc: Vec<Pose2>,
    /// The ground cost under the (left, right) wheel track at each point of `arc` (`None` where no
    /// layer knows the ground), read once at the candidate's ground speed: the surface and path
    /// critics both read it, and each prices unknown ground its own way.
    pub tracks: Vec<[Option<f64>; 2]>,
    /// Free distance along `arc` before the footprint touches an obstacle (m), at most the
    /// clearance horizon (0 for a turn on the spot that would touch one).
    pub free_distance: f64,
    /// Whether the footprint is blocked within the clearance horizon.
    pub blocked: bool,
}

/// The cost-to-go of the global layer, in the robot frame: metres of free-ground-equivalent driving
/// from a point to the goal.
pub trait CostToGo {
    fn at(&self, x: f64, y: f64) -> Option<f64>;
}

/// What the critics see of the world this cycle, shared by every candidate.
pub struct Scene<'a> {
    pub goal: Goal,
    /// Scan points in the robot frame.
    pub points: &'a [(f64, f64)],
    /// The global layer's cost-to-go, when there is one.
    pub path: Option<&'a dyn CostToGo>,
}

/// A term of the objective. `'a` is the cycle's scene, which a critic may keep a reference into
/// between [`Critic::prepare`] and the last [`Critic::score`].
pub trait Critic<'a> {
    fn name(&self) -> &'static str;
    /// Once per cycle, before any candidate: set up what every candidate's score shares.
    fn prepare(&mut self, scene: &Scene<'a>);
    /// Score in [0, 1], higher is better.
    fn score(&mut self, c: &Candidate) -> f64;
}

pub struct Weighted<'a> {
    pub critic: Box<dyn Critic<'a> + 'a>,
    pub weight: f64,
}

/// One parameter section per critic, each with the critic's weight.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticParams {
    pub heading: heading::HeadingParams,
    pub clearance: clearance::ClearanceParams,
    pub speed: speed::SpeedParams,
    pub path: path::PathParams,
    pub surface: surface::SurfaceParams,
    pub goal_distance: goal_distance::GoalDistanceParams,
}

impl CriticParams {
    pub fn new(robot: &RobotConfig, nav: &NavigationConfig) -> Self {
        Self {
            heading: heading::HeadingParams { weight: nav.alpha },
            clearance: clearance::ClearanceParams {
                weight: nav.beta,
                horizon: nav.clearance_horizon_m,
                buffer: nav.clearance_buffer_m,
                footprint: Footprint {
                    half_length: robot.footprint.length / 2.0 + nav.safety_margin,
                    half_width: robot.footprint.width / 2.0 + nav.safety_margin,
                },
                arc_length: robot.v_max * f64::from(nav.s_num) * nav.dt,
            },
            speed: speed::SpeedParams {
                weight: nav.gamma,
                v_max: robot.v_max,
            },
            path: path::PathParams {
                weight: nav.path_weight,
                unknown_cost: nav.rolling_map.unknown_cost,
                tau_min: nav.tau_min,
            },
            surface: surface::SurfaceParams {
                weight: nav.delta,
                unknown_cost: nav.out_of_image_cost,
            },
            goal_distance: goal_distance::GoalDistanceParams {
                weight: nav.goal_distance_weight,
                range: nav.goal_slowdown_m,
            },
        }
    }
}

/// The critics of a method, each with its own section of `p`. Plain DWA has no surface critic; both
/// have the path critic (DWA's global layer knows obstacles only), so a comparison isolates surface
/// awareness.
pub fn critics_for<'a>(method: Method, p: &CriticParams) -> Vec<Weighted<'a>> {
    let mut v: Vec<Weighted<'a>> = vec![
        Weighted {
            critic: Box::new(heading::Heading::default()),
            weight: p.heading.weight,
        },
        Weighted {
            critic: Box::new(clearance::Clearance::new(p.clearance)),
            weight: p.clearance.weight,
        },
        Weighted {
            critic: Box::new(speed::Speed(p.speed)),
            weight: p.speed.weight,
        },
        Weighted {
            critic: Box::new(path::PathProgress::new(p.path)),
            weight: p.path.weight,
        },
        Weighted {
            critic: Box::new(goal_distance::GoalDistance::new(p.goal_distance)),
            weight: p.goal_distance.weight,
        },
    ];
    if method == Method::Terrapn {
        v.push(Weighted {
            critic: Box::new(surface::Surface(p.surface)),
            weight: p.surface.weight,
        });
    }
    v
}
