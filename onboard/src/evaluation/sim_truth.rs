//! What the evaluation plugs into the runtime from the simulator's truth: the oracle's view of the
//! ground ([`OracleProvider`]) and the true surface under a labelled patch ([`SimSurfaceTruth`]).
//! Both read the shared simulated robot; the runtime sees only its traits. [`drive_simulated`] runs
//! the loop on it.

use super::oracle::OracleGround;
use crate::navigation::ground::{GroundCost, Visible};
use crate::runtime::{
    self, Behaviour, ControlLoop, CycleObserver, GroundProvider, RunEnd, RunIo, SurfaceTruth,
};
use std::cell::Ref;
use std::sync::atomic::AtomicBool;
use terrapn_core::geometry::CameraModel;
use terrapn_core::robot_io::RobotIoError;
use terrapn_sim::{SharedSim, SimDrive, SimRobot, SimSensors};

/// Run the loop with the simulated robot as its sensor source and command sink.
pub fn drive_simulated(
    lp: &mut ControlLoop,
    behaviour: &mut dyn Behaviour,
    sim: &SharedSim,
    observer: &mut dyn CycleObserver,
    stop: Option<&AtomicBool>,
) -> Result<RunEnd, RobotIoError> {
    runtime::run(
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

/// The true costs of the surfaces where the camera would see them, around the true pose.
pub struct OracleProvider {
    pub sim: SharedSim,
    /// True cost of each surface, indexed like the world's surfaces.
    pub costs: Vec<f64>,
    pub camera: CameraModel,
}

struct OracleView<'a> {
    robot: Ref<'a, SimRobot>,
    costs: &'a [f64],
    camera: &'a CameraModel,
}

impl GroundCost for OracleView<'_> {
    fn cost(&self, x: f64, y: f64, v: f64) -> Option<f64> {
        Visible {
            ground: OracleGround {
                world: self.robot.simulator().world(),
                pose: self.robot.truth().pose,
                costs: self.costs,
            },
            camera: self.camera,
        }
        .cost(x, y, v)
    }
}

impl GroundProvider for OracleProvider {
    fn view(&self) -> Box<dyn GroundCost + '_> {
        Box::new(OracleView {
            robot: self.sim.borrow(),
            costs: &self.costs,
            camera: &self.camera,
        })
    }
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
