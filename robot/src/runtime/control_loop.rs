//! One control cycle, the same for every sensor source and every behaviour: take the cycle's
//! messages → watchdog → model snapshot → cost map → ground costs → the behaviour's decision → one
//! velocity command with its reason. The labeller sees every message; labelled samples and the
//! telemetry go to their sinks (the link, when there is one), which cannot block the cycle.

use super::behaviour::{Behaviour, CycleState, Decision};
use super::ground::GroundSource;
use super::sensing::Sensing;
use super::telemetry::{self, CycleReport};
use crate::costmap::{CostMap, CostMapper, Sampling};
use crate::navigation::ground::{CameraGround, GroundCost, UniformGround};
use crate::navigation::watchdog::{Sensor, Watchdog};
use crate::ports::ModelSource;
use crate::ports::{SampleSink, TelemetrySink};
use crate::samples::SampleRecorder;
use std::time::Instant;
use terrapn_core::config::ConfigSet;
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_core::robot_io::{SensorEvent, StopReason, VelocityCommand};
use terrapn_core::sensors::{CameraFrame, WheelOdometry};

/// The true surface under a ground point, where something outside the runtime knows it (the
/// simulator). It only sorts labelled samples into the coverage table; no label or cost reads it.
pub trait SurfaceTruth {
    /// The surface's name under robot-frame ground point (x, y).
    fn surface_under(&self, x: f64, y: f64) -> Option<String>;
}

/// What the loop plugs together.
pub struct LoopParts<'a> {
    pub models: &'a dyn ModelSource,
    pub ground: GroundSource<'a>,
    /// Takes labelled samples (the link's spool); `None`: nothing is labelled.
    pub samples: Option<&'a dyn SampleSink>,
    /// Takes each cycle's telemetry (the link); `None`: none is sent.
    pub telemetry: Option<&'a dyn TelemetrySink>,
    pub surface_truth: Option<&'a dyn SurfaceTruth>,
    /// Build the learned cost map of every frame even when the planner does not read it (pictures).
    pub map_every_frame: bool,
}

impl<'a> LoopParts<'a> {
    /// A loop on `ground` with its model from `models`, and nothing else plugged in.
    pub fn new(models: &'a dyn ModelSource, ground: GroundSource<'a>) -> Self {
        Self {
            models,
            ground,
            samples: None,
            telemetry: None,
            surface_truth: None,
            map_every_frame: false,
        }
    }

    /// The link to the trainer, when there is one: it takes both the samples and the telemetry.
    pub fn with_uplink<L: SampleSink + TelemetrySink>(mut self, link: Option<&'a L>) -> Self {
        self.samples = link.map(|l| l as &dyn SampleSink);
        self.telemetry = link.map(|l| l as &dyn TelemetrySink);
        self
    }
}

/// Counts over a run.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LoopStats {
    pub cycles: u64,
    /// Cycles that started more than one period late (wall-clock sources only).
    pub late_cycles: u64,
    /// Cycles that ran more than one period past their deadline: the robot was stopped instead.
    pub overruns: u64,
    pub max_cycle_ms: f64,
    /// Cycles the watchdog stopped the robot, by sensor.
    pub watchdog_stops: Vec<(Sensor, u64)>,
    /// Model versions in the order the loop first used them.
    pub model_versions: Vec<u64>,
    pub frames_received: u64,
    /// Frames turned into a learned cost map.
    pub frames_mapped: u64,
    /// Frames whose map was built with a model other than the cycle's snapshot.
    pub frames_mixed: u64,
    /// Cycles a surface-aware planner ran without a verified model, on the unknown cost.
    pub cycles_without_model: u64,
    /// Goals from the source (`/goal_pose`) the behaviour took.
    pub goals_taken: u64,
}

/// What one cycle did.
pub struct CycleOutput {
    pub command: VelocityCommand,
    /// The behaviour has finished: the run ends after this cycle.
    pub finished: bool,
    pub frame: Option<CameraFrame>,
    /// A new learned cost map was built from this cycle's frame ([`ControlLoop::map`]).
    pub mapped: bool,
    /// The cost model the cycle took (0: none, or the cycle stopped before taking one).
    pub model_version: u64,
    /// Perception and planning time (ms), for cycles that got as far as planning.
    pub timings: Option<(f64, f64)>,
}

/// What a cycle that stops the robot returns: a stop command for `why`, nothing mapped or timed.
fn stopped(t: f64, why: StopReason) -> CycleOutput {
    CycleOutput {
        command: VelocityCommand::stop(t, why),
        finished: false,
        frame: None,
        mapped: false,
        model_version: 0,
        timings: None,
    }
}

/// A planning cycle's times (ms), for its telemetry.
struct CycleTimes {
    perception_ms: f64,
    planning_ms: f64,
    cycle_ms: f64,
}

pub struct ControlLoop<'a> {
    robot_id: String,
    period: f64,
    camera: CameraModel,
    mapper: CostMapper,
    sampling: Sampling,
    /// Speeds the learned map is re-scored at for velocity-conditioned planning (empty: off).
    levels: Vec<f64>,
    sensing: Sensing,
    map: Option<CostMap>,
    labeller: Option<SampleRecorder>,
    parts: LoopParts<'a>,
    /// Whether camera frames are expected: the watchdog watches the camera only then.
    camera_expected: bool,
    /// What all ground costs while no verified model prices it (`rolling_map.unknown_cost`).
    unknown_cost: f64,
    last_stale: Vec<Sensor>,
    pub stats: LoopStats,
}

impl<'a> ControlLoop<'a> {
    pub fn new(config: &ConfigSet, parts: LoopParts<'a>) -> anyhow::Result<Self> {
        let camera = CameraModel::from_config(&config.camera);
        let period = 1.0 / config.navigation.control_rate_hz;
        let camera_expected = parts.ground.needs_camera() || parts.map_every_frame || parts.samples.is_some();
        let mut watchdog = Watchdog::new(config.navigation.stale_after_periods * period);
        if !camera_expected {
            watchdog.ignore(Sensor::Camera);
        }
        let labeller = match parts.samples {
            Some(_) => Some(SampleRecorder::new(config, &camera, None)?),
            None => None,
        };
        let v_max = config.robot.v_max;
        Ok(Self {
            robot_id: config.link.robot_id.clone(),
            period,
            mapper: CostMapper::from_config(&config.perception),
            sampling: if config.perception.non_uniform {
                Sampling::NonUniform
            } else {
                Sampling::Uniform
            },
            levels: if config.navigation.velocity_conditioned_cost {
                (0..=4).map(|k| v_max * f64::from(k) / 4.0).collect()
            } else {
                Vec::new()
            },
            sensing: Sensing::new(
                &config.navigation.localisation,
                watchdog,
                terrapn_costnet::VELOCITIES,
            ),
            camera,
            map: None,
            labeller,
            parts,
            camera_expected,
            unknown_cost: config.navigation.rolling_map.unknown_cost,
            last_stale: Vec::new(),
            stats: LoopStats::default(),
        })
    }

    /// Replace the labeller (collection writes a local copy of every sample too).
    pub fn with_labeller(mut self, labeller: SampleRecorder) -> Self {
        self.labeller = Some(labeller);
        self
    }

    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The learned cost map of the latest mapped frame.
    pub fn map(&self) -> Option<&CostMap> {
        self.map.as_ref()
    }

    pub fn labeller(&self) -> Option<&SampleRecorder> {
        self.labeller.as_ref()
    }

    pub fn labeller_mut(&mut self) -> Option<&mut SampleRecorder> {
        self.labeller.as_mut()
    }

    pub fn sensing(&self) -> &Sensing {
        &self.sensing
    }

    /// One cycle at time `t` over the messages that arrived since the last.
    pub fn cycle(
        &mut self,
        t: f64,
        events: impl Iterator<Item = SensorEvent>,
        behaviour: &mut dyn Behaviour,
    ) -> CycleOutput {
        let started = Instant::now();
        let frame = self.take_messages(t, events, behaviour);
        let (odom, pose) = match self.ready_to_plan(t, behaviour) {
            Ok(ready) => ready,
            Err((why, finished)) => {
                return CycleOutput {
                    finished,
                    frame,
                    ..stopped(t, why)
                };
            }
        };
        let (model, version) = self.take_model();
        let t_perception = Instant::now();
        let mapped = self.perceive(frame.as_ref(), model);
        let perception_ms = t_perception.elapsed().as_secs_f64() * 1e3;
        let t_planning = Instant::now();
        let decision = self.decide(t, &pose, &odom, frame.is_some(), behaviour);
        let planning_ms = t_planning.elapsed().as_secs_f64() * 1e3;
        let command = match decision {
            Decision::Drive { v, omega, reason } => VelocityCommand { t, v, omega, reason },
            Decision::Stop(why) => VelocityCommand::stop(t, why),
        };
        let cycle_ms = started.elapsed().as_secs_f64() * 1e3;
        self.stats.max_cycle_ms = self.stats.max_cycle_ms.max(cycle_ms);
        let times = CycleTimes {
            perception_ms,
            planning_ms,
            cycle_ms,
        };
        self.publish_telemetry(&pose, &command, version, &times);
        CycleOutput {
            command,
            finished: false,
            frame,
            mapped,
            model_version: version,
            timings: Some((perception_ms, planning_ms)),
        }
    }

    /// The cycle's messages into the sensing state (a new goal to the behaviour, the frame to the
    /// labeller), counted; the cycle's camera frame, if one came.
    fn take_messages(
        &mut self,
        t: f64,
        events: impl Iterator<Item = SensorEvent>,
        behaviour: &mut dyn Behaviour,
    ) -> Option<CameraFrame> {
        let frame = self.sensing.ingest(events, self.labeller.as_mut());
        if let Some(goal) = self.sensing.new_goal.take() {
            if behaviour.new_goal(&goal) {
                self.stats.goals_taken += 1;
                tracing::info!(x = goal.x, y = goal.y, "new goal");
            }
        }
        self.label(t, frame.as_ref());
        self.stats.cycles += 1;
        self.stats.frames_received = self.sensing.frames_received;
        frame
    }

    /// The odometry and pose to plan from, or why the robot stops this cycle (and whether the
    /// behaviour has finished): a stale sensor, no pose yet, or the goal reached.
    fn ready_to_plan(
        &mut self,
        t: f64,
        behaviour: &dyn Behaviour,
    ) -> Result<(WheelOdometry, Pose2), (StopReason, bool)> {
        if !self.watchdog_clear(t) {
            return Err((StopReason::StaleSensor, false));
        }
        let (Some(odom), Some(pose)) = (self.sensing.odom, self.sensing.pose()) else {
            return Err((StopReason::NoPose, false));
        };
        if behaviour.done(&pose) {
            return Err((StopReason::Goal, true));
        }
        Ok((odom, pose))
    }

    /// The cost model for this cycle, one snapshot for the whole cycle, and its version (0: none);
    /// a version the loop has not used before is recorded.
    fn take_model(&mut self) -> (Option<std::sync::Arc<terrapn_costnet::CostModel>>, u64) {
        let model = self.parts.models.current();
        let version = model.as_ref().map_or(0, |m| m.version);
        if model.is_some() && self.stats.model_versions.last() != Some(&version) {
            self.stats.model_versions.push(version);
        }
        (model, version)
    }

    /// The cycle's telemetry to its sink, when one is plugged in.
    fn publish_telemetry(&self, pose: &Pose2, command: &VelocityCommand, version: u64, times: &CycleTimes) {
        if let Some(sink) = self.parts.telemetry {
            telemetry::publish(
                sink,
                &CycleReport {
                    robot_id: &self.robot_id,
                    pose,
                    command,
                    map: self.map.as_ref(),
                    model_version: version,
                    perception_ms: times.perception_ms,
                    planning_ms: times.planning_ms,
                    cycle_ms: times.cycle_ms,
                    late_cycles: self.stats.late_cycles,
                },
            );
        }
    }

    /// Offer the frame's patch to the labeller and hand what is labelled to the sample sink.
    fn label(&mut self, t: f64, frame: Option<&CameraFrame>) {
        let (Some(r), Some(sink)) = (self.labeller.as_mut(), self.parts.samples) else {
            return;
        };
        if let Some(f) = frame {
            let truth = self.parts.surface_truth;
            r.add_frame(f, &|x, y| truth.and_then(|s| s.surface_under(x, y)));
        }
        r.poll(t, sink);
    }

    /// The watchdog: `false` (and counted) when a sensor the loop plans with is stale.
    fn watchdog_clear(&mut self, t: f64) -> bool {
        let stale = self.sensing.watchdog.stale(t);
        if stale.is_empty() {
            self.last_stale.clear();
            return true;
        }
        for s in &stale {
            match self.stats.watchdog_stops.iter_mut().find(|(k, _)| k == s) {
                Some((_, c)) => *c += 1,
                None => self.stats.watchdog_stops.push((*s, 1)),
            }
        }
        if stale != self.last_stale && self.stats.cycles > 3 {
            tracing::warn!("watchdog: stale {stale:?}: robot stopped");
        }
        self.last_stale = stale;
        false
    }

    /// The learned cost map of a new frame, when the planner reads it or pictures want it; whether
    /// one was built.
    fn perceive(
        &mut self,
        frame: Option<&CameraFrame>,
        model: Option<std::sync::Arc<terrapn_costnet::CostModel>>,
    ) -> bool {
        let wanted = matches!(self.parts.ground, GroundSource::Learned) || self.parts.map_every_frame;
        let (Some(f), true) = (frame, wanted) else {
            return false;
        };
        let version = model.as_ref().map_or(0, |m| m.version);
        let m = self
            .mapper
            .build(&f.image, self.sampling, model, &self.sensing.history());
        self.stats.frames_mapped += 1;
        if m.model_version() != version {
            self.stats.frames_mixed += 1;
        }
        self.map = Some(m);
        true
    }

    /// The ground view of this cycle and the behaviour's decision over it.
    fn decide(
        &mut self,
        t: f64,
        pose: &terrapn_core::geometry::Pose2,
        odom: &terrapn_core::sensors::WheelOdometry,
        new_frame: bool,
        behaviour: &mut dyn Behaviour,
    ) -> Decision {
        let points = self.sensing.points();
        let learned;
        let provided;
        let unknown;
        let view: Option<&dyn GroundCost> = match &self.parts.ground {
            GroundSource::Learned => match &self.map {
                Some(m) if m.model.is_some() => {
                    learned = CameraGround::new(m, &self.camera, &self.levels);
                    Some(&learned)
                }
                // A map without a verified model prices every patch at 0: the planner would take
                // all ground for free. Until one arrives, all ground costs the configured unknown
                // cost, and TerraPN's τ scaling slows the robot (telemetry: model_version 0).
                Some(_) => {
                    self.stats.cycles_without_model += 1;
                    unknown = UniformGround(self.unknown_cost);
                    Some(&unknown)
                }
                // No cost map yet: nothing to plan on.
                None => return Decision::Stop(StopReason::NoModel),
            },
            GroundSource::Blind => None,
            GroundSource::Provided(p) => {
                provided = p.view();
                Some(provided.as_ref())
            }
        };
        behaviour.decide(&CycleState {
            t,
            pose: *pose,
            odom,
            points: &points,
            view,
            fresh_view: new_frame || !self.camera_expected,
            camera: &self.camera,
        })
    }
}
