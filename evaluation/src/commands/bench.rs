//! `bench`: perception and planning timings on simulated frames from the five scenarios.
//!
//! For each frame (the robot drives toward the goal with a gentle weave, a frame every 0.5 s): weak
//! segmentation alone, the whole uniform map, the whole non-uniform map (segmentation included),
//! TerraPN's DWA on that map and the frame's scan, and the whole cycle (non-uniform map + DWA).
//! Each is timed `repeats` times per frame; the figures are medians over all of them.
//!
//! On the same frames, both maps are scored against the simulator's true surface under every pixel
//! ([`costmap_fidelity`]): `costmap_mae_*` and `boundary_error_*`. They mean something only with
//! trained `--weights`.

use super::median;
use crate::cli::BenchArgs;
use std::cell::RefCell;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::normalize_angle;
use terrapn_core::sensors::LaserScan;
use terrapn_evaluation::costmap_fidelity::{Fidelity, FidelityOptions, TruthImage};
use terrapn_evaluation::oracle;
use terrapn_onboard::costmap::{weak_seg, CostMapper, Sampling};
use terrapn_onboard::navigation::dwa::{DwaParams, Goal, Method};
use terrapn_onboard::navigation::ground::CameraGround;
use terrapn_onboard::navigation::navigator::{NavInputs, Navigator};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

struct Frame {
    image: image::RgbImage,
    points: Vec<(f64, f64)>,
    goal: Goal,
    v: f64,
    omega: f64,
    truth: TruthImage,
}

fn frames(config: &ConfigSet, per_scenario: usize, fidelity: &FidelityOptions) -> anyhow::Result<Vec<Frame>> {
    let mut out = Vec::new();
    let camera = terrapn_core::geometry::CameraModel::from_config(&config.camera);
    for path in terrapn_core::config::ConfigSet::shipped_worlds(&config.dir)
        .into_iter()
        .skip(1)
    {
        let world = WorldConfig::load(&path, &config.surfaces)?;
        let goal = world
            .goal
            .map_or((world.start.x + 10.0, world.start.y), |g| (g.x, g.y));
        let mut sim = Simulator::new(
            config,
            &world,
            SimOptions {
                seed: 3,
                render_camera: false,
                ..Default::default()
            },
        )?;
        let true_costs = oracle::surface_costs(&sim.world().surfaces);
        let mut events = Vec::new();
        let mut scan: Option<LaserScan> = None;
        for k in 0..per_scenario {
            let pose = sim.truth().pose;
            let dir = normalize_angle((goal.1 - pose.y).atan2(goal.0 - pose.x) - pose.theta);
            let w = (0.8 * dir + 0.3 * (k as f64 * 0.7).sin()).clamp(-0.8, 0.8);
            sim.set_command(0.5, w);
            sim.run_for(0.5, &mut events);
            for e in events.drain(..) {
                if let SensorEvent::Scan(s) = e {
                    scan = Some(s);
                }
            }
            let truth = *sim.truth();
            out.push(Frame {
                image: sim.render_camera(),
                points: scan.as_ref().map(|s| s.points().collect()).unwrap_or_default(),
                goal: Goal {
                    direction: normalize_angle(
                        (goal.1 - truth.pose.y).atan2(goal.0 - truth.pose.x) - truth.pose.theta,
                    ),
                    distance: truth.pose.distance_to(goal.0, goal.1),
                },
                v: truth.v,
                omega: truth.omega,
                truth: TruthImage::new(&camera, sim.world(), &truth.pose, &true_costs, fidelity),
            });
        }
    }
    Ok(out)
}

pub fn run(config_dir: &Path, args: BenchArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let model = match super::drive::load_model(&config, args.weights.as_deref())? {
        Some(m) => m,
        // Timings do not depend on the weights' values: a seeded untrained network of the same shape.
        None => Arc::new(terrapn_costnet::CostModel::from_body(
            &terrapn_costnet::examples::costnet_body(1, 1),
        )?),
    };
    eprintln!(
        "rendering {} frames from scenarios 1–5 ...",
        5 * args.frames_per_scenario
    );
    let fidelity_opts = FidelityOptions::default();
    let frames = frames(&config, args.frames_per_scenario, &fidelity_opts)?;
    let (mut fid_uni, mut fid_non) = (Fidelity::default(), Fidelity::default());
    let mapper = CostMapper::from_config(&config.perception);
    let params = DwaParams::new(&config.robot, &config.navigation);
    let camera = terrapn_core::geometry::CameraModel::from_config(&config.camera);
    let history = vec![[0.4f32, 0.0]; terrapn_costnet::VELOCITIES];
    let levels: Vec<f64> = if params.velocity_conditioned {
        (0..=4).map(|k| params.v_max * f64::from(k) / 4.0).collect()
    } else {
        Vec::new()
    };
    let navigator = RefCell::new(Navigator::new(
        &config.navigation.rolling_map,
        params.clone(),
        terrapn_core::geometry::Pose2::default(),
        true,
    ));
    let (mut seg, mut uni, mut non, mut dwa, mut cycle) = (vec![], vec![], vec![], vec![], vec![]);
    let (mut n_uni, mut n_non) = (vec![], vec![]);
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    for (i, f) in frames.iter().enumerate() {
        // Warm-up on the first frame is not counted.
        let repeats = if i == 0 { 1 } else { 3 };
        for r in 0..repeats {
            let t = Instant::now();
            let s = weak_seg::segment(&f.image, &mapper.seg);
            let seg_ms = ms(t);
            std::hint::black_box(&s);
            let t = Instant::now();
            let u = mapper.build(&f.image, Sampling::Uniform, Some(model.clone()), &history);
            let uni_ms = ms(t);
            let t = Instant::now();
            let m = mapper.build(&f.image, Sampling::NonUniform, Some(model.clone()), &history);
            let non_ms = ms(t);
            // The planning step as the robot runs it: fuse the view into the rolling map, the global
            // layer over it, the critics over every candidate.
            let plan = |map: &terrapn_onboard::costmap::CostMap| {
                let ground = CameraGround::new(map, &camera, &levels);
                let mut nav = navigator.borrow_mut();
                let origin = terrapn_core::geometry::Pose2::default();
                nav.observe(&origin, &ground, &camera, f.v, i as f64);
                let c = nav.plan(&NavInputs {
                    t: i as f64,
                    method: Method::Terrapn,
                    pose: origin,
                    v: f.v,
                    omega: f.omega,
                    goal: goal_point(&f.goal),
                    points: &f.points,
                    view: Some(&ground),
                });
                std::hint::black_box(c);
            };
            let t = Instant::now();
            plan(&m);
            let dwa_ms = ms(t);
            // The cycle as the robot runs it, timed as one: map then plan.
            let t = Instant::now();
            plan(&mapper.build(&f.image, Sampling::NonUniform, Some(model.clone()), &history));
            let cycle_ms = ms(t);
            if i > 0 {
                seg.push(seg_ms);
                uni.push(uni_ms);
                non.push(non_ms);
                dwa.push(dwa_ms);
                cycle.push(cycle_ms);
                if r == 0 {
                    n_uni.push(u.boxes.len() as f64);
                    n_non.push(m.boxes.len() as f64);
                    fid_uni.add(&u, &f.truth, fidelity_opts.tolerance);
                    fid_non.add(&m, &f.truth, fidelity_opts.tolerance);
                }
            }
        }
    }
    let report = serde_json::json!({
        "frames": frames.len(),
        "weights": args.weights.as_ref().map_or("untrained (seeded)".to_string(), |p| p.display().to_string()),
        "weak_seg_ms": median(&mut seg),
        "uniform_ms": median(&mut uni),
        "nonuniform_ms": median(&mut non),
        "patches_uniform": median(&mut n_uni),
        "patches_nonuniform": median(&mut n_non),
        "dwa_ms": median(&mut dwa),
        "cycle_ms": median(&mut cycle),
        "velocity_conditioned": params.velocity_conditioned,
        "costmap_mae_uniform": fid_uni.mae(),
        "costmap_mae_nonuniform": fid_non.mae(),
        "boundary_error_uniform": fid_uni.boundary_error(),
        "boundary_error_nonuniform": fid_non.boundary_error(),
        "fidelity_pixels": fid_uni.pixels,
        "fidelity_boundary_pixels": fid_uni.boundary_pixels,
    });
    let ratio = report["nonuniform_ms"].as_f64().unwrap_or(f64::NAN)
        / report["uniform_ms"].as_f64().unwrap_or(f64::NAN);
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{}\nnonuniform / uniform = {ratio:.3}",
            serde_json::to_string_pretty(&report)?
        );
    }
    Ok(())
}

/// A robot-frame goal as a point (a goal given by direction only lies 100 m that way).
fn goal_point(goal: &Goal) -> (f64, f64) {
    let d = if goal.distance.is_finite() {
        goal.distance
    } else {
        100.0
    };
    (d * goal.direction.cos(), d * goal.direction.sin())
}
