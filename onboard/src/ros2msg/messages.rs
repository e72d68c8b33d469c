//! The ROS 2 messages the robot records and speaks on a ROS 2 graph ([`crate::ros2`]): our sensor types to and from CDR, with
//! REP-103 units and frames. Only the fields the runtime uses come back on decode; a covariance the
//! robot does not estimate is sent as zeros ("unknown"), and an IMU without orientation sets
//! `orientation_covariance[0] = -1` (REP-145).

use super::cdr::{CdrError, CdrReader, CdrWriter};
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::{CameraFrame, GoalPose, ImuSample, LaserScan, LidarOdometry, WheelOdometry};

/// The frame ids the messages carry (REP-105 names).
#[derive(Debug, Clone)]
pub struct Frames {
    pub odom: String,
    pub base: String,
    pub imu: String,
    pub laser: String,
    pub camera: String,
}

impl Default for Frames {
    fn default() -> Self {
        Self {
            odom: "odom".into(),
            base: "base_link".into(),
            imu: "imu_link".into(),
            laser: "laser".into(),
            camera: "camera".into(),
        }
    }
}

/// builtin_interfaces/Time from seconds: whole seconds and nanoseconds, rounded to the nanosecond.
pub fn time_of(t: f64) -> (i32, u32) {
    let ns = (t * 1e9).round() as i64;
    (
        ns.div_euclid(1_000_000_000) as i32,
        ns.rem_euclid(1_000_000_000) as u32,
    )
}

pub fn seconds_of(sec: i32, nanosec: u32) -> f64 {
    f64::from(sec) + f64::from(nanosec) * 1e-9
}

pub(super) fn header(w: &mut CdrWriter, t: f64, frame: &str) {
    let (sec, nanosec) = time_of(t);
    w.i32(sec);
    w.u32(nanosec);
    w.string(frame);
}

/// The header's time (s) and frame id.
pub(super) fn read_header(r: &mut CdrReader) -> Result<(f64, String), CdrError> {
    let sec = r.i32()?;
    let nanosec = r.u32()?;
    if nanosec >= 1_000_000_000 {
        return Err(CdrError::Invalid("nanosec ≥ 10⁹"));
    }
    Ok((seconds_of(sec, nanosec), r.string()?))
}

/// The stamp (s) and frame id of any message that starts with a std_msgs/Header (every sensor
/// message the robot reads): what a bring-up check compares with the robot's clock and frames.
pub fn read_stamp_and_frame(bytes: &[u8]) -> Result<(f64, String), CdrError> {
    read_header(&mut CdrReader::new(bytes)?)
}

/// A sensor_msgs/Image's encoding, width and height, without its pixels.
pub fn read_image_layout(bytes: &[u8]) -> Result<(String, u32, u32), CdrError> {
    let mut r = CdrReader::new(bytes)?;
    read_header(&mut r)?;
    let height = r.u32()?;
    let width = r.u32()?;
    Ok((r.string()?, width, height))
}

/// A sensor_msgs/CameraInfo: the image size, the distortion, the intrinsic matrix K of the raw
/// image and the projection P of the rectified one (both row-major), binning and region of interest.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    pub t: f64,
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub p: [f64; 12],
    pub binning: (u32, u32),
    /// x_offset, y_offset, height, width (all 0: the full image).
    pub roi: [u32; 4],
}

pub fn read_camera_info(bytes: &[u8]) -> Result<CameraInfo, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, frame_id) = read_header(&mut r)?;
    let height = r.u32()?;
    let width = r.u32()?;
    let distortion_model = r.string()?;
    let d = r.f64_seq()?;
    let k = r.f64s::<9>()?;
    let _rectification = r.f64s::<9>()?;
    let p = r.f64s::<12>()?;
    let binning = (r.u32()?, r.u32()?);
    let roi = [r.u32()?, r.u32()?, r.u32()?, r.u32()?];
    let _do_rectify = r.u8()?;
    Ok(CameraInfo {
        t,
        frame_id,
        width,
        height,
        distortion_model,
        d,
        k,
        p,
        binning,
        roi,
    })
}

/// rosgraph_msgs/Clock: a simulator's time (s).
pub fn read_clock(bytes: &[u8]) -> Result<f64, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let sec = r.i32()?;
    let nanosec = r.u32()?;
    if nanosec >= 1_000_000_000 {
        return Err(CdrError::Invalid("nanosec ≥ 10⁹"));
    }
    Ok(seconds_of(sec, nanosec))
}

/// geometry_msgs/Twist: v forward (m/s), ω about z (rad/s).
pub fn twist(v: f64, omega: f64) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.f64s(&[v, 0.0, 0.0, 0.0, 0.0, omega]);
    w.finish()
}

pub fn read_twist(bytes: &[u8]) -> Result<(f64, f64), CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let [v, _, _, _, _, omega] = r.f64s::<6>()?;
    Ok((v, omega))
}

pub fn imu(s: &ImuSample, frames: &Frames) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header(&mut w, s.t, &frames.imu);
    w.f64s(&[0.0, 0.0, 0.0, 1.0]);
    let mut no_orientation = [0.0; 9];
    no_orientation[0] = -1.0;
    w.f64s(&no_orientation);
    w.f64s(&s.gyro);
    w.f64s(&[0.0; 9]);
    w.f64s(&s.accel);
    w.f64s(&[0.0; 9]);
    w.finish()
}

pub fn read_imu(bytes: &[u8]) -> Result<ImuSample, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, _) = read_header(&mut r)?;
    let _orientation = r.f64s::<4>()?;
    let _ = r.f64s::<9>()?;
    let gyro = r.f64s::<3>()?;
    let _ = r.f64s::<9>()?;
    let accel = r.f64s::<3>()?;
    Ok(ImuSample { t, gyro, accel })
}

/// sensor_msgs/LaserScan; the scan's period is `scan_time` (s).
pub fn laser_scan(s: &LaserScan, scan_time: f64, frames: &Frames) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(64 + 4 * s.ranges.len());
    header(&mut w, s.t, &frames.laser);
    let last = s.ranges.len().saturating_sub(1) as f64;
    w.f32(s.angle_min as f32);
    w.f32((s.angle_min + last * s.angle_increment) as f32);
    w.f32(s.angle_increment as f32);
    w.f32(0.0);
    w.f32(scan_time as f32);
    w.f32(s.range_min as f32);
    w.f32(s.range_max as f32);
    w.f32_seq(&s.ranges);
    w.f32_seq(&[]);
    w.finish()
}

pub fn read_laser_scan(bytes: &[u8]) -> Result<LaserScan, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, _) = read_header(&mut r)?;
    let angle_min = f64::from(r.f32()?);
    let _angle_max = r.f32()?;
    let angle_increment = f64::from(r.f32()?);
    let _time_increment = r.f32()?;
    let _scan_time = r.f32()?;
    let range_min = f64::from(r.f32()?);
    let range_max = f64::from(r.f32()?);
    let ranges = r.f32_seq()?;
    Ok(LaserScan {
        t,
        angle_min,
        angle_increment,
        range_min,
        range_max,
        ranges,
    })
}

/// nav_msgs/Odometry of a planar pose (yaw as a quaternion about z) and body twist.
pub fn odometry(t: f64, pose: &Pose2, twist: (f64, f64), frames: &Frames) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header(&mut w, t, &frames.odom);
    w.string(&frames.base);
    let half = pose.theta / 2.0;
    w.f64s(&[pose.x, pose.y, 0.0, 0.0, 0.0, half.sin(), half.cos()]);
    w.f64s(&[0.0; 36]);
    w.f64s(&[twist.0, 0.0, 0.0, 0.0, 0.0, twist.1]);
    w.f64s(&[0.0; 36]);
    w.finish()
}

/// (time, pose, (v, ω)) of a nav_msgs/Odometry; the yaw is the quaternion's rotation about z.
pub fn read_odometry(bytes: &[u8]) -> Result<(f64, Pose2, (f64, f64)), CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, _) = read_header(&mut r)?;
    let _child = r.string()?;
    let pose = read_planar_pose(&mut r)?;
    let _ = r.f64s::<36>()?;
    let [v, _, _, _, _, omega] = r.f64s::<6>()?;
    Ok((t, pose, (v, omega)))
}

/// A geometry_msgs/Pose as a planar pose: x, y and the yaw of any quaternion (roll and pitch
/// ignored: the robot is planar).
fn read_planar_pose(r: &mut CdrReader) -> Result<Pose2, CdrError> {
    let [x, y, _z, qx, qy, qz, qw] = r.f64s::<7>()?;
    if !(qx * qx + qy * qy + qz * qz + qw * qw).is_normal() {
        return Err(CdrError::Invalid("zero or non-finite orientation quaternion"));
    }
    let theta = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
    Ok(Pose2::new(x, y, theta))
}

/// geometry_msgs/PoseStamped of a goal in the odometry frame, its yaw `theta`.
pub fn goal_pose(g: &GoalPose, theta: f64, frames: &Frames) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header(&mut w, g.t, &frames.odom);
    let half = theta / 2.0;
    w.f64s(&[g.x, g.y, 0.0, 0.0, 0.0, half.sin(), half.cos()]);
    w.finish()
}

/// A goal from a geometry_msgs/PoseStamped. Only goals in the odometry frame are taken: the robot
/// has no transform to any other (a map frame needs a localisation it does not run).
pub fn read_goal_pose(bytes: &[u8], odom_frame: &str) -> Result<GoalPose, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, frame) = read_header(&mut r)?;
    if frame != odom_frame {
        return Err(CdrError::Invalid("goal not in the odometry frame"));
    }
    let pose = read_planar_pose(&mut r)?;
    if !(pose.x.is_finite() && pose.y.is_finite()) {
        return Err(CdrError::Invalid("non-finite goal position"));
    }
    Ok(GoalPose {
        t,
        x: pose.x,
        y: pose.y,
    })
}

pub fn wheel_odometry(o: &WheelOdometry, frames: &Frames) -> Vec<u8> {
    odometry(o.t, &o.pose, (o.v, o.omega), frames)
}

/// Wheel odometry back from its message; the rim speeds follow from (v, ω) and the track width.
pub fn read_wheel_odometry(bytes: &[u8], track_width: f64) -> Result<WheelOdometry, CdrError> {
    let (t, pose, (v, omega)) = read_odometry(bytes)?;
    let half = omega * track_width / 2.0;
    Ok(WheelOdometry {
        t,
        pose,
        v,
        omega,
        wheel_speeds: [v - half, v + half],
    })
}

pub fn lidar_odometry(l: &LidarOdometry, frames: &Frames) -> Vec<u8> {
    odometry(l.t, &l.pose, (0.0, 0.0), frames)
}

pub fn read_lidar_odometry(bytes: &[u8]) -> Result<LidarOdometry, CdrError> {
    let (t, pose, _) = read_odometry(bytes)?;
    Ok(LidarOdometry { t, pose })
}

/// sensor_msgs/Image, rgb8.
pub fn image_rgb8(t: f64, image: &image::RgbImage, frame: &str) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(64 + image.as_raw().len());
    header(&mut w, t, frame);
    w.u32(image.height());
    w.u32(image.width());
    w.string("rgb8");
    w.u8(0);
    w.u32(3 * image.width());
    w.bytes_seq(image.as_raw());
    w.finish()
}

/// sensor_msgs/Image, mono8 (a cost map for viewing).
pub fn image_mono8(t: f64, width: u32, height: u32, data: &[u8], frame: &str) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(64 + data.len());
    header(&mut w, t, frame);
    w.u32(height);
    w.u32(width);
    w.string("mono8");
    w.u8(0);
    w.u32(width);
    w.bytes_seq(data);
    w.finish()
}

/// A camera frame from an rgb8 or bgr8 sensor_msgs/Image, rows of `step` bytes.
pub fn read_camera_frame(bytes: &[u8]) -> Result<CameraFrame, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, _) = read_header(&mut r)?;
    let height = r.u32()?;
    let width = r.u32()?;
    let encoding = r.string()?;
    let _big_endian = r.u8()?;
    let step = r.u32()? as usize;
    let data = r.bytes_seq()?;
    let row = 3 * width as usize;
    if step < row || data.len() < step.saturating_mul(height as usize) {
        return Err(CdrError::Invalid("image data shorter than height × step"));
    }
    let mut rgb = Vec::with_capacity(row * height as usize);
    for line in data.chunks(step).take(height as usize) {
        rgb.extend_from_slice(&line[..row]);
    }
    match encoding.as_str() {
        "rgb8" => {}
        "bgr8" => rgb.chunks_exact_mut(3).for_each(|p| p.swap(0, 2)),
        _ => return Err(CdrError::Invalid("image encoding is neither rgb8 nor bgr8")),
    }
    let image = image::RgbImage::from_raw(width, height, rgb).ok_or(CdrError::Invalid("image size"))?;
    Ok(CameraFrame { t, image })
}

/// A terrain cost grid for nav_msgs/OccupancyGrid: row-major from the origin corner, x fastest,
/// each cell 0 (free) … 100 (worst) or -1 (unknown).
pub struct OccupancyGrid<'a> {
    pub t: f64,
    pub frame: &'a str,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    /// The first cell's outer corner in `frame` (m); the grid is axis-aligned with the frame.
    pub origin: (f64, f64),
    pub data: &'a [i8],
}

/// nav_msgs/OccupancyGrid; `map_load_time` is the header's stamp, as nav2's costmaps write it.
pub fn occupancy_grid(g: &OccupancyGrid) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(128 + g.data.len());
    header(&mut w, g.t, g.frame);
    let (sec, nanosec) = time_of(g.t);
    w.i32(sec);
    w.u32(nanosec);
    w.f32(g.resolution);
    w.u32(g.width);
    w.u32(g.height);
    w.f64s(&[g.origin.0, g.origin.1, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let bytes: Vec<u8> = g.data.iter().map(|&c| c as u8).collect();
    w.bytes_seq(&bytes);
    w.finish()
}
