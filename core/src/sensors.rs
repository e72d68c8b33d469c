//! Sensor messages, as a real or simulated robot produces them. Times are seconds on the robot's clock.

use crate::geometry::Pose2;
use image::RgbImage;
use serde::{Deserialize, Serialize};

/// One 6-DOF IMU reading in the robot's body frame (x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    pub t: f64,
    /// Angular velocity (rad/s).
    pub gyro: [f64; 3],
    /// Specific force (m/s²), gravity included: about +9.81 on z at rest.
    pub accel: [f64; 3],
}

/// Wheel odometry: the pose integrated from wheel speeds, and the speeds themselves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WheelOdometry {
    pub t: f64,
    pub pose: Pose2,
    pub v: f64,
    pub omega: f64,
    /// Left and right wheel rim speeds (m/s).
    pub wheel_speeds: [f64; 2],
}

/// Lidar odometry (LOAM-like): a pose that slip does not fool.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LidarOdometry {
    pub t: f64,
    pub pose: Pose2,
}

/// A navigation goal from the operator (ROS: `geometry_msgs/PoseStamped` on `/goal_pose`, Nav2's
/// convention): a point in the odometry frame (m). The planner drives to a point; the pose's yaw is
/// not used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GoalPose {
    pub t: f64,
    pub x: f64,
    pub y: f64,
}

/// A planar laser scan. Beam i points at `angle_min + i·angle_increment` in the robot frame. A beam
/// with no return reads `range_max`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub t: f64,
    pub angle_min: f64,
    pub angle_increment: f64,
    pub range_min: f64,
    pub range_max: f64,
    pub ranges: Vec<f32>,
}

impl LaserScan {
    /// Beam end points in the robot frame, skipping beams without a return.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.ranges.iter().enumerate().filter_map(|(i, &r)| {
            let r = f64::from(r);
            (r >= self.range_min && r < self.range_max).then(|| {
                let a = self.angle_min + i as f64 * self.angle_increment;
                (r * a.cos(), r * a.sin())
            })
        })
    }
}

/// A camera frame.
#[derive(Debug, Clone)]
pub struct CameraFrame {
    pub t: f64,
    pub image: RgbImage,
}
