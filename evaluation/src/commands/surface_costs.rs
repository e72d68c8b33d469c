//! `surface-costs`: how a set of weights sees each surface of `surfaces.toml`, trained or not.
//!
//! For every surface, a world made only of it (the training world's size, no obstacles) is rendered
//! from `--views` poses; the centre-bottom patch of each view is scored at a constant velocity
//! history. The property we want (and the end-to-end test checks): every untrained surface costs at
//! least as much as the roughest trained one.

use crate::cli::SurfaceCostsArgs;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::Pose2;
use terrapn_costnet::CostModel;
use terrapn_sim::{SimOptions, Simulator};

#[derive(Debug, Serialize)]
pub struct SurfaceCost {
    pub trained: bool,
    pub roughness_gd: f64,
    pub median_cost: f32,
    pub p10_cost: f32,
    pub median_novelty_distance: f32,
}

#[derive(Debug, Serialize)]
pub struct SurfaceCosts {
    pub weights_version: u64,
    pub v: f64,
    pub surfaces: BTreeMap<String, SurfaceCost>,
    /// The trained surface of highest roughness, and its median cost.
    pub roughest_trained: String,
    pub roughest_trained_cost: f32,
    /// Every untrained surface's median cost ≥ the roughest trained surface's median cost.
    pub untrained_at_least_roughest: bool,
}

fn quantile(mut v: Vec<f32>, q: f64) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Centre-bottom patches of `views` camera frames over ground made only of `surface`.
pub fn surface_patches(config: &ConfigSet, surface: &str, views: usize) -> anyhow::Result<Vec<Vec<u8>>> {
    let mut world = WorldConfig::load(&ConfigSet::training_world(&config.dir), &config.surfaces)?;
    world.name = format!("only-{surface}");
    world.default_surface = surface.to_string();
    world.regions.clear();
    world.obstacles.clear();
    world.untrained.clear();
    let n = config.perception.patch_size;
    let b = world.bounds;
    let mut out = Vec::with_capacity(views);
    for k in 0..views {
        let f = (k as f64 + 0.5) / views as f64;
        let start = Pose2::new(
            b.min_x + b.width() * (0.2 + 0.6 * f),
            b.min_y + b.height() * (0.3 + 0.4 * ((k * 7) % views) as f64 / views as f64),
            std::f64::consts::TAU * f,
        );
        let sim = Simulator::new(
            config,
            &world,
            SimOptions {
                seed: k as u64,
                render_camera: true,
                start: Some(start),
                jitter_start: false,
            },
        )?;
        let (u0, v0) = sim.camera_model().center_bottom_patch(n);
        let frame = sim.render_camera();
        out.push(
            image::imageops::crop_imm(&frame, u0, v0, n, n)
                .to_image()
                .into_raw(),
        );
    }
    Ok(out)
}

pub fn surface_costs(
    config: &ConfigSet,
    model: &CostModel,
    views: usize,
    v: f64,
) -> anyhow::Result<SurfaceCosts> {
    let history = vec![[v as f32, 0.0]; terrapn_costnet::VELOCITIES];
    let mut surfaces = BTreeMap::new();
    for s in &config.surfaces.surfaces {
        let patches = surface_patches(config, &s.name, views)?;
        let refs: Vec<&[u8]> = patches.iter().map(Vec::as_slice).collect();
        let features = model.features(&refs);
        let costs = model.costs(&features, &history);
        surfaces.insert(
            s.name.clone(),
            SurfaceCost {
                trained: s.trained,
                roughness_gd: s.roughness_gd,
                median_cost: quantile(costs.clone(), 0.5),
                p10_cost: quantile(costs, 0.1),
                median_novelty_distance: quantile(features.novelty_distance.clone(), 0.5),
            },
        );
    }
    let (roughest, rough_cost) = surfaces
        .iter()
        .filter(|(_, c)| c.trained)
        .max_by(|a, b| a.1.roughness_gd.total_cmp(&b.1.roughness_gd))
        .map_or((String::new(), 0.0), |(n, c)| (n.clone(), c.median_cost));
    let ok = surfaces
        .values()
        .filter(|c| !c.trained)
        .all(|c| c.median_cost >= rough_cost);
    Ok(SurfaceCosts {
        weights_version: model.version,
        v,
        surfaces,
        roughest_trained: roughest,
        roughest_trained_cost: rough_cost,
        untrained_at_least_roughest: ok,
    })
}

pub fn run(config_dir: &Path, args: SurfaceCostsArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let model = terrapn_onboard::runtime::load_verified(&config, &args.weights)?;
    let report = surface_costs(&config, &model, args.views, args.v)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
