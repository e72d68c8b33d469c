//! Data collection: the maneuvers ([`maneuvers`]) over a tour of the world's surfaces ([`tour`]),
//! driven as a behaviour ([`behaviour`]) of the robot's runtime, which cuts a labelled sample from
//! every camera frame and hands it to the spool. The link sends it on; the loop never waits for the
//! network. The simulated collection run is `terrapn_onboard::sim_collect::run`.

pub mod area;
pub mod behaviour;
pub mod maneuvers;
pub mod tour;

#[cfg(test)]
mod sim_tests;

use crate::labels::aligner::AlignerStats;
use crate::navigation::dwa::DwaParams;
use crate::samples::coverage::SurfaceSpeedCoverage;
use behaviour::Collect;
use maneuvers::{Coverage, Driver, SLOW_DURATION_FACTOR};
use terrapn_core::config::{ConfigSet, WorldConfig};
use tour::{maneuver_seconds, planned_transit_speed, surface_tour};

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
    /// Record the run's sensors and commands here (MCAP).
    pub record: Option<std::path::PathBuf>,
    /// Transit speeds, fractions of v_max (empty: [`maneuvers::DEFAULT_TRANSIT_SPEEDS`]); see
    /// [`Driver::with_transit_speeds`].
    pub transit_speeds: Vec<f64>,
}

/// What a run did, printed as JSON at its end.
#[derive(Debug, Default, serde::Serialize)]
pub struct CollectSummary {
    pub robot_id: String,
    /// Seconds on the robot's clock: simulated time in the simulator.
    pub seconds: f64,
    pub samples_written: u64,
    pub cycles: u64,
    /// Cycles that started more than one control period late (only meaningful with --realtime).
    pub late_cycles: u64,
    pub max_cycle_ms: f64,
    /// Samples lost because the spool stayed busy while [`crate::samples::HAND_OVER_MAX`] samples
    /// waited for it (should stay 0).
    pub samples_lost_busy_spool: u64,
    pub model_versions_seen: Vec<u64>,
    /// Cycles in which DWA steered around an obstacle instead of the maneuver.
    pub avoiding_cycles: u64,
    /// Maneuvers cut short at the operator's area's edge (a robot's collection; 0 in the simulator).
    pub maneuvers_cut_short: u64,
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

/// A finished collection run, as [`CollectSummary::of_run`] reads it.
pub struct CollectRun<'a> {
    pub robot_id: &'a str,
    /// Seconds on the robot's clock.
    pub seconds: f64,
    pub stats: &'a crate::runtime::LoopStats,
    pub labeller: &'a crate::samples::SampleRecorder,
    pub behaviour: &'a Collect,
    /// Seconds per fast maneuver.
    pub maneuver_s: f64,
}

impl CollectSummary {
    /// The summary of a run, the same in the simulator and on a robot.
    pub fn of_run(r: CollectRun) -> Self {
        Self {
            robot_id: r.robot_id.to_string(),
            seconds: r.seconds,
            samples_written: r.labeller.written,
            cycles: r.stats.cycles,
            late_cycles: r.stats.late_cycles,
            max_cycle_ms: r.stats.max_cycle_ms,
            samples_lost_busy_spool: r.labeller.lost_busy_spool,
            model_versions_seen: r.stats.model_versions.clone(),
            avoiding_cycles: r.behaviour.avoiding_cycles,
            maneuvers_cut_short: r.behaviour.maneuvers_cut_short(),
            transits_abandoned: r.behaviour.driver.transits_abandoned,
            maneuver_s: r.maneuver_s,
            coverage_fraction: r.behaviour.coverage.fraction_covered(5),
            coverage: Some(r.behaviour.coverage.clone()),
            labels: r.labeller.stats(),
            label_coverage: Some(r.labeller.coverage.clone()),
        }
    }
}

/// The maneuvers over a tour of the world's surfaces, each maneuver shortened so the tour fits the
/// collection's time; returns the behaviour and the fast maneuvers' length (s).
pub fn collection_behaviour(
    config: &ConfigSet,
    world: &WorldConfig,
    opts: &CollectOptions,
) -> (Collect, f64) {
    let tour = surface_tour(world);
    // The tour's first stop is where the robot stands (two maneuvers there before the first transit).
    let stops: Vec<(f64, f64)> = std::iter::once((world.start.x, world.start.y))
        .chain(tour.iter().copied())
        .collect();
    // A stop's slow maneuver counts SLOW_DURATION_FACTOR fast ones.
    let units_per_stop = SLOW_DURATION_FACTOR + (MANEUVERS_PER_STOP - 1) as f64;
    let maneuver_s = maneuver_seconds(
        &stops,
        planned_transit_speed(config.robot.v_max, &opts.transit_speeds),
        units_per_stop,
        opts.minutes * 60.0,
        opts.maneuver_s,
    );
    let driver = Driver::new(
        DwaParams::new(&config.robot, &config.navigation),
        world.bounds,
        maneuver_s,
        opts.seed ^ 0xC011,
    )
    .with_waypoints(tour, MANEUVERS_PER_STOP)
    .with_transit_speeds(&opts.transit_speeds);
    let behaviour = Collect::new(
        driver,
        Coverage::new(6, 7, config.robot.v_max, config.robot.omega_max),
    );
    (behaviour, maneuver_s)
}

/// The maneuvers inside the operator's area on a robot (no tour: the operator moves the robot to
/// the next surface); `maneuver_s` per fast maneuver, slow ones [`SLOW_DURATION_FACTOR`] times that.
pub fn area_collection_behaviour(
    config: &ConfigSet,
    area: area::Area,
    maneuver_s: f64,
    seed: u64,
) -> Result<Collect, area::AreaError> {
    let dwa = DwaParams::new(&config.robot, &config.navigation);
    let keeper = area::AreaKeeper::new(area, &dwa)?;
    let driver = Driver::in_area(dwa, keeper, maneuver_s, seed ^ 0xC011);
    Ok(Collect::new(
        driver,
        Coverage::new(6, 7, config.robot.v_max, config.robot.omega_max),
    ))
}
