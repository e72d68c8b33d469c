//! Cost map → planner → command: the planner ([`dwa`]: the window and the choice), its numbers
//! ([`params`]), the candidates' judged ground ([`arcs`], [`candidates`]) and the critics that score
//! them ([`critics`]), the scan points it keeps clear of ([`obstacles`]), the ground costs it reads
//! ([`ground`]) and the speed they allow ([`ground_speed`]), the remembered cost map and its
//! global layer ([`rolling_map`], [`global_layer`], searched over [`frontier`]), backing out of dead
//! ends ([`recovery`]), and the sensor watchdog ([`watchdog`]).
//! The planner on a real robot's scans is checked in `terrapn-evaluation`'s datasets.

pub mod arcs;
pub mod candidates;
pub mod critics;
pub mod dwa;
pub mod frontier;
pub mod global_layer;
pub mod goal;
pub mod ground;
pub mod ground_speed;
pub mod method;
pub mod navigator;
pub mod obstacles;
pub mod params;
pub mod recovery;
pub mod request;
pub mod rolling_map;
pub mod watchdog;
