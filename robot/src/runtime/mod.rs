//! The robot's runtime: one control loop, whatever the sensor data comes from (the simulator, a
//! recorded log, a real robot, behind [`terrapn_core::robot_io`]) and whatever the robot is doing
//! (going to a goal, collecting data).
//!
//! - [`sensing`]: the messages of a cycle → pose estimate, latest odometry and scan, watchdog.
//! - [`model`]: weights from a file, checked like weights from the network.
//! - [`ground`]: which ground the planner reads (learned, none, or provided from outside).
//! - [`behaviour`]: what the robot is trying to do; [`behaviour::GoToGoal`] plans with the navigator.
//! - [`control_loop`]: one cycle, watchdog → model → cost map → ground → decision → command.
//! - [`watch`]: a person drives and the robot only senses, labels and maps (teaching by driving).
//! - [`stack`]: the loop and its behaviour (a drive to a goal, or watching), set up once for every
//!   sensor source.
//! - [`scheduler`]: cycles at the control rate, deadline and late cycles, observers beside the loop.
//! - [`telemetry`]: the per-cycle record the link publishes.
//!
//! Where samples and telemetry go and where the model comes from are the ports ([`crate::ports`]).
//!
//! Ground truth never enters: the evaluation watches through a [`scheduler::CycleObserver`] and
//! plugs its oracle in as a [`ground::GroundProvider`].

pub mod behaviour;
pub mod control_loop;
pub mod ground;
pub mod model;
pub mod scheduler;
pub mod sensing;
pub mod stack;
pub mod telemetry;
pub mod watch;

pub use behaviour::{Behaviour, CycleState, Decision, GoToGoal, GoalSpec};
pub use control_loop::{ControlLoop, CycleOutput, LoopParts, LoopStats, SurfaceTruth};
pub use ground::{GroundProvider, GroundSource};
pub use model::load_verified;
pub use scheduler::{run, Both, CycleObserver, NoObserver, RunEnd, RunIo};
pub use stack::{GoalTarget, Stack};
pub use watch::Watch;
