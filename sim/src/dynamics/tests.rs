//! Sinkage against hand-derived times: stuck_time / (share · √deformability) seconds above the
//! surface's stuck speed, where share is the fraction of wheels on that ground.

use super::*;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};

fn setup() -> (ConfigSet, World) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let config = ConfigSet::load(&dir).expect("config");
    let world_cfg =
        WorldConfig::load(&dir.join("scenarios/scenario-2.toml"), &config.surfaces).expect("world");
    let world = World::new(&config, &world_cfg).expect("world");
    (config, world)
}

fn surface<'a>(config: &'a ConfigSet, name: &str) -> &'a SurfaceConfig {
    config
        .surfaces
        .surfaces
        .iter()
        .find(|s| s.name == name)
        .expect(name)
}

/// Seconds until stuck at a constant commanded speed, or `None` within `limit` s. The robot drives
/// far outside the world, where nothing can be hit, so only the ground effect acts.
fn seconds_to_stuck(
    config: &ConfigSet,
    world: &World,
    effect: &SurfaceEffect,
    v: f64,
    limit: f64,
) -> Option<f64> {
    let mut drive = Drive::new(&config.robot, Pose2::new(1e4, 1e4, 0.0));
    let dt = 0.01;
    let steps = (limit / dt) as usize;
    (1..=steps).find_map(|i| {
        drive.step(v, 0.0, effect, dt, world);
        drive.state.stuck.then_some(i as f64 * dt)
    })
}

#[test]
fn one_wheel_on_rocks_sinks_four_times_slower_than_four_and_never_below_the_stuck_speed() {
    let (config, world) = setup();
    let (rocks, asphalt) = (surface(&config, "rocks"), surface(&config, "asphalt"));
    let four = SurfaceEffect::blend(&[rocks; 4]);
    let one = SurfaceEffect::blend(&[rocks, asphalt, asphalt, asphalt]);
    let full = rocks.stuck_time / rocks.deformability.sqrt();
    let v = rocks.stuck_speed + 0.15;
    // Speeding up to the stuck speed takes stuck_speed / (accel_max · traction) first; allow for it.
    let ramp = rocks.stuck_speed / (config.robot.accel_max * four.traction.min(one.traction));
    let t4 = seconds_to_stuck(&config, &world, &four, v, 3.0 * full).expect("four wheels on rocks sink");
    assert!((t4 - full).abs() <= ramp + 0.05, "{t4} vs {full}");
    let t1 = seconds_to_stuck(&config, &world, &one, v, 8.0 * full).expect("one wheel sinks, slowly");
    assert!((t1 - 4.0 * full).abs() <= ramp + 0.05, "{t1} vs {}", 4.0 * full);
    // Below the rocks' own stuck speed no share of wheels sinks, however long it drives.
    let slow = rocks.stuck_speed - 0.05;
    assert_eq!(seconds_to_stuck(&config, &world, &one, slow, 10.0 * full), None);
    assert_eq!(seconds_to_stuck(&config, &world, &four, slow, 10.0 * full), None);
}

#[test]
fn rigid_ground_never_sinks_and_a_mixed_contact_keeps_each_surfaces_thresholds() {
    let (config, world) = setup();
    let (mud, rocks, asphalt) = (
        surface(&config, "mud"),
        surface(&config, "rocks"),
        surface(&config, "asphalt"),
    );
    let rigid = SurfaceEffect::blend(&[asphalt; 4]);
    assert_eq!(
        seconds_to_stuck(&config, &world, &rigid, config.robot.v_max, 120.0),
        None
    );
    // Two wheels in mud, two on rocks, between the two stuck speeds: only the mud wheels sink.
    let mixed = SurfaceEffect::blend(&[mud, mud, rocks, rocks]);
    let v = 0.5 * (mud.stuck_speed + rocks.stuck_speed);
    assert!(mud.stuck_speed < v && v < rocks.stuck_speed);
    let expected = mud.stuck_time / (0.5 * mud.deformability.sqrt());
    let ramp = mud.stuck_speed / (config.robot.accel_max * mixed.traction);
    let t = seconds_to_stuck(&config, &world, &mixed, v, 3.0 * expected).expect("the mud wheels sink");
    assert!(
        t >= expected - 0.05 && t <= expected + ramp + 0.05,
        "{t} vs {expected}"
    );
}
