//! ROS 2 messages without ROS: CDR ([`cdr`]), the standard types the robot records ([`messages`]),
//! and their `ros2msg` schema texts for MCAP ([`schema`]). The schema texts and the golden bytes the
//! tests compare against come from an independent implementation (the Python `rosbags` package,
//! `fixtures/ros2/make_golden.py`).

pub mod cdr;
pub mod compressed;
pub mod events;
pub mod messages;
pub mod tf;

/// A ROS 2 message type: its name as MCAP and ROS tools expect it, its `ros2msg` schema text (the
/// .msg definition followed by each nested type's) and its RIHS01 type hash (REP-2011, which Jazzy's
/// rmw_zenoh puts in every key), as rosbags generates them for Jazzy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    pub name: &'static str,
    pub schema: &'static str,
    pub rihs01: &'static str,
}

pub mod schema {
    use super::MessageType;

    pub const TWIST: MessageType = MessageType {
        name: "geometry_msgs/msg/Twist",
        schema: include_str!("schemas/geometry_msgs__Twist.msg"),
        rihs01: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    };
    pub const IMU: MessageType = MessageType {
        name: "sensor_msgs/msg/Imu",
        schema: include_str!("schemas/sensor_msgs__Imu.msg"),
        rihs01: "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    };
    pub const LASER_SCAN: MessageType = MessageType {
        name: "sensor_msgs/msg/LaserScan",
        schema: include_str!("schemas/sensor_msgs__LaserScan.msg"),
        rihs01: "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    };
    pub const ODOMETRY: MessageType = MessageType {
        name: "nav_msgs/msg/Odometry",
        schema: include_str!("schemas/nav_msgs__Odometry.msg"),
        rihs01: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    };
    pub const IMAGE: MessageType = MessageType {
        name: "sensor_msgs/msg/Image",
        schema: include_str!("schemas/sensor_msgs__Image.msg"),
        rihs01: "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    };
    pub const COMPRESSED_IMAGE: MessageType = MessageType {
        name: "sensor_msgs/msg/CompressedImage",
        schema: include_str!("schemas/sensor_msgs__CompressedImage.msg"),
        rihs01: "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
    };
    pub const POSE_STAMPED: MessageType = MessageType {
        name: "geometry_msgs/msg/PoseStamped",
        schema: include_str!("schemas/geometry_msgs__PoseStamped.msg"),
        rihs01: "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    };
    pub const OCCUPANCY_GRID: MessageType = MessageType {
        name: "nav_msgs/msg/OccupancyGrid",
        schema: include_str!("schemas/nav_msgs__OccupancyGrid.msg"),
        rihs01: "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
    };
    pub const CAMERA_INFO: MessageType = MessageType {
        name: "sensor_msgs/msg/CameraInfo",
        schema: include_str!("schemas/sensor_msgs__CameraInfo.msg"),
        rihs01: "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
    };
    pub const CLOCK: MessageType = MessageType {
        name: "rosgraph_msgs/msg/Clock",
        schema: include_str!("schemas/rosgraph_msgs__Clock.msg"),
        rihs01: "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    };
    pub const TF_MESSAGE: MessageType = MessageType {
        name: "tf2_msgs/msg/TFMessage",
        schema: include_str!("schemas/tf2_msgs__TFMessage.msg"),
        rihs01: "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    };
}

#[cfg(test)]
mod tests;
