//! Driving the scenarios and scoring the drives: one trial ([`trial`]), the paper's metrics
//! ([`metrics`]), and the oracle's true surface costs ([`oracle`]).

pub mod metrics;
#[cfg(feature = "sim")]
pub mod oracle;
#[cfg(feature = "sim")]
pub mod pictures;
pub mod report;
#[cfg(feature = "sim")]
pub mod trial;
