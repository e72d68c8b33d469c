//! The simulated world behaves as the issue specifies. Each test drives the real simulator.

use std::path::Path;
use terrapn_core::config::{parse_toml, ConfigSet, WorldConfig};
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_sim::appearance::{GroundAppearance, SurfaceLook};
use terrapn_sim::sensors::camera::CameraRenderer;
use terrapn_sim::world::World;
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

fn config() -> ConfigSet {
    ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A world of one surface, with optional extra TOML (regions, obstacles).
fn flat_world(surface: &str, extra: &str) -> WorldConfig {
    let text = format!(
        "name = \"flat-{surface}\"\ndefault_surface = \"{surface}\"\nbounds = {{ min_x = -20.0, min_y = -20.0, max_x = 40.0, max_y = 20.0 }}\nstart = {{ x = 0.0, y = 0.0, theta_deg = 0.0 }}\n{extra}"
    );
    parse_toml(&text, Path::new("test-world.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn sim(config: &ConfigSet, world: &WorldConfig, seed: u64) -> Simulator {
    Simulator::new(
        config,
        world,
        SimOptions {
            seed,
            render_camera: false,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// A compact fingerprint of every reading, for equality between runs.
fn stream_fingerprint(sim: &mut Simulator, seconds: f64) -> Vec<u64> {
    let mut events = Vec::new();
    let mut out = Vec::new();
    let mut t = 0.0;
    while t < seconds {
        sim.set_command(0.4 + 0.2 * (t * 0.7).sin(), 0.5 * (t * 0.3).cos());
        sim.run_for(0.1, &mut events);
        t += 0.1;
        for e in events.drain(..) {
            let bits: Vec<f64> = match e {
                SensorEvent::Imu(s) => s.accel.iter().chain(&s.gyro).copied().collect(),
                SensorEvent::WheelOdometry(o) => vec![o.pose.x, o.pose.y, o.pose.theta, o.v],
                SensorEvent::LidarOdometry(o) => vec![o.pose.x, o.pose.y, o.pose.theta],
                SensorEvent::Scan(s) => s.ranges.iter().map(|&r| f64::from(r)).collect(),
                SensorEvent::Camera(f) => f.image.as_raw().iter().map(|&b| f64::from(b)).collect(),
                SensorEvent::Goal(g) => vec![g.x, g.y],
            };
            out.extend(bits.iter().map(|b| b.to_bits()));
        }
    }
    out
}

#[test]
fn same_seed_gives_identical_sensor_streams() {
    let config = config();
    let world = WorldConfig::load(&config.dir.join("scenarios/scenario-2.toml"), &config.surfaces)
        .unwrap_or_else(|e| panic!("{e}"));
    let run = |seed| {
        let mut s = Simulator::new(
            &config,
            &world,
            SimOptions {
                seed,
                render_camera: true,
                jitter_start: true,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        stream_fingerprint(&mut s, 3.0)
    };
    let a = run(11);
    assert!(!a.is_empty());
    assert_eq!(a, run(11), "same seed, different streams");
    assert_ne!(a, run(12), "a different seed must change the noise");
}

/// A clock started at 100 s shifts every stamp by exactly 100 s and changes nothing else: the same
/// readings, at the same rates, from the same poses (the field phase starts each trial where the
/// last one's clock ended).
#[test]
fn a_clock_started_later_shifts_every_stamp_and_nothing_else() {
    let config = config();
    let world = flat_world("grass", "");
    let drive = |start: f64| {
        let mut s = sim(&config, &world, 5).with_clock_at(start);
        let (mut events, mut all) = (Vec::new(), Vec::new());
        for _ in 0..30 {
            s.set_command(0.5, 0.2);
            s.run_for(0.1, &mut events);
            all.append(&mut events);
        }
        (all, *s.truth())
    };
    let (early, early_end) = drive(0.0);
    let (late, late_end) = drive(100.0);
    assert!(early.len() > 30, "{} readings in 3 s", early.len());
    assert_eq!(early.len(), late.len(), "the rates changed with the clock");
    for (a, b) in early.iter().zip(&late) {
        assert!(
            (b.time() - a.time() - 100.0).abs() < 1e-6,
            "{} → {}",
            a.time(),
            b.time()
        );
        assert_eq!(std::mem::discriminant(a), std::mem::discriminant(b));
    }
    assert!((late_end.t - early_end.t - 100.0).abs() < 1e-6);
    assert_eq!(
        (early_end.pose.x, early_end.pose.y),
        (late_end.pose.x, late_end.pose.y)
    );
}

/// Variance of the vibration channels (vertical acceleration, roll and pitch rate) while cruising with
/// the body (not the wheels) at `body_v`: slip would otherwise lower the speed the ground is crossed at.
fn vibration_variance(config: &ConfigSet, surface: &str, body_v: f64, window_s: f64) -> f64 {
    let slip = config.surfaces.find(surface).map_or(0.0, |(_, s)| s.slip);
    let cmd = (body_v / (1.0 - slip)).min(config.robot.v_max);
    let world = flat_world(surface, "");
    let mut s = sim(config, &world, 5);
    s.set_command(cmd, 0.0);
    let mut events = Vec::new();
    // Reach cruise speed first: acceleration is not vibration.
    while s.truth().wheel_v < cmd - 1e-6 && s.time() < 5.0 {
        s.step(&mut events);
    }
    s.run_for(0.2, &mut events);
    events.clear();
    s.run_for(window_s, &mut events);
    vibration_of(&events)
}

/// Summed variance of the vibration channels (vertical acceleration, roll and pitch rate) of the IMU
/// readings among `events`.
fn vibration_of(events: &[SensorEvent]) -> f64 {
    let channels: Vec<[f64; 3]> = events
        .iter()
        .filter_map(|e| match e {
            SensorEvent::Imu(i) => Some([i.accel[2], i.gyro[0], i.gyro[1]]),
            _ => None,
        })
        .collect();
    assert!(channels.len() > 50, "{} IMU readings", channels.len());
    (0..3)
        .map(|c| {
            let m = channels.iter().map(|x| x[c]).sum::<f64>() / channels.len() as f64;
            channels.iter().map(|x| (x[c] - m).powi(2)).sum::<f64>() / channels.len() as f64
        })
        .sum()
}

/// Variance of the vibration channels over `seconds` of a steady (v, ω) command after 3 s to settle,
/// and the body's mean yaw rate meanwhile.
fn vibration_under(config: &ConfigSet, surface: &str, command: (f64, f64), seconds: f64) -> (f64, f64) {
    let mut s = sim(config, &flat_world(surface, ""), 5);
    s.set_command(command.0, command.1);
    let mut events = Vec::new();
    s.run_for(3.0, &mut events);
    events.clear();
    let (mut yaw, mut ticks) = (0.0, 0usize);
    let end = s.time() + seconds;
    while s.time() < end {
        s.step(&mut events);
        yaw += s.truth().omega;
        ticks += 1;
    }
    (vibration_of(&events), yaw / ticks.max(1) as f64)
}

/// Spinning on the spot, each wheel slides around a circle at |ω|·r (r: its distance from the
/// centre) without rolling along it. The ground is the same in every direction, and a tyre's contact
/// patch is about as wide as it is long, so the wheels must feel it as when rolling straight at that
/// speed (measured: 1.04×). A contact line along the body's heading, swept side-on across the
/// bumps, shook 12× more. The bounds leave room for the wheels following each other differently
/// (on one circle in the spin, in two tracks when rolling).
#[test]
fn a_wheel_sliding_in_a_spin_feels_the_ground_as_one_rolling_at_its_speed() {
    let config = config();
    let r = (config.robot.wheel_base / 2.0).hypot(config.robot.track_width / 2.0);
    let (spin, yaw) = vibration_under(&config, "grass", (0.0, 1.0), 12.0);
    let (rolling, _) = vibration_under(&config, "grass", (yaw.abs() * r, 0.0), 12.0);
    assert!(yaw.abs() > 0.3, "the body spins: {yaw} rad/s");
    let ratio = spin / rolling;
    assert!(
        (0.5..2.0).contains(&ratio),
        "spinning at {yaw:.2} rad/s shakes {ratio:.2}× as much as rolling at {:.2} m/s",
        yaw.abs() * r
    );
}

#[test]
fn vibration_grows_strictly_with_speed_on_every_surface() {
    let config = config();
    for (surface, slip) in config.surfaces.surfaces.iter().map(|s| (s.name.as_str(), s.slip)) {
        // Up to 95% of the fastest body speed this surface allows at full wheel speed.
        let top = config.robot.v_max * (1.0 - slip);
        let speeds = [0.25, 0.5, 0.75, 0.95].map(|f| f * top);
        let var: Vec<f64> = speeds
            .iter()
            .map(|&v| vibration_variance(&config, surface, v, 2.5))
            .collect();
        for w in var.windows(2) {
            assert!(
                w[1] > w[0],
                "{surface}: vibration variance {var:?} at speeds {speeds:?} is not increasing"
            );
        }
    }
}

#[test]
fn vibration_grows_strictly_with_roughness_alone() {
    // The same surface at 1×, 2×, 4× and 8× its roughness, everything else equal.
    let mut config = config();
    let base = config.surfaces.surfaces[0].clone();
    for k in [2.0, 4.0, 8.0] {
        let mut s = base.clone();
        s.name = format!("{}-x{k}", base.name);
        s.roughness_gd *= k;
        config.surfaces.surfaces.push(s);
    }
    let names: Vec<String> = std::iter::once(base.name.clone())
        .chain([2, 4, 8].map(|k| format!("{}-x{k}", base.name)))
        .collect();
    for v in [0.2, 0.5] {
        let var: Vec<f64> = names
            .iter()
            .map(|n| vibration_variance(&config, n, v, 10.0))
            .collect();
        for w in var.windows(2) {
            assert!(
                w[1] > w[0],
                "at {v} m/s, vibration {var:?} does not grow with roughness"
            );
        }
    }
}

#[test]
fn shipped_surfaces_vibrate_in_the_order_of_their_roughness() {
    let config = config();
    let mut surfaces: Vec<_> = config.surfaces.surfaces.iter().collect();
    surfaces.sort_by(|a, b| a.roughness_gd.total_cmp(&b.roughness_gd));
    let var: Vec<(String, f64)> = surfaces
        .iter()
        .map(|s| (s.name.clone(), vibration_variance(&config, &s.name, 0.2, 25.0)))
        .collect();
    for w in var.windows(2) {
        assert!(
            w[1].1 > w[0].1,
            "vibration at a body speed of 0.2 m/s not ordered by roughness: {var:?}"
        );
    }
}

/// (true distance, wheel-odometry distance) after cruising straight.
fn distances(config: &ConfigSet, surface: &str, v: f64, seconds: f64) -> (f64, f64) {
    let world = flat_world(surface, "");
    let mut s = sim(config, &world, 9);
    s.set_command(v, 0.0);
    let mut events = Vec::new();
    s.run_for(seconds, &mut events);
    let odom = events
        .iter()
        .rev()
        .find_map(|e| match e {
            SensorEvent::WheelOdometry(o) => Some(o.pose),
            _ => None,
        })
        .expect("wheel odometry readings");
    let truth = s.truth().pose;
    (truth.x.hypot(truth.y), odom.x.hypot(odom.y))
}

#[test]
fn wheel_odometry_is_accurate_on_concrete_and_overestimates_on_mud() {
    let config = config();
    let (truth, odom) = distances(&config, "concrete", 0.4, 20.0);
    assert!(truth > 7.0, "robot barely moved: {truth}");
    assert!(
        (odom - truth).abs() / truth < 0.01,
        "concrete: odometry {odom} vs true {truth}"
    );
    let (truth, odom) = distances(&config, "mud", 0.2, 20.0);
    assert!(
        odom > truth * 1.1,
        "mud: odometry {odom} should overestimate true {truth}"
    );
}

#[test]
fn deformable_ground_traps_a_fast_robot_but_not_a_slow_one() {
    let config = config();
    let world = flat_world("mud", "");
    let mut fast = sim(&config, &world, 1);
    fast.set_command(0.6, 0.0);
    fast.run_for(15.0, &mut Vec::new());
    assert!(
        fast.truth().stuck,
        "0.6 m/s through mud for 15 s should get stuck"
    );
    let mut slow = sim(&config, &world, 1);
    slow.set_command(0.2, 0.0);
    slow.run_for(15.0, &mut Vec::new());
    assert!(!slow.truth().stuck && slow.truth().pose.x > 1.5);
    let concrete = flat_world("concrete", "");
    let mut fine = sim(&config, &concrete, 1);
    fine.set_command(0.6, 0.0);
    fine.run_for(15.0, &mut Vec::new());
    assert!(!fine.truth().stuck);
}

#[test]
fn lidar_beam_returns_the_known_distance_to_an_obstacle() {
    let config = config();
    let world = flat_world(
        "concrete",
        "[[obstacle]]\nkind = \"circle\"\nx = 5.0\ny = 0.0\nradius = 0.5\nheight = 2.0\n\n[[obstacle]]\nkind = \"box\"\nx = 0.0\ny = 3.0\nlength = 2.0\nwidth = 1.0\nheight = 1.0\n",
    );
    let mut s = sim(&config, &world, 3);
    let mut events = Vec::new();
    s.run_for(0.2, &mut events);
    let scan = events
        .iter()
        .find_map(|e| match e {
            SensorEvent::Scan(s) => Some(s.clone()),
            _ => None,
        })
        .expect("a scan");
    assert_eq!(scan.ranges.len(), 360);
    let beam = |angle: f64| ((angle - scan.angle_min) / scan.angle_increment).round() as usize;
    let ahead = f64::from(scan.ranges[beam(0.0)]);
    assert!(
        (ahead - 4.5).abs() < 0.05,
        "beam ahead reads {ahead}, expected 4.5"
    );
    let left = f64::from(scan.ranges[beam(std::f64::consts::FRAC_PI_2)]);
    assert!((left - 2.5).abs() < 0.05, "beam left reads {left}, expected 2.5");
    let behind = f64::from(scan.ranges[beam(std::f64::consts::PI - 1e-9) % 360]);
    assert_eq!(behind, scan.range_max as f32 as f64, "nothing behind: no return");
}

#[test]
fn robot_never_drives_through_an_obstacle() {
    let config = config();
    let world = flat_world(
        "concrete",
        "[[obstacle]]\nkind = \"box\"\nx = 3.0\ny = 0.0\nlength = 0.4\nwidth = 3.0\nheight = 1.0\n",
    );
    let mut s = sim(&config, &world, 3);
    s.set_command(0.6, 0.0);
    s.run_for(10.0, &mut Vec::new());
    let t = s.truth();
    assert!(t.collisions >= 1, "the wall should have been hit");
    assert!(
        t.pose.x + config.robot.footprint.length / 2.0 <= 2.8 + 1e-6,
        "front of robot at {} went into the wall",
        t.pose.x + 0.495
    );
}

fn two_colour_world(extra: &str) -> (ConfigSet, World, GroundAppearance) {
    let mut config = config();
    config.surfaces.surfaces.truncate(2); // two surfaces: 0 = red ground, 1 = blue ground
    config.sim.surface_raster = 0.002; // boundaries sharper than a pixel's footprint
    let names: Vec<String> = config.surfaces.names().iter().map(|s| s.to_string()).collect();
    let text = format!(
        "name = \"two-colour\"\ndefault_surface = \"{}\"\nbounds = {{ min_x = -1.0, min_y = -3.0, max_x = 5.0, max_y = 3.0 }}\nstart = {{ x = 0.0, y = 0.0, theta_deg = 0.0 }}\n{}",
        names[0],
        extra.replace("SECOND", &names[1])
    );
    let wc: WorldConfig = parse_toml(&text, Path::new("two-colour.toml")).unwrap_or_else(|e| panic!("{e}"));
    let world = World::new(&config, &wc).unwrap_or_else(|e| panic!("{e}"));
    let look = GroundAppearance::from_looks(
        vec![
            SurfaceLook::solid([200, 30, 30]),
            SurfaceLook::solid([30, 30, 200]),
        ],
        1,
        1.0,
        0.1,
    );
    (config, world, look)
}

fn is_blue(p: &image::Rgb<u8>) -> bool {
    p.0[2] > p.0[0]
}

#[test]
fn rendered_boundary_row_matches_the_camera_model() {
    let (config, world, look) = two_colour_world(
        "[[region]]\nsurface = \"SECOND\"\npolygon = [[2.0, -3.0], [5.0, -3.0], [5.0, 3.0], [2.0, 3.0]]\n",
    );
    let model = CameraModel::from_config(&config.camera);
    let renderer = CameraRenderer::new(&model, 8.0, 25.0);
    let img = renderer.render(&Pose2::default(), &world, &look);
    let u = model.width / 2;
    // Rows from the bottom up: red (x < 2) until the boundary, blue beyond.
    let rendered = (0..model.height)
        .rev()
        .find(|&v| is_blue(img.get_pixel(u, v)))
        .expect("a blue row");
    let predicted = (0..model.height)
        .rev()
        .find(|&v| {
            model
                .pixel_to_ground(f64::from(u) + 0.5, f64::from(v) + 0.5)
                .is_some_and(|(x, _)| x >= 2.0)
        })
        .expect("boundary visible");
    assert!(
        rendered.abs_diff(predicted) <= 1,
        "rendered boundary row {rendered}, camera model says {predicted}"
    );
}

#[test]
fn centre_bottom_patch_shows_exactly_its_ground_footprint() {
    let config = config();
    let model = CameraModel::from_config(&config.camera);
    let n = config.perception.patch_size;
    let (u0, v0) = model.center_bottom_patch(n);
    let fp = model
        .ground_footprint(f64::from(u0), f64::from(v0), f64::from(u0 + n), f64::from(v0 + n))
        .expect("the patch sees ground");
    let poly = fp
        .iter()
        .map(|p| format!("[{}, {}]", p[0], p[1]))
        .collect::<Vec<_>>()
        .join(", ");
    let (_, world, look) =
        two_colour_world(&format!("[[region]]\nsurface = \"SECOND\"\npolygon = [{poly}]\n"));
    let renderer = CameraRenderer::new(&model, 8.0, 25.0);
    let img = renderer.render(&Pose2::default(), &world, &look);
    let mut inside_blue = 0;
    for v in v0..v0 + n {
        for u in u0..u0 + n {
            inside_blue += usize::from(is_blue(img.get_pixel(u, v)));
        }
    }
    let inside_fraction = inside_blue as f64 / f64::from(n * n);
    assert!(
        inside_fraction > 0.95,
        "only {inside_fraction} of the patch shows its footprint"
    );
    // A ring 3 px outside the patch shows the other surface.
    let ring: Vec<(u32, u32)> = (u0 - 3..u0 + n + 3)
        .flat_map(|u| [(u, v0 - 3)])
        .chain((v0 - 3..model.height).flat_map(|v| [(u0 - 3, v), (u0 + n + 2, v)]))
        .collect();
    let ring_blue = ring
        .iter()
        .filter(|&&(u, v)| is_blue(img.get_pixel(u, v)))
        .count();
    assert!(
        (ring_blue as f64) < 0.05 * ring.len() as f64,
        "{ring_blue} of {} ring pixels show the footprint's surface",
        ring.len()
    );
    // The footprint lies ahead of the robot's front bumper, centred on its axis.
    let centre_x = fp.iter().map(|p| p[0]).sum::<f64>() / 4.0;
    let centre_y = fp.iter().map(|p| p[1]).sum::<f64>() / 4.0;
    assert!(
        centre_x > config.robot.footprint.length / 2.0 && centre_y.abs() < 1e-9,
        "footprint centre ({centre_x}, {centre_y})"
    );
}

#[test]
fn shipped_worlds_render_with_their_photographs() {
    let config = config();
    let world = WorldConfig::load(&config.dir.join("scenarios/scenario-1.toml"), &config.surfaces)
        .unwrap_or_else(|e| panic!("{e}"));
    let s = Simulator::new(&config, &world, SimOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let img = s.render_camera();
    // The bottom half shows ground texture (varied pixels), the top rows sky.
    let bottom: std::collections::HashSet<_> = (240..480)
        .step_by(5)
        .flat_map(|v| (0..640).step_by(5).map(move |u| (u, v)))
        .map(|(u, v)| img.get_pixel(u, v).0)
        .collect();
    assert!(
        bottom.len() > 500,
        "ground looks flat: {} distinct colours",
        bottom.len()
    );
    let sky = img.get_pixel(320, 0).0;
    assert!(sky[2] > sky[0], "top of the frame should be sky, got {sky:?}");
}
