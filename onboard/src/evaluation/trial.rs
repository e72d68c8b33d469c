//! One trial: the simulated robot drives a scenario to its goal with one method, at 10 Hz:
//! latest image → cost map → DWA → velocity command, with the sensor watchdog in front.
//!
//! The robot navigates on its pose estimate (wheel odometry, gyro and lidar odometry fused by
//! [`PoseEstimator`]) and stops where it believes the goal is; the trial's metrics are taken on the
//! true pose. Every method plans through the same [`Navigator`] (rolling cost map, global layer,
//! critics); they differ only in the ground they see. With a link it also keeps labelling samples for the trainer
//! and takes new weights between frames.

use super::metrics::{PathPoint, TrialMetrics, TrialRecorder};
use super::oracle::{self, OracleGround};
use crate::costmap::{picture, CostMap, CostMapper, Sampling};
use crate::link::Link;
use crate::localisation::PoseEstimator;
use crate::navigation::dwa::{DwaParams, Method};
use crate::navigation::ground::{CameraGround, GroundCost, Visible};
use crate::navigation::navigator::{NavInputs, Navigator};
use crate::navigation::watchdog::{Sensor, Watchdog};
use crate::samples::SampleRecorder;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::sensors::{LaserScan, WheelOdometry};
use terrapn_protocol::costnet::CostModel;
use terrapn_protocol::{CycleTimings, Telemetry};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

/// The methods `eval` and `run` compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalMethod {
    Terrapn,
    Dwa,
    /// TerraPN's planner on the simulator's true surface costs.
    Oracle,
}

impl std::str::FromStr for EvalMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "terrapn" => Ok(Self::Terrapn),
            "dwa" => Ok(Self::Dwa),
            "oracle" => Ok(Self::Oracle),
            other => Err(format!("unknown method `{other}` (terrapn, dwa or oracle)")),
        }
    }
}

impl EvalMethod {
    pub fn name(self) -> &'static str {
        match self {
            Self::Terrapn => "terrapn",
            Self::Dwa => "dwa",
            Self::Oracle => "oracle",
        }
    }
}

/// Where the cost model comes from: fixed weights, or whatever the link applied last.
pub trait ModelSource {
    fn current(&self) -> Option<Arc<CostModel>>;
}

pub struct FixedModel(pub Option<Arc<CostModel>>);

impl ModelSource for FixedModel {
    fn current(&self) -> Option<Arc<CostModel>> {
        self.0.clone()
    }
}

impl ModelSource for crate::link::weights::WeightsSlot {
    fn current(&self) -> Option<Arc<CostModel>> {
        crate::link::weights::WeightsSlot::current(self).map(|w| w.model.clone())
    }
}

pub struct TrialOptions {
    pub method: EvalMethod,
    pub seed: u64,
    /// Vary the start pose by the world's start jitter.
    pub jitter: bool,
    pub time_limit_s: f64,
    pub realtime: bool,
    /// Keep a cost-map picture every this many cycles (0: none), at most `keep_frames`.
    pub frame_every: u64,
    pub keep_frames: usize,
}

pub struct Trial {
    pub metrics: TrialMetrics,
    pub path: Vec<PathPoint>,
    /// Camera frame | cost map pictures.
    pub frames: Vec<image::RgbImage>,
    pub cycles: u64,
    pub late_cycles: u64,
    pub perception_ms: Vec<f64>,
    pub planning_ms: Vec<f64>,
    /// Cycles the watchdog stopped the robot, by sensor.
    pub watchdog_stops: Vec<(Sensor, u64)>,
    pub model_versions: Vec<u64>,
    pub samples_written: u64,
    /// Camera frames that arrived, and those turned into a cost map (TerraPN: every one).
    pub frames_received: u64,
    pub frames_mapped: u64,
    /// Frames whose map was built with a model other than the one taken at the frame's start.
    pub frames_mixed: u64,
}

/// Seconds the robot must be stuck in a row before the trial counts it as stuck.
const STUCK_S: f64 = 2.0;

pub fn run_trial(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    source: &dyn ModelSource,
    link: Option<&Link>,
    opts: &TrialOptions,
) -> anyhow::Result<Trial> {
    // Plain DWA and the oracle never look at the camera's image: render it only for TerraPN, for the
    // pictures, and for the labels a link streams. The oracle's view is the truth where the camera
    // would see, taken every cycle (the camera runs at the control rate).
    let render_camera = opts.method == EvalMethod::Terrapn || opts.frame_every > 0 || link.is_some();
    let goal = world_cfg
        .goal
        .ok_or_else(|| anyhow::anyhow!("world `{}` has no [goal]: nothing to drive to", world_cfg.name))?;
    let mut sim = Simulator::new(
        config,
        world_cfg,
        SimOptions {
            seed: opts.seed,
            render_camera,
            start: None,
            jitter_start: opts.jitter,
        },
    )?;
    let camera = sim.camera_model().clone();
    let mapper = CostMapper::from_config(&config.perception);
    let sampling = if config.perception.non_uniform {
        Sampling::NonUniform
    } else {
        Sampling::Uniform
    };
    let params = DwaParams::new(&config.robot, &config.navigation);
    let levels: Vec<f64> = if params.velocity_conditioned {
        (0..=4).map(|k| params.v_max * f64::from(k) / 4.0).collect()
    } else {
        Vec::new()
    };
    let true_costs = oracle::surface_costs(&sim.world().surfaces);
    let start = world_cfg.start;
    let mut navigator = Navigator::new(
        &config.navigation.rolling_map,
        params.clone(),
        terrapn_core::geometry::Pose2::new(start.x, start.y, start.theta_deg.to_radians()),
        opts.method != EvalMethod::Dwa,
    );
    let mut estimator: Option<PoseEstimator> = None;
    let period = 1.0 / config.navigation.control_rate_hz;
    let mut watchdog = Watchdog::new(config.navigation.stale_after_periods * period);
    if !render_camera {
        watchdog.ignore(Sensor::Camera);
    }
    let mut recorder = match link {
        Some(_) => Some(SampleRecorder::new(config, &camera, None)?),
        None => None,
    };
    let n_hist = terrapn_protocol::costnet::VELOCITIES;
    let mut history: VecDeque<[f32; 2]> = VecDeque::with_capacity(n_hist + 1);
    let mut rec = TrialRecorder::default();
    let mut events = Vec::new();
    let (mut odom, mut scan): (Option<WheelOdometry>, Option<LaserScan>) = (None, None);
    let mut map: Option<CostMap> = None;
    let mut trial = Trial {
        metrics: TrialMetrics::default(),
        path: Vec::new(),
        frames: Vec::new(),
        cycles: 0,
        late_cycles: 0,
        perception_ms: Vec::new(),
        planning_ms: Vec::new(),
        watchdog_stops: Vec::new(),
        model_versions: Vec::new(),
        samples_written: 0,
        frames_received: 0,
        frames_mapped: 0,
        frames_mixed: 0,
    };
    let ticks = (period / sim.physics_dt()).round().max(1.0) as usize;
    let (mut stuck_for, mut stuck) = (0.0, false);
    // Stop a little inside the tolerance: odometry drifts, and success is judged on the true pose.
    let stop_radius = goal.tolerance * 0.75;
    let wall_start = Instant::now();
    let mut last_stale: Vec<Sensor> = Vec::new();
    while sim.time() < opts.time_limit_s {
        let cycle_start = Instant::now();
        if opts.realtime {
            let scheduled = wall_start + Duration::from_secs_f64(trial.cycles as f64 * period);
            if cycle_start > scheduled + Duration::from_secs_f64(period) {
                trial.late_cycles += 1;
            }
        }
        for _ in 0..ticks {
            sim.step(&mut events);
            let truth = sim.truth();
            rec.push_z(truth.z);
            stuck_for = if truth.stuck {
                stuck_for + sim.physics_dt()
            } else {
                0.0
            };
            stuck |= stuck_for >= STUCK_S;
        }
        let now = sim.time();
        let mut frame = None;
        for e in events.drain(..) {
            match e {
                SensorEvent::Imu(s) => {
                    if let Some(e) = estimator.as_mut() {
                        e.imu(&s);
                    }
                    if let Some(r) = recorder.as_mut() {
                        r.push_imu(s);
                    }
                }
                SensorEvent::WheelOdometry(o) => {
                    watchdog.saw(Sensor::Odometry, o.t);
                    estimator
                        .get_or_insert_with(|| PoseEstimator::new(&config.navigation.localisation, o.pose))
                        .wheel(&o);
                    odom = Some(o);
                    if let Some(r) = recorder.as_mut() {
                        r.push_odom(o);
                    }
                }
                SensorEvent::LidarOdometry(l) => {
                    if let Some(e) = estimator.as_mut() {
                        e.lidar(&l);
                    }
                    if let Some(r) = recorder.as_mut() {
                        r.push_lidar(l);
                    }
                }
                SensorEvent::Scan(s) => {
                    watchdog.saw(Sensor::Lidar, s.t);
                    scan = Some(s);
                }
                SensorEvent::Camera(f) => {
                    watchdog.saw(Sensor::Camera, f.t);
                    trial.frames_received += 1;
                    frame = Some(f);
                }
            }
        }
        let truth = *sim.truth();
        let true_cost = true_costs
            .get(usize::from(sim.world().surface_at(truth.pose.x, truth.pose.y)))
            .copied()
            .unwrap_or(0.0);
        rec.push_point(PathPoint {
            t: now,
            x: truth.pose.x,
            y: truth.pose.y,
            v: truth.v,
            true_cost,
        });
        if let Some(o) = odom {
            history.push_back([o.v as f32, o.omega as f32]);
            if history.len() > n_hist {
                history.pop_front();
            }
        }
        trial.cycles += 1;
        let stale = watchdog.stale(now);
        if !stale.is_empty() {
            sim.set_command(0.0, 0.0);
            for s in &stale {
                match trial.watchdog_stops.iter_mut().find(|(k, _)| k == s) {
                    Some((_, c)) => *c += 1,
                    None => trial.watchdog_stops.push((*s, 1)),
                }
            }
            if stale != last_stale && trial.cycles > 3 {
                tracing::warn!("watchdog: stale {stale:?}: robot stopped");
            }
            last_stale = stale;
            continue;
        }
        last_stale.clear();
        let (Some(o), Some(pose)) = (odom, estimator.as_ref().map(PoseEstimator::pose)) else {
            continue;
        };
        let (gx, gy) = (goal.x, goal.y);
        if pose.distance_to(gx, gy) <= stop_radius {
            sim.set_command(0.0, 0.0);
            break;
        }
        // Perception: one model per frame, so a hot swap lands between two frames.
        let model = source.current();
        if let Some(m) = &model {
            if trial.model_versions.last() != Some(&m.version) {
                trial.model_versions.push(m.version);
            }
        }
        let t_perception = Instant::now();
        let hist: Vec<[f32; 2]> = history.iter().copied().collect();
        if let Some(f) = &frame {
            // Plain DWA and the oracle do not look at the camera's cost map: only TerraPN pays for it.
            if opts.method == EvalMethod::Terrapn || opts.frame_every > 0 {
                let m = mapper.build(&f.image, sampling, model.clone(), &hist);
                trial.frames_mapped += 1;
                if m.model_version() != model.as_ref().map_or(0, |m| m.version) {
                    trial.frames_mixed += 1;
                }
                map = Some(m);
            }
        }
        let perception_ms = t_perception.elapsed().as_secs_f64() * 1e3;
        let t_planning = Instant::now();
        let points: Vec<(f64, f64)> = scan.as_ref().map(|s| s.points().collect()).unwrap_or_default();
        // Each method differs only in the ground it sees: one navigator plans for all.
        let oracle_view;
        let camera_view;
        let (planner, view): (Method, Option<&dyn GroundCost>) = match (opts.method, &map) {
            (EvalMethod::Oracle, _) => {
                oracle_view = Visible {
                    ground: OracleGround {
                        world: sim.world(),
                        pose: truth.pose,
                        costs: &true_costs,
                    },
                    camera: &camera,
                };
                (Method::Terrapn, Some(&oracle_view))
            }
            (EvalMethod::Dwa, _) => (Method::Dwa, None),
            (EvalMethod::Terrapn, Some(m)) => {
                camera_view = CameraGround::new(m, &camera, &levels);
                (Method::Terrapn, Some(&camera_view))
            }
            (EvalMethod::Terrapn, None) => (Method::Terrapn, None),
        };
        if let (true, Some(v)) = (frame.is_some() || !render_camera, view) {
            navigator.observe(&pose, v, &camera, o.v, now);
        }
        // TerraPN without a cost map yet (no model) does not move.
        let choice = (opts.method != EvalMethod::Terrapn || view.is_some())
            .then(|| {
                navigator.plan(&NavInputs {
                    method: planner,
                    pose,
                    v: o.v,
                    omega: o.omega,
                    goal: (gx, gy),
                    points: &points,
                    view,
                })
            })
            .flatten();
        let (v, w) = choice.map_or((0.0, 0.0), |c| (c.v, c.omega));
        if let Some(c) = &choice {
            tracing::trace!(
                t = now,
                v_meas = o.v,
                tau = c.tau,
                v = c.v,
                omega = c.omega,
                sur = c.sur,
                "plan"
            );
        }
        sim.set_command(v, w);
        let planning_ms = t_planning.elapsed().as_secs_f64() * 1e3;
        trial.perception_ms.push(perception_ms);
        trial.planning_ms.push(planning_ms);
        if let (Some(f), Some(m)) = (&frame, &map) {
            if opts.frame_every > 0
                && trial.cycles.is_multiple_of(opts.frame_every)
                && trial.frames.len() < opts.keep_frames
            {
                let caption = format!("t={now:.1}s v{}", m.model_version());
                trial.frames.push(picture::side_by_side(
                    &f.image,
                    &picture::overlay(&f.image, m, &caption),
                ));
            }
        }
        if let (Some(r), Some(link)) = (recorder.as_mut(), link) {
            if let Some(f) = &frame {
                let (px, py) = truth.pose.transform_point(r.patch_ground.0, r.patch_ground.1);
                let world = sim.world();
                r.add_frame(f, Some(world.surface_name(world.surface_at(px, py)).to_string()));
            }
            r.poll(now, link);
            publish_telemetry(
                link,
                config,
                now,
                &pose,
                v,
                w,
                map.as_ref(),
                &model,
                perception_ms,
                planning_ms,
                trial.late_cycles,
            );
        }
        if opts.realtime {
            let next = wall_start + Duration::from_secs_f64(trial.cycles as f64 * period);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
    if let (Some(r), Some(link)) = (recorder.as_mut(), link) {
        r.finish(link);
        trial.samples_written = r.written;
    }
    trial.metrics = rec.finish((goal.x, goal.y), goal.tolerance, stuck, sim.truth().collisions);
    if let Some(e) = &estimator {
        let (t, est) = (sim.truth().pose, e.pose());
        trial.metrics.end_pose_error_m = est.distance_to(t.x, t.y);
    }
    trial.path = rec.path;
    Ok(trial)
}

#[allow(clippy::too_many_arguments)]
fn publish_telemetry(
    link: &Link,
    config: &ConfigSet,
    t: f64,
    pose: &terrapn_core::geometry::Pose2,
    v: f64,
    w: f64,
    map: Option<&CostMap>,
    model: &Option<Arc<CostModel>>,
    perception_ms: f64,
    planning_ms: f64,
    late_cycles: u64,
) {
    if let Ok(mut slot) = link.telemetry.try_lock() {
        let (pending, dropped) = link
            .spool
            .try_lock()
            .map_or((0, 0), |s| (s.pending(), s.dropped()));
        let cost = map
            .and_then(|m| m.cost_at(f64::from(m.grid.width) / 2.0, f64::from(m.grid.height) - 1.0))
            .unwrap_or(0.0);
        *slot = Some(Telemetry {
            robot_id: config.link.robot_id.clone(),
            t,
            pose: [pose.x, pose.y, pose.theta],
            v,
            omega: w,
            surface_cost: cost,
            model_version: model.as_ref().map_or(0, |m| m.version),
            cycle: CycleTimings {
                perception_ms: perception_ms as f32,
                planning_ms: planning_ms as f32,
                total_ms: (perception_ms + planning_ms) as f32,
                late_cycles,
            },
            spool_pending: pending,
            spool_dropped: dropped,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A new model on every request: the worst case of a link that swaps weights between every two
    /// frames. Deterministic (one swap per call, not per wall-clock tick), so the test checks the
    /// same thing on a loaded machine as on an idle one.
    struct Rotating {
        models: Vec<Arc<CostModel>>,
        calls: AtomicUsize,
    }

    impl ModelSource for Rotating {
        fn current(&self) -> Option<Arc<CostModel>> {
            let i = self.calls.fetch_add(1, Ordering::Relaxed);
            Some(self.models[i % self.models.len()].clone())
        }
    }

    #[test]
    fn a_swap_between_every_two_frames_loses_no_frame_and_lands_at_the_next_one() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = ConfigSet::load(&dir).expect("config");
        let world =
            WorldConfig::load(&dir.join("scenarios/scenario-1.toml"), &config.surfaces).expect("world");
        let models: Vec<Arc<CostModel>> = (1..=6)
            .map(|v| {
                Arc::new(
                    CostModel::from_body(&terrapn_protocol::examples::costnet_body(v, v)).expect("model"),
                )
            })
            .collect();
        let source = Rotating {
            models,
            calls: AtomicUsize::new(0),
        };
        let opts = TrialOptions {
            method: EvalMethod::Terrapn,
            seed: 1,
            jitter: false,
            time_limit_s: 6.0,
            realtime: false,
            frame_every: 0,
            keep_frames: 0,
        };
        let trial = run_trial(&config, &world, &source, None, &opts).expect("trial");
        let calls = source.calls.load(Ordering::Relaxed);
        // Each mapped frame asked for the model afresh (a model held across cycles would miss swaps).
        assert!(
            calls as u64 >= trial.frames_mapped,
            "{calls} requests, {} frames",
            trial.frames_mapped
        );
        assert!(trial.frames_received >= 50, "{}", trial.frames_received);
        // Frames before the first odometry reading cannot be planned on; every later one is mapped.
        assert!(
            trial.frames_mapped + 2 >= trial.frames_received,
            "{} of {}",
            trial.frames_mapped,
            trial.frames_received
        );
        assert_eq!(trial.frames_mixed, 0);
    }
}
