//! Planar poses, exact unicycle motion, the pinhole camera, and the shapes worlds are made of.

mod camera_model;
mod pose;
mod shapes;

pub use camera_model::CameraModel;
pub use pose::{normalize_angle, Pose2};
pub use shapes::{point_in_polygon, segment_distance, Circle, OrientedBox};
