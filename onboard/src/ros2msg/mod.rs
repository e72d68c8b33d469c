//! ROS 2 messages without ROS: CDR ([`cdr`]), the standard types the robot records ([`messages`]),
//! and their `ros2msg` schema texts for MCAP ([`schema`]). The schema texts and the golden bytes the
//! tests compare against come from an independent implementation (the Python `rosbags` package,
//! `fixtures/ros2/make_golden.py`).

pub mod cdr;
pub mod messages;

/// A ROS 2 message type: its name as MCAP and ROS tools expect it, and its `ros2msg` schema text
/// (the .msg definition followed by each nested type's), as rosbags generates it for Jazzy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    pub name: &'static str,
    pub schema: &'static str,
}

pub mod schema {
    use super::MessageType;

    pub const TWIST: MessageType = MessageType {
        name: "geometry_msgs/msg/Twist",
        schema: include_str!("schemas/geometry_msgs__Twist.msg"),
    };
    pub const IMU: MessageType = MessageType {
        name: "sensor_msgs/msg/Imu",
        schema: include_str!("schemas/sensor_msgs__Imu.msg"),
    };
    pub const LASER_SCAN: MessageType = MessageType {
        name: "sensor_msgs/msg/LaserScan",
        schema: include_str!("schemas/sensor_msgs__LaserScan.msg"),
    };
    pub const ODOMETRY: MessageType = MessageType {
        name: "nav_msgs/msg/Odometry",
        schema: include_str!("schemas/nav_msgs__Odometry.msg"),
    };
    pub const IMAGE: MessageType = MessageType {
        name: "sensor_msgs/msg/Image",
        schema: include_str!("schemas/sensor_msgs__Image.msg"),
    };
    pub const POSE_STAMPED: MessageType = MessageType {
        name: "geometry_msgs/msg/PoseStamped",
        schema: include_str!("schemas/geometry_msgs__PoseStamped.msg"),
    };
}

#[cfg(test)]
mod tests;
