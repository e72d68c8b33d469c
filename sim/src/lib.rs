//! The simulated world the robot lives in when there is no robot.
//!
//! Data flow inside: [`world`] (surfaces and obstacles from TOML) → [`dynamics`] (the robot driving on
//! them, with slip and sinkage; [`tyre`], [`height_blend`] and [`bounce`] for what it feels) → [`sensors`] (camera, IMU, wheel and lidar odometry, 2D lidar) →
//! [`Simulator`] (one clock that schedules them). Everything is deterministic for a given seed: each
//! noise source draws from its own seeded stream, and ground appearance and road profiles are pure
//! functions of position, so rendering or not rendering a frame never changes another sensor.

pub mod appearance;
pub mod bounce;
pub mod dynamics;
mod error;
pub mod hash;
pub mod height_blend;
pub mod preview;
pub mod profile;
pub mod robot;
pub mod sensors;
mod simulator;
pub mod tyre;
pub mod world;

pub use error::SimError;
pub use robot::{SharedSim, SimDrive, SimRobot, SimSensors};
pub use simulator::{GroundTruth, SimOptions, Simulator};
pub use terrapn_core::robot_io::SensorEvent;
