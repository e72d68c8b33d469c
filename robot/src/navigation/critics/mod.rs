//! The planner's objective as a sum of critics, as nav2's DWB builds it: each critic scores a
//! candidate in [0, 1] (higher is better) and the planner picks the largest weighted sum. Adding a
//! critic is a new file here and a line in [`critics_for`]; the planning loop does not change.
//!
//! With the paper's terms: G1 = α·head + β·dist + γ·vel ([`heading`], [`clearance`], [`speed`]);
//! TerraPN's G2 = G1 − δ·sur is here G1 + δ·(1 − sur) ([`surface`]), the same argmax. Beyond the
//! paper, [`path`] scores progress along the global layer's cost-to-go, so the robot routes around
//! costly ground it has seen but can no longer reach with one arc.

pub mod clearance;
pub mod heading;
pub mod path;
pub mod speed;
pub mod surface;

use super::dwa::{DwaParams, Goal, Method};
use super::ground::GroundCost;
use terrapn_core::geometry::Pose2;

/// One (v, ω) sample and the geometry every critic reads.
pub struct Candidate {
    pub v: f64,
    pub omega: f64,
    /// The time-sampled trajectory: s_num + 1 poses, Δt apart.
    pub trajectory: Vec<Pose2>,
    /// The ground the candidate heads over: its arc at a fixed length ([`super::dwa::ground_arc`]),
    /// or for a turn on the spot the straight line from the heading it turns to
    /// ([`super::dwa::turned_ground_arc`]), cut at the goal.
    pub arc: Vec<Pose2>,
    /// Free distance along that arc before the footprint touches an obstacle (m), and before the
    /// footprint grown by `clearance_buffer` does (0 for a turn on the spot that would touch one).
    pub free_distance: f64,
    pub free_distance_wide: f64,
}

/// The cost-to-go of the global layer, in the robot frame: metres of free-ground-equivalent driving
/// from a point to the goal.
pub trait CostToGo {
    fn at(&self, x: f64, y: f64) -> Option<f64>;
}

/// What the critics see of the world this cycle.
pub struct Scene<'a> {
    pub goal: Goal,
    pub ground: &'a dyn GroundCost,
    pub path: Option<&'a dyn CostToGo>,
    /// The measured speed (ground is read at it unless `velocity_conditioned`).
    pub v_now: f64,
}

pub trait Critic: Send + Sync {
    fn name(&self) -> &'static str;
    /// Score in [0, 1], higher is better.
    fn score(&self, c: &Candidate, scene: &Scene, p: &DwaParams) -> f64;
}

pub struct Weighted {
    pub critic: Box<dyn Critic>,
    pub weight: f64,
}

/// The critics of a method, weighted from `DwaParams`. Plain DWA has no surface critic; both have the
/// path critic (DWA's global layer knows obstacles only), so a comparison isolates surface awareness.
pub fn critics_for(method: Method, p: &DwaParams) -> Vec<Weighted> {
    let mut v: Vec<Weighted> = vec![
        Weighted {
            critic: Box::new(heading::Heading),
            weight: p.alpha,
        },
        Weighted {
            critic: Box::new(clearance::Clearance),
            weight: p.beta,
        },
        Weighted {
            critic: Box::new(speed::Speed),
            weight: p.gamma,
        },
        Weighted {
            critic: Box::new(path::PathProgress),
            weight: p.path_weight,
        },
    ];
    if method == Method::Terrapn {
        v.push(Weighted {
            critic: Box::new(surface::Surface),
            weight: p.delta,
        });
    }
    v
}
