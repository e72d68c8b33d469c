//! The labels on simulated driving: they rank surfaces, see slip, and land on the right ground (the
//! simulator, a dev-dependency, is the independent truth).

use crate::labels::aligner::{Aligner, PatchCandidate, VelocityHistory};
use crate::labels::odometry_error::odometry_error;
use crate::labels::pca::principal_variances;
use crate::labels::vibration::{high_pass, high_pass_width};
use std::path::Path;
use terrapn_core::config::{parse_toml, ConfigSet, WorldConfig};
use terrapn_core::geometry::CameraModel;
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

fn config() -> ConfigSet {
    ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn world(default: &str, extra: &str) -> WorldConfig {
    let text = format!(
        "name = \"labels-{default}\"\ndefault_surface = \"{default}\"\nbounds = {{ min_x = -20.0, min_y = -20.0, max_x = 60.0, max_y = 20.0 }}\nstart = {{ x = 0.0, y = 0.0, theta_deg = 0.0 }}\n{extra}"
    );
    parse_toml(&text, Path::new("labels-world.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn drive(config: &ConfigSet, surface: &str, v: f64, seconds: f64) -> Vec<SensorEvent> {
    let mut sim = Simulator::new(
        config,
        &world(surface, ""),
        SimOptions {
            seed: 4,
            render_camera: false,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    sim.set_command(v, 0.0);
    let mut warmup = Vec::new();
    sim.run_for(3.0, &mut warmup);
    let mut events = Vec::new();
    sim.run_for(seconds, &mut events);
    events
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn sigma_pc1_ranks_the_trained_surfaces_by_roughness_at_every_speed() {
    let config = config();
    let mut trained: Vec<_> = config.surfaces.surfaces.iter().filter(|s| s.trained).collect();
    trained.sort_by(|a, b| a.roughness_gd.total_cmp(&b.roughness_gd));
    let window = config.labels.imu_window as usize;
    for v in [0.2, 0.4, 0.55] {
        let pc1: Vec<(String, f64)> = trained
            .iter()
            .map(|s| {
                let imu: Vec<[f64; 6]> = drive(&config, &s.name, v, 15.0)
                    .into_iter()
                    .filter_map(|e| match e {
                        SensorEvent::Imu(i) => Some([
                            i.accel[0], i.accel[1], i.accel[2], i.gyro[0], i.gyro[1], i.gyro[2],
                        ]),
                        _ => None,
                    })
                    .collect();
                // The labels' own σ_PC1: the vibration (high-passed stream), windowed.
                let width = high_pass_width(config.sensors.imu.rate_hz, config.labels.vibration_highpass_hz);
                let vibration = high_pass(&imu, width);
                (
                    s.name.clone(),
                    median(
                        vibration
                            .chunks_exact(window)
                            .map(|w| principal_variances(w).0)
                            .collect(),
                    ),
                )
            })
            .collect();
        for w in pc1.windows(2) {
            assert!(
                w[1].1 > w[0].1,
                "at {v} m/s, median σ_PC1 not in roughness order: {pc1:?}"
            );
        }
    }
}

/// Median |d_error| over label intervals while cruising.
fn median_distance_error(config: &ConfigSet, surface: &str) -> f64 {
    let events = drive(config, surface, 0.2, 12.0);
    let odom: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let SensorEvent::WheelOdometry(o) = e {
                Some(*o)
            } else {
                None
            }
        })
        .collect();
    let lidar: Vec<_> = events
        .iter()
        .filter_map(|e| {
            if let SensorEvent::LidarOdometry(l) = e {
                Some(*l)
            } else {
                None
            }
        })
        .collect();
    let step = (config.labels.odometry_window_s * 10.0).round() as usize; // lidar odometry at 10 Hz
    let at = |t: f64| {
        odom.iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .map(|o| o.pose)
            .expect("odom")
    };
    let errors: Vec<f64> = lidar
        .windows(step + 1)
        .step_by(step)
        .map(|w| {
            odometry_error((w[0].pose, w[step].pose), (at(w[0].t), at(w[step].t)))
                .0
                .abs()
        })
        .collect();
    median(errors)
}

#[test]
fn odometry_error_is_near_zero_on_concrete_and_large_on_mud() {
    let config = config();
    let concrete = median_distance_error(&config, "concrete");
    let mud = median_distance_error(&config, "mud");
    assert!(concrete < 0.005, "concrete |d_error| {concrete} m per interval");
    assert!(mud > 0.02, "mud |d_error| {mud} m per interval");
}

#[test]
fn a_patch_showing_grass_gets_labels_recorded_on_grass() {
    let config = config();
    let boundary = 4.0;
    let w = world("concrete", &format!("[[region]]\nsurface = \"grass\"\npolygon = [[{boundary}, -20.0], [60.0, -20.0], [60.0, 20.0], [{boundary}, 20.0]]\n"));
    let mut sim = Simulator::new(
        &config,
        &w,
        SimOptions {
            seed: 2,
            render_camera: false,
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let camera = CameraModel::from_config(&config.camera);
    let n = config.perception.patch_size;
    let (u0, v0) = camera.center_bottom_patch(n);
    let ground = camera
        .pixel_to_ground(f64::from(u0 + n / 2), f64::from(v0 + n / 2))
        .expect("patch sees ground");
    let grass = sim.world().surface_index("grass").expect("grass");
    let mut aligner = Aligner::new(
        &config.labels,
        config.sensors.imu.rate_hz,
        VelocityHistory {
            count: 25,
            period: 0.1,
        },
    );
    let mut truth_log: Vec<(f64, bool)> = Vec::new(); // (t, all four wheels on grass)
    let mut frame_time_on_grass = Vec::new();
    let mut labelled = Vec::new();
    let mut events = Vec::new();
    sim.set_command(0.4, 0.0);
    while sim.time() < 25.0 {
        sim.run_for(0.1, &mut events);
        let mut last_odom = None;
        for e in events.drain(..) {
            match e {
                SensorEvent::Imu(s) => aligner.push_imu(s),
                SensorEvent::WheelOdometry(o) => {
                    last_odom = Some(o);
                    aligner.push_odom(o);
                }
                SensorEvent::LidarOdometry(l) => aligner.push_lidar(l),
                _ => {}
            }
        }
        let t = sim.truth();
        truth_log.push((t.t, t.wheel_surfaces.iter().all(|&s| s == grass)));
        if let Some(o) = last_odom {
            let (gx, _) = t.pose.transform_point(ground.0, ground.1);
            let surface = if gx >= boundary { "grass" } else { "concrete" };
            frame_time_on_grass.push((
                surface == "grass",
                t.wheel_surfaces.iter().all(|&s| s == grass),
                (gx - boundary).abs(),
            ));
            aligner.add_patch(PatchCandidate {
                t: o.t,
                patch_rgb: Vec::new(),
                ground: o.pose.transform_point(ground.0, ground.1),
                surface: Some(surface.into()),
            });
        }
        labelled.extend(
            aligner
                .poll(sim.time())
                .into_iter()
                .map(|l| (l.candidate.surface, l.crossed_at, l.candidate.ground)),
        );
    }
    // The naive labelling (IMU at the frame's own time) would get grass patches wrong near the boundary:
    // the scenario must exercise that, or this test proves nothing.
    let naive_wrong = frame_time_on_grass
        .iter()
        .filter(|(patch_grass, robot_grass, _)| *patch_grass && !robot_grass)
        .count();
    assert!(
        naive_wrong >= 10,
        "only {naive_wrong} grass patches were seen from concrete"
    );
    let on_grass_at = |t: f64| {
        truth_log
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .is_some_and(|x| x.1)
    };
    let grass_patches: Vec<_> = labelled
        .iter()
        .filter(|(s, _, g)| s.as_deref() == Some("grass") && g.0 > boundary + 0.6)
        .collect();
    assert!(
        grass_patches.len() > 50,
        "{} grass patches labelled",
        grass_patches.len()
    );
    let right = grass_patches.iter().filter(|(_, tc, _)| on_grass_at(*tc)).count();
    assert_eq!(
        right,
        grass_patches.len(),
        "grass patches labelled while the robot was on concrete"
    );
}
