//! The data-collection run: drive the simulated robot, cut a labelled sample from every camera frame,
//! and hand it to the spool. The link sends it on; this loop never waits for the network.

pub mod maneuvers;

use crate::labels::aligner::{Aligner, AlignerStats, PatchCandidate};
use crate::link::Link;
use crate::navigation::dwa::DwaParams;
use maneuvers::{Coverage, Driver};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::sensors::{LaserScan, WheelOdometry};
use terrapn_protocol::{CycleTimings, Sample, Telemetry};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

pub struct CollectOptions {
    pub minutes: f64,
    /// Append labelled samples here too (see [`write_local`]).
    pub samples_file: Option<std::path::PathBuf>,
    /// Seconds per maneuver before the next one starts.
    pub maneuver_s: f64,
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
    /// Cycles in which DWA steered around an obstacle instead of the maneuver.
    pub avoiding_cycles: u64,
    /// Fraction of the 6 × 7 (v, ω) grid commanded at least 5 times, and the grid itself.
    pub coverage_fraction: f64,
    pub coverage: Option<Coverage>,
    /// Patches labelled, and those discarded (ground never reached, standing still, queue full).
    pub labels: AlignerStats,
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

/// Append one sample to a local file as a length-prefixed (u32 LE) wire `SampleBatch` of one: the same
/// bytes the link would send, so the trainer decodes them with the same checks.
pub fn write_local(file: &mut std::fs::File, robot_id: &str, sample: &Sample) -> anyhow::Result<()> {
    use std::io::Write;
    let batch = terrapn_protocol::SampleBatch {
        robot_id: robot_id.into(),
        floor_seq: 1,
        samples: vec![sample.clone()],
    };
    let bytes = terrapn_protocol::encode(&batch)?;
    file.write_all(&(bytes.len() as u32).to_le_bytes())?;
    file.write_all(&bytes)?;
    Ok(())
}

pub fn run(
    config: &ConfigSet,
    world: &WorldConfig,
    link: &Link,
    opts: &CollectOptions,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<CollectSummary> {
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
    let mut aligner = Aligner::new(&config.labels, config.sensors.imu.rate_hz);
    let mut latest: Option<WheelOdometry> = None;
    // The ground at the patch centre, in the robot frame.
    let patch_ground = camera
        .pixel_to_ground(
            f64::from(u0) + f64::from(n) / 2.0,
            f64::from(v0) + f64::from(n) / 2.0,
        )
        .ok_or_else(|| anyhow::anyhow!("the centre-bottom patch sees no ground: check camera.toml"))?;
    let mut velocities: VecDeque<[f32; 2]> = VecDeque::with_capacity(n as usize / 2 + 1);
    let mut scan: Option<LaserScan> = None;
    let mut driver = Driver::new(
        DwaParams::new(&config.robot, &config.navigation),
        world.bounds,
        opts.maneuver_s,
        opts.seed ^ 0xC011,
    );
    let mut coverage = Coverage::new(6, 7, config.robot.v_max, config.robot.omega_max);
    let mut events = Vec::new();
    let mut summary = CollectSummary {
        robot_id: config.link.robot_id.clone(),
        ..Default::default()
    };
    let total = opts.minutes * 60.0;
    let wall_start = Instant::now();
    let mut late = 0;
    let mut hand_over: VecDeque<Sample> = VecDeque::new();
    let mut local = match &opts.samples_file {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?,
        ),
        None => None,
    };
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
                SensorEvent::Imu(s) => aligner.push_imu(s),
                SensorEvent::WheelOdometry(o) => {
                    latest = Some(o);
                    aligner.push_odom(o);
                }
                SensorEvent::LidarOdometry(l) => aligner.push_lidar(l),
                SensorEvent::Scan(s) => scan = Some(s),
                SensorEvent::Camera(f) => frame = Some(f),
            }
        }
        if let Some(o) = latest {
            velocities.push_back([o.v as f32, o.omega as f32]);
            if velocities.len() > n as usize / 2 {
                velocities.pop_front();
            }
        }
        if let (Some(frame), Some(o)) = (frame, latest.filter(|_| velocities.len() == n as usize / 2)) {
            let patch = image::imageops::crop_imm(&frame.image, u0, v0, n, n).to_image();
            let truth = sim.truth().pose;
            let (gx, gy) = truth.transform_point(patch_ground.0, patch_ground.1);
            let surface = Some(
                sim.world()
                    .surface_name(sim.world().surface_at(gx, gy))
                    .to_string(),
            );
            let odom_pose = aligner.odom_pose_at(frame.t).unwrap_or(o.pose);
            aligner.add_patch(PatchCandidate {
                t: frame.t,
                patch_rgb: patch.into_raw(),
                velocities: velocities.iter().copied().collect(),
                ground: odom_pose.transform_point(patch_ground.0, patch_ground.1),
                surface,
            });
        }
        for labelled in aligner.poll(sim.time()) {
            let c = labelled.candidate;
            hand_over.push_back(Sample {
                seq: 0,
                t: c.t,
                patch_size: n as u16,
                patch_rgb: c.patch_rgb,
                velocities: c.velocities,
                label: labelled.label,
                surface: c.surface,
            });
            if hand_over.len() > HAND_OVER_MAX {
                hand_over.pop_front();
                summary.samples_lost_busy_spool += 1;
            }
        }
        // Never wait for the spool: the link may hold it for a compaction's fsync. Samples queue here
        // (bounded) until the next cycle finds it free.
        if let Ok(mut spool) = link.spool.try_lock() {
            if let Some(file) = local.as_mut() {
                let written = spool.written();
                for (k, sample) in hand_over.iter().enumerate() {
                    let seq = written + 1 + k as u64;
                    if let Err(e) = write_local(
                        file,
                        &config.link.robot_id,
                        &Sample {
                            seq,
                            ..sample.clone()
                        },
                    ) {
                        tracing::error!("local samples file: {e:#}");
                    }
                }
            }
            flush(&mut spool, &mut hand_over, &mut summary);
        }
        let pose = latest.map_or(sim.truth().pose, |o| o.pose);
        let points: Vec<(f64, f64)> = scan.as_ref().map(|s| s.points().collect()).unwrap_or_default();
        let current = latest.map_or((0.0, 0.0), |o| (o.v, o.omega));
        let (v, w, mode) = driver.command(sim.time(), &pose, current, &points);
        if matches!(mode, maneuvers::Mode::Avoiding) {
            summary.avoiding_cycles += 1;
        }
        coverage.add(v, w);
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
    summary.labels = aligner.stats;
    summary.coverage_fraction = coverage.fraction_covered(5);
    summary.coverage = Some(coverage);
    summary.late_cycles = late;
    Ok(summary)
}
