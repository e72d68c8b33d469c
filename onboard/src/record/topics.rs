//! The topics a recording holds, named as a ROS 2 robot would publish them (the ROS 2 adapter's
//! defaults), and what each carries.

/// `sensor_msgs/Imu`.
pub const IMU: &str = "/imu/data";
/// `nav_msgs/Odometry` from the wheels.
pub const WHEEL_ODOMETRY: &str = "/odom";
/// `nav_msgs/Odometry` from lidar odometry.
pub const LIDAR_ODOMETRY: &str = "/odom/lidar";
/// `sensor_msgs/LaserScan`.
pub const SCAN: &str = "/scan";
/// `sensor_msgs/Image`, rgb8.
pub const CAMERA: &str = "/camera/image_raw";
/// `geometry_msgs/PoseStamped`: a new goal (odometry frame), Nav2's topic.
pub const GOAL: &str = "/goal_pose";
/// `geometry_msgs/Twist`: the command of every cycle.
pub const CMD_VEL: &str = "/cmd_vel";
/// `sensor_msgs/Image`, mono8: the learned cost map of the cycle, 0 (free) to 254 (π/2), 255 unknown.
pub const COSTMAP_IMAGE: &str = "/terrain_costmap/image";
/// JSON: one record per cycle, the command with its reason and time (the cycle's clock), the model
/// version and the cycle's timings. Replay takes its cycle boundaries from here.
pub const CYCLE: &str = "/terrapn/cycle";
/// JSON, the log's first message: what run this was ([`super::run_info::RunInfo`]).
pub const RUN: &str = "/terrapn/run";
