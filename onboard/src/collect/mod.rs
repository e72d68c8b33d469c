//! The data-collection run: drive the simulated robot, cut a labelled sample from every camera frame,
//! and hand it to the spool. The link sends it on; this loop never waits for the network.

pub mod maneuvers;
pub mod tour;

use crate::labels::aligner::AlignerStats;
use crate::link::Link;
use crate::localisation::PoseEstimator;
use crate::navigation::dwa::DwaParams;
use crate::samples::coverage::SurfaceSpeedCoverage;
use crate::samples::SampleRecorder;
use maneuvers::{Coverage, Driver, SLOW_DURATION_FACTOR};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::sensors::{LaserScan, WheelOdometry};
use terrapn_protocol::{CycleTimings, Telemetry};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};
use tour::{maneuver_seconds, surface_tour};

/// One slow and one fast maneuver at every stop of the tour.
const MANEUVERS_PER_STOP: usize = 2;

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
    /// Surface stops skipped because the robot did not reach them in time.
    pub transits_abandoned: u64,
    /// Seconds per fast maneuver (slow ones last twice that), shortened from `--maneuver-s` when the
    /// tour would not fit otherwise.
    pub maneuver_s: f64,
    /// Fraction of the 6 × 7 (v, ω) grid commanded at least 5 times, and the grid itself.
    pub coverage_fraction: f64,
    pub coverage: Option<Coverage>,
    /// Patches labelled, and those discarded (ground never reached, standing still, queue full).
    pub labels: AlignerStats,
    /// Labelled samples per surface and speed bin: every trained surface should have every speed.
    pub label_coverage: Option<SurfaceSpeedCoverage>,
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
    let period = 1.0 / config.navigation.control_rate_hz;
    let local = match &opts.samples_file {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?,
        ),
        None => None,
    };
    let mut recorder = SampleRecorder::new(config, sim.camera_model(), local)?;
    let mut latest: Option<WheelOdometry> = None;
    let mut estimator: Option<PoseEstimator> = None;
    let mut scan: Option<LaserScan> = None;
    let tour = surface_tour(world);
    // The tour's first stop is where the robot stands (two maneuvers there before the first transit).
    let stops: Vec<(f64, f64)> = std::iter::once((world.start.x, world.start.y))
        .chain(tour.iter().copied())
        .collect();
    // A stop's slow maneuver counts SLOW_DURATION_FACTOR fast ones.
    let units_per_stop = SLOW_DURATION_FACTOR + (MANEUVERS_PER_STOP - 1) as f64;
    let maneuver_s = maneuver_seconds(
        (world.start.x, world.start.y),
        &stops,
        units_per_stop,
        opts.minutes * 60.0,
        opts.maneuver_s,
    );
    let mut driver = Driver::new(
        DwaParams::new(&config.robot, &config.navigation),
        world.bounds,
        maneuver_s,
        opts.seed ^ 0xC011,
    )
    .with_waypoints(tour, MANEUVERS_PER_STOP);
    let mut coverage = Coverage::new(6, 7, config.robot.v_max, config.robot.omega_max);
    let mut events = Vec::new();
    let mut summary = CollectSummary {
        robot_id: config.link.robot_id.clone(),
        ..Default::default()
    };
    let total = opts.minutes * 60.0;
    let wall_start = Instant::now();
    let mut late = 0;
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
                    if let Some(e) = estimator.as_mut() {
                        e.imu(&s);
                    }
                    recorder.push_imu(s);
                }
                SensorEvent::WheelOdometry(o) => {
                    estimator
                        .get_or_insert_with(|| PoseEstimator::new(&config.navigation.localisation, o.pose))
                        .wheel(&o);
                    latest = Some(o);
                    recorder.push_odom(o);
                }
                SensorEvent::LidarOdometry(l) => {
                    if let Some(e) = estimator.as_mut() {
                        e.lidar(&l);
                    }
                    recorder.push_lidar(l);
                }
                SensorEvent::Scan(s) => scan = Some(s),
                SensorEvent::Camera(f) => frame = Some(f),
            }
        }
        if let Some(frame) = frame {
            let truth = sim.truth().pose;
            let (gx, gy) = truth.transform_point(recorder.patch_ground.0, recorder.patch_ground.1);
            let world = sim.world();
            let surface = Some(world.surface_name(world.surface_at(gx, gy)).to_string());
            recorder.add_frame(&frame, surface);
        }
        recorder.poll(sim.time(), link);
        // The estimate, not raw wheel odometry: on slippery ground the wheels overcount by metres
        // over minutes, and the driver's turn-back margin at the world's edge is 2.5 m.
        let pose = estimator
            .as_ref()
            .map(PoseEstimator::pose)
            .or(latest.map(|o| o.pose))
            .unwrap_or(sim.truth().pose);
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
    recorder.finish(link);
    summary.samples_written = recorder.written;
    summary.samples_lost_busy_spool = recorder.lost_busy_spool;
    summary.sim_seconds = sim.time();
    summary.labels = recorder.stats();
    summary.label_coverage = Some(recorder.coverage.clone());
    summary.coverage_fraction = coverage.fraction_covered(5);
    summary.coverage = Some(coverage);
    summary.late_cycles = late;
    summary.transits_abandoned = driver.transits_abandoned;
    summary.maneuver_s = maneuver_s;
    Ok(summary)
}
