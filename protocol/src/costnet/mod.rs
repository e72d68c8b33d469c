//! The cost network, shared by trainer and robot: its architecture ([`net`]), how its parameters
//! travel as [`crate::NamedTensor`]s ([`tensors`]), and everything around it that turns a patch into a
//! calibrated cost ([`model`]).

pub mod model;
pub mod net;
pub mod tensors;

pub use model::{CostModel, CostModelError, ImageFeatures};
pub use net::{CostNet, IMAGE_FEATURES, PATCH, VELOCITIES};
