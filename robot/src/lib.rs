//! The robot itself, apart from its adapters: sensing → labels → samples → (sample port), and
//! (model port) → cost map → planner → command. It needs no network, no ROS messages, no recording
//! and no command line; the adapters (`terrapn-onboard`: the link, ROS 2, MCAP, the simulator) plug
//! into the seams it defines: `terrapn_core::robot_io` for sensors and commands, [`ports`] for the
//! samples and telemetry it hands over and the cost model it reads.
//!
//! This file is the front door: what other crates may use is listed below, by stage. Everything else
//! is private to the crate, so a module can change without reaching past it.
//!
//! - `runtime`: the one control loop ([`ControlLoop`], [`run_loop`]) and what drives it
//!   ([`Behaviour`], [`GoToGoal`]); ground from outside ([`GroundProvider`]) for the evaluation.
//! - [`ports`]: [`SampleSink`], [`TelemetrySink`], [`ModelSource`] (the link implements all three).
//! - `labels`, `samples`, `collect`: what the robot feels, cut into labelled camera patches while it
//!   drives the collection maneuvers.
//! - `costmap`: the cost network's map in the camera ([`CostMapper`]).
//! - `navigation`: the planner ([`Navigator`], DWA [`plan`]) and the ground it reads.
//! - `localisation`: the pose estimate the loop fuses (internal).

mod collect;
mod costmap;
mod labels;
mod localisation;
mod navigation;
pub mod ports;
mod runtime;
mod samples;

// The loop and what drives it.
pub use runtime::run as run_loop;
pub use runtime::{
    load_verified, Behaviour, Both, ControlLoop, CycleObserver, CycleOutput, CycleState, Decision, GoToGoal,
    GoalSpec, GoalTarget, GroundProvider, GroundSource, LoopParts, LoopStats, NoObserver, RunEnd, RunIo,
    Stack, SurfaceTruth, Watch,
};

// The ports the adapters implement.
pub use ports::{FixedModel, ModelSource, SampleSink, TelemetrySink};

// Labels, samples and data collection. The label functions are public because the dataset readers
// check them against recorded data (BorealTC, CARMEN).
pub use collect::area::{Area, AreaError, AreaKeeper};
pub use collect::behaviour::Collect;
pub use collect::maneuvers::TRANSIT_SPEED_RANGE;
pub use collect::maneuvers::{Boundary, Coverage};
pub use collect::{
    area_collection_behaviour, collection_behaviour, CollectOptions, CollectRun, CollectSummary,
};
pub use labels::aligner::AlignerStats;
pub use labels::odometry_error::odometry_error;
pub use labels::pca::{principal_variances, ImuVector};
pub use labels::vibration::{high_pass, high_pass_width};
pub use samples::SampleRecorder;

// The cost map, and its pictures, patch grid and weak segmentation.
pub use costmap::{patches, picture, weak_seg, CostMap, CostMapper, Sampling};

// The planner and the ground it reads.
pub use navigation::dwa::{plan, DwaParams, Goal, Method, PlanRequest};
pub use navigation::ground::{CameraGround, FlatGround, GroundCost, Visible};
pub use navigation::navigator::{NavInputs, Navigator};
pub use navigation::rolling_map::RollingCostMap;
pub use navigation::watchdog::Sensor;
