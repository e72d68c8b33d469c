//! `terrapn-trainer eval`: how well a set of weights predicts the held-out samples of a store.
//!
//! - `mae`: mean |λ̂ − λ| per component, in the label's own units;
//! - `held_out_loss`: the training objective over the four normalised components (λ̃ = asinh(λ / s)
//!   with the weights' own label scale): mean |λ̃̂ − λ̃|, d_error's term the pinball loss of
//!   `trainer.toml: d_error_quantile` (`training::trainer::quantile_loss`; the L1 at 0.5). Raw-unit `mae` is dominated by the heavy
//!   tail of IMU variance; this is the figure that says whether one version fits better than another
//!   of the same run (same label scale);
//! - `spearman_roughness`: Spearman's ρ between each held-out sample's predicted cost (at its own
//!   velocity history) and the ground-truth roughness of the surface it was recorded on;
//! - `spearman_roughness_without_novelty`: the same for the network's own cost, without the novelty
//!   floor: on ground the weights never saw, how much the floor moves the rank
//!   (`spearman_by_speed_without_novelty`: per speed bin);
//! - `spearman_by_speed`: the same within bins of the speed the label was felt at (the sample's mean
//!   |v| around the crossing), where the speed's own effect on vibration mixes in less;
//! - `spearman_by_speed_at_bin_speed`: the same bins, but every patch of a bin costed at one velocity
//!   history (the bin's middle speed, straight), as the planner costs all the patches of a frame at
//!   the robot's one velocity: whether the network ranks the ground at a speed, free of the spread of
//!   speeds inside the bin (vibration grows about as v^3.6 in the simulator, so a 2× spread of speed
//!   in a bin moves a label further than the 2–4.5× that separates neighbouring surfaces);
//! - `label_spearman_roughness`, `label_spearman_roughness_per_bin`: the same for the labels
//!   themselves (σ_PC1 vs roughness): what a predictor that reproduced each label would rank at (one
//!   that averages their noise over like ground can rank higher, and at one speed has);
//! - `spearman_ci95` in every bin: the 95 % interval of its ρ as if its samples were independent
//!   (`terrapn_core::stats::spearman_interval95`), the least the figure is uncertain by;
//! - `spearman_roughness_speed_matched`, `label_spearman_roughness_speed_matched`: both ranks again
//!   within strata of speeds no more than [`SPEED_MATCH_RATIO`] apart, averaged by samples; the
//!   `*_motion_matched` pair also holds the mean |ω| within [`YAW_RATE_MATCH_WIDTH`]. Diagnostics of
//!   how much of a bin's shortfall is the maneuver inside the bin (vibration grows as a power of
//!   speed, and with the turn), not targets;
//! - `surfaces`: per surface, the mean predicted cost and novelty distance, and `spearman_surface_means`
//!   the rank agreement of those means with roughness;
//! - `robots`: per robot id, its samples, `held_out_loss` and `spearman_roughness`.

use super::metrics::{log_stratum, spearman, stratified_spearman, Stratified};
use super::split::Split;
use crate::store::{Store, StoreError};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use terrapn_core::speed_bins::SpeedBins;
use terrapn_core::stats::{median, quantile, spearman_interval95};
use terrapn_costnet::model::{mean_speed, velocity_input};
use terrapn_costnet::{CostModel, PATCH, VELOCITIES};
use terrapn_protocol::D_ERROR;

#[derive(Debug, Serialize)]
pub struct SpeedBin {
    pub v_min: f64,
    pub v_max: f64,
    pub samples: usize,
    pub spearman: Option<f64>,
    /// The 95 % interval of `spearman` as if its samples were independent
    /// (`terrapn_core::stats::spearman_interval95`): at the bins' 40–200 samples it spans ±0.1–0.3,
    /// so one figure near a goal cannot say it is met.
    pub spearman_ci95: Option<[f64; 2]>,
}

#[derive(Debug, Serialize)]
pub struct SurfaceFigures {
    pub samples: usize,
    pub roughness_gd: f64,
    pub mean_cost: f64,
    pub mean_novelty_distance: f64,
    /// The labels' d_error at the quantile the trainer fits (`d_error_quantile`), m: what the
    /// network should predict for this ground.
    pub d_error_label_at_quantile: f64,
    /// The median of the network's d_error over the same samples, m. Far above the label's
    /// quantile, the network does not tell this ground's slip from the others' (scenario 3's mud,
    /// docs/training.md): the cost then prices it like them.
    pub d_error_predicted_median: f64,
}

#[derive(Debug, Serialize)]
pub struct EvalReport {
    pub weights_version: u64,
    pub held_out_samples: usize,
    pub mae: [f64; 4],
    pub held_out_loss: f64,
    pub spearman_roughness: Option<f64>,
    /// The same without the novelty floor: what the floor costs (or gains) in rank on this store.
    pub spearman_roughness_without_novelty: Option<f64>,
    pub spearman_by_speed: Vec<SpeedBin>,
    /// `spearman_by_speed` without the novelty floor: which bins the floor takes the rank from.
    pub spearman_by_speed_without_novelty: Vec<SpeedBin>,
    pub spearman_by_speed_at_bin_speed: Vec<SpeedBin>,
    pub label_spearman_roughness: Option<f64>,
    pub label_spearman_roughness_per_bin: Vec<SpeedBin>,
    pub spearman_roughness_speed_matched: Option<Stratified>,
    pub label_spearman_roughness_speed_matched: Option<Stratified>,
    pub spearman_roughness_motion_matched: Option<Stratified>,
    pub label_spearman_roughness_motion_matched: Option<Stratified>,
    pub spearman_surface_means: Option<f64>,
    pub surfaces: BTreeMap<String, SurfaceFigures>,
    /// The same figures per robot (a fleet's store holds several).
    pub robots: BTreeMap<String, RobotFigures>,
}

pub struct EvalOptions<'a> {
    /// Which samples are held out: the trainer's own split.
    pub split: Split,
    /// Roughness by surface name; samples of other surfaces are left out of the correlations.
    pub roughness: &'a HashMap<String, f64>,
    pub v_max: f64,
    pub speed_bins: usize,
    /// Evaluate every sample, not only the held-out split (for stores the trainer never saw).
    pub all_samples: bool,
    /// The quantile of d_error the trainer fits (`trainer.toml: d_error_quantile`): `held_out_loss`
    /// is then the training objective the trainer validated on, not a plain L1 beside it.
    pub d_error_quantile: f64,
}

/// Per robot of a fleet: whether the weights fit each robot's data alike.
#[derive(Debug, Serialize)]
pub struct RobotFigures {
    pub samples: usize,
    pub held_out_loss: f64,
    pub spearman_roughness: Option<f64>,
}

/// Speeds within 5 % of each other share a stratum of the speed-matched ranks: any power law v^k of
/// the speed then moves the vibration by at most 1.05^k (1.19 at k = 3.6, the simulator's), below the
/// 2–4.5× that separates neighbouring surfaces.
pub const SPEED_MATCH_RATIO: f64 = 1.05;

/// Mean |ω| (rad/s) within this of each other share a stratum of the motion-matched ranks: a tenth of
/// the collection's ±1 rad/s.
pub const YAW_RATE_MATCH_WIDTH: f64 = 0.1;

/// Which figure of a prediction a correlation reads.
type Value = fn(&Prediction) -> f64;

struct Prediction {
    robot: String,
    cost: f64,
    /// The cost at its speed bin's reference velocity history (see [`reference_history`]).
    cost_at_bin_speed: f64,
    /// The cost without the novelty and felt-slip floors: the network's own.
    cost_without_novelty: f64,
    /// |λ̂ − λ| per component, label units.
    abs_err: [f64; 4],
    /// Mean |λ̃̂ − λ̃| over the components (the training objective).
    loss: f64,
    /// The sample's own σ_PC1.
    label_pc1: f64,
    roughness: Option<f64>,
    surface: Option<String>,
    v: f64,
    /// Mean |ω| of the velocity history around the crossing (rad/s).
    yaw_rate: f64,
    novelty: f64,
    /// The network's d_error (m).
    d_error_predicted: f64,
    /// The label's d_error (m).
    d_error_felt: f64,
}

/// The model's prediction for every evaluated sample of the store (held-out, or all).
fn predict(model: &CostModel, store: &Store, opts: &EvalOptions) -> Result<Vec<Prediction>, StoreError> {
    let mut after = 0;
    let mut preds: Vec<Prediction> = Vec::new();
    loop {
        let read = store.read_since(after, 512)?;
        let done = read.samples.len() < 512;
        after = read.last_row.max(after);
        let held: Vec<_> = read
            .samples
            .into_iter()
            .map(|(_, s)| s)
            .filter(|s| {
                usize::from(s.sample.patch_size) == PATCH
                    && s.sample.velocities.len() == VELOCITIES
                    && (opts.all_samples || opts.split.is_validation(s.sample.t))
            })
            .collect();
        if !held.is_empty() {
            let patches: Vec<&[u8]> = held.iter().map(|s| s.sample.patch_rgb.as_slice()).collect();
            let features = model.features(&patches);
            let vel: Vec<f32> = held
                .iter()
                .flat_map(|s| velocity_input(&s.sample.velocities, model.velocity_scale))
                .collect();
            let scaled = model.scaled_lambda_each(&features, &vel);
            let bins = speed_bins(opts);
            let histories: Vec<Vec<[f32; 2]>> = held
                .iter()
                .map(|s| reference_history(bins, bins.bin_of(s.sample.speed())))
                .collect();
            let reference: Vec<f32> = histories
                .iter()
                .flat_map(|h| velocity_input(h, model.velocity_scale))
                .collect();
            let at_bin_speed = model.scaled_lambda_each(&features, &reference);
            for ((((s, l), reference), history), (i, novelty)) in held
                .iter()
                .zip(scaled)
                .zip(at_bin_speed)
                .zip(&histories)
                .zip(features.novelty_distance.iter().enumerate())
            {
                let floor = features.floor(i);
                let speed = s.sample.speed() as f32;
                let lambda = model.cost.unscale(l);
                let target = model.cost.scale(s.sample.label);
                let surface = s.sample.surface.clone();
                preds.push(Prediction {
                    robot: s.robot_id.clone(),
                    cost: f64::from(model.cost_of(l, speed, floor)),
                    cost_at_bin_speed: f64::from(model.cost_of(reference, mean_speed(history), floor)),
                    cost_without_novelty: f64::from(model.cost_of(l, speed, 0.0)),
                    abs_err: std::array::from_fn(|k| f64::from((lambda[k] - s.sample.label[k]).abs())),
                    loss: objective(l, target, opts.d_error_quantile),
                    label_pc1: f64::from(s.sample.label[0]),
                    roughness: surface.as_ref().and_then(|n| opts.roughness.get(n).copied()),
                    surface,
                    v: s.sample.speed(),
                    yaw_rate: s.sample.mean_yaw_rate(),
                    novelty: f64::from(*novelty),
                    d_error_predicted: f64::from(lambda[D_ERROR]),
                    d_error_felt: f64::from(s.sample.label[D_ERROR]),
                });
            }
        }
        if done {
            return Ok(preds);
        }
    }
}

/// Spearman's ρ of `value` against roughness over the predictions with a known surface.
fn rho_of(value: Value, subset: &[&Prediction]) -> Option<f64> {
    let (c, r): (Vec<f64>, Vec<f64>) = subset
        .iter()
        .filter_map(|p| p.roughness.map(|r| (value(p), r)))
        .unzip();
    spearman(&c, &r)
}

/// ρ of `value` within strata of nearly equal speed (see [`SPEED_MATCH_RATIO`]) and, with
/// `hold_turn`, nearly equal mean |ω| ([`YAW_RATE_MATCH_WIDTH`]).
fn matched(preds: &[Prediction], value: Value, hold_turn: bool) -> Option<Stratified> {
    let known: Vec<&Prediction> = preds.iter().filter(|p| p.roughness.is_some()).collect();
    let values: Vec<f64> = known.iter().map(|p| value(p)).collect();
    let rough: Vec<f64> = known.iter().filter_map(|p| p.roughness).collect();
    let strata: Vec<Option<(i64, i64)>> = known
        .iter()
        .map(|p| {
            let turn = if hold_turn {
                (p.yaw_rate / YAW_RATE_MATCH_WIDTH).floor() as i64
            } else {
                0
            };
            log_stratum(p.v, SPEED_MATCH_RATIO).map(|v| (v, turn))
        })
        .collect();
    stratified_spearman(&values, &rough, &strata)
}

/// eval's speed bins.
fn speed_bins(opts: &EvalOptions) -> SpeedBins {
    SpeedBins::new(opts.v_max, opts.speed_bins)
}

/// The velocity history every patch of bin `b` is costed at for `spearman_by_speed_at_bin_speed`:
/// driving straight at the bin's middle speed the whole history.
fn reference_history(bins: SpeedBins, b: usize) -> Vec<[f32; 2]> {
    let (lo, hi) = bins.edges(b);
    vec![[((lo + hi) / 2.0) as f32, 0.0]; VELOCITIES]
}

/// ρ of `value` within each speed bin.
fn by_speed(preds: &[Prediction], value: Value, opts: &EvalOptions) -> Vec<SpeedBin> {
    let bins = speed_bins(opts);
    (0..bins.bins)
        .map(|b| {
            let (lo, hi) = bins.edges(b);
            let subset: Vec<&Prediction> = preds.iter().filter(|p| bins.bin_of(p.v) == b).collect();
            let spearman = rho_of(value, &subset);
            let ranked = subset.iter().filter(|p| p.roughness.is_some()).count();
            SpeedBin {
                v_min: lo,
                v_max: hi,
                samples: subset.len(),
                spearman,
                spearman_ci95: spearman.and_then(|r| spearman_interval95(r, ranked)),
            }
        })
        .collect()
}

fn surface_figures(preds: &[Prediction], d_error_quantile: f64) -> BTreeMap<String, SurfaceFigures> {
    let mut by_surface: BTreeMap<&str, (f64, Vec<&Prediction>)> = BTreeMap::new();
    for p in preds {
        if let (Some(name), Some(r)) = (&p.surface, p.roughness) {
            by_surface.entry(name).or_insert((r, Vec::new())).1.push(p);
        }
    }
    by_surface
        .into_iter()
        .map(|(name, (roughness_gd, mine))| {
            let n = mine.len() as f64;
            let felt: Vec<f64> = mine.iter().map(|p| p.d_error_felt).collect();
            let mut predicted: Vec<f64> = mine.iter().map(|p| p.d_error_predicted).collect();
            let figures = SurfaceFigures {
                samples: mine.len(),
                roughness_gd,
                mean_cost: mine.iter().map(|p| p.cost).sum::<f64>() / n,
                mean_novelty_distance: mine.iter().map(|p| p.novelty).sum::<f64>() / n,
                d_error_label_at_quantile: quantile(&felt, d_error_quantile),
                d_error_predicted_median: median(&mut predicted),
            };
            (name.to_string(), figures)
        })
        .collect()
}

fn robot_figures(preds: &[Prediction]) -> BTreeMap<String, RobotFigures> {
    let mut by_robot: BTreeMap<&str, Vec<&Prediction>> = BTreeMap::new();
    for p in preds {
        by_robot.entry(&p.robot).or_default().push(p);
    }
    by_robot
        .into_iter()
        .map(|(robot, mine)| {
            let figures = RobotFigures {
                samples: mine.len(),
                held_out_loss: mine.iter().map(|p| p.loss).sum::<f64>() / mine.len() as f64,
                spearman_roughness: rho_of(|p| p.cost, &mine),
            };
            (robot.to_string(), figures)
        })
        .collect()
}

pub fn evaluate(model: &CostModel, store: &Store, opts: &EvalOptions) -> Result<EvalReport, StoreError> {
    let preds = predict(model, store, opts)?;
    let n = preds.len().max(1) as f64;
    let all: Vec<&Prediction> = preds.iter().collect();
    let cost: Value = |p| p.cost;
    let label: Value = |p| p.label_pc1;
    let surfaces = surface_figures(&preds, opts.d_error_quantile);
    let (means, rough): (Vec<f64>, Vec<f64>) =
        surfaces.values().map(|f| (f.mean_cost, f.roughness_gd)).unzip();
    Ok(EvalReport {
        weights_version: model.version,
        held_out_samples: preds.len(),
        mae: std::array::from_fn(|k| preds.iter().map(|p| p.abs_err[k]).sum::<f64>() / n),
        held_out_loss: preds.iter().map(|p| p.loss).sum::<f64>() / n,
        spearman_roughness: rho_of(cost, &all),
        spearman_roughness_without_novelty: rho_of(|p| p.cost_without_novelty, &all),
        spearman_by_speed: by_speed(&preds, cost, opts),
        spearman_by_speed_without_novelty: by_speed(&preds, |p| p.cost_without_novelty, opts),
        spearman_by_speed_at_bin_speed: by_speed(&preds, |p| p.cost_at_bin_speed, opts),
        label_spearman_roughness: rho_of(label, &all),
        label_spearman_roughness_per_bin: by_speed(&preds, label, opts),
        spearman_roughness_speed_matched: matched(&preds, cost, false),
        label_spearman_roughness_speed_matched: matched(&preds, label, false),
        spearman_roughness_motion_matched: matched(&preds, cost, true),
        label_spearman_roughness_motion_matched: matched(&preds, label, true),
        spearman_surface_means: spearman(&means, &rough),
        robots: robot_figures(&preds),
        surfaces,
    })
}

/// The trainer's loss on one sample, in f64 ([`super::trainer::quantile_loss`] is its burn twin):
/// 2 · mean over k of q_k (y − ŷ)⁺ + (1 − q_k) (ŷ − y)⁺, q = 0.5 but for d_error's.
fn objective(pred: [f32; 4], target: [f32; 4], d_error_quantile: f64) -> f64 {
    let quantiles = super::trainer::component_quantiles(d_error_quantile as f32);
    (0..4)
        .map(|k| {
            let q = f64::from(quantiles[k]);
            let e = f64::from(target[k]) - f64::from(pred[k]);
            2.0 * (q * e.max(0.0) + (1.0 - q) * (-e).max(0.0))
        })
        .sum::<f64>()
        / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_protocol::examples::sample_batch;

    /// The example samples' one surface, and its roughness.
    fn grass_only() -> HashMap<String, f64> {
        HashMap::from([("grass".to_string(), 0.4)])
    }

    /// Every sample of the store, in eval's three bins over [0, 0.6] m/s.
    fn every_sample(roughness: &HashMap<String, f64>) -> EvalOptions<'_> {
        EvalOptions {
            split: Split {
                fraction: 0.15,
                block_s: 5.0,
                guard_s: 1.5,
            },
            roughness,
            v_max: 0.6,
            speed_bins: 3,
            all_samples: true,
            d_error_quantile: 0.5,
        }
    }

    #[test]
    fn a_fleet_store_is_reported_per_robot_and_the_parts_make_the_whole() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("store");
        store.insert_batch(&sample_batch("r1", 1, 20, 50)).expect("r1");
        let mut r2 = sample_batch("r2", 1, 30, 50);
        for (i, s) in r2.samples.iter_mut().enumerate() {
            s.label[0] = 0.1 * i as f32; // r2's labels differ from r1's, so its loss does too
        }
        store.insert_batch(&r2).expect("r2");
        let model = CostModel::from_body(&terrapn_costnet::examples::costnet_body(1, 1)).expect("model");
        let roughness = grass_only();
        let opts = every_sample(&roughness);
        let report = evaluate(&model, &store, &opts).expect("eval");
        let (a, b) = (&report.robots["r1"], &report.robots["r2"]);
        assert_eq!((a.samples, b.samples, report.held_out_samples), (20, 30, 50));
        let whole = (20.0 * a.held_out_loss + 30.0 * b.held_out_loss) / 50.0;
        assert!(
            (whole - report.held_out_loss).abs() < 1e-9,
            "{whole} vs {}",
            report.held_out_loss
        );
        assert!(
            (a.held_out_loss - b.held_out_loss).abs() > 1e-6,
            "the robots' figures are their own"
        );
    }

    fn prediction(label: f64, roughness: Option<f64>, v: f64, yaw_rate: f64) -> Prediction {
        Prediction {
            robot: "r".into(),
            cost: 0.0,
            cost_at_bin_speed: 0.0,
            cost_without_novelty: 0.0,
            abs_err: [0.0; 4],
            loss: 0.0,
            label_pc1: label,
            roughness,
            surface: None,
            v,
            yaw_rate,
            novelty: 0.0,
            d_error_predicted: 0.0,
            d_error_felt: 0.0,
        }
    }

    /// Mud felt at −0.4, −0.3, −0.2, −0.1 and predicted at −0.05, −0.02, 0.0, 0.01; grass felt and
    /// predicted at 0. By hand: mud's quarter (nearest rank 1 of 4) is −0.4, its predicted median
    /// (−0.02 + 0.0) / 2 = −0.01; ground of unknown roughness is left out.
    #[test]
    fn each_surface_reports_its_felt_slip_at_the_quantile_beside_the_predicted_median() {
        let on = |surface: &str, felt: f64, predicted: f64, roughness: Option<f64>| Prediction {
            surface: Some(surface.into()),
            d_error_predicted: predicted,
            d_error_felt: felt,
            ..prediction(0.0, roughness, 0.3, 0.0)
        };
        let preds = vec![
            on("mud", -0.3, 0.01, Some(0.2)),
            on("mud", -0.1, -0.05, Some(0.2)),
            on("mud", -0.4, 0.0, Some(0.2)),
            on("mud", -0.2, -0.02, Some(0.2)),
            on("grass", 0.0, 0.0, Some(0.4)),
            on("ice", -1.0, 0.0, None),
        ];
        let s = surface_figures(&preds, 0.25);
        assert_eq!(s.keys().collect::<Vec<_>>(), ["grass", "mud"]);
        let mud = &s["mud"];
        assert_eq!(mud.samples, 4);
        assert!((mud.d_error_label_at_quantile + 0.4).abs() < 1e-12, "{mud:?}");
        assert!((mud.d_error_predicted_median + 0.01).abs() < 1e-12, "{mud:?}");
        assert_eq!(s["grass"].d_error_label_at_quantile, 0.0);
    }

    /// Surfaces of roughness 1, 2, 3, twice each, under each (speed, yaw rate, label scale): the label
    /// is roughness × scale.
    fn surfaces_under(conditions: [(f64, f64, f64); 2]) -> Vec<Prediction> {
        conditions
            .iter()
            .flat_map(|&(v, yaw_rate, scale)| {
                [1.0, 2.0, 3.0, 1.0, 2.0, 3.0].map(|r| prediction(r * scale, Some(r), v, yaw_rate))
            })
            .collect()
    }

    /// Two speeds, three surfaces each; the label ranks the surfaces at each speed but the slow rough
    /// surface feels less than the fast smooth one. Samples of unknown ground are left out.
    #[test]
    fn speed_matched_ranks_compare_samples_of_one_speed_only() {
        let mut preds = surfaces_under([(0.2, 0.0, 1.0), (0.4, 0.0, 10.0)]);
        preds.extend([0.2, 0.4].map(|v| prediction(-100.0, None, v, 0.0)));
        let label: Value = |p| p.label_pc1;
        let m = matched(&preds, label, false).expect("matched");
        assert_eq!((m.samples, m.strata), (12, 2));
        assert!((m.rho - 1.0).abs() < 1e-12, "{m:?}");
        let all: Vec<&Prediction> = preds.iter().collect();
        assert!(
            rho_of(label, &all).expect("pooled") < 0.9,
            "speed mixes in when pooled"
        );
    }

    /// At one speed, turning (|ω| 0.5) multiplies the label by 10: the smooth surface turning outranks
    /// the rough one driven straight. Holding the speed alone cannot see it; holding the turn too
    /// ranks each stratum perfectly.
    #[test]
    fn motion_matched_ranks_also_hold_the_turn() {
        let preds = surfaces_under([(0.45, 0.02, 1.0), (0.45, 0.52, 10.0)]);
        let label: Value = |p| p.label_pc1;
        let speed = matched(&preds, label, false).expect("speed");
        let motion = matched(&preds, label, true).expect("motion");
        assert_eq!((speed.strata, motion.strata), (1, 2));
        assert!(speed.rho < 0.9, "{speed:?}");
        assert!((motion.rho - 1.0).abs() < 1e-12, "{motion:?}");
    }

    /// Weights whose one novelty prototype no patch comes near: every patch gets the full floor, so
    /// the rank with the floor is undefined (all costs π/2). The rank without it must be the rank of
    /// the same weights stripped of their prototypes, where no floor is ever computed.
    #[test]
    fn the_rank_without_novelty_is_the_rank_of_the_weights_without_prototypes() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("store");
        let mut batch = sample_batch("r1", 1, 12, PATCH as u16);
        for (i, s) in batch.samples.iter_mut().enumerate().filter(|(i, _)| i % 2 == 1) {
            s.surface = Some("leaves".into());
            s.patch_rgb
                .iter_mut()
                .for_each(|b| *b = b.wrapping_add(40 + i as u8));
        }
        store.insert_batch(&batch).expect("insert");
        let plain = terrapn_costnet::examples::costnet_body(1, 1);
        let mut far = plain.clone();
        far.novelty.radius = 1e-3;
        far.novelty.full_ratio = 1.2;
        far.tensors.push(terrapn_protocol::NamedTensor::from_values(
            terrapn_costnet::model::NOVELTY_PROTOTYPES,
            &[1, terrapn_costnet::IMAGE_FEATURES as u32],
            &[1e3; terrapn_costnet::IMAGE_FEATURES],
        ));
        let roughness = HashMap::from([("grass".to_string(), 0.4), ("leaves".to_string(), 3.0)]);
        let opts = every_sample(&roughness);
        let report = |body| {
            let model = CostModel::from_body(&body).expect("model");
            evaluate(&model, &store, &opts).expect("eval")
        };
        let (with, without) = (report(far), report(plain));
        let own = without
            .spearman_roughness
            .expect("the plain weights rank the two surfaces");
        assert_eq!(with.spearman_roughness, None, "every patch at the floor: no rank");
        assert_eq!(with.spearman_roughness_without_novelty, Some(own));
        let rhos = |bins: &[SpeedBin]| bins.iter().map(|b| b.spearman).collect::<Vec<_>>();
        assert!(rhos(&without.spearman_by_speed).iter().any(Option::is_some));
        assert_eq!(
            rhos(&with.spearman_by_speed_without_novelty),
            rhos(&without.spearman_by_speed)
        );
    }

    /// Three samples of one patch: two in the 0.2–0.4 m/s bin at different speeds, one driving
    /// straight at 0.5 m/s, the 0.4–0.6 bin's middle. Costed at their own velocity the first two
    /// differ; at their bin's speed they are equal, and the third's cost at its bin's speed is its own.
    #[test]
    fn costs_at_a_bins_speed_ignore_the_speed_inside_the_bin() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("store");
        let mut batch = sample_batch("r1", 1, 3, PATCH as u16);
        let patch = batch.samples[0].patch_rgb.clone();
        for (s, v) in batch.samples.iter_mut().zip([0.22_f32, 0.38, 0.5]) {
            s.patch_rgb = patch.clone();
            s.velocities = vec![[v, if v < 0.45 { 0.4 } else { 0.0 }]; VELOCITIES];
        }
        store.insert_batch(&batch).expect("insert");
        let model = CostModel::from_body(&terrapn_costnet::examples::costnet_body(1, 1)).expect("model");
        let roughness = grass_only();
        let opts = every_sample(&roughness);
        let preds = predict(&model, &store, &opts).expect("predict");
        let [slow, fast, straight] = [0, 1, 2].map(|i| &preds[i]);
        assert!(
            (slow.cost - fast.cost).abs() > 1e-6,
            "the example network must feel the speed for this test to mean anything"
        );
        assert_eq!(slow.cost_at_bin_speed, fast.cost_at_bin_speed);
        assert!(
            (straight.cost_at_bin_speed - straight.cost).abs() < 1e-6,
            "{} vs {}",
            straight.cost_at_bin_speed,
            straight.cost
        );
    }
}
