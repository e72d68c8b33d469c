//! The collection maneuvers cover the (v, ω) grid, stay inside the world and avoid obstacles, on
//! the simulator (a dev-dependency: the independent judge of where the robot truly went).

use crate::collect::maneuvers::{Coverage, Driver, Mode};
use crate::localisation::PoseEstimator;
use crate::navigation::dwa::DwaParams;
use std::path::Path;
use terrapn_core::config::{parse_toml, ConfigSet, WorldConfig};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

fn config() -> ConfigSet {
    ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Drive `seconds` with the collection driver; returns (coverage, avoiding cycles, worst clearance).
fn drive(config: &ConfigSet, world: &WorldConfig, seconds: f64, seed: u64) -> (Coverage, u64, f64) {
    let mut sim = Simulator::new(
        config,
        world,
        SimOptions {
            seed,
            render_camera: false,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut driver = Driver::new(
        DwaParams::new(&config.robot, &config.navigation),
        world.bounds,
        20.0,
        seed,
    );
    let mut coverage = Coverage::new(6, 7, config.robot.v_max, config.robot.omega_max);
    let (mut avoiding, mut worst) = (0, f64::INFINITY);
    let mut events = Vec::new();
    let (mut pose, mut current, mut points) = (sim.truth().pose, (0.0, 0.0), Vec::new());
    // The driver steers by the robot's pose estimate, as the collection does.
    let mut estimator: Option<PoseEstimator> = None;
    let b = world.bounds;
    while sim.time() < seconds {
        sim.run_for(0.1, &mut events);
        for e in events.drain(..) {
            match e {
                SensorEvent::Imu(i) => {
                    if let Some(e) = estimator.as_mut() {
                        e.imu(&i);
                    }
                }
                SensorEvent::WheelOdometry(o) => {
                    let e = estimator
                        .get_or_insert_with(|| PoseEstimator::new(&config.navigation.localisation, o.pose));
                    e.wheel(&o);
                    pose = e.pose();
                    current = (o.v, o.omega);
                }
                SensorEvent::LidarOdometry(l) => {
                    if let Some(e) = estimator.as_mut() {
                        e.lidar(&l);
                        pose = e.pose();
                    }
                }
                SensorEvent::Scan(s) => points = s.points().collect(),
                _ => {}
            }
        }
        let (v, w, mode) = driver.command(sim.time(), &pose, current, &points);
        avoiding += u64::from(mode == Mode::Avoiding);
        coverage.add(v, w);
        sim.set_command(v, w);
        let t = sim.truth();
        assert!(
            b.contains(t.pose.x, t.pose.y),
            "left the world at {:?} (t = {:.1} s)",
            t.pose,
            t.t
        );
        assert_eq!(t.collisions, 0, "hit an obstacle at {:?}", t.pose);
        worst = worst.min(sim.world().clearance(t.pose.x, t.pose.y));
    }
    (coverage, avoiding, worst)
}

#[test]
fn six_minutes_in_the_training_world_cover_the_velocity_grid_and_stay_inside() {
    let config = config();
    let world = WorldConfig::load(&ConfigSet::training_world(&config.dir), &config.surfaces)
        .unwrap_or_else(|e| panic!("{e}"));
    let (coverage, _, _) = drive(&config, &world, 360.0, 3);
    let covered = coverage.fraction_covered(5);
    assert!(
        covered >= 0.85,
        "only {:.0}% of the (v, ω) grid commanded:\n{}",
        covered * 100.0,
        coverage.table()
    );
}

#[test]
fn obstacles_are_avoided_with_dwa() {
    let config = config();
    let mut extra = String::new();
    for (i, (x, y)) in [
        (4.0, 0.5),
        (7.0, -2.0),
        (9.0, 3.0),
        (12.0, 0.0),
        (5.0, 5.0),
        (10.0, -5.0),
        (14.0, 4.0),
        (2.0, -4.0),
    ]
    .iter()
    .enumerate()
    {
        extra += &format!(
            "[[obstacle]]\nkind = \"{}\"\nx = {x}\ny = {y}\n",
            if i % 2 == 0 { "circle" } else { "box" }
        );
        extra += if i % 2 == 0 {
            "radius = 0.6\nheight = 2.0\n\n"
        } else {
            "length = 1.5\nwidth = 0.8\nyaw_deg = 30.0\nheight = 1.0\n\n"
        };
    }
    let text = format!("name = \"forest\"\ndefault_surface = \"concrete\"\nbounds = {{ min_x = -4.0, min_y = -9.0, max_x = 18.0, max_y = 9.0 }}\nstart = {{ x = 0.0, y = 0.0, theta_deg = 0.0 }}\n{extra}");
    let world: WorldConfig = parse_toml(&text, Path::new("forest.toml")).unwrap_or_else(|e| panic!("{e}"));
    let (_, avoiding, worst) = drive(&config, &world, 240.0, 5);
    assert!(
        avoiding > 20,
        "DWA took over only {avoiding} cycles: the test did not meet obstacles"
    );
    assert!(
        worst > 0.3,
        "the robot's centre came within {worst} m of an obstacle"
    );
}
