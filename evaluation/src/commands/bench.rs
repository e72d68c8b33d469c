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
use terrapn_core::stats::quantile;
use terrapn_evaluation::costmap_fidelity::{Fidelity, FidelityOptions, TruthImage};
use terrapn_evaluation::layouts::generate::{generate, GeneratorSettings};
use terrapn_evaluation::oracle;
use terrapn_robot::CameraGround;
use terrapn_robot::{weak_seg, CostMapper, Sampling};
use terrapn_robot::{DwaParams, Goal, Method};
use terrapn_robot::{NavInputs, Navigator};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

struct Frame {
    image: image::RgbImage,
    points: Vec<(f64, f64)>,
    goal: Goal,
    v: f64,
    omega: f64,
    truth: TruthImage,
}

/// The worlds the frames come from: scenarios 1–5, or `layouts` generated ones (drawn from
/// `layout_seed`), so the maps' fidelity can be measured on ground nobody tuned anything to.
fn worlds(config: &ConfigSet, args: &BenchArgs) -> anyhow::Result<Vec<WorldConfig>> {
    if args.layouts == 0 {
        return terrapn_core::config::ConfigSet::shipped_worlds(&config.dir)
            .into_iter()
            .skip(1)
            .map(|path| Ok(WorldConfig::load(&path, &config.surfaces)?))
            .collect();
    }
    let settings = GeneratorSettings::for_robot(config);
    (0..args.layouts)
        .map(|i| Ok(generate(args.layout_seed, i, &settings)?.world))
        .collect()
}

fn frames(
    config: &ConfigSet,
    worlds: &[WorldConfig],
    per_world: usize,
    fidelity: &FidelityOptions,
) -> anyhow::Result<Vec<Frame>> {
    let mut out = Vec::new();
    let camera = terrapn_core::geometry::CameraModel::from_config(&config.camera);
    for world in worlds {
        let goal = world
            .goal
            .map_or((world.start.x + 10.0, world.start.y), |g| (g.x, g.y));
        let mut sim = Simulator::new(
            config,
            world,
            SimOptions {
                seed: 3,
                render_camera: false,
                ..Default::default()
            },
        )?;
        let true_costs = oracle::surface_costs(&sim.world().surfaces);
        let mut events = Vec::new();
        let mut scan: Option<LaserScan> = None;
        for k in 0..per_world {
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
                    point: None,
                },
                v: truth.v,
                omega: truth.omega,
                truth: TruthImage::new(&camera, sim.world(), &truth.pose, &true_costs, fidelity),
            });
        }
    }
    Ok(out)
}

/// Every timing of the bench, one entry per timed repeat of a frame (ms), and the maps' fidelity.
#[derive(Default)]
struct Measured {
    seg: Vec<f64>,
    uni: Vec<f64>,
    non: Vec<f64>,
    dwa: Vec<f64>,
    cycle: Vec<f64>,
    n_uni: Vec<f64>,
    n_non: Vec<f64>,
    /// The stages of one cycle, in the order the robot runs them.
    stages: Vec<(&'static str, Vec<f64>)>,
    fid_uni: Fidelity,
    fid_non: Fidelity,
}

impl Measured {
    fn stage(&mut self, name: &'static str, ms: f64) {
        match self.stages.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(ms),
            None => self.stages.push((name, vec![ms])),
        }
    }
}

/// What the timed loop needs beside the frames.
struct Bench<'a> {
    config: &'a ConfigSet,
    model: Arc<terrapn_costnet::CostModel>,
    mapper: CostMapper,
    params: DwaParams,
    camera: terrapn_core::geometry::CameraModel,
    fidelity: FidelityOptions,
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
    let worlds = worlds(&config, &args)?;
    let source = if args.layouts == 0 {
        "scenarios 1–5".to_string()
    } else {
        format!("{} generated layouts (seed {})", args.layouts, args.layout_seed)
    };
    eprintln!(
        "rendering {} frames from {source} ...",
        worlds.len() * args.frames_per_scenario
    );
    let bench = Bench {
        config: &config,
        model,
        mapper: CostMapper::from_config(&config.perception),
        params: DwaParams::new(&config.robot, &config.navigation),
        camera: terrapn_core::geometry::CameraModel::from_config(&config.camera),
        fidelity: FidelityOptions::default(),
    };
    let frames = frames(&config, &worlds, args.frames_per_scenario, &bench.fidelity)?;
    let mut m = measure(&bench, &frames);
    report(&args, &bench, &frames, &mut m)
}

/// Time every frame: segmentation alone, both maps whole, the planning step and the whole cycle,
/// and each stage of the cycle on its own.
fn measure(b: &Bench, frames: &[Frame]) -> Measured {
    let planner = PlanningStep::new(b);
    let mut out = Measured::default();
    for (i, f) in frames.iter().enumerate() {
        // Warm-up on the first frame is not counted.
        let repeats = if i == 0 { 1 } else { 3 };
        for r in 0..repeats {
            measure_frame(b, &planner, (i, f), (i > 0).then_some(&mut out), r == 0);
        }
    }
    out
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// One frame's cycle, each part timed: segmentation, both samplings' maps, the planning step, and
/// map-then-plan as one. Into `out` unless it is the warm-up; patch counts and fidelity on the
/// first repeat only.
fn measure_frame(
    b: &Bench,
    planner: &PlanningStep,
    (i, f): (usize, &Frame),
    out: Option<&mut Measured>,
    first: bool,
) {
    let history = vec![[0.4f32, 0.0]; terrapn_costnet::VELOCITIES];
    let t = Instant::now();
    std::hint::black_box(weak_seg::segment(&f.image, &b.mapper.seg));
    let seg_ms = ms(t);
    let t = Instant::now();
    let u = b
        .mapper
        .build(&f.image, Sampling::Uniform, Some(b.model.clone()), &history);
    let uni_ms = ms(t);
    let t = Instant::now();
    let m = b
        .mapper
        .build(&f.image, Sampling::NonUniform, Some(b.model.clone()), &history);
    let non_ms = ms(t);
    let t = Instant::now();
    planner.plan(&m, (i, f), None);
    let dwa_ms = ms(t);
    // The cycle as the robot runs it, timed as one: map then plan.
    let t = Instant::now();
    let map = b
        .mapper
        .build(&f.image, Sampling::NonUniform, Some(b.model.clone()), &history);
    planner.plan(&map, (i, f), None);
    let cycle_ms = ms(t);
    let Some(out) = out else {
        return;
    };
    out.seg.push(seg_ms);
    out.uni.push(uni_ms);
    out.non.push(non_ms);
    out.dwa.push(dwa_ms);
    out.cycle.push(cycle_ms);
    out.stage("segmentation", m.timings.segmentation_ms);
    out.stage("patch sampling and extraction", m.timings.extract_ms);
    out.stage("inference", m.timings.inference_ms);
    planner.plan(&m, (i, f), Some(out));
    if first {
        out.n_uni.push(u.boxes.len() as f64);
        out.n_non.push(m.boxes.len() as f64);
        out.fid_uni.add(&u, &f.truth, b.fidelity.tolerance);
        out.fid_non.add(&m, &f.truth, b.fidelity.tolerance);
    }
}

/// The planning step as the robot runs it: fuse the view into the rolling map, the global layer over
/// it, the critics over every candidate; each stage timed on its own too when asked.
struct PlanningStep<'a> {
    b: &'a Bench<'a>,
    navigator: RefCell<Navigator>,
    levels: Vec<f64>,
}

impl<'a> PlanningStep<'a> {
    fn new(b: &'a Bench<'a>) -> Self {
        let levels: Vec<f64> = if b.params.velocity_conditioned {
            (0..=4).map(|k| b.params.v_max * f64::from(k) / 4.0).collect()
        } else {
            Vec::new()
        };
        let navigator = RefCell::new(Navigator::new(
            &b.config.navigation.rolling_map,
            b.params.clone(),
            terrapn_core::geometry::Pose2::default(),
            true,
        ));
        Self { b, navigator, levels }
    }

    fn plan(&self, map: &terrapn_robot::CostMap, (i, f): (usize, &Frame), stages: Option<&mut Measured>) {
        let ground = CameraGround::new(map, &self.b.camera, &self.levels);
        let mut nav = self.navigator.borrow_mut();
        let origin = terrapn_core::geometry::Pose2::default();
        let inputs = NavInputs {
            t: i as f64,
            method: Method::Terrapn,
            pose: origin,
            v: f.v,
            omega: f.omega,
            goal: goal_point(&f.goal),
            points: &f.points,
            view: Some(&ground),
        };
        let t = Instant::now();
        nav.observe(&origin, &ground, &self.b.camera, f.v, i as f64);
        let fuse_ms = ms(t);
        let layer_ms = stages.is_some().then(|| {
            let t = Instant::now();
            std::hint::black_box(nav.layer(&inputs));
            ms(t)
        });
        let t = Instant::now();
        std::hint::black_box(nav.plan(&inputs));
        let plan_ms = ms(t);
        if let (Some(s), Some(layer_ms)) = (stages, layer_ms) {
            s.stage("rolling map (fuse the view)", fuse_ms);
            s.stage("global layer", layer_ms);
            s.stage("critics (plan − global layer)", (plan_ms - layer_ms).max(0.0));
        }
    }
}

fn report(args: &BenchArgs, b: &Bench, frames: &[Frame], m: &mut Measured) -> anyhow::Result<()> {
    let stages: Vec<serde_json::Value> = m
        .stages
        .iter()
        .map(|(name, v)| {
            serde_json::json!({"stage": name, "median_ms": median(&mut v.clone()), "p99_ms": quantile(v, 0.99)})
        })
        .collect();
    let report = serde_json::json!({
        "frames": frames.len(),
        "layouts": args.layouts,
        "layout_seed": (args.layouts > 0).then_some(args.layout_seed),
        "weights": args.weights.as_ref().map_or("untrained (seeded)".to_string(), |p| p.display().to_string()),
        "weak_seg_ms": median(&mut m.seg),
        "uniform_ms": median(&mut m.uni),
        "nonuniform_ms": median(&mut m.non),
        "patches_uniform": median(&mut m.n_uni),
        "patches_nonuniform": median(&mut m.n_non),
        "dwa_ms": median(&mut m.dwa),
        "dwa_p99_ms": quantile(&m.dwa, 0.99),
        "cycle_ms": median(&mut m.cycle),
        "cycle_p99_ms": quantile(&m.cycle, 0.99),
        "stages": stages,
        "velocity_conditioned": b.params.velocity_conditioned,
        "costmap_mae_uniform": m.fid_uni.mae(),
        "costmap_mae_nonuniform": m.fid_non.mae(),
        "boundary_error_uniform": m.fid_uni.boundary_error(),
        "boundary_error_nonuniform": m.fid_non.boundary_error(),
        "fidelity_pixels": m.fid_uni.pixels,
        "fidelity_boundary_pixels": m.fid_uni.boundary_pixels,
    });
    let ratio = report["nonuniform_ms"].as_f64().unwrap_or(f64::NAN)
        / report["uniform_ms"].as_f64().unwrap_or(f64::NAN);
    if args.json {
        println!("{report}");
        return Ok(());
    }
    println!(
        "{}\nnonuniform / uniform = {ratio:.3}",
        serde_json::to_string_pretty(&report)?
    );
    println!("\n{:<34} {:>10} {:>10}", "stage", "median ms", "p99 ms");
    for (name, v) in &m.stages {
        println!(
            "{name:<34} {:>10.2} {:>10.2}",
            median(&mut v.clone()),
            quantile(v, 0.99)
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
