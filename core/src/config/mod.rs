//! The typed schema of `config/`. Each file maps to one struct; each struct validates its own ranges.
//!
//! Unknown keys are rejected (`deny_unknown_fields`), because a misspelt key silently falling back to a
//! default is the kind of error that costs a field day.

mod camera;
mod check;
mod error;
mod labels;
mod link;
mod load;
mod navigation;
mod perception;
mod robot;
mod ros2;
mod sensors;
mod sim;
mod surfaces;
mod trainer;
mod world;

pub use camera::{CameraConfig, CameraMount};
pub use check::Check;
pub use error::ConfigError;
pub use labels::{LabelsConfig, StationaryPolicy};
pub use link::LinkConfig;
pub use load::{load_toml, parse_toml, ConfigSet, Validate};
pub use navigation::{LocalisationConfig, NavigationConfig, RecoveryConfig, RollingMapConfig};
pub use perception::PerceptionConfig;
pub use robot::{Footprint, RobotConfig};
pub use ros2::{is_ros_name, CameraTransport, Ros2Config, Ros2Distro, Ros2Frames, Ros2Topics};
pub use sensors::{ImuConfig, LidarConfig, LidarOdometryConfig, SensorsConfig, WheelOdometryConfig};
pub use sim::SimConfig;
pub use surfaces::{SurfaceConfig, SurfacesConfig};
pub use trainer::TrainerConfig;
pub use world::{Bounds, GoalConfig, ObstacleConfig, RegionConfig, StartConfig, StartJitter, WorldConfig};

#[cfg(test)]
mod tests;
