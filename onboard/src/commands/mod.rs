//! One module per command of the robot's binary.

pub mod check_config;
#[cfg(feature = "sim")]
pub mod collect;
pub mod replay;
