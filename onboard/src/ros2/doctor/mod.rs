//! `doctor`: a bring-up check. It joins the ROS 2 graph as the robot would, listens to every input
//! for a few seconds, and says per input what it heard (type and type hash, rate, frame, stamp
//! offset to the robot's clock, image layout) and what is wrong, each problem with its fix. The
//! most common first-day failure is a robot that does nothing with no message saying why; this is
//! the message.

pub mod diagnose;
pub mod heard;
pub mod mount;

use super::camera_mount::TfListener;
use super::graph::Qos;
use super::names::dds_type_name;
use super::node::{unix_time_ns, Ros2Error, Ros2Node, Topic};
use crate::ros2msg::{schema, MessageType};
use diagnose::{diagnose, Expectation, Problem};
use heard::{Heard, Layout};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use terrapn_core::config::{CameraTransport, ConfigSet, Ros2Config};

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
    /// The clock stamps are judged against: the system clock, or the simulator's `/clock`.
    pub robot_clock: String,
    /// No problem blocks driving.
    pub can_drive: bool,
    /// Said when nothing at all was heard: the graph itself is likely out of reach.
    pub hint: Option<String>,
}

impl DoctorReport {
    /// Every problem that blocks driving (`can_drive` is false exactly when there is one).
    pub fn blocking(&self) -> impl Iterator<Item = &Problem> {
        self.inputs
            .iter()
            .flat_map(|r| &r.problems)
            .filter(|p| p.blocks_driving)
    }
}

/// One input the robot reads: its message type, how it is laid out, and what is expected of it.
pub struct Input {
    pub ty: MessageType,
    pub layout: Layout,
    pub expect: Expectation,
}

/// The inputs the robot reads and what it expects of each (the simulator's `/clock` too with
/// `use_sim_time`).
pub fn expectations(config: &ConfigSet, ros2: &Ros2Config, camera_needed: bool) -> Vec<Input> {
    let nav = &config.navigation;
    // The watchdog's limit: a stream older than stale_after_periods control periods stops the robot.
    let watchdog_rate = nav.control_rate_hz / nav.stale_after_periods;
    let t = &ros2.topics;
    let input = |ty: MessageType, input, topic: &str, required, min_rate| Input {
        ty,
        layout: Layout::Header,
        expect: Expectation {
            input,
            topic: topic.to_string(),
            dds_type: dds_type_name(ty.name),
            required,
            min_rate_hz: min_rate,
            nominal_rate_hz: None,
            frame: None,
            image_size: None,
        },
    };
    let (camera_type, camera_layout) = match ros2.camera_transport {
        CameraTransport::Raw => (schema::IMAGE, Layout::Image),
        CameraTransport::Compressed => (schema::COMPRESSED_IMAGE, Layout::CompressedImage),
    };
    let mut camera = input(
        camera_type,
        "camera",
        &t.camera,
        camera_needed,
        camera_needed.then_some(watchdog_rate),
    );
    camera.layout = camera_layout;
    camera.expect.nominal_rate_hz = Some(config.camera.rate_hz);
    camera.expect.frame = Some((ros2.frames.camera.clone(), "frames.camera"));
    camera.expect.image_size = Some((config.camera.width, config.camera.height));
    let mut wheel = input(
        schema::ODOMETRY,
        "wheel_odometry",
        &t.wheel_odometry,
        true,
        Some(watchdog_rate),
    );
    wheel.expect.frame = Some((ros2.frames.odom.clone(), "frames.odom"));
    let mut inputs = vec![
        camera,
        input(schema::IMU, "imu", &t.imu, false, None),
        wheel,
        input(schema::ODOMETRY, "lidar_odometry", &t.lidar_odometry, false, None),
        input(schema::LASER_SCAN, "scan", &t.scan, true, Some(watchdog_rate)),
    ];
    if ros2.camera_info_wait_s > 0.0 {
        // Optional: without it the camera model is camera.toml's.
        let mut info = input(schema::CAMERA_INFO, "camera_info", &t.camera_info, false, None);
        info.layout = Layout::CameraInfo;
        info.expect.frame = Some((ros2.frames.camera.clone(), "frames.camera"));
        inputs.insert(1, info);
    }
    if ros2.use_sim_time {
        // The cycle runs on it; any steady rate will do (gazebo's default is 10 Hz).
        let mut clock = input(schema::CLOCK, "clock", &t.clock, true, None);
        clock.layout = Layout::Clock;
        inputs.push(clock);
    }
    inputs
}

/// The robot's clock now: a simulator's latest `/clock` with `use_sim_time`, else this machine's.
#[derive(Clone)]
struct RobotClock(Option<Arc<Mutex<Option<f64>>>>);

impl RobotClock {
    fn now(&self, arrival: f64) -> Option<f64> {
        match &self.0 {
            None => Some(arrival),
            Some(sim) => sim.lock().ok().and_then(|t| *t),
        }
    }
}

/// Listen for `opts.listen` and judge every input.
pub fn examine(config: &ConfigSet, opts: DoctorOptions) -> Result<DoctorReport, Ros2Error> {
    // Its own node name: it may run beside the robot.
    let mut as_node = opts.ros2.clone();
    as_node.node_name = format!("{}_doctor", opts.ros2.node_name);
    let node = Ros2Node::open(opts.session, &as_node)?;
    let mut inputs = expectations(config, opts.ros2, opts.camera_needed);
    let clock = RobotClock(opts.ros2.use_sim_time.then(Arc::default));
    let tf = (opts.camera_needed && opts.ros2.tf_static_wait_s > 0.0)
        .then(|| TfListener::subscribe(&node, &opts.ros2.topics.tf_static))
        .transpose()?;
    let mut heard = Vec::new();
    for input in &inputs {
        let slot = Arc::new(Mutex::new(Heard::default()));
        let (into, layout, clock) = (slot.clone(), input.layout, clock.clone());
        node.subscribe_any_type(
            &Topic {
                name: &input.expect.topic,
                ty: &input.ty,
                qos: Qos::SENSOR_DATA,
            },
            move |key, payload| {
                let arrival = unix_time_ns() as f64 * 1e-9;
                let Ok(mut h) = into.lock() else { return };
                h.take(key, payload, arrival, clock.now(arrival), layout);
                if let (Layout::Clock, Some(sim), Some(t)) = (layout, &clock.0, h.clock) {
                    if let Ok(mut now) = sim.lock() {
                        *now = Some(t);
                    }
                }
            },
        )?;
        heard.push(slot);
    }
    std::thread::sleep(opts.listen);
    node.close();
    let listened_s = opts.listen.as_secs_f64();
    let heard: Vec<Heard> = heard
        .iter()
        .map(|slot| slot.lock().map(|h| h.clone()).unwrap_or_default())
        .collect();
    let info_problem = camera_from_info(config, opts.ros2, &mut inputs, &heard);
    let mut rows: Vec<InputRow> = inputs
        .iter()
        .zip(&heard)
        .map(|(input, h)| row_of(&input.expect, h, listened_s))
        .collect();
    if let (Some(problem), Some(row)) = (info_problem, rows.iter_mut().find(|r| r.input == "camera_info")) {
        row.problems.push(problem);
    }
    let (mount_row, mount_said) = mount::judge(&config.camera, opts.ros2, tf.as_ref(), &heard);
    rows.extend(mount_row);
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
        camera_model: format!(
            "intrinsics from camera_info when it comes within camera_info_wait_s, else camera.toml; \
             {mount_said}"
        ),
        robot_clock: if opts.ros2.use_sim_time {
            format!("{} (use_sim_time)", opts.ros2.topics.clock)
        } else {
            "the system clock".into()
        },
    })
}

/// What `run` would do with the camera_info heard: judge the camera's images against its size,
/// and a camera_info `run` would refuse (distorted, uncalibrated) is a problem that blocks.
fn camera_from_info(
    config: &ConfigSet,
    ros2: &Ros2Config,
    inputs: &mut [Input],
    heard: &[Heard],
) -> Option<Problem> {
    let k = inputs.iter().position(|i| i.layout == Layout::CameraInfo)?;
    let info = heard[k].camera_info.as_ref()?;
    match super::camera_info::apply(info, &ros2.topics.camera_info, &config.camera, ros2) {
        Ok((camera, _)) => {
            if let Some(image) = inputs.iter_mut().find(|i| i.layout == Layout::Image) {
                image.expect.image_size = Some((camera.width, camera.height));
            }
            None
        }
        Err(e) => Some(Problem {
            what: format!("camera_info: `run` would refuse it: {e}"),
            fix: "see above; or set camera_info_wait_s = 0 in ros2.toml to use camera.toml".into(),
            blocks_driving: true,
        }),
    }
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
