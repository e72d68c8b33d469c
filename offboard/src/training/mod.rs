//! Training: store → replay dataset → burn trainer → calibrated, signed weights.
//!
//! - [`dataset`]: replay with a fixed train/validation split and the start thresholds;
//! - [`balance`]: how often replay draws each training sample (velocity-balanced);
//! - [`trainer`]: the network, Adam, the L1 loss, checkpoint files;
//! - [`average`]: the moving average of the network that is validated and published;
//! - [`calibrate`]: label scale, cost calibration, novelty prototypes;
//! - [`export`]: trainer state → `WeightsBody`;
//! - [`issuer`]: the body stamped with fleet, target and expiry, and signed;
//! - [`run`]: when to validate, publish, checkpoint (shared by `serve` and `train`);
//! - [`gate`]: whether a due publication goes out (the candidate against the published network);
//! - [`online`]: the training thread inside `serve`;
//! - [`metrics`] and [`eval`]: `terrapn-trainer eval`.

pub mod average;
pub mod balance;
pub mod calibrate;
pub mod dataset;
pub mod eval;
pub mod export;
pub mod gate;
pub mod issuer;
pub mod metrics;
pub mod online;
pub mod robot_facts;
pub mod run;
pub mod split;
pub mod trainer;

/// burn's Flex backend draws every random number (initial weights, dropout) from one process-wide
/// generator (`Device::seed`). Tests that train run on parallel threads of one process, so without
/// this lock their draws interleave and a seeded run differs from run to run.
#[cfg(test)]
pub(crate) fn burn_rng_guard() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}
