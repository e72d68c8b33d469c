//! The simulated robot as the runtime's sensor source and command sink ([`drive_simulated`]), and
//! the simulator's true surface under a labelled patch ([`SimSurfaceTruth`]), which names the
//! samples' surfaces for the coverage table. Only the simulator knows it: a real robot's samples
//! carry no surface name. The runtime sees only its traits.

use std::sync::atomic::AtomicBool;
use terrapn_core::robot_io::RobotIoError;
use terrapn_robot::{Behaviour, ControlLoop, CycleObserver, RunEnd, RunIo, SurfaceTruth};
use terrapn_sim::{SharedSim, SimDrive, SimSensors};

/// Run the loop with the simulated robot as its sensor source and command sink.
pub fn drive_simulated(
    lp: &mut ControlLoop,
    behaviour: &mut dyn Behaviour,
    sim: &SharedSim,
    observer: &mut dyn CycleObserver,
    stop: Option<&AtomicBool>,
) -> Result<RunEnd, RobotIoError> {
    terrapn_robot::run_loop(
        lp,
        behaviour,
        RunIo {
            source: &mut SimSensors(sim.clone()),
            sink: &mut SimDrive(sim.clone()),
            observer,
            stop,
        },
    )
}

/// The surface's name under a robot-frame ground point, at the true pose.
pub struct SimSurfaceTruth(pub SharedSim);

impl SurfaceTruth for SimSurfaceTruth {
    fn surface_under(&self, x: f64, y: f64) -> Option<String> {
        let robot = self.0.borrow();
        let (wx, wy) = robot.truth().pose.transform_point(x, y);
        let world = robot.simulator().world();
        Some(world.surface_name(world.surface_at(wx, wy)).to_string())
    }
}
