//! Which ROS 2 message each sensor stream arrives as, and how one becomes the runtime's
//! [`SensorEvent`]: the same for a recorded log and for a live ROS 2 graph.

use super::cdr::CdrError;
use super::{compressed, messages, schema, MessageType};
use terrapn_core::config::CameraTransport;
use terrapn_core::robot_io::SensorEvent;

/// A stream the runtime reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorStream {
    Imu,
    WheelOdometry,
    LidarOdometry,
    Scan,
    Camera,
    Goal,
}

/// How camera frames arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraInput {
    /// sensor_msgs/Image, rgb8 or bgr8.
    Raw,
    /// sensor_msgs/CompressedImage (JPEG or PNG), decoded to at most `max` (width, height) pixels:
    /// the camera model's size, which a frame must have anyway.
    Compressed { max: (u32, u32) },
}

impl CameraInput {
    /// The input for ros2.toml's `camera_transport`, with the camera model's `size`.
    pub fn new(transport: CameraTransport, size: (u32, u32)) -> Self {
        match transport {
            CameraTransport::Raw => Self::Raw,
            CameraTransport::Compressed => Self::Compressed { max: size },
        }
    }
}

/// What decoding needs besides the bytes.
#[derive(Debug, Clone)]
pub struct DecodeContext {
    /// Rim speeds follow from (v, ω) and the track width (m).
    pub track_width: f64,
    /// Goals are taken in this frame only.
    pub odom_frame: String,
    pub camera: CameraInput,
}

impl SensorStream {
    pub const ALL: [SensorStream; 6] = [
        Self::Imu,
        Self::WheelOdometry,
        Self::LidarOdometry,
        Self::Scan,
        Self::Camera,
        Self::Goal,
    ];

    pub fn message_type(self) -> MessageType {
        match self {
            Self::Imu => schema::IMU,
            Self::WheelOdometry | Self::LidarOdometry => schema::ODOMETRY,
            Self::Scan => schema::LASER_SCAN,
            Self::Camera => schema::IMAGE,
            Self::Goal => schema::POSE_STAMPED,
        }
    }

    /// The message type of this stream as `ctx` receives it (the camera's depends on its transport).
    pub fn message_type_in(self, ctx: &DecodeContext) -> MessageType {
        match (self, ctx.camera) {
            (Self::Camera, CameraInput::Compressed { .. }) => schema::COMPRESSED_IMAGE,
            _ => self.message_type(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Imu => "imu",
            Self::WheelOdometry => "wheel_odometry",
            Self::LidarOdometry => "lidar_odometry",
            Self::Scan => "scan",
            Self::Camera => "camera",
            Self::Goal => "goal",
        }
    }

    /// Decode one message of this stream (CDR with its encapsulation header). Untrusted bytes:
    /// every failure is an error, never a panic.
    pub fn decode(self, data: &[u8], ctx: &DecodeContext) -> Result<SensorEvent, CdrError> {
        Ok(match self {
            Self::Imu => SensorEvent::Imu(messages::read_imu(data)?),
            Self::WheelOdometry => {
                SensorEvent::WheelOdometry(messages::read_wheel_odometry(data, ctx.track_width)?)
            }
            Self::LidarOdometry => SensorEvent::LidarOdometry(messages::read_lidar_odometry(data)?),
            Self::Scan => SensorEvent::Scan(messages::read_laser_scan(data)?),
            Self::Camera => SensorEvent::Camera(match ctx.camera {
                CameraInput::Raw => messages::read_camera_frame(data)?,
                CameraInput::Compressed { max } => compressed::read_compressed_frame(data, max)?,
            }),
            Self::Goal => SensorEvent::Goal(messages::read_goal_pose(data, &ctx.odom_frame)?),
        })
    }
}
