//! Driving the scenarios and scoring the drives: one trial ([`trial`]), the paper's metrics
//! ([`metrics`]), the oracle's true surface costs ([`oracle`]), and how close a camera cost map is
//! to them per pixel ([`costmap_fidelity`]).

#[cfg(feature = "sim")]
pub mod costmap_fidelity;
pub mod metrics;
#[cfg(feature = "sim")]
pub mod oracle;
#[cfg(feature = "sim")]
pub mod pictures;
pub mod report;
#[cfg(feature = "sim")]
pub mod sim_truth;
#[cfg(feature = "sim")]
pub mod trial;
