//! The simulator behind the runtime's seam: [`SimSensors`] is its sensor source, [`SimDrive`] its
//! command sink, both handles on one [`SimRobot`]. The evaluation keeps a third handle to read the
//! truth the runtime never sees ([`SimRobot::truth`], the ticks of the last cycle).

use crate::{GroundTruth, Simulator};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};
use terrapn_core::robot_io::{CommandSink, RobotIoError, SensorEvent, SensorSource, VelocityCommand};

/// The simulated robot, its clock and what each physics tick of the last cycle looked like.
pub struct SimRobot {
    sim: Simulator,
    /// The simulated time at which the source ends (a trial's time limit, a collection's length).
    until: f64,
    /// Pace the clock to the wall clock (`--realtime`): then cycles can be late.
    realtime: bool,
    wall_start: Option<Instant>,
    /// The true state after each physics tick of the last cycle, oldest first.
    ticks: Vec<GroundTruth>,
    /// The last command taken, with its reason.
    last_command: Option<VelocityCommand>,
}

/// One simulated robot shared by its sensor source, its drive and the evaluation: the control loop
/// is single-threaded, and each handle borrows it only inside its own call.
pub type SharedSim = Rc<RefCell<SimRobot>>;

impl SimRobot {
    pub fn new(sim: Simulator, until: f64, realtime: bool) -> Self {
        Self {
            sim,
            until,
            realtime,
            wall_start: None,
            ticks: Vec::new(),
            last_command: None,
        }
    }

    pub fn shared(self) -> SharedSim {
        Rc::new(RefCell::new(self))
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    pub fn truth(&self) -> &GroundTruth {
        self.sim.truth()
    }

    /// The true state after each physics tick of the last cycle.
    pub fn ticks(&self) -> &[GroundTruth] {
        &self.ticks
    }

    pub fn last_command(&self) -> Option<&VelocityCommand> {
        self.last_command.as_ref()
    }

    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Option<f64> {
        if self.sim.time() >= self.until {
            return None;
        }
        let wall_start = *self.wall_start.get_or_insert_with(Instant::now);
        let ticks = (period / self.sim.physics_dt()).round().max(1.0) as usize;
        self.ticks.clear();
        for _ in 0..ticks {
            self.sim.step(out);
            self.ticks.push(*self.sim.truth());
        }
        let t = self.sim.time();
        if self.realtime {
            let due = wall_start + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        Some(t)
    }
}

/// The simulated robot's sensors.
pub struct SimSensors(pub SharedSim);

impl SensorSource for SimSensors {
    fn next_cycle(&mut self, period: f64, out: &mut Vec<SensorEvent>) -> Result<Option<f64>, RobotIoError> {
        Ok(self.0.borrow_mut().next_cycle(period, out))
    }

    fn realtime(&self) -> bool {
        self.0.borrow().realtime
    }
}

/// The simulated robot's drive: it tracks each command until the next.
pub struct SimDrive(pub SharedSim);

impl CommandSink for SimDrive {
    fn send(&mut self, command: &VelocityCommand) -> Result<(), RobotIoError> {
        let mut robot = self.0.borrow_mut();
        robot.sim.set_command(command.v, command.omega);
        robot.last_command = Some(*command);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimOptions;
    use terrapn_core::config::{ConfigSet, WorldConfig};
    use terrapn_core::robot_io::CommandReason;

    fn robot(until: f64) -> SharedSim {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = ConfigSet::load(&dir).expect("config");
        let world = WorldConfig::load(&ConfigSet::training_world(&dir), &config.surfaces).expect("world");
        let opts = SimOptions {
            render_camera: false,
            ..Default::default()
        };
        SimRobot::new(Simulator::new(&config, &world, opts).expect("sim"), until, false).shared()
    }

    #[test]
    fn the_source_steps_one_period_per_cycle_and_ends_at_its_limit() {
        let shared = robot(0.5);
        let mut sensors = SimSensors(shared.clone());
        let mut events = Vec::new();
        let mut times = Vec::new();
        while let Some(t) = sensors.next_cycle(0.1, &mut events).expect("sim never fails") {
            times.push(t);
        }
        assert_eq!(times.len(), 5, "{times:?}");
        for (k, t) in times.iter().enumerate() {
            assert!((t - 0.1 * (k + 1) as f64).abs() < 1e-9, "{times:?}");
        }
        // Every message is stamped within the cycle that delivered it, and the ticks cover it.
        assert!(events.iter().all(|e| e.time() <= 0.5 + 1e-9));
        let dt = shared.borrow().simulator().physics_dt();
        assert_eq!(shared.borrow().ticks().len(), (0.1 / dt).round() as usize);
    }

    #[test]
    fn the_drive_tracks_the_last_command() {
        let shared = robot(3.0);
        let mut sensors = SimSensors(shared.clone());
        let mut drive = SimDrive(shared.clone());
        let command = VelocityCommand {
            t: 0.0,
            v: 0.4,
            omega: 0.0,
            reason: CommandReason::Plan,
        };
        drive.send(&command).expect("sim never fails");
        let mut events = Vec::new();
        while sensors
            .next_cycle(0.1, &mut events)
            .expect("sim never fails")
            .is_some()
        {}
        let truth = *shared.borrow().truth();
        // The training world starts at (6, 6) facing +x: 3 s at up to 0.4 m/s, less the ramp up.
        assert!(truth.pose.x - 6.0 > 0.5, "{:?}", truth.pose);
        assert!((truth.pose.y - 6.0).abs() < 0.2, "{:?}", truth.pose);
        assert_eq!(shared.borrow().last_command(), Some(&command));
    }
}
