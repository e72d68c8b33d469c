//! The data-collection run: drive the simulated robot, cut a labelled sample from every camera frame,
//! and hand it to the spool. The link sends it on; this loop never waits for the network.

use crate::link::Link;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::{normalize_angle, Pose2};
use terrapn_core::sensors::{ImuSample, LaserScan, LidarOdometry, WheelOdometry};
use terrapn_protocol::{CycleTimings, Sample, Telemetry};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

pub struct CollectOptions {
    pub minutes: f64,
    pub realtime: bool,
    pub seed: u64,
}

/// What a run did, printed as JSON at its end.
#[derive(Debug, Default, serde::Serialize)]
pub struct CollectSummary {
    pub robot_id: String,
    pub sim_seconds: f64,
    pub samples_written: u64,
    pub cycles: u64,
    /// Cycles that started more than one control period late (only meaningful with --realtime).
    pub late_cycles: u64,
    pub max_cycle_ms: f64,
    /// Samples lost because the spool stayed busy for more than 256 cycles (should stay 0).
    pub samples_lost_busy_spool: u64,
    pub model_versions_seen: Vec<u64>,
}

/// Interim labels from the raw sensor streams, until the PCA labeller of the labels issue replaces
/// them: [vertical-acceleration variance, roll/pitch-rate variance, Δd_lidar − Δd_odom, Δθ_lidar − Δθ_odom]
/// over the last second.
fn interim_label(
    imu: &VecDeque<ImuSample>,
    odom: &VecDeque<WheelOdometry>,
    lidar: &VecDeque<LidarOdometry>,
) -> [f32; 4] {
    let var = |f: &dyn Fn(&ImuSample) -> f64| {
        let n = imu.len().max(1) as f64;
        let m = imu.iter().map(f).sum::<f64>() / n;
        imu.iter().map(|s| (f(s) - m).powi(2)).sum::<f64>() / n
    };
    let vz = var(&|s| s.accel[2]);
    let vg = var(&|s| s.gyro[0]) + var(&|s| s.gyro[1]);
    let delta = |a: Pose2, b: Pose2| (a.distance_to(b.x, b.y), normalize_angle(b.theta - a.theta));
    let (dd, dt) = match (odom.front(), odom.back(), lidar.front(), lidar.back()) {
        (Some(o0), Some(o1), Some(l0), Some(l1)) => {
            let (d_odom, t_odom) = delta(o0.pose, o1.pose);
            let (d_lidar, t_lidar) = delta(l0.pose, l1.pose);
            (d_lidar - d_odom, t_lidar - t_odom)
        }
        _ => (0.0, 0.0),
    };
    [vz as f32, vg as f32, dd as f32, dt as f32]
}

/// A wandering policy that covers speeds and stays clear of obstacles and of the world's edge.
struct Wander {
    rng: rand::rngs::StdRng,
    segment: (f64, f64),
    until: f64,
}

impl Wander {
    fn command(
        &mut self,
        t: f64,
        pose: &Pose2,
        scan: Option<&LaserScan>,
        world: &WorldConfig,
        v_max: f64,
        w_max: f64,
    ) -> (f64, f64) {
        use rand::Rng;
        if let Some(scan) = scan {
            let blocked = |lo: f64, hi: f64| {
                scan.ranges.iter().enumerate().any(|(i, &r)| {
                    let a = scan.angle_min + i as f64 * scan.angle_increment;
                    a > lo && a < hi && f64::from(r) < 1.3
                })
            };
            if blocked(-0.8, 0.8) {
                let turn = if blocked(0.0, 1.6) { -1.0 } else { 1.0 };
                return (0.0, turn * w_max * 0.6);
            }
        }
        let b = world.bounds;
        let margin = 2.5;
        if pose.x < b.min_x + margin
            || pose.x > b.max_x - margin
            || pose.y < b.min_y + margin
            || pose.y > b.max_y - margin
        {
            let to_centre = ((b.min_y + b.max_y) / 2.0 - pose.y).atan2((b.min_x + b.max_x) / 2.0 - pose.x);
            let err = normalize_angle(to_centre - pose.theta);
            let v = if err.abs() < 0.6 { 0.25 } else { 0.0 };
            return (v, (1.5 * err).clamp(-w_max, w_max));
        }
        if t >= self.until {
            let fast = self.rng.gen_bool(0.5);
            let (vs, ws) = if fast {
                (v_max, w_max)
            } else {
                (v_max / 2.0, w_max / 2.0)
            };
            self.segment = (self.rng.gen_range(0.0..=vs), self.rng.gen_range(-ws..=ws));
            self.until = t + self.rng.gen_range(1.5..4.0);
        }
        self.segment
    }
}

/// Samples waiting for a busy spool; beyond this the oldest is lost (and counted).
const HAND_OVER_MAX: usize = 256;

fn flush(spool: &mut crate::link::spool::Spool, queue: &mut VecDeque<Sample>, summary: &mut CollectSummary) {
    while let Some(sample) = queue.pop_front() {
        match spool.append(sample) {
            Ok(_) => summary.samples_written += 1,
            Err(e) => tracing::error!("{e}"),
        }
    }
}

pub fn run(
    config: &ConfigSet,
    world: &WorldConfig,
    link: &Link,
    opts: &CollectOptions,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<CollectSummary> {
    use rand::SeedableRng;
    let mut sim = Simulator::new(
        config,
        world,
        SimOptions {
            seed: opts.seed,
            render_camera: true,
            ..Default::default()
        },
    )?;
    let n = config.perception.patch_size;
    let camera = sim.camera_model().clone();
    let (u0, v0) = camera.center_bottom_patch(n);
    let period = 1.0 / config.navigation.control_rate_hz;
    let imu_window = (config.sensors.imu.rate_hz as usize).max(1);
    let mut imu: VecDeque<ImuSample> = VecDeque::with_capacity(imu_window + 1);
    let mut odom: VecDeque<WheelOdometry> = VecDeque::new();
    let mut lidar: VecDeque<LidarOdometry> = VecDeque::new();
    let mut velocities: VecDeque<[f32; 2]> = VecDeque::with_capacity(n as usize / 2 + 1);
    let mut scan: Option<LaserScan> = None;
    let mut wander = Wander {
        rng: rand::rngs::StdRng::seed_from_u64(opts.seed ^ 0xC011),
        segment: (0.0, 0.0),
        until: 0.0,
    };
    let mut events = Vec::new();
    let mut summary = CollectSummary {
        robot_id: config.link.robot_id.clone(),
        ..Default::default()
    };
    let total = opts.minutes * 60.0;
    let wall_start = Instant::now();
    let mut late = 0;
    let mut hand_over: VecDeque<Sample> = VecDeque::new();
    while sim.time() < total && !stop.load(Ordering::Relaxed) {
        let cycle_start = Instant::now();
        if opts.realtime {
            let scheduled = wall_start + Duration::from_secs_f64(summary.cycles as f64 * period);
            if cycle_start > scheduled + Duration::from_secs_f64(period) {
                late += 1;
            }
        }
        let model = link.weights.current(); // one model per frame: a swap lands between frames
        if let Some(m) = &model {
            if summary.model_versions_seen.last() != Some(&m.body.version) {
                summary.model_versions_seen.push(m.body.version);
            }
        }
        sim.run_for(period, &mut events);
        let mut frame = None;
        for e in events.drain(..) {
            match e {
                SensorEvent::Imu(s) => {
                    imu.push_back(s);
                    if imu.len() > imu_window {
                        imu.pop_front();
                    }
                }
                SensorEvent::WheelOdometry(o) => {
                    odom.push_back(o);
                    while odom.front().is_some_and(|f| o.t - f.t > 1.0) {
                        odom.pop_front();
                    }
                }
                SensorEvent::LidarOdometry(l) => {
                    lidar.push_back(l);
                    while lidar.front().is_some_and(|f| l.t - f.t > 1.0) {
                        lidar.pop_front();
                    }
                }
                SensorEvent::Scan(s) => scan = Some(s),
                SensorEvent::Camera(f) => frame = Some(f),
            }
        }
        let latest = odom.back().copied();
        if let Some(o) = latest {
            velocities.push_back([o.v as f32, o.omega as f32]);
            if velocities.len() > n as usize / 2 {
                velocities.pop_front();
            }
        }
        if let (Some(frame), true) = (frame, velocities.len() == n as usize / 2) {
            let patch = image::imageops::crop_imm(&frame.image, u0, v0, n, n).to_image();
            let truth = sim.truth().pose;
            let surface = camera
                .pixel_to_ground(f64::from(u0 + n / 2), f64::from(v0 + n / 2))
                .map(|(x, y)| truth.transform_point(x, y))
                .map(|(x, y)| sim.world().surface_name(sim.world().surface_at(x, y)).to_string());
            let sample = Sample {
                seq: 0,
                t: frame.t,
                patch_size: n as u16,
                patch_rgb: patch.into_raw(),
                velocities: velocities.iter().copied().collect(),
                label: interim_label(&imu, &odom, &lidar),
                surface,
            };
            hand_over.push_back(sample);
            if hand_over.len() > HAND_OVER_MAX {
                hand_over.pop_front();
                summary.samples_lost_busy_spool += 1;
            }
        }
        // Never wait for the spool: the link may hold it for a compaction's fsync. Samples queue here
        // (bounded) until the next cycle finds it free.
        if let Ok(mut spool) = link.spool.try_lock() {
            flush(&mut spool, &mut hand_over, &mut summary);
        }
        let pose = latest.map_or(sim.truth().pose, |o| o.pose);
        let (v, w) = wander.command(
            sim.time(),
            &pose,
            scan.as_ref(),
            world,
            config.robot.v_max,
            config.robot.omega_max,
        );
        sim.set_command(v, w);
        let cycle_ms = cycle_start.elapsed().as_secs_f64() * 1e3;
        summary.max_cycle_ms = summary.max_cycle_ms.max(cycle_ms);
        summary.cycles += 1;
        if let Ok(mut t) = link.telemetry.try_lock() {
            let (pending, dropped) = link
                .spool
                .try_lock()
                .map_or((0, 0), |s| (s.pending(), s.dropped()));
            *t = Some(Telemetry {
                robot_id: config.link.robot_id.clone(),
                t: sim.time(),
                pose: [pose.x, pose.y, pose.theta],
                v,
                omega: w,
                surface_cost: 0.0,
                model_version: model.map_or(0, |m| m.body.version),
                cycle: CycleTimings {
                    perception_ms: 0.0,
                    planning_ms: 0.0,
                    total_ms: cycle_ms as f32,
                    late_cycles: late,
                },
                spool_pending: pending,
                spool_dropped: dropped,
            });
        }
        if opts.realtime {
            let next = wall_start + Duration::from_secs_f64(summary.cycles as f64 * period);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
    if let Ok(mut spool) = link.spool.lock() {
        flush(&mut spool, &mut hand_over, &mut summary);
    }
    summary.sim_seconds = sim.time();
    summary.late_cycles = late;
    Ok(summary)
}
