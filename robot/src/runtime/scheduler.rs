//! The scheduler: one cycle per control period, paced by the source's clock, until the behaviour
//! finishes, the source ends or someone asks the run to stop. On a wall clock it counts late cycles,
//! and a cycle that runs more than one period past its deadline commands a stop instead of its plan
//! (the plan was made on sensor data that old). The robot is commanded to stop when the run ends.

use super::behaviour::Behaviour;
use super::control_loop::{ControlLoop, CycleOutput};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use terrapn_core::robot_io::{
    CommandSink, RobotIoError, SensorEvent, SensorSource, StopReason, VelocityCommand,
};

/// Sees every cycle beside the loop (the evaluation's metrics and pictures, a recorder).
pub trait CycleObserver {
    /// The messages of the cycle at time `t`, before the loop takes them.
    fn before_cycle(&mut self, _t: f64, _events: &[SensorEvent]) {}
    fn after_cycle(&mut self, cycle: u64, output: &CycleOutput, lp: &ControlLoop);
}

/// Two observers, one after the other.
pub struct Both<'a>(pub &'a mut dyn CycleObserver, pub &'a mut dyn CycleObserver);

impl CycleObserver for Both<'_> {
    fn before_cycle(&mut self, t: f64, events: &[SensorEvent]) {
        self.0.before_cycle(t, events);
        self.1.before_cycle(t, events);
    }
    fn after_cycle(&mut self, cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        self.0.after_cycle(cycle, output, lp);
        self.1.after_cycle(cycle, output, lp);
    }
}

/// Observes nothing.
pub struct NoObserver;

impl CycleObserver for NoObserver {
    fn after_cycle(&mut self, _cycle: u64, _output: &CycleOutput, _lp: &ControlLoop) {}
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    Finished,
    SourceEnded,
    Stopped,
}

/// What the scheduler drives.
pub struct RunIo<'a> {
    pub source: &'a mut dyn SensorSource,
    pub sink: &'a mut dyn CommandSink,
    pub observer: &'a mut dyn CycleObserver,
    /// Set from outside (Ctrl-C, the main job) to end the run after the current cycle.
    pub stop: Option<&'a AtomicBool>,
}

pub fn run(lp: &mut ControlLoop, behaviour: &mut dyn Behaviour, io: RunIo) -> Result<RunEnd, RobotIoError> {
    let period = lp.period();
    let mut events = Vec::new();
    let wall_start = Instant::now();
    let mut last_t = 0.0;
    let end = loop {
        if io.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            break RunEnd::Stopped;
        }
        let Some(t) = io.source.next_cycle(period, &mut events)? else {
            break RunEnd::SourceEnded;
        };
        last_t = t;
        let realtime = io.source.realtime();
        let started = Instant::now();
        if realtime && wall_start.elapsed().as_secs_f64() - t > period {
            lp.stats.late_cycles += 1;
        }
        io.observer.before_cycle(t, &events);
        let mut output = lp.cycle(t, events.drain(..), behaviour);
        if realtime && started.elapsed().as_secs_f64() > 2.0 * period {
            lp.stats.overruns += 1;
            output.command = VelocityCommand::stop(t, StopReason::Overrun);
        }
        io.sink.send(&output.command)?;
        io.observer.after_cycle(lp.stats.cycles, &output, lp);
        if output.finished {
            break RunEnd::Finished;
        }
    };
    if end != RunEnd::Finished {
        io.sink
            .send(&VelocityCommand::stop(last_t, StopReason::Shutdown))?;
    }
    Ok(end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::watchdog::Sensor;
    use crate::ports::FixedModel;
    use crate::runtime::{Behaviour, CycleState, Decision, GroundSource, LoopParts, LoopStats};
    use terrapn_core::config::ConfigSet;
    use terrapn_core::geometry::Pose2;
    use terrapn_core::robot_io::{CommandReason, SensorEvent};
    use terrapn_core::sensors::{LaserScan, WheelOdometry};

    /// Odometry every cycle and a scan for the first `scan_cycles`; ends after `cycles`.
    struct Scripted {
        k: u32,
        t: f64,
        scan_cycles: u32,
        cycles: u32,
        realtime: bool,
    }

    impl SensorSource for Scripted {
        fn next_cycle(
            &mut self,
            period: f64,
            out: &mut Vec<SensorEvent>,
        ) -> Result<Option<f64>, RobotIoError> {
            if self.k == self.cycles {
                return Ok(None);
            }
            self.k += 1;
            self.t = f64::from(self.k) * period;
            out.push(SensorEvent::WheelOdometry(WheelOdometry {
                t: self.t,
                pose: Pose2::default(),
                v: 0.0,
                omega: 0.0,
                wheel_speeds: [0.0; 2],
            }));
            if self.k <= self.scan_cycles {
                out.push(SensorEvent::Scan(LaserScan {
                    t: self.t,
                    angle_min: 0.0,
                    angle_increment: 0.1,
                    range_min: 0.1,
                    range_max: 10.0,
                    ranges: vec![10.0; 4],
                }));
            }
            Ok(Some(self.t))
        }

        fn realtime(&self) -> bool {
            self.realtime
        }
    }

    #[derive(Default)]
    struct Sink(Vec<VelocityCommand>);

    impl CommandSink for Sink {
        fn send(&mut self, command: &VelocityCommand) -> Result<(), RobotIoError> {
            self.0.push(*command);
            Ok(())
        }
    }

    /// Always 0.3 m/s ahead, after sleeping `think` (a slow planner).
    struct Ahead {
        think: std::time::Duration,
    }

    impl Behaviour for Ahead {
        fn decide(&mut self, _s: &CycleState) -> Decision {
            std::thread::sleep(self.think);
            Decision::Drive {
                v: 0.3,
                omega: 0.0,
                reason: CommandReason::Plan,
            }
        }
    }

    /// A loop without a link or truth, on `ground`.
    fn parts<'a>(models: &'a FixedModel, ground: GroundSource<'a>) -> LoopParts<'a> {
        LoopParts {
            models,
            ground,
            samples: None,
            telemetry: None,
            surface_truth: None,
            map_every_frame: false,
        }
    }

    fn config() -> ConfigSet {
        ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")).expect("config")
    }

    fn drive(
        config: &ConfigSet,
        source: &mut Scripted,
        think: std::time::Duration,
    ) -> (Vec<VelocityCommand>, LoopStats) {
        let models = FixedModel(None);
        let parts = parts(&models, GroundSource::Blind);
        let mut lp = ControlLoop::new(config, parts).expect("loop");
        let mut sink = Sink::default();
        let end = run(
            &mut lp,
            &mut Ahead { think },
            RunIo {
                source,
                sink: &mut sink,
                observer: &mut NoObserver,
                stop: None,
            },
        )
        .expect("run");
        assert_eq!(end, RunEnd::SourceEnded);
        (sink.0, lp.stats.clone())
    }

    #[test]
    fn a_scan_that_goes_quiet_stops_the_robot_within_the_watchdog_age() {
        let mut config = config();
        // 2.5 periods: no cycle lands on the boundary, where rounding would decide.
        config.navigation.stale_after_periods = 2.5;
        let (scan_cycles, cycles) = (10, 20);
        let mut source = Scripted {
            k: 0,
            t: 0.0,
            scan_cycles,
            cycles: cycles as u32,
            realtime: false,
        };
        let (commands, stats) = drive(&config, &mut source, std::time::Duration::ZERO);
        // One command per cycle, and a last stop when the source ends.
        assert_eq!(commands.len(), cycles + 1);
        assert_eq!(
            commands.last().map(|c| c.reason),
            Some(CommandReason::Stop(StopReason::Shutdown))
        );
        // The last scan came in cycle 10: cycles 11 and 12 are within 2.5 periods of it, 13 on are not.
        let stale = |k: usize| k >= 13;
        for (k, c) in (1..).zip(&commands[..cycles]) {
            if stale(k) {
                assert_eq!(c.reason, CommandReason::Stop(StopReason::StaleSensor), "{c:?}");
                assert_eq!((c.v, c.omega), (0.0, 0.0));
            } else {
                assert_eq!(c.reason, CommandReason::Plan, "{c:?}");
            }
        }
        assert_eq!(stats.watchdog_stops, vec![(Sensor::Lidar, (cycles - 12) as u64)]);
        // A virtual clock has no deadline: nothing is late, however long a cycle took.
        assert_eq!((stats.late_cycles, stats.overruns), (0, 0));
    }

    #[test]
    fn on_a_wall_clock_a_cycle_past_its_deadline_commands_a_stop() {
        let config = config();
        let period = 1.0 / config.navigation.control_rate_hz;
        let mut source = Scripted {
            k: 0,
            t: 0.0,
            scan_cycles: 10,
            cycles: 3,
            realtime: true,
        };
        // Each decision takes 2.5 periods: more than one period past the deadline.
        let think = std::time::Duration::from_secs_f64(2.5 * period);
        let (commands, stats) = drive(&config, &mut source, think);
        assert_eq!(stats.overruns, 3);
        assert!(commands[..3]
            .iter()
            .all(|c| c.reason == CommandReason::Stop(StopReason::Overrun) && c.v == 0.0));
        // The source does not pace itself here, so from the second cycle on each starts late.
        assert!(stats.late_cycles >= 1, "{stats:?}");
    }

    /// [`Scripted`] plus a grey camera frame every cycle.
    struct WithCamera(Scripted, u32, u32);

    impl SensorSource for WithCamera {
        fn next_cycle(
            &mut self,
            period: f64,
            out: &mut Vec<SensorEvent>,
        ) -> Result<Option<f64>, RobotIoError> {
            let t = self.0.next_cycle(period, out)?;
            if let Some(t) = t {
                out.push(SensorEvent::Camera(terrapn_core::sensors::CameraFrame {
                    t,
                    image: image::RgbImage::from_pixel(self.1, self.2, image::Rgb([128, 128, 128])),
                }));
            }
            Ok(t)
        }

        fn realtime(&self) -> bool {
            false
        }
    }

    #[test]
    fn without_a_model_a_surface_aware_robot_plans_on_the_unknown_cost_not_on_free_ground() {
        /// Records what the ground 1 m ahead costs in each cycle's view.
        struct Probe(Vec<Option<f64>>);
        impl Behaviour for Probe {
            fn decide(&mut self, s: &CycleState) -> Decision {
                self.0.push(s.view.and_then(|v| v.cost(1.0, 0.0, 0.3)));
                Decision::Stop(StopReason::Goal)
            }
        }
        let config = config();
        let mut source = WithCamera(
            Scripted {
                k: 0,
                t: 0.0,
                scan_cycles: 5,
                cycles: 5,
                realtime: false,
            },
            config.camera.width,
            config.camera.height,
        );
        let models = FixedModel(None);
        let parts = parts(&models, GroundSource::Learned);
        let mut lp = ControlLoop::new(&config, parts).expect("loop");
        let mut probe = Probe(Vec::new());
        let io = RunIo {
            source: &mut source,
            sink: &mut Sink::default(),
            observer: &mut NoObserver,
            stop: None,
        };
        run(&mut lp, &mut probe, io).expect("run");
        // A map built without a model prices every patch at 0; the planner must not see that.
        let unknown = config.navigation.rolling_map.unknown_cost;
        assert!(unknown > 0.0);
        assert_eq!(probe.0, vec![Some(unknown); 5]);
        assert_eq!(lp.stats.cycles_without_model, 5);
    }

    /// [`Scripted`] plus one goal message in cycle `at`.
    struct WithGoal(Scripted, u32, terrapn_core::sensors::GoalPose);

    impl SensorSource for WithGoal {
        fn next_cycle(
            &mut self,
            period: f64,
            out: &mut Vec<SensorEvent>,
        ) -> Result<Option<f64>, RobotIoError> {
            let t = self.0.next_cycle(period, out)?;
            if self.0.k == self.1 {
                out.push(SensorEvent::Goal(self.2));
            }
            Ok(t)
        }

        fn realtime(&self) -> bool {
            false
        }
    }

    #[test]
    fn a_goal_from_the_source_reaches_the_behaviour_once() {
        /// Counts cycles and keeps the goals it is handed, with the cycle they came in.
        #[derive(Default)]
        struct Listener {
            cycle: u32,
            goals: Vec<(u32, f64, f64)>,
        }
        impl Behaviour for Listener {
            fn decide(&mut self, _s: &CycleState) -> Decision {
                self.cycle += 1;
                Decision::Stop(StopReason::Goal)
            }
            fn new_goal(&mut self, g: &terrapn_core::sensors::GoalPose) -> bool {
                self.goals.push((self.cycle + 1, g.x, g.y));
                true
            }
        }
        let config = config();
        let goal = terrapn_core::sensors::GoalPose {
            t: 0.3,
            x: 7.0,
            y: -2.0,
        };
        let scripted = Scripted {
            k: 0,
            t: 0.0,
            scan_cycles: 6,
            cycles: 6,
            realtime: false,
        };
        let mut source = WithGoal(scripted, 3, goal);
        let models = FixedModel(None);
        let parts = parts(&models, GroundSource::Blind);
        let mut lp = ControlLoop::new(&config, parts).expect("loop");
        let mut listener = Listener::default();
        let io = RunIo {
            source: &mut source,
            sink: &mut Sink::default(),
            observer: &mut NoObserver,
            stop: None,
        };
        run(&mut lp, &mut listener, io).expect("run");
        assert_eq!(
            listener.goals,
            vec![(3, 7.0, -2.0)],
            "taken in the cycle it arrived, once"
        );
        assert_eq!(lp.stats.goals_taken, 1);
    }
}
