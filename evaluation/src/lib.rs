//! The evaluation: the simulated robot driven by the robot's runtime (`terrapn-onboard`), scored
//! against the simulator's truth. Nothing here runs on a robot.
//!
//! - [`trial`]: one drive of a scenario with one method, observed beside the loop;
//! - [`oracle`]: the true surface costs, plugged into the runtime as a ground provider;
//! - [`metrics`]: the paper's metrics of a drive, and their summary over trials;
//! - [`report`], [`pictures`]: tables and pictures of the results;
//! - [`linear_autoencoder`]: a reconstruction model of novelty, measured against the shipped one;
//! - [`costmap_fidelity`]: how close a camera cost map is to the oracle's, per pixel;
//! - [`datasets`]: real recordings (BorealTC, CARMEN) read and run through the robot's labels and
//!   planner.
//!
//! The binary, `terrapn-eval`, runs the main job without a command, and the trials, benchmarks and
//! pictures as commands.

pub mod costmap_fidelity;
pub mod datasets;
pub mod layouts;
pub mod linear_autoencoder;
pub mod metrics;
pub mod oracle;
pub mod pictures;
pub mod pool;
pub mod report;
pub mod trial;
