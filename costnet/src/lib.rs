//! The cost network, shared by trainer and robot: its architecture ([`net`]), how its parameters
//! travel as [`terrapn_protocol::NamedTensor`]s ([`tensors`]), everything around it that turns a patch
//! into a calibrated cost ([`model`]), and signed weights files ([`weights_file`]).
//!
//! Its own crate, so that what needs only the wire messages (`terrapn-protocol`: a bridge, a viewer)
//! does not compile a neural-network framework.

pub mod appearance;
pub mod appearance_neighbours;
pub mod direct;
pub mod felt_slip;
pub mod folded;
pub mod model;
pub mod net;
pub mod tensors;
pub mod weights_file;

/// Weights bodies whose networks run, for tests and benchmarks.
pub mod examples;

pub use appearance::{AppearanceModel, APPEARANCE_FEATURES};
pub use model::{CostModel, CostModelError, ImageFeatures};
pub use net::{CostNet, IMAGE_FEATURES, PATCH, VELOCITIES};
