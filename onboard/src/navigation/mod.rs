//! Cost map → DWA → command: the planner ([`dwa`]), the ground costs it reads from the camera's cost
//! map ([`ground`]), and the sensor watchdog ([`watchdog`]).

pub mod dwa;
pub mod ground;
pub mod watchdog;
