//! Self-supervised labels: the robot labels what it saw with what it then felt.
//!
//! λ = [σ_PC1, σ_PC2, d_error, θ_error]:
//! - [`pca`]: variances of a 6-D IMU window along its first two principal components;
//! - [`vibration`]: the IMU's vibration, high-passed so that the PCA sees the ground, not the maneuver;
//! - [`odometry_error`]: lidar-odometry motion minus wheel-odometry motion over an interval;
//! - [`aligner`]: which window belongs to which camera patch (the ground the patch shows is reached a
//!   moment later, so the label is taken when the robot drives over it, not when it saw it);
//! - [`stuck`]: wheels that turn while the lidar sees the robot stand still; the ground it is stuck
//!   on is labelled though never crossed;
//! - [`readings`]: the reading nearest a time in a sensor buffer (the aligner's and the detector's).
//!
//! The same computations on real recordings (BorealTC, CARMEN) are in `terrapn-evaluation`'s datasets.

pub mod aligner;
pub mod odometry_error;
pub mod pca;
mod readings;
pub mod stuck;
pub mod vibration;

#[cfg(test)]
mod sim_tests;
