//! The robot process: sensing → labels → samples → link; link → weights → cost map → DWA → command.
//!
//! Built with the `sim` feature (the default) it drives the simulated robot of `terrapn-sim`; built
//! with `--no-default-features` it has no simulator and expects a real robot's sensor streams.

pub mod cli;
#[cfg(feature = "sim")]
pub mod collect;
pub mod commands;
pub mod costmap;
pub mod evaluation;
pub mod labels;
pub mod link;
pub mod localisation;
pub mod navigation;
pub mod samples;
