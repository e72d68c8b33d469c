//! Trainer state → a [`WeightsBody`]: the network's tensors, its label scale, W, the calibration and
//! the novelty prototypes, all fitted on the current replay data.

use super::calibrate::{self, kmeans, nearest};
use super::dataset::{Dataset, Item};
use super::robot_facts::RobotFacts;
use super::trainer::Trainer;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::TrainerConfig;
use terrapn_costnet::appearance::{self, appearance_features, AppearanceFit, AppearanceModel};
use terrapn_costnet::appearance_neighbours::{self, NeighbourFit, NeighbourModel};
use terrapn_costnet::felt_slip::{self, FeltSlipFit, FeltSlipMemory};
use terrapn_costnet::model::slip_cost;
use terrapn_costnet::model::{NOVELTY_PROTOTYPES, NOVELTY_RADII};
use terrapn_costnet::{tensors, CostNet, APPEARANCE_FEATURES, IMAGE_FEATURES, PATCH};
use terrapn_protocol::{
    NamedTensor, NoveltyParams, SlipCostParams, TrainingMetrics, WeightsBody, COST_NET_ARCHITECTURE, D_ERROR,
};

/// Items sampled for k-means and for the novelty radius.
const NOVELTY_FIT_ITEMS: usize = 1500;
const NOVELTY_RADIUS_ITEMS: usize = 600;
/// Items the appearance mixture is fitted on (and the neighbour model draws its reference from), and
/// held-out items their thresholds come from: bounded, so a publish costs the same however large the
/// replay grows.
pub const APPEARANCE_FIT_ITEMS: usize = 3000;
const APPEARANCE_THRESHOLD_ITEMS: usize = 1000;
/// EM iterations of the appearance mixture after its k-means++ start.
const APPEARANCE_EM_ITERATIONS: usize = 40;

pub fn cost_weights(config: &TrainerConfig) -> [f32; 4] {
    config.cost_weights.map(|w| w as f32)
}

pub fn weights_body(
    trainer: &mut Trainer,
    data: &Dataset,
    config: &TrainerConfig,
    robot: &RobotFacts,
    version: u64,
    metrics: TrainingMetrics,
) -> Result<WeightsBody, String> {
    let net = trainer.inference().map_err(|e| e.to_string())?;
    let mut tensors = tensors::export(&net).map_err(|e| e.to_string())?;
    let cost_weights = cost_weights(config);
    let calibration = calibrate::calibration(
        data.train.iter(),
        &calibrate::CalibrationFit {
            label_scale: trainer.label_scale,
            cost_weights,
            percentiles: config.calibration_percentiles,
            min_speed: config.calibration_min_speed as f32,
        },
    );
    let mut novelty = NoveltyParams {
        radius: 0.0,
        full_ratio: config.novelty_full_ratio as f32,
    };
    if let Some(fit) = fit_novelty(&net, data, config, trainer.rng()) {
        novelty.radius = fit.radius;
        tensors.push(fit.prototypes);
        tensors.push(fit.radii);
    }
    let (mixture, neighbours) = appearance_models(data, config, version);
    if let Some(model) = mixture {
        tensors.extend(model.to_tensors());
    }
    if let Some(model) = neighbours {
        tensors.extend(model.to_tensors());
    }
    let slip = robot.slip(config);
    if let Some(memory) = felt_slip_memory(data, config, &slip, version) {
        tensors.extend(memory.to_tensors());
    }
    Ok(WeightsBody {
        architecture: COST_NET_ARCHITECTURE.into(),
        version,
        created_unix_ms: terrapn_protocol::wire::now_unix_ms(),
        // Stamped by the issuer when it signs (`issuer.rs`).
        fleet_id: String::new(),
        target_robot: None,
        not_after_unix_ms: 0,
        metrics,
        label_scale: trainer.label_scale,
        cost_weights,
        calibration,
        velocity_scale: robot.velocity_scale,
        novelty,
        slip,
        tensors,
    })
}

/// The novelty prototypes as the robot reads them: the radius every prototype falls back to, and
/// the tensors of the prototypes and of their own radii.
struct NoveltyFit {
    radius: f32,
    prototypes: NamedTensor,
    radii: NamedTensor,
}

/// K-means prototypes of the training patches' image features, with radii from held-out patches
/// (`None` when novelty is off, the data too thin, or the radius degenerate). Its draws come from
/// the trainer's stream (the appearance mixture has its own).
fn fit_novelty(
    net: &CostNet,
    data: &Dataset,
    config: &TrainerConfig,
    rng: &mut ChaCha8Rng,
) -> Option<NoveltyFit> {
    let enough_data =
        config.novelty_prototypes > 0 && data.train.len() >= 2 * config.novelty_prototypes as usize;
    if !enough_data {
        return None;
    }
    let mut fit: Vec<&Item> = data.train.iter().collect();
    fit.shuffle(rng);
    fit.truncate(NOVELTY_FIT_ITEMS);
    let fit_features = calibrate::features(net, &fit);
    let prototypes = kmeans(&fit_features, config.novelty_prototypes as usize, 8, rng);
    // The radius comes from held-out samples: training points sit closer to their own centres.
    let mut held: Vec<&Item> = if data.val.len() >= 50 {
        data.val.iter().collect()
    } else {
        fit.clone()
    };
    held.shuffle(rng);
    held.truncate(NOVELTY_RADIUS_ITEMS);
    let nearest_of: Vec<(usize, f32)> = calibrate::features(net, &held)
        .iter()
        .map(|f| nearest(&prototypes, f))
        .collect();
    let distances: Vec<f32> = nearest_of.iter().map(|(_, d)| *d).collect();
    let radius = calibrate::percentile(&distances, config.novelty_radius_percentile);
    let usable = radius > 0.0 && radius.is_finite();
    if !usable {
        return None;
    }
    let radii = prototype_radii(
        &nearest_of,
        prototypes.len(),
        config.novelty_radius_percentile,
        radius * config.novelty_radius_floor as f32,
    )
    .into_iter()
    .map(|r| r.unwrap_or(radius))
    .collect::<Vec<f32>>();
    let flat: Vec<f32> = prototypes.iter().flatten().copied().collect();
    Some(NoveltyFit {
        radius,
        prototypes: NamedTensor::from_values(
            NOVELTY_PROTOTYPES,
            &[prototypes.len() as u32, IMAGE_FEATURES as u32],
            &flat,
        ),
        radii: NamedTensor::from_values(NOVELTY_RADII, &[radii.len() as u32], &radii),
    })
}

/// The appearance mixture and the neighbour model on one bounded draw of the training patches, their
/// thresholds from the held-out ones (`None` for one that is off or without enough patches). Their
/// draws come from streams of their own (seeded by the trainer's seed and the version), so fitting
/// them leaves the network's training exactly as it would be without them.
fn appearance_models(
    data: &Dataset,
    config: &TrainerConfig,
    version: u64,
) -> (Option<AppearanceModel>, Option<NeighbourModel>) {
    if config.appearance_components == 0 && config.appearance_neighbours == 0 {
        return (None, None);
    }
    let features_of = |items: &[&Item]| -> Vec<[f32; APPEARANCE_FEATURES]> {
        items
            .iter()
            .map(|i| appearance_features(&i.patch, PATCH))
            .collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ version.rotate_left(32));
    let mut train: Vec<&Item> = data.train.iter().collect();
    train.shuffle(&mut rng);
    train.truncate(APPEARANCE_FIT_ITEMS);
    let mut held: Vec<&Item> = data.val.iter().collect();
    held.shuffle(&mut rng);
    held.truncate(APPEARANCE_THRESHOLD_ITEMS);
    let (train, held) = (features_of(&train), features_of(&held));
    let mixture = (config.appearance_components > 0)
        .then(|| {
            let fit = AppearanceFit {
                components: config.appearance_components as usize,
                iterations: APPEARANCE_EM_ITERATIONS,
                familiar_sigmas: config.appearance_familiar_sigmas as f32,
                full_sigmas: config.appearance_full_sigmas as f32,
                unfamiliar_cost: config.appearance_unfamiliar_cost as f32,
            };
            appearance::fit(&train, &held, &fit, &mut rng)
        })
        .flatten();
    let neighbours = (config.appearance_neighbours > 0)
        .then(|| {
            let fit = NeighbourFit {
                reference: config.appearance_neighbours as usize,
                k: config.appearance_neighbours_k as usize,
                familiar_sigmas: config.appearance_familiar_sigmas as f32,
                full_sigmas: config.appearance_full_sigmas as f32,
                unfamiliar_cost: config.appearance_unfamiliar_cost as f32,
            };
            let mut own =
                ChaCha8Rng::seed_from_u64(config.seed ^ version.rotate_left(32) ^ NEIGHBOURS_STREAM);
            appearance_neighbours::fit(&train, &held, &fit, &mut own)
        })
        .flatten();
    (mixture, neighbours)
}

/// Mixed into the neighbour model's seed, so its draw is not the mixture's.
const NEIGHBOURS_STREAM: u64 = 0x6e65_6967_6862_6f75;
/// Mixed into the felt-slip memory's seed.
const FELT_SLIP_STREAM: u64 = 0x666c_745f_736c_6970;

/// The felt-slip memory over every sample replay holds, held-out ones too ([`Dataset::felt`] says
/// why; `None` when it is off, the slip term is off, or nothing slipped): each patch's felt slip
/// cost from its own label and speed, priced by the same ramp as the network's slip term, looked up
/// as the mean of the worse share of its nearest that mirrors the network's pessimistic d_error
/// quantile (the worse quarter at `d_error_quantile = 0.25`). Its draw has a
/// stream of its own, like the appearance models'. A held-out figure taken with the floors
/// (`terrapn-trainer eval` on the training store) therefore meets its own slipping samples in the
/// memory; the unseen drive's figures and the publication gate (the network's own loss) do not.
fn felt_slip_memory(
    data: &Dataset,
    config: &TrainerConfig,
    slip: &SlipCostParams,
    version: u64,
) -> Option<FeltSlipMemory> {
    if config.felt_slip_reference == 0 || slip.window_s <= 0.0 {
        return None;
    }
    let felt = data.felt();
    let costs: Vec<f32> = felt
        .iter()
        .map(|i| slip_cost(slip, i.label[D_ERROR], i.speed))
        .collect();
    let fit = FeltSlipFit {
        reference: config.felt_slip_reference as usize,
        k: config.felt_slip_k as usize,
        quantile: (1.0 - config.d_error_quantile) as f32,
    };
    let mut own = ChaCha8Rng::seed_from_u64(config.seed ^ version.rotate_left(32) ^ FELT_SLIP_STREAM);
    let features_of = |i: usize| appearance_features(&felt[i].patch, PATCH);
    felt_slip::fit(&costs, features_of, &fit, &mut own)
}

/// Each prototype's radius: the `percentile` of the distances of the held-out points whose nearest
/// prototype it is (`nearest_of`: (prototype, distance) per point), at least `floor`; `None` where
/// fewer than 8 points are (the caller uses the global radius). The floor is there because a
/// prototype's own percentile comes from a handful of points, often of one or two held-out blocks of
/// time: offline, two seeds, with a floor of 0.25 of the global radius 12–16 % of the views of
/// trained ground in a new place were unfamiliar; with the global radius, 4–7 % (`docs/training.md`,
/// "A held-out split that holds out").
pub fn prototype_radii(
    nearest_of: &[(usize, f32)],
    prototypes: usize,
    percentile: f64,
    floor: f32,
) -> Vec<Option<f32>> {
    (0..prototypes)
        .map(|k| {
            let mine: Vec<f32> = nearest_of
                .iter()
                .filter(|(i, _)| *i == k)
                .map(|(_, d)| *d)
                .collect();
            (mine.len() >= 8).then(|| calibrate::percentile(&mine, percentile).max(floor))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prototype_radius_is_its_points_percentile_at_least_the_floor() {
        let mut nearest_of: Vec<(usize, f32)> = (1..=10).map(|d| (0, d as f32)).collect();
        nearest_of.extend(std::iter::repeat_n((1, 0.5), 9));
        nearest_of.extend(std::iter::repeat_n((2, 7.0), 3));
        let radii = prototype_radii(&nearest_of, 4, 95.0, 2.0);
        // Prototype 0: the 95th percentile of 1…10 lies 0.95 × 9 = 8.55 ranks in: 9 + 0.55 = 9.55.
        assert!((radii[0].expect("10 points") - 9.55).abs() < 1e-5, "{radii:?}");
        // Prototype 1: nine points at 0.5, below the floor.
        assert_eq!(radii[1], Some(2.0));
        // Prototypes 2 and 3: too few points (3, none) for a radius of their own.
        assert_eq!(radii[2], None);
        assert_eq!(radii[3], None);
    }
}
