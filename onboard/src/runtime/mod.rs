//! The robot's runtime: one control loop, whatever the sensor data comes from (the simulator, a
//! recorded log, a real robot, behind [`terrapn_core::robot_io`]) and whatever the robot is doing
//! (going to a goal, collecting data).
//!
//! - [`sensing`]: the messages of a cycle → pose estimate, latest odometry and scan, watchdog.
//! - [`model`]: where the cost model comes from (fixed weights, the link's hot-swapped ones).
//! - [`ground`]: which ground the planner reads (learned, none, or provided from outside).
//! - [`behaviour`]: what the robot is trying to do; [`behaviour::GoToGoal`] plans with the navigator.
//! - [`control_loop`]: one cycle, watchdog → model → cost map → ground → decision → command.
//! - [`scheduler`]: cycles at the control rate, deadline and late cycles, observers beside the loop.
//! - [`telemetry`]: the per-cycle record the link publishes.
//! - [`sinks`]: where samples and telemetry go (the link implements both).
//!
//! Ground truth never enters: the evaluation watches through a [`scheduler::CycleObserver`] and
//! plugs its oracle in as a [`ground::GroundProvider`].

pub mod behaviour;
pub mod control_loop;
pub mod ground;
pub mod model;
pub mod scheduler;
pub mod sensing;
pub mod sinks;
pub mod telemetry;

pub use behaviour::{Behaviour, CycleState, Decision, GoToGoal, GoalSpec};
pub use control_loop::{ControlLoop, CycleOutput, LoopParts, LoopStats, SurfaceTruth};
pub use ground::{GroundProvider, GroundSource};
pub use model::{load_verified, refuse_rollback, FixedModel, ModelSource};
pub use scheduler::{run, Both, CycleObserver, NoObserver, RunEnd, RunIo};
pub use sinks::{SampleSink, TelemetrySink};
