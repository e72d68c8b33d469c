//! `novelty`: does a set of weights price unseen ground high, at every distance the camera sees it?
//!
//! For every surface of `surfaces.toml` a world made only of it is rendered from `--views` poses,
//! under a world name the training never used (so every photo tile and bump is new), and from each
//! frame a patch is cut straight ahead at ground distances in three bands (1–3, 3–6, 6–10 m from the
//! robot's origin). Per band it reports:
//! - `auroc`: how well each novelty test tells untrained surfaces (positives) from trained ones:
//!   the appearance mixture's NLL and the cost network's prototype ratio, side by side;
//! - `ordered_share`: the share of (view, distance, speed) where every untrained surface costs more
//!   than every trained one, for the network alone, with each test's floor, and as shipped (both);
//! - per surface, the median cost at each speed and the share of views each test calls familiar.
//!
//! And per trained surface the largest gap between the medians of two bands (`band_spread`): one
//! ground should cost the same at every distance.
//!
//! `--fit-samples F` fits a fresh appearance mixture on a samples file (`trainer.toml`'s settings,
//! `--components` to try another size) in place of what the weights carry, so mixtures can be
//! compared on one network without training it again (a neighbour model the weights carry stays, and
//! its floor stays in the `shipped` pricing); and, for comparison, a reconstruction model
//! ([`terrapn_evaluation::linear_autoencoder`]) on the same patches, with the same k-sigma
//! threshold and floor (`reconstruction` in the report).

use super::novelty_patches;
use super::surface_costs::{frame_unfamiliar, surface_frames};
use crate::cli::NoveltyArgs;
use rand::SeedableRng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_core::stats::auroc;
use terrapn_costnet::appearance::{self, appearance_features, AppearanceFit, AppearanceModel};
use terrapn_costnet::{CostModel, APPEARANCE_FEATURES, PATCH, VELOCITIES};
use terrapn_evaluation::linear_autoencoder::{downsampled, LinearAutoencoder};
use terrapn_protocol::samples_file::read_samples_file;

/// The camera's distance bands (m, robot frame, ground straight ahead).
pub const BANDS: [[f64; 2]; 3] = [[1.0, 3.0], [3.0, 6.0], [6.0, 10.0]];
/// Distances a patch is cut at, two per band.
const DISTANCES: [f64; 6] = [1.2, 2.4, 3.6, 5.0, 6.8, 9.0];

/// One cut patch: its band, its slot (see [`Scored::slot`]) and its RGB pixels.
pub type BandedPatch = (usize, usize, Vec<u8>);

/// One patch, scored.
struct Scored {
    band: usize,
    /// Index of (view, distance) shared by every surface: the same pose and distance.
    slot: usize,
    appearance_nll: f32,
    /// Mean distance to the nearest reference patches in appearance (0 without a neighbour model).
    appearance_distance: f32,
    prototype_ratio: f32,
    appearance_floor: f32,
    neighbours_floor: f32,
    prototype_floor: f32,
    /// The reconstruction model's error and floor (0 without one).
    reconstruction_error: f64,
    reconstruction_floor: f32,
    /// The network's cost without any floor, per speed.
    network: Vec<f32>,
}

#[derive(Debug, Serialize)]
pub struct SurfaceBand {
    pub trained: bool,
    /// Median cost as shipped (both floors), per speed of `speeds`.
    pub median_cost: Vec<f32>,
    /// Median cost of the network alone, per speed.
    pub median_network_cost: Vec<f32>,
    pub familiar_share_appearance: Option<f64>,
    pub familiar_share_neighbours: Option<f64>,
    pub familiar_share_prototypes: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct BandReport {
    pub band_m: [f64; 2],
    pub auroc_appearance: Option<f64>,
    /// The appearance neighbours' (when the weights carry them).
    pub auroc_neighbours: Option<f64>,
    pub auroc_prototypes: Option<f64>,
    /// The reconstruction model's (with `--fit-samples` only).
    pub auroc_reconstruction: Option<f64>,
    /// Keys: `network`, `prototypes`, `appearance`, `shipped` (both), and with `--fit-samples`
    /// `reconstruction` (the network with the reconstruction model's floor alone).
    pub ordered_share: BTreeMap<String, f64>,
    pub surfaces: BTreeMap<String, SurfaceBand>,
}

#[derive(Debug, Serialize)]
pub struct NoveltyReport {
    pub weights_version: u64,
    pub views: usize,
    pub speeds: Vec<f64>,
    /// Where the appearance mixture came from: the weights, a samples file, or none.
    pub appearance_source: String,
    pub appearance_components: usize,
    pub bands: Vec<BandReport>,
    /// Per trained surface: the largest gap (rad) between two bands' median shipped costs, over the speeds.
    pub band_spread: BTreeMap<String, f32>,
    /// The goals: AUROC ≥ 0.95 in every band (appearance), ordered share ≥ 0.9 (shipped),
    /// every band spread ≤ 0.15 rad.
    pub auroc_goal_met: bool,
    pub ordered_goal_met: bool,
    pub band_spread_goal_met: bool,
}

/// Patches per surface: straight ahead at each of [`DISTANCES`] in each view (slot = view · 6 + d).
fn banded_patches(config: &ConfigSet, surface: &str, views: usize) -> anyhow::Result<Vec<BandedPatch>> {
    let n = config.perception.patch_size;
    let (camera, frames) = surface_frames(config, surface, views, &format!("novelty-{surface}"))?;
    let mut out = Vec::with_capacity(views * DISTANCES.len());
    for (k, frame) in frames.iter().enumerate() {
        for (d, &distance) in DISTANCES.iter().enumerate() {
            let Some((u, v)) = camera.ground_to_pixel(distance, 0.0) else {
                continue;
            };
            let half = f64::from(n) / 2.0;
            let u0 = (u - half).round().clamp(0.0, f64::from(frame.width() - n)) as u32;
            let v0 = (v - half).round().clamp(0.0, f64::from(frame.height() - n)) as u32;
            let band = BANDS
                .iter()
                .position(|b| (b[0]..b[1]).contains(&distance))
                .unwrap_or(BANDS.len() - 1);
            let patch = image::imageops::crop_imm(frame, u0, v0, n, n)
                .to_image()
                .into_raw();
            out.push((band, k * DISTANCES.len() + d, patch));
        }
    }
    Ok(out)
}

/// The reconstruction model with its threshold: familiar up to `familiar`, π/2 from `full`.
pub struct Reconstruction {
    pub model: LinearAutoencoder,
    pub familiar: f64,
    pub full: f64,
    pub unfamiliar_cost: f32,
}

impl Reconstruction {
    fn floor(&self, error: f64) -> f32 {
        if error <= self.familiar {
            return 0.0;
        }
        let t = ((error - self.familiar) / (self.full - self.familiar).max(1e-12)).clamp(0.0, 1.0) as f32;
        self.unfamiliar_cost + (std::f32::consts::FRAC_PI_2 - self.unfamiliar_cost) * t
    }
}

fn score(
    model: &CostModel,
    reconstruction: Option<&Reconstruction>,
    patches: &[BandedPatch],
    speeds: &[f64],
) -> Vec<Scored> {
    let refs: Vec<&[u8]> = patches.iter().map(|p| p.2.as_slice()).collect();
    let features = model.features(&refs);
    let per_speed: Vec<Vec<f32>> = speeds
        .iter()
        .map(|&v| {
            let history = vec![[v as f32, 0.0]; VELOCITIES];
            model
                .scaled_lambda(&features, &history)
                .into_iter()
                .map(|l| model.cost_of(l, v as f32, 0.0))
                .collect()
        })
        .collect();
    patches
        .iter()
        .enumerate()
        .map(|(i, (band, slot, _))| {
            let nll = features.appearance_nll[i];
            let distance = features.appearance_distance[i];
            let ratio = features.novelty_distance[i];
            let error = match (reconstruction, downsampled(&patches[i].2, PATCH)) {
                (Some(r), Some(x)) => r.model.error(&x),
                _ => 0.0,
            };
            Scored {
                reconstruction_error: error,
                reconstruction_floor: reconstruction.map_or(0.0, |r| r.floor(error)),
                band: *band,
                slot: *slot,
                appearance_nll: nll,
                appearance_distance: distance,
                prototype_ratio: ratio,
                appearance_floor: model.appearance.as_ref().map_or(0.0, |a| a.cost_floor(nll)),
                neighbours_floor: model
                    .appearance_neighbours
                    .as_ref()
                    .map_or(0.0, |a| a.cost_floor(distance)),
                prototype_floor: model.novelty.as_ref().map_or(0.0, |p| p.cost_floor(ratio)),
                network: per_speed.iter().map(|c| c[i]).collect(),
            }
        })
        .collect()
}

/// The cost of a patch at speed `s` under one of the four pricings.
fn priced(p: &Scored, s: usize, pricing: &str) -> f32 {
    let net = p.network[s];
    match pricing {
        "prototypes" => net.max(p.prototype_floor),
        "appearance" => net.max(p.appearance_floor),
        "neighbours" => net.max(p.neighbours_floor),
        "reconstruction" => net.max(p.reconstruction_floor),
        "shipped" => net
            .max(p.prototype_floor)
            .max(p.appearance_floor)
            .max(p.neighbours_floor),
        _ => net,
    }
}

const PRICINGS: [&str; 5] = ["network", "prototypes", "appearance", "neighbours", "shipped"];

fn median_f32(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// Share of (slot, speed) in `band` where every untrained surface's patch costs more than every
/// trained one's (slots missing a surface are skipped).
fn ordered_share(
    scored: &BTreeMap<String, (bool, Vec<Scored>)>,
    band: usize,
    speeds: usize,
    pricing: &str,
) -> f64 {
    let mut slots: BTreeMap<usize, (f32, f32, usize)> = BTreeMap::new();
    let surfaces = scored.len();
    let (mut ordered, mut total) = (0usize, 0usize);
    for s in 0..speeds {
        slots.clear();
        for (trained, patches) in scored.values() {
            for p in patches.iter().filter(|p| p.band == band) {
                let c = priced(p, s, pricing);
                let e = slots
                    .entry(p.slot)
                    .or_insert((f32::NEG_INFINITY, f32::INFINITY, 0));
                if *trained {
                    e.0 = e.0.max(c);
                } else {
                    e.1 = e.1.min(c);
                }
                e.2 += 1;
            }
        }
        for (max_trained, min_untrained, count) in slots.values() {
            if *count == surfaces {
                total += 1;
                ordered += usize::from(min_untrained > max_trained);
            }
        }
    }
    if total == 0 {
        f64::NAN
    } else {
        ordered as f64 / total as f64
    }
}

fn band_report(
    scored: &BTreeMap<String, (bool, Vec<Scored>)>,
    band: usize,
    speeds: usize,
    model: &CostModel,
    with_reconstruction: bool,
) -> BandReport {
    let in_band = |trained: bool, f: &dyn Fn(&Scored) -> f64| -> Vec<f64> {
        scored
            .values()
            .filter(|(t, _)| *t == trained)
            .flat_map(|(_, ps)| ps.iter().filter(|p| p.band == band).map(f).collect::<Vec<_>>())
            .collect()
    };
    let nll = |p: &Scored| f64::from(p.appearance_nll);
    let ratio = |p: &Scored| f64::from(p.prototype_ratio);
    let distance = |p: &Scored| f64::from(p.appearance_distance);
    let auroc_neighbours = model
        .appearance_neighbours
        .as_ref()
        .and_then(|_| auroc(&in_band(false, &distance), &in_band(true, &distance)));
    let auroc_appearance = model
        .appearance
        .as_ref()
        .and_then(|_| auroc(&in_band(false, &nll), &in_band(true, &nll)));
    let auroc_prototypes = model
        .novelty
        .as_ref()
        .and_then(|_| auroc(&in_band(false, &ratio), &in_band(true, &ratio)));
    let error = |p: &Scored| p.reconstruction_error;
    let auroc_reconstruction = with_reconstruction
        .then(|| auroc(&in_band(false, &error), &in_band(true, &error)))
        .flatten();
    let extra: &[&str] = if with_reconstruction {
        &["reconstruction"]
    } else {
        &[]
    };
    let ordered = PRICINGS
        .iter()
        .chain(extra)
        .map(|p| (p.to_string(), ordered_share(scored, band, speeds, p)))
        .collect();
    let surfaces = scored
        .iter()
        .map(|(name, (trained, ps))| {
            let mine: Vec<&Scored> = ps.iter().filter(|p| p.band == band).collect();
            let share = |familiar: &dyn Fn(&Scored) -> bool| {
                (!mine.is_empty())
                    .then(|| mine.iter().filter(|p| familiar(p)).count() as f64 / mine.len() as f64)
            };
            let figures = SurfaceBand {
                trained: *trained,
                median_cost: (0..speeds)
                    .map(|s| median_f32(mine.iter().map(|p| priced(p, s, "shipped")).collect()))
                    .collect(),
                median_network_cost: (0..speeds)
                    .map(|s| median_f32(mine.iter().map(|p| p.network[s]).collect()))
                    .collect(),
                familiar_share_appearance: model
                    .appearance
                    .as_ref()
                    .and_then(|a| share(&|p| p.appearance_nll <= a.threshold.familiar)),
                familiar_share_neighbours: model
                    .appearance_neighbours
                    .as_ref()
                    .and_then(|a| share(&|p| p.appearance_distance <= a.threshold.familiar)),
                familiar_share_prototypes: model
                    .novelty
                    .as_ref()
                    .and_then(|_| share(&|p| p.prototype_ratio <= 1.0)),
            };
            (name.clone(), figures)
        })
        .collect();
    BandReport {
        band_m: BANDS[band],
        auroc_appearance,
        auroc_neighbours,
        auroc_prototypes,
        auroc_reconstruction,
        ordered_share: ordered,
        surfaces,
    }
}

/// Per trained surface, the largest gap between two bands' medians at any one speed.
fn band_spreads(bands: &[BandReport], speeds: usize) -> BTreeMap<String, f32> {
    let Some(first) = bands.first() else {
        return BTreeMap::new();
    };
    first
        .surfaces
        .iter()
        .filter(|(_, f)| f.trained)
        .map(|(name, _)| {
            let spread = (0..speeds)
                .map(|s| {
                    let medians: Vec<f32> = bands
                        .iter()
                        .filter_map(|b| b.surfaces.get(name).map(|f| f.median_cost[s]))
                        .collect();
                    let hi = medians.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    let lo = medians.iter().copied().fold(f32::INFINITY, f32::min);
                    hi - lo
                })
                .fold(0.0f32, f32::max);
            (name.clone(), spread)
        })
        .collect()
}

/// Appearance features and the reconstruction model's inputs of the patches of a samples file,
/// split in time: every 7th 5-s block held out for the thresholds.
struct SampleInputs {
    train: Vec<[f32; APPEARANCE_FEATURES]>,
    held: Vec<[f32; APPEARANCE_FEATURES]>,
    train_pixels: Vec<Vec<f64>>,
    held_pixels: Vec<Vec<f64>>,
}

/// At most this many patches feed the reconstruction model's covariance (300 × 300).
const RECONSTRUCTION_FIT_ITEMS: usize = 4000;
/// The reconstruction model's code length.
const RECONSTRUCTION_CODE: usize = 16;

fn sample_inputs(file: &Path) -> anyhow::Result<SampleInputs> {
    let bytes = std::fs::read(file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let read = read_samples_file(&bytes);
    let mut inputs = SampleInputs {
        train: Vec::new(),
        held: Vec::new(),
        train_pixels: Vec::new(),
        held_pixels: Vec::new(),
    };
    for s in read.batches.iter().flat_map(|b| &b.samples) {
        if usize::from(s.patch_size) != PATCH {
            continue;
        }
        let f = appearance_features(&s.patch_rgb, PATCH);
        let pixels = downsampled(&s.patch_rgb, PATCH);
        let held = (s.t / 5.0).floor() as i64 % 7 == 3;
        let (fs, ps) = if held {
            (&mut inputs.held, &mut inputs.held_pixels)
        } else {
            (&mut inputs.train, &mut inputs.train_pixels)
        };
        fs.push(f);
        ps.extend(pixels);
    }
    // An even stride over the whole drive, not its first minutes.
    let stride = inputs
        .train_pixels
        .len()
        .div_ceil(RECONSTRUCTION_FIT_ITEMS)
        .max(1);
    inputs.train_pixels = inputs.train_pixels.into_iter().step_by(stride).collect();
    Ok(inputs)
}

/// A mixture fitted on a samples file, and the reconstruction model beside it.
fn fit_on_samples(
    config: &ConfigSet,
    file: &Path,
    components: Option<usize>,
) -> anyhow::Result<(AppearanceModel, Reconstruction)> {
    let inputs = sample_inputs(file)?;
    let t = &config.trainer;
    let fit = AppearanceFit {
        components: components.unwrap_or(t.appearance_components as usize).max(1),
        iterations: 40,
        familiar_sigmas: t.appearance_familiar_sigmas as f32,
        full_sigmas: t.appearance_full_sigmas as f32,
        unfamiliar_cost: t.appearance_unfamiliar_cost as f32,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(t.seed);
    let mixture = appearance::fit(&inputs.train, &inputs.held, &fit, &mut rng).ok_or_else(|| {
        anyhow::anyhow!(
            "{}: too few samples ({}) for the mixture",
            file.display(),
            inputs.train.len()
        )
    })?;
    let model = LinearAutoencoder::fit(&inputs.train_pixels, RECONSTRUCTION_CODE)
        .ok_or_else(|| anyhow::anyhow!("{}: too few patches for the reconstruction model", file.display()))?;
    let reference = if inputs.held_pixels.len() >= 20 {
        &inputs.held_pixels
    } else {
        &inputs.train_pixels
    };
    let errors: Vec<f64> = reference.iter().map(|x| model.error(x)).collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errors.len() as f64).sqrt();
    let reconstruction = Reconstruction {
        model,
        familiar: mean + t.appearance_familiar_sigmas * std,
        full: mean + t.appearance_full_sigmas * std,
        unfamiliar_cost: t.appearance_unfamiliar_cost as f32,
    };
    Ok((mixture, reconstruction))
}

/// Width of the margin naming each row of the patches picture (px).
const NAME_MARGIN: u32 = 96;

/// The scored patches for a person: a row per surface and band (named in the margin), views left to
/// right, each framed red where the shipped pricing put a novelty floor on it.
fn patches_picture(
    config: &ConfigSet,
    patches: &BTreeMap<String, Vec<BandedPatch>>,
    scored: &BTreeMap<String, (bool, Vec<Scored>)>,
) -> image::RgbImage {
    use terrapn_core::draw;
    let n = config.perception.patch_size;
    let mut rows = Vec::new();
    let mut unfamiliar = Vec::new();
    let mut names = Vec::new();
    for s in &config.surfaces.surfaces {
        let (Some(ps), Some((_, sc))) = (patches.get(&s.name), scored.get(&s.name)) else {
            continue;
        };
        for (band, range) in BANDS.iter().enumerate() {
            let mine: Vec<usize> = (0..ps.len()).filter(|&i| ps[i].0 == band).collect();
            rows.push(mine.iter().map(|&i| ps[i].2.clone()).collect::<Vec<_>>());
            unfamiliar.push(
                mine.iter()
                    .map(|&i| sc[i].prototype_floor.max(sc[i].appearance_floor) > 0.0)
                    .collect::<Vec<_>>(),
            );
            names.push((
                s.name.clone(),
                s.trained,
                format!("{:.0}-{:.0} m", range[0], range[1]),
            ));
        }
    }
    let grid = super::surface_costs::contact_sheet(&rows, n);
    let mut img = image::RgbImage::from_pixel(
        grid.width() + NAME_MARGIN,
        grid.height(),
        image::Rgb([255, 255, 255]),
    );
    image::imageops::replace(&mut img, &grid, i64::from(NAME_MARGIN), 0);
    let step = i64::from(n + 2);
    for (r, ((name, trained, band), flags)) in names.iter().zip(&unfamiliar).enumerate() {
        let y = r as i64 * step;
        let colour = if *trained {
            image::Rgb([0, 0, 0])
        } else {
            image::Rgb([160, 0, 0])
        };
        draw::text(&mut img, 2, y + 4, name, colour, 1);
        draw::text(&mut img, 2, y + 16, band, colour, 1);
        for (c, flagged) in flags.iter().enumerate() {
            if *flagged {
                let x = i64::from(NAME_MARGIN) + c as i64 * step;
                frame_unfamiliar(&mut img, x, y, n);
            }
        }
    }
    img
}

/// Where the scored patches go besides the report: drawn in a picture, written for other tools.
#[derive(Default)]
pub struct PatchOutputs<'a> {
    pub picture: Option<&'a Path>,
    /// A folder for `patches.npy` and `patches.json` ([`super::novelty_patches`]).
    pub files: Option<&'a Path>,
}

/// The report of `model` (and, when given, the reconstruction model beside it) on `views` views
/// of every surface, scored at each of `speeds`; the scored patches also go to `outputs`.
pub fn novelty(
    config: &ConfigSet,
    model: &CostModel,
    reconstruction: Option<&Reconstruction>,
    views: usize,
    speeds: &[f64],
    outputs: &PatchOutputs,
) -> anyhow::Result<NoveltyReport> {
    let mut scored = BTreeMap::new();
    let mut all_patches = BTreeMap::new();
    for s in &config.surfaces.surfaces {
        let patches = banded_patches(config, &s.name, views)?;
        scored.insert(
            s.name.clone(),
            (s.trained, score(model, reconstruction, &patches, speeds)),
        );
        all_patches.insert(s.name.clone(), patches);
    }
    if let Some(path) = outputs.picture {
        patches_picture(config, &all_patches, &scored)
            .save(path)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    }
    if let Some(dir) = outputs.files {
        let trained = |name: &str| scored.get(name).is_some_and(|(t, _)| *t);
        let records = novelty_patches::records(&all_patches, trained, &DISTANCES);
        novelty_patches::write_patches(dir, config.perception.patch_size as usize, &records)?;
    }
    let bands: Vec<BandReport> = (0..BANDS.len())
        .map(|b| band_report(&scored, b, speeds.len(), model, reconstruction.is_some()))
        .collect();
    let band_spread = band_spreads(&bands, speeds.len());
    Ok(NoveltyReport {
        weights_version: model.version,
        views,
        speeds: speeds.to_vec(),
        appearance_source: if model.appearance.is_some() {
            "weights"
        } else {
            "none"
        }
        .into(),
        appearance_components: model.appearance.as_ref().map_or(0, |a| a.means.len()),
        // Met by either appearance test the weights carry, in every band.
        auroc_goal_met: [
            |b: &BandReport| b.auroc_appearance,
            |b: &BandReport| b.auroc_neighbours,
        ]
        .iter()
        .any(|test| bands.iter().all(|b| test(b).is_some_and(|a| a >= 0.95))),
        ordered_goal_met: bands
            .iter()
            .all(|b| b.ordered_share.get("shipped").is_some_and(|s| *s >= 0.9)),
        band_spread_goal_met: band_spread.values().all(|s| *s <= 0.15),
        bands,
        band_spread,
    })
}

pub fn run(config_dir: &Path, args: NoveltyArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let trusted = terrapn_protocol::TrustedKeys::from_hex(&config.link.trusted_keys)?;
    let policy = terrapn_protocol::WeightsPolicy::robot(&config.link.fleet_id, &config.link.robot_id, 0);
    let mut model = terrapn_costnet::weights_file::load(&args.weights, &trusted, &policy)?;
    let mut source = None;
    let mut reconstruction = None;
    if let Some(file) = &args.fit_samples {
        let (mixture, linear) = fit_on_samples(&config, file, args.components)?;
        model.appearance = Some(mixture);
        reconstruction = Some(linear);
        source = Some(format!("fitted on {}", file.display()));
    }
    eprintln!("[novelty] rendering {} views of each surface ...", args.views);
    let mut report = novelty(
        &config,
        &model,
        reconstruction.as_ref(),
        args.views,
        &args.speeds,
        &PatchOutputs {
            picture: args.patches_png.as_deref(),
            files: args.patches_out.as_deref(),
        },
    )?;
    if let Some(s) = source {
        report.appearance_source = s;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(r: &NoveltyReport) {
    println!(
        "weights v{} · appearance: {} ({} components) · {} views · speeds {:?}",
        r.weights_version, r.appearance_source, r.appearance_components, r.views, r.speeds
    );
    let fmt = |x: Option<f64>| x.map_or("–".to_string(), |v| format!("{v:.3}"));
    for b in &r.bands {
        println!(
            "{:.0}–{:.0} m: AUROC appearance {} · neighbours {} · prototypes {} · reconstruction {} · ordered share: {}",
            b.band_m[0],
            b.band_m[1],
            fmt(b.auroc_appearance),
            fmt(b.auroc_neighbours),
            fmt(b.auroc_prototypes),
            fmt(b.auroc_reconstruction),
            b.ordered_share
                .iter()
                .map(|(k, v)| format!("{k} {v:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        for (name, f) in &b.surfaces {
            println!(
                "    {name:10} {} cost {:?} (network {:?}) familiar: appearance {} neighbours {} prototypes {}",
                if f.trained { "trained  " } else { "untrained" },
                f.median_cost
                    .iter()
                    .map(|c| (c * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                f.median_network_cost
                    .iter()
                    .map(|c| (c * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                fmt(f.familiar_share_appearance),
                fmt(f.familiar_share_neighbours),
                fmt(f.familiar_share_prototypes),
            );
        }
    }
    println!("band spread (rad, goal ≤ 0.15): {:?}", r.band_spread);
    println!(
        "goals: AUROC ≥ 0.95 every band {} · ordered share ≥ 0.9 {} · band spread {}",
        r.auroc_goal_met, r.ordered_goal_met, r.band_spread_goal_met
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(band: usize, slot: usize, net: f32, appearance_floor: f32) -> Scored {
        Scored {
            band,
            slot,
            appearance_nll: 0.0,
            appearance_distance: 0.0,
            prototype_ratio: 0.0,
            appearance_floor,
            neighbours_floor: 0.0,
            prototype_floor: 0.0,
            reconstruction_error: 0.0,
            reconstruction_floor: 0.0,
            network: vec![net],
        }
    }

    /// Two trained surfaces and one untrained, two slots: in slot 0 the untrained patch costs more
    /// than both trained ones only with its appearance floor; in slot 1 a trained one costs more
    /// even then. By hand: network 0 of 2, appearance 1 of 2.
    #[test]
    fn the_ordered_share_counts_slots_where_every_untrained_patch_costs_more() {
        let mut scored = BTreeMap::new();
        scored.insert(
            "a".to_string(),
            (true, vec![patch(0, 0, 0.5, 0.0), patch(0, 1, 1.5, 0.0)]),
        );
        scored.insert(
            "b".to_string(),
            (true, vec![patch(0, 0, 0.7, 0.0), patch(0, 1, 0.2, 0.0)]),
        );
        scored.insert(
            "mud".to_string(),
            (false, vec![patch(0, 0, 0.3, 1.2), patch(0, 1, 0.3, 1.2)]),
        );
        assert_eq!(ordered_share(&scored, 0, 1, "network"), 0.0);
        assert_eq!(ordered_share(&scored, 0, 1, "appearance"), 0.5);
        assert!(
            ordered_share(&scored, 1, 1, "network").is_nan(),
            "no slot in band 1"
        );
    }
}
