//! `doctor`: a bring-up check. It joins the ROS 2 graph as the robot would, listens to every input
//! for a few seconds, and says per input what it heard (type and type hash, rate, frame, stamp
//! offset to this machine's clock, image layout) and what is wrong, each problem with its fix. The
//! most common first-day failure is a robot that does nothing with no message saying why; this is
//! the message.

pub mod diagnose;
pub mod heard;

use super::graph::Qos;
use super::names::dds_type_name;
use super::node::{unix_time_ns, Ros2Error, Ros2Node, Topic};
use crate::ros2msg::events::SensorStream;
use diagnose::{diagnose, Expectation, Problem};
use heard::Heard;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use terrapn_core::config::{ConfigSet, Ros2Config};

pub struct DoctorOptions<'a> {
    pub ros2: &'a Ros2Config,
    pub session: zenoh::Config,
    pub listen: Duration,
    /// Whether the robot will need the camera (TerraPN, or labelling).
    pub camera_needed: bool,
}

/// One input's row.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InputRow {
    pub input: &'static str,
    pub topic: String,
    pub required: bool,
    pub heard: u64,
    pub dds_type: Option<String>,
    pub type_hash: Option<String>,
    pub rate_hz: Option<f64>,
    pub frame_id: Option<String>,
    pub stamp_offset_s: Option<f64>,
    /// (encoding, width, height) of an image input.
    pub image: Option<(String, u32, u32)>,
    pub problems: Vec<Problem>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct DoctorReport {
    pub listened_s: f64,
    pub inputs: Vec<InputRow>,
    /// What the robot does about its camera's mount and intrinsics.
    pub camera_model: String,
    /// No problem blocks driving.
    pub can_drive: bool,
    /// Said when nothing at all was heard: the graph itself is likely out of reach.
    pub hint: Option<String>,
}

/// The inputs the robot reads and what it expects of each.
pub fn expectations(
    config: &ConfigSet,
    ros2: &Ros2Config,
    camera_needed: bool,
) -> Vec<(SensorStream, Expectation)> {
    let nav = &config.navigation;
    // The watchdog's limit: a stream older than stale_after_periods control periods stops the robot.
    let watchdog_rate = nav.control_rate_hz / nav.stale_after_periods;
    let t = &ros2.topics;
    let row = |stream: SensorStream, input, topic: &str, required, min_rate| Expectation {
        input,
        topic: topic.to_string(),
        dds_type: dds_type_name(stream.message_type().name),
        required,
        min_rate_hz: min_rate,
        nominal_rate_hz: None,
        frame: None,
        image_size: None,
    };
    let camera = Expectation {
        nominal_rate_hz: Some(config.camera.rate_hz),
        frame: Some((ros2.frames.camera.clone(), "frames.camera")),
        image_size: Some((config.camera.width, config.camera.height)),
        ..row(
            SensorStream::Camera,
            "camera",
            &t.camera,
            camera_needed,
            camera_needed.then_some(watchdog_rate),
        )
    };
    let wheel = Expectation {
        frame: Some((ros2.frames.odom.clone(), "frames.odom")),
        ..row(
            SensorStream::WheelOdometry,
            "wheel_odometry",
            &t.wheel_odometry,
            true,
            Some(watchdog_rate),
        )
    };
    vec![
        (SensorStream::Camera, camera),
        (
            SensorStream::Imu,
            row(SensorStream::Imu, "imu", &t.imu, false, None),
        ),
        (SensorStream::WheelOdometry, wheel),
        (
            SensorStream::LidarOdometry,
            row(
                SensorStream::LidarOdometry,
                "lidar_odometry",
                &t.lidar_odometry,
                false,
                None,
            ),
        ),
        (
            SensorStream::Scan,
            row(SensorStream::Scan, "scan", &t.scan, true, Some(watchdog_rate)),
        ),
    ]
}

/// Listen for `opts.listen` and judge every input.
pub fn examine(config: &ConfigSet, opts: DoctorOptions) -> Result<DoctorReport, Ros2Error> {
    let node = Ros2Node::open(opts.session, opts.ros2)?;
    let inputs = expectations(config, opts.ros2, opts.camera_needed);
    let mut heard = Vec::new();
    for (stream, e) in &inputs {
        let slot = Arc::new(Mutex::new(Heard::default()));
        let (into, is_image) = (slot.clone(), *stream == SensorStream::Camera);
        node.subscribe_any_type(
            &Topic {
                name: &e.topic,
                ty: &stream.message_type(),
                qos: Qos::SENSOR_DATA,
            },
            move |key, payload| {
                if let Ok(mut h) = into.lock() {
                    h.take(key, payload, unix_time_ns() as f64 * 1e-9, is_image);
                }
            },
        )?;
        heard.push(slot);
    }
    std::thread::sleep(opts.listen);
    node.close();
    let listened_s = opts.listen.as_secs_f64();
    let rows: Vec<InputRow> = inputs
        .iter()
        .zip(&heard)
        .map(|((_, e), slot)| {
            let h = slot.lock().map(|h| h.clone()).unwrap_or_default();
            row_of(e, &h, listened_s)
        })
        .collect();
    let hint = rows.iter().all(|r| r.heard == 0).then(|| {
        format!(
            "nothing heard on any topic: is the ROS 2 graph's router reachable (--connect, \
             zenoh/ros2.json5), and is ROS_DOMAIN_ID {} (ros2.toml domain_id)?",
            opts.ros2.domain_id
        )
    });
    Ok(DoctorReport {
        listened_s,
        hint,
        can_drive: rows.iter().all(|r| r.problems.iter().all(|p| !p.blocks_driving)),
        inputs: rows,
        camera_model: "camera.toml (camera_info and the /tf_static mount are not read yet)".into(),
    })
}

fn row_of(e: &Expectation, h: &Heard, listened_s: f64) -> InputRow {
    InputRow {
        input: e.input,
        topic: e.topic.clone(),
        required: e.required,
        heard: h.count,
        dds_type: h.dds_type.clone(),
        type_hash: h.type_hash.clone(),
        rate_hz: h.rate_hz(),
        frame_id: h.frame_id.clone(),
        stamp_offset_s: h.stamp_offset(),
        image: h.image.clone(),
        problems: diagnose(e, h, listened_s),
    }
}
