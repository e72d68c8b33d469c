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
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_costnet::CostModel;
use terrapn_sim::{SimOptions, Simulator};

#[derive(Debug, Serialize)]
pub struct SurfaceCost {
    pub trained: bool,
    pub roughness_gd: f64,
    pub median_cost: f32,
    pub p10_cost: f32,
    pub median_novelty_distance: f32,
    /// Share of the views at a novelty ratio ≤ 1 (familiar). A trained surface seen in a new place
    /// should be near the radius percentile (0.95); below it, the radius was fitted too tight.
    pub familiar_share: f32,
    /// Each view's novelty ratio, in view order (the columns of `--patches-png`).
    pub novelty_distances: Vec<f32>,
    /// Each view's cost (rad), in the same order.
    pub view_costs: Vec<f32>,
    /// Each view's novelty floor (rad; > 0: a novelty test, the prototypes' or the appearance
    /// mixture's, called it unfamiliar), in the same order.
    pub view_floors: Vec<f32>,
    /// Each view's felt-slip floor (rad; > 0: the memory of slip felt on ground that looks like it
    /// raised it), in the same order.
    pub view_felt_floors: Vec<f32>,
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

/// Share of novelty ratios ≤ 1; NaN for none (a model without novelty gives ratio 0: all familiar).
fn familiar_share(ratios: &[f32]) -> f32 {
    if ratios.is_empty() {
        return f32::NAN;
    }
    ratios.iter().filter(|&&r| r <= 1.0).count() as f32 / ratios.len() as f32
}

/// Centre-bottom patches of `views` camera frames over ground made only of `surface`.
pub fn surface_patches(config: &ConfigSet, surface: &str, views: usize) -> anyhow::Result<Vec<Vec<u8>>> {
    let n = config.perception.patch_size;
    let (camera, frames) = surface_frames(config, surface, views, &format!("only-{surface}"))?;
    let (u0, v0) = camera.center_bottom_patch(n);
    Ok(frames
        .iter()
        .map(|frame| {
            image::imageops::crop_imm(frame, u0, v0, n, n)
                .to_image()
                .into_raw()
        })
        .collect())
}

/// `views` camera frames over ground made only of `surface` (the training world's size, no
/// obstacles), in a world named `world_name`: the name seeds the ground's look, so another name
/// gives every photo tile and bump anew. Poses spread over the world, headings all round.
pub fn surface_frames(
    config: &ConfigSet,
    surface: &str,
    views: usize,
    world_name: &str,
) -> anyhow::Result<(CameraModel, Vec<image::RgbImage>)> {
    let mut world = WorldConfig::load(&ConfigSet::training_world(&config.dir), &config.surfaces)?;
    world.name = world_name.to_string();
    world.default_surface = surface.to_string();
    world.regions.clear();
    world.obstacles.clear();
    world.untrained.clear();
    let b = world.bounds;
    let mut camera = CameraModel::from_config(&config.camera);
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
        camera = sim.camera_model().clone();
        out.push(sim.render_camera());
    }
    Ok((camera, out))
}

/// The report, and the patches it scored (per surface, in `surfaces.toml` order) for the picture.
pub fn surface_costs(
    config: &ConfigSet,
    model: &CostModel,
    views: usize,
    v: f64,
) -> anyhow::Result<(SurfaceCosts, Vec<Vec<Vec<u8>>>)> {
    let history = vec![[v as f32, 0.0]; terrapn_costnet::VELOCITIES];
    let mut surfaces = BTreeMap::new();
    let mut scored = Vec::with_capacity(config.surfaces.surfaces.len());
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
                p10_cost: quantile(costs.clone(), 0.1),
                view_costs: costs,
                view_floors: features.novelty_floor.clone(),
                view_felt_floors: features.felt_slip_floor.clone(),
                median_novelty_distance: quantile(features.novelty_distance.clone(), 0.5),
                familiar_share: familiar_share(&features.novelty_distance),
                novelty_distances: features.novelty_distance,
            },
        );
        scored.push(patches);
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
    let report = SurfaceCosts {
        weights_version: model.version,
        v,
        surfaces,
        roughest_trained: roughest,
        roughest_trained_cost: rough_cost,
        untrained_at_least_roughest: ok,
    };
    Ok((report, scored))
}

/// White space between the patches of a sheet (px).
const GAP: u32 = 2;

/// One picture of square `n`×`n` RGB patches: a row per entry of `rows`, a column per patch, [`GAP`]
/// apart. A patch of the wrong length is left white rather than misread.
pub fn contact_sheet(rows: &[Vec<Vec<u8>>], n: u32) -> image::RgbImage {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let step = n + GAP;
    let mut sheet = image::RgbImage::from_pixel(
        (cols * step).max(1),
        (rows.len() as u32 * step).max(1),
        image::Rgb([255, 255, 255]),
    );
    for (r, row) in rows.iter().enumerate() {
        for (c, patch) in row.iter().enumerate() {
            let Some(img) = image::RgbImage::from_raw(n, n, patch.clone()) else {
                continue;
            };
            image::imageops::replace(
                &mut sheet,
                &img,
                i64::from(c as u32 * step),
                i64::from(r as u32 * step),
            );
        }
    }
    sheet
}

/// Width of the margin that names each row's surface in [`annotated_sheet`] (px).
const NAME_MARGIN: u32 = 88;

/// The contact sheet for a person: a margin naming each row's surface (and whether it was
/// trained), each view's cost (rad) in its corner, and a red frame round the views a novelty
/// test calls unfamiliar (a novelty floor above 0), so a cost can be read against what the network
/// was shown.
pub fn annotated_sheet(
    config: &ConfigSet,
    report: &SurfaceCosts,
    patches: &[Vec<Vec<u8>>],
    n: u32,
) -> image::RgbImage {
    use terrapn_core::draw;
    let grid = contact_sheet(patches, n);
    let mut img = image::RgbImage::from_pixel(
        grid.width() + NAME_MARGIN,
        grid.height(),
        image::Rgb([255, 255, 255]),
    );
    image::imageops::replace(&mut img, &grid, i64::from(NAME_MARGIN), 0);
    let step = i64::from(n + GAP);
    for (r, surface) in config.surfaces.surfaces.iter().enumerate() {
        let y = r as i64 * step;
        draw::text(&mut img, 2, y + 4, &surface.name, image::Rgb([0, 0, 0]), 1);
        if !surface.trained {
            draw::text(&mut img, 2, y + 16, "untrained", image::Rgb([160, 0, 0]), 1);
        }
        let Some(figures) = report.surfaces.get(&surface.name) else {
            continue;
        };
        for (k, (cost, floor)) in figures.view_costs.iter().zip(&figures.view_floors).enumerate() {
            let x = i64::from(NAME_MARGIN) + k as i64 * step;
            draw::label(&mut img, x, y + i64::from(n) - 12, &format!("{cost:.2}"), 1);
            if *floor > 0.0 {
                frame_unfamiliar(&mut img, x, y, n);
            }
        }
    }
    img
}

/// The red frame round an n×n patch at (x, y) that a novelty test put a floor on.
pub fn frame_unfamiliar(img: &mut image::RgbImage, x: i64, y: i64, n: u32) {
    terrapn_core::draw::rect_outline(img, x, y, i64::from(n), i64::from(n), image::Rgb([230, 0, 0]));
}

pub fn run(config_dir: &Path, args: SurfaceCostsArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let model = terrapn_robot::load_verified(&config, &args.weights)?;
    let (report, patches) = surface_costs(&config, &model, args.views, args.v)?;
    if let Some(path) = &args.patches_png {
        annotated_sheet(&config, &report, &patches, config.perception.patch_size)
            .save(path)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_sheet_puts_each_patch_in_its_row_and_column_with_white_gaps() {
        // Two surfaces of 2×2 patches, each patch one flat colour: (row r, column c) → [r, c, 7].
        let flat = |r: u8, c: u8| [r, c, 7].repeat(4);
        let rows = vec![vec![flat(0, 0), flat(0, 1), flat(0, 2)], vec![flat(1, 0)]];
        let sheet = contact_sheet(&rows, 2);
        // Columns and rows 2 + 2 px apart: 3 × 4 wide, 2 × 4 high.
        assert_eq!(sheet.dimensions(), (12, 8));
        for (r, row) in rows.iter().enumerate() {
            for c in 0..row.len() {
                let (x, y) = (c as u32 * 4, r as u32 * 4);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    assert_eq!(sheet.get_pixel(x + dx, y + dy).0, [r as u8, c as u8, 7]);
                }
                assert_eq!(
                    sheet.get_pixel(x + 2, y).0,
                    [255, 255, 255],
                    "gap right of ({r}, {c})"
                );
            }
        }
        // Row 1 has one patch: the rest of it stays white.
        assert_eq!(sheet.get_pixel(4, 4).0, [255, 255, 255]);
    }

    #[test]
    fn a_patch_of_the_wrong_length_is_left_white() {
        let sheet = contact_sheet(&[vec![vec![0u8; 5]]], 2);
        assert_eq!(sheet.get_pixel(0, 0).0, [255, 255, 255]);
    }

    /// The shipped surfaces, one flat grey view each; the first surface's view novel (ratio 2), the
    /// rest familiar (0.5): only the first gets the red frame, and every row sits right of the names.
    #[test]
    fn unfamiliar_views_are_framed_red_beside_their_surfaces_name() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = ConfigSet::load(&dir).expect("config");
        let n = config.perception.patch_size;
        let surfaces: BTreeMap<String, SurfaceCost> = config
            .surfaces
            .surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let ratio = if i == 0 { 2.0 } else { 0.5 };
                let figures = SurfaceCost {
                    trained: s.trained,
                    roughness_gd: s.roughness_gd,
                    median_cost: 0.5,
                    p10_cost: 0.5,
                    median_novelty_distance: ratio,
                    familiar_share: familiar_share(&[ratio]),
                    novelty_distances: vec![ratio],
                    view_costs: vec![0.5],
                    view_floors: vec![if ratio > 1.0 { 0.8 } else { 0.0 }],
                    view_felt_floors: vec![0.0],
                };
                (s.name.clone(), figures)
            })
            .collect();
        let report = SurfaceCosts {
            weights_version: 1,
            v: 0.4,
            surfaces,
            roughest_trained: String::new(),
            roughest_trained_cost: 0.0,
            untrained_at_least_roughest: true,
        };
        let rows: Vec<Vec<Vec<u8>>> = config
            .surfaces
            .surfaces
            .iter()
            .map(|_| vec![vec![128u8; (n * n * 3) as usize]])
            .collect();
        let img = annotated_sheet(&config, &report, &rows, n);
        assert_eq!(img.width(), NAME_MARGIN + n + 2);
        assert_eq!(
            img.get_pixel(NAME_MARGIN, 0).0,
            [230, 0, 0],
            "the novel view's frame"
        );
        assert_eq!(
            img.get_pixel(NAME_MARGIN, n + 2).0,
            [128, 128, 128],
            "a familiar view's corner"
        );
        assert_eq!(
            img.get_pixel(NAME_MARGIN + n / 2, n / 2).0,
            [128, 128, 128],
            "the patch itself"
        );
    }

    #[test]
    fn familiar_means_a_ratio_of_at_most_one() {
        assert_eq!(familiar_share(&[0.5, 1.0, 1.2, 2.0]), 0.5);
        assert!(familiar_share(&[]).is_nan());
    }
}
