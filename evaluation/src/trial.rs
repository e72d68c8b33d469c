//! One trial: the simulated robot drives a scenario to its goal with one method, through the robot's
//! own runtime (`terrapn_robot`'s [`Stack`]): the same control loop a real robot runs, the simulator behind its
//! sensor-source and command-sink seam.
//!
//! The robot navigates on its pose estimate and stops where it believes the goal is; the trial's
//! metrics are taken on the true pose, by an observer beside the loop. Every method plans through the
//! same navigator; they differ only in the ground they see (learned, none, or the oracle's truth
//! plugged in as a ground provider). With a link it also keeps labelling samples for the trainer and
//! takes new weights between frames.

use crate::metrics::{PathPoint, TrialMetrics, TrialRecorder};
use crate::oracle::{self, OracleProvider};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_onboard::link::Link;
use terrapn_onboard::record::mcap_log::LogSummary;
use terrapn_onboard::record::recorder::McapRecorder;
use terrapn_onboard::record::run_info::RunInfo;
use terrapn_onboard::sim_adapter::{drive_simulated, SimSurfaceTruth};
use terrapn_robot::picture;
use terrapn_robot::AlignerStats;
use terrapn_robot::Sensor;
use terrapn_robot::{
    Behaviour, Both, ControlLoop, CycleObserver, CycleOutput, GoalTarget, GroundSource, LoopParts, Stack,
};
use terrapn_sim::{SharedSim, SimOptions, SimRobot, Simulator};

/// The methods `eval` and `run` compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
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

pub use terrapn_robot::{FixedModel, ModelSource};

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
    /// Record the trial's sensors, commands and cost maps here (MCAP).
    pub record: Option<std::path::PathBuf>,
    /// The simulated clock at the trial's start (s): 0 for a trial on its own, where the last one's
    /// ended for a field phase's trials ([`Simulator::with_clock_at`] says why).
    pub clock_start_s: f64,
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
    /// What the recording holds, when the trial was recorded.
    pub recorded: Option<LogSummary>,
    /// The labeller's counts (crossings, stuck episodes, ...), when a link took its samples.
    pub label_stats: Option<AlignerStats>,
}

/// Seconds the robot must be stuck in a row before the trial counts it as stuck.
const STUCK_S: f64 = 2.0;

/// Drive one trial through the robot's runtime: the simulated robot behind the sensor-source and
/// command-sink seam, the oracle plugged in as a ground provider, the metrics taken beside the loop.
pub fn run_trial(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    source: &dyn ModelSource,
    link: Option<&Link>,
    opts: &TrialOptions,
) -> anyhow::Result<Trial> {
    let goal = world_cfg
        .goal
        .ok_or_else(|| anyhow::anyhow!("world `{}` has no [goal]: nothing to drive to", world_cfg.name))?;
    let sim = trial_simulator(config, world_cfg, link.is_some(), opts)?.with_clock_at(opts.clock_start_s);
    let true_costs = oracle::surface_costs(&sim.world().surfaces);
    let until = sim.time() + opts.time_limit_s;
    let shared = SimRobot::new(sim, until, opts.realtime).shared();
    let oracle = OracleProvider {
        sim: shared.clone(),
        costs: true_costs.clone(),
        camera: CameraModel::from_config(&config.camera),
    };
    let surface_truth = SimSurfaceTruth(shared.clone());
    let ground = match opts.method {
        EvalMethod::Terrapn => GroundSource::Learned,
        EvalMethod::Dwa => GroundSource::Blind,
        EvalMethod::Oracle => GroundSource::Provided(&oracle),
    };
    let parts = LoopParts {
        surface_truth: Some(&surface_truth),
        map_every_frame: opts.frame_every > 0,
        ..LoopParts::new(source, ground).with_uplink(link)
    };
    let start = world_cfg.start;
    let target = GoalTarget {
        goal: (goal.x, goal.y),
        tolerance: goal.tolerance,
        start: Pose2::new(start.x, start.y, start.theta_deg.to_radians()),
    };
    let Stack {
        control: mut lp,
        mut behaviour,
    } = Stack::to_goal(config, &target, parts)?;
    let mut observer = TrialObserver::new(shared.clone(), true_costs, opts);
    let mut recorder = open_recorder(config, world_cfg, opts)?;
    drive_observed(&mut lp, &mut behaviour, &shared, &mut observer, recorder.as_mut())?;
    let recorded = recorder.map(McapRecorder::finish).transpose()?;
    let (samples_written, label_stats) = finish_labels(&mut lp, link);
    let mut trial = finish(observer, &lp, samples_written, (goal.x, goal.y, goal.tolerance));
    trial.recorded = recorded;
    trial.label_stats = label_stats;
    Ok(trial)
}

/// The trial's simulator. Plain DWA and the oracle never look at the camera's image: render it only
/// for TerraPN, for the pictures, for the labels a link streams (`labelling`), and for a recording
/// (a recording is the robot's sensors, whichever planner drives). The oracle's view is the truth
/// where the camera would see, taken every cycle (the camera runs at the control rate).
fn trial_simulator(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    labelling: bool,
    opts: &TrialOptions,
) -> anyhow::Result<Simulator> {
    let render_camera =
        opts.method == EvalMethod::Terrapn || opts.frame_every > 0 || labelling || opts.record.is_some();
    Ok(Simulator::new(
        config,
        world_cfg,
        SimOptions {
            seed: opts.seed,
            render_camera,
            start: None,
            jitter_start: opts.jitter,
        },
    )?)
}

/// The MCAP recorder of `--record`, when the trial is recorded.
fn open_recorder(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    opts: &TrialOptions,
) -> anyhow::Result<Option<McapRecorder>> {
    Ok(match &opts.record {
        Some(path) => Some(McapRecorder::create(
            path,
            &run_info(config, world_cfg, opts.method),
            1.0 / config.sensors.lidar.rate_hz,
            !opts.realtime,
        )?),
        None => None,
    })
}

/// Drives the loop to its end with the trial's observer beside it, and the recorder too when the
/// trial is recorded (both see every cycle).
fn drive_observed(
    lp: &mut ControlLoop,
    behaviour: &mut dyn Behaviour,
    shared: &SharedSim,
    observer: &mut TrialObserver,
    recorder: Option<&mut McapRecorder>,
) -> anyhow::Result<()> {
    let mut both;
    let observers: &mut dyn CycleObserver = match recorder {
        Some(r) => {
            both = Both(observer, r);
            &mut both
        }
        None => observer,
    };
    drive_simulated(lp, behaviour, shared, observers, None)?;
    Ok(())
}

/// The labeller's last samples handed to the link, and what it wrote and counted (0 and `None`
/// without a link, where nothing was labelled).
fn finish_labels(lp: &mut ControlLoop, link: Option<&Link>) -> (u64, Option<AlignerStats>) {
    let (mut samples_written, mut label_stats) = (0, None);
    if let (Some(r), Some(link)) = (lp.labeller_mut(), link) {
        r.finish(link);
        samples_written = r.written;
        label_stats = Some(r.stats());
    }
    (samples_written, label_stats)
}

/// What a recording of this trial says about itself: enough for a replay to drive the same way.
fn run_info(config: &ConfigSet, world_cfg: &WorldConfig, method: EvalMethod) -> RunInfo {
    let s = world_cfg.start;
    RunInfo {
        method: method.name().to_string(),
        goal: world_cfg.goal.map(|g| [g.x, g.y, g.tolerance]),
        start: [s.x, s.y, s.theta_deg.to_radians()],
        robot_id: config.link.robot_id.clone(),
        cycle_records: true,
    }
}

/// The trial's figures: the metrics on the true pose (goal x, y, tolerance), the loop's counts.
fn finish(observer: TrialObserver, lp: &ControlLoop, samples_written: u64, goal: (f64, f64, f64)) -> Trial {
    let truth = *observer.sim.borrow().truth();
    let mut metrics = observer
        .rec
        .finish((goal.0, goal.1), goal.2, observer.stuck, truth.collisions);
    if let Some(est) = lp.sensing().pose() {
        metrics.end_pose_error_m = est.distance_to(truth.pose.x, truth.pose.y);
    }
    let stats = lp.stats.clone();
    Trial {
        metrics,
        path: observer.rec.path,
        frames: observer.frames,
        cycles: stats.cycles,
        late_cycles: stats.late_cycles,
        perception_ms: observer.perception_ms,
        planning_ms: observer.planning_ms,
        watchdog_stops: stats.watchdog_stops,
        model_versions: stats.model_versions,
        samples_written,
        frames_received: stats.frames_received,
        frames_mapped: stats.frames_mapped,
        frames_mixed: stats.frames_mixed,
        recorded: None,
        label_stats: None,
    }
}

/// The trial's view from beside the loop: the true path, vibration and stuck time from every physics
/// tick, the loop's timings, and a picture every `frame_every` cycles.
struct TrialObserver {
    sim: SharedSim,
    true_costs: Vec<f64>,
    rec: TrialRecorder,
    stuck_for: f64,
    stuck: bool,
    frames: Vec<image::RgbImage>,
    frame_every: u64,
    keep_frames: usize,
    perception_ms: Vec<f64>,
    planning_ms: Vec<f64>,
}

impl TrialObserver {
    fn new(sim: SharedSim, true_costs: Vec<f64>, opts: &TrialOptions) -> Self {
        Self {
            sim,
            true_costs,
            rec: TrialRecorder::default(),
            stuck_for: 0.0,
            stuck: false,
            frames: Vec::new(),
            frame_every: opts.frame_every,
            keep_frames: opts.keep_frames,
            perception_ms: Vec::new(),
            planning_ms: Vec::new(),
        }
    }

    fn picture(&mut self, cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        let due = self.frame_every > 0 && cycle.is_multiple_of(self.frame_every);
        if let (true, Some(f), Some(m)) = (
            due && self.frames.len() < self.keep_frames,
            &output.frame,
            lp.map(),
        ) {
            let caption = format!("t={:.1}s v{}", output.command.t, m.model_version());
            self.frames.push(picture::side_by_side(
                &f.image,
                &picture::overlay(&f.image, m, &caption),
            ));
        }
    }
}

impl CycleObserver for TrialObserver {
    fn after_cycle(&mut self, cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        let robot = self.sim.borrow();
        let dt = robot.simulator().physics_dt();
        for tick in robot.ticks() {
            self.rec.push_z(tick.z);
            self.stuck_for = if tick.stuck { self.stuck_for + dt } else { 0.0 };
            self.stuck |= self.stuck_for >= STUCK_S;
        }
        let truth = *robot.truth();
        let world = robot.simulator().world();
        let true_cost = self
            .true_costs
            .get(usize::from(world.surface_at(truth.pose.x, truth.pose.y)))
            .copied()
            .unwrap_or(0.0);
        drop(robot);
        self.rec.push_point(PathPoint {
            t: truth.t,
            x: truth.pose.x,
            y: truth.pose.y,
            v: truth.v,
            true_cost,
        });
        if let Some((perception, planning)) = output.timings {
            self.perception_ms.push(perception);
            self.planning_ms.push(planning);
            self.picture(cycle, output, lp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    use terrapn_costnet::CostModel;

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

    /// The shipped configuration and scenario 1.
    fn scenario_1() -> (ConfigSet, WorldConfig) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = ConfigSet::load(&dir).expect("config");
        let world =
            WorldConfig::load(&dir.join("scenarios/scenario-1.toml"), &config.surfaces).expect("world");
        (config, world)
    }

    /// A trial of `method` on no jitter, no pictures and no recording.
    fn plain(method: EvalMethod, time_limit_s: f64, clock_start_s: f64) -> TrialOptions {
        TrialOptions {
            method,
            seed: 1,
            jitter: false,
            time_limit_s,
            realtime: false,
            frame_every: 0,
            keep_frames: 0,
            record: None,
            clock_start_s,
        }
    }

    #[test]
    fn a_swap_between_every_two_frames_loses_no_frame_and_lands_at_the_next_one() {
        let (config, world) = scenario_1();
        let models: Vec<Arc<CostModel>> = (1..=6)
            .map(|v| {
                Arc::new(CostModel::from_body(&terrapn_costnet::examples::costnet_body(v, v)).expect("model"))
            })
            .collect();
        let source = Rotating {
            models,
            calls: AtomicUsize::new(0),
        };
        let opts = plain(EvalMethod::Terrapn, 6.0, 0.0);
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

    /// A trial whose clock starts at 40 s (a field phase's later trial) drives as one started at 0,
    /// for its own time limit, not 40 s less: the same path, every point 40 s later.
    #[test]
    fn a_trial_on_a_later_clock_drives_the_same_way_for_its_whole_limit() {
        let (config, world) = scenario_1();
        let drive = |clock_start_s| {
            let opts = plain(EvalMethod::Dwa, 4.0, clock_start_s);
            run_trial(&config, &world, &FixedModel(None), None, &opts).expect("trial")
        };
        let (early, late) = (drive(0.0), drive(40.0));
        assert!(early.metrics.time_s > 3.5, "{}", early.metrics.time_s);
        assert!((late.metrics.time_s - early.metrics.time_s).abs() < 1e-6);
        assert_eq!(early.path.len(), late.path.len());
        for (a, b) in early.path.iter().zip(&late.path) {
            assert!((b.t - a.t - 40.0).abs() < 1e-6, "{} → {}", a.t, b.t);
            assert!(
                (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9,
                "{a:?} vs {b:?}"
            );
        }
    }
}
