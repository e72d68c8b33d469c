//! A [`CostNet`] with everything its weights ship (label scale, cost weights W, calibration, velocity
//! scale, novelty prototypes): patch + velocity history → λ and a calibrated cost in [0, π/2].
//!
//! The image stream runs once per patch ([`CostModel::features`]); the head is cheap, so the same
//! features can be scored at any velocity ([`CostModel::costs`]).

use super::appearance::{appearance_features, AppearanceModel};
use super::appearance_neighbours::NeighbourModel;
use super::direct::DirectImageStream;
use super::felt_slip::FeltSlipMemory;
use super::folded::FoldedImageStream;
use super::net::{CostNet, IMAGE_FEATURES, PATCH, VELOCITIES};
use super::tensors::{self, TensorError};
use burn::prelude::*;
use std::f32::consts::FRAC_PI_2;
use terrapn_protocol::{
    CostCalibration, NoveltyParams, SlipCostParams, WeightsBody, COST_NET_ARCHITECTURE, D_ERROR,
};

/// Name of the novelty prototypes [K, IMAGE_FEATURES] in [`WeightsBody::tensors`].
pub const NOVELTY_PROTOTYPES: &str = "novelty.prototypes";
/// Each prototype's own familiarity radius [K] (optional; the global radius otherwise).
pub const NOVELTY_RADII: &str = "novelty.radii";

#[derive(Debug, thiserror::Error)]
pub enum CostModelError {
    #[error("weights are for architecture `{got}`, this build runs `{expected}`")]
    Architecture { got: String, expected: String },
    #[error(transparent)]
    Tensors(#[from] TensorError),
    #[error("weights: {0}")]
    Invalid(String),
}

/// Everything about a cost except the network: how its output λ̃ becomes a cost.
///
/// The network regresses λ̃_k = asinh(λ_k / s_k), s the per-component robust scale shipped as
/// `label_scale`. IMU variance spans three orders of magnitude between concrete and leaves; asinh is
/// linear near 0 (and keeps the sign of the odometry errors) and logarithmic beyond, so smooth
/// surfaces are not all squashed to zero. This transform is part of the architecture contract.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostFunction {
    pub label_scale: [f32; 4],
    pub cost_weights: [f32; 4],
    pub calibration: CostCalibration,
    /// The no-progress term: beside the calibrated cost, never inside it (slip is already a share
    /// of the commanded travel, so it needs neither the asinh nor the calibration).
    pub slip: SlipCostParams,
}

impl CostFunction {
    /// c = sqrt(λ̃ᵀWλ̃) for a network output λ̃ (already divided by the label scale).
    pub fn raw(&self, scaled: [f32; 4]) -> f32 {
        scaled
            .iter()
            .zip(self.cost_weights)
            .map(|(l, w)| w * l * l)
            .sum::<f32>()
            .sqrt()
    }

    /// The calibrated cost in [0, π/2] (never normalised per frame): linear from c_low to c_high,
    /// bending near each end into a tail that keeps the order ([`soft_unit`]).
    pub fn calibrated(&self, raw: f32) -> f32 {
        let CostCalibration { c_low, c_high } = self.calibration;
        let span = (c_high - c_low).max(1e-6);
        FRAC_PI_2 * soft_unit((raw - c_low) / span)
    }

    /// The share of the commanded travel lost over the labels' odometry window, from λ̃'s d_error
    /// and the mean |v| of the velocity history it was felt (or is predicted) at; 0 with the term off.
    pub fn slip_ratio(&self, scaled: [f32; 4], speed: f32) -> f32 {
        slip_ratio(&self.slip, self.unscale(scaled)[D_ERROR], speed)
    }

    /// The least cost slip alone gives, in [0, π/2].
    pub fn slip_cost(&self, scaled: [f32; 4], speed: f32) -> f32 {
        slip_cost(&self.slip, self.unscale(scaled)[D_ERROR], speed)
    }

    /// The cost in [0, π/2] of λ̃ felt at `speed`: the calibrated cost, raised to the slip term's
    /// and to the patch's floor (novelty, felt slip: [`ImageFeatures::floor`]).
    pub fn cost(&self, scaled: [f32; 4], speed: f32, floor: f32) -> f32 {
        self.calibrated(self.raw(scaled))
            .max(self.slip_cost(scaled, speed))
            .max(floor)
    }

    /// λ from the network's λ̃.
    pub fn unscale(&self, scaled: [f32; 4]) -> [f32; 4] {
        std::array::from_fn(|i| scaled[i].sinh() * self.label_scale[i])
    }

    /// λ̃ from a label λ: what the network is trained to output.
    pub fn scale(&self, label: [f32; 4]) -> [f32; 4] {
        scale_label(label, self.label_scale)
    }
}

/// The share of the commanded travel lost over the window: −d_error / max(|v̄|·window, least
/// travel), for a felt d_error (m) as well as a predicted one; 0 with the term off.
pub fn slip_ratio(slip: &SlipCostParams, d_error: f32, speed: f32) -> f32 {
    if slip.window_s <= 0.0 {
        return 0.0;
    }
    -d_error / (speed.abs() * slip.window_s).max(slip.min_travel_m.max(1e-6))
}

/// The least cost that slip alone gives, in [0, π/2]: π/2 · clamp((ρ − from) / (full − from), 0, 1).
pub fn slip_cost(slip: &SlipCostParams, d_error: f32, speed: f32) -> f32 {
    if slip.window_s <= 0.0 {
        return 0.0;
    }
    let x = (slip_ratio(slip, d_error, speed) - slip.from) / (slip.full - slip.from).max(1e-6);
    if x.is_nan() {
        return 0.0;
    }
    FRAC_PI_2 * x.clamp(0.0, 1.0)
}

/// The share of the cost range at each end where the calibration bends into a tail instead of a
/// clamp. A clamp tied every raw cost below c_low at 0: with the calibration fitted at cruising speed,
/// every patch a slow robot saw cost 0, so a slowed robot could not tell grass from concrete, and
/// ties pulled the slowest speed bin's held-out rank down (0.38). The tails keep the order; at the ends of the
/// calibration they differ from the clamp by CALIBRATION_TAIL / 2 of the range (0.04 rad).
pub const CALIBRATION_TAIL: f32 = 0.05;

/// x on [t, 1 − t] (t = [`CALIBRATION_TAIL`]); below t the hyperbola t² / (2t − x), above 1 − t its
/// mirror 1 − t² / (x − 1 + 2t): continuous with slope 1 at the joins, strictly increasing, and
/// inside (0, 1) for every finite x. NaN maps to 0, the infinities to the ends.
pub fn soft_unit(x: f32) -> f32 {
    let t = CALIBRATION_TAIL;
    if x.is_nan() {
        0.0
    } else if x < t {
        t * t / (2.0 * t - x)
    } else if x > 1.0 - t {
        1.0 - t * t / (x - 1.0 + 2.0 * t)
    } else {
        x
    }
}

/// Mean |v| of a velocity history ([v, ω] pairs), 0 for an empty one: the speed a label was felt
/// at, as `terrapn_protocol::Sample::speed` computes it.
pub fn mean_speed(history: &[[f32; 2]]) -> f32 {
    if history.is_empty() {
        return 0.0;
    }
    history.iter().map(|v| v[0].abs()).sum::<f32>() / history.len() as f32
}

/// λ̃_k = asinh(λ_k / s_k).
pub fn scale_label(label: [f32; 4], label_scale: [f32; 4]) -> [f32; 4] {
    std::array::from_fn(|k| (label[k] / label_scale[k].max(1e-9)).asinh())
}

/// Prototypes of the training data's image features and how far from them is still familiar.
#[derive(Debug, Clone)]
pub struct Novelty {
    pub prototypes: Vec<[f32; IMAGE_FEATURES]>,
    /// Per-prototype radius: a wide cluster (leaves) tolerates more spread than a tight one.
    pub radii: Vec<f32>,
    pub params: NoveltyParams,
}

impl Novelty {
    /// Distance to the nearest prototype, in units of that prototype's radius (the novelty ratio):
    /// ≤ 1 is familiar.
    pub fn ratio(&self, feature: &[f32]) -> f32 {
        self.prototypes
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let d = p
                    .iter()
                    .zip(feature)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f32>()
                    .sqrt();
                let r = self.radii.get(k).copied().unwrap_or(self.params.radius);
                d / r.max(1e-6)
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// The least cost a patch at this novelty ratio gets, in [0, π/2].
    pub fn cost_floor(&self, ratio: f32) -> f32 {
        let NoveltyParams { radius, full_ratio } = self.params;
        if radius <= 0.0 {
            return 0.0;
        }
        FRAC_PI_2 * ((ratio - 1.0) / (full_ratio - 1.0).max(1e-3)).clamp(0.0, 1.0)
    }
}

/// Image features of a batch of patches, with each patch's novelty floor.
#[derive(Debug, Clone)]
pub struct ImageFeatures {
    tensor: Tensor<2>,
    count: usize,
    /// Each patch's novelty ratio: distance to the nearest training prototype over that
    /// prototype's radius (0 without novelty).
    pub novelty_distance: Vec<f32>,
    /// Each patch's negative log-likelihood under the appearance mixture (0 without one).
    pub appearance_nll: Vec<f32>,
    /// Each patch's mean distance to its nearest training patches in appearance (0 without a
    /// neighbour model).
    pub appearance_distance: Vec<f32>,
    /// Least cost of each patch from novelty alone: the largest of the prototypes' floor, the
    /// appearance mixture's and the appearance neighbours'.
    pub novelty_floor: Vec<f32>,
    /// Least cost of each patch from the slip felt on ground that looks like it (0 without a
    /// memory): apart from `novelty_floor`, because it says the ground is known and costly, not
    /// unfamiliar.
    pub felt_slip_floor: Vec<f32>,
}

impl ImageFeatures {
    pub fn len(&self) -> usize {
        self.count
    }
    /// The least cost of patch `i`: its novelty floor or its felt-slip floor, whichever is higher.
    pub fn floor(&self, i: usize) -> f32 {
        let novelty = self.novelty_floor.get(i).copied().unwrap_or(0.0);
        novelty.max(self.felt_slip_floor.get(i).copied().unwrap_or(0.0))
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The raw feature values, row-major [len, IMAGE_FEATURES].
    pub fn values(&self) -> Vec<f32> {
        self.tensor
            .clone()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default()
    }
}

/// What the appearance statistics of a batch of patches say, one value per patch.
#[derive(Debug, Clone, PartialEq)]
pub struct AppearanceScores {
    /// Negative log-likelihood under the appearance mixture.
    pub nll: Vec<f32>,
    /// Mean distance to the neighbour model's nearest reference patches.
    pub distance: Vec<f32>,
    /// The felt-slip memory's floor.
    pub felt_slip_floor: Vec<f32>,
}

/// A ready-to-run cost model.
pub struct CostModel {
    net: CostNet,
    /// The image stream with its batch norms folded in, as direct convolutions: what
    /// [`CostModel::features`] runs.
    image_stream: DirectImageStream,
    device: Device,
    pub version: u64,
    pub cost: CostFunction,
    pub velocity_scale: [f32; 2],
    pub novelty: Option<Novelty>,
    /// Novelty from appearance alone ([`crate::appearance`]), when the weights carry one.
    pub appearance: Option<AppearanceModel>,
    /// Novelty from appearance by nearest neighbours ([`crate::appearance_neighbours`]).
    pub appearance_neighbours: Option<NeighbourModel>,
    /// The slip felt on ground that looks alike ([`crate::felt_slip`]), when anything slipped.
    pub felt_slip: Option<FeltSlipMemory>,
}

impl std::fmt::Debug for CostModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CostModel")
            .field("version", &self.version)
            .field("cost", &self.cost)
            .finish_non_exhaustive()
    }
}

/// n×n RGB patches (row-major HWC bytes, n = [`PATCH`]) → the network's [B, 3, n, n] input in [0, 1].
pub fn patch_input(patches: &[&[u8]]) -> Vec<f32> {
    let plane = PATCH * PATCH;
    let mut out = vec![0.0f32; patches.len() * 3 * plane];
    for (b, patch) in patches.iter().enumerate() {
        let base = b * 3 * plane;
        for (i, px) in patch.chunks_exact(3).take(plane).enumerate() {
            for c in 0..3 {
                out[base + c * plane + i] = f32::from(px[c]) / 255.0;
            }
        }
    }
    out
}

/// The last [`VELOCITIES`] (v, ω) pairs (oldest first; left-padded with the oldest known pair when
/// shorter) → the 2 × n/2 velocity input, row 0 v / scale_v, row 1 ω / scale_ω.
pub fn velocity_input(history: &[[f32; 2]], scale: [f32; 2]) -> Vec<f32> {
    let tail = &history[history.len().saturating_sub(VELOCITIES)..];
    let pad = tail.first().copied().unwrap_or([0.0, 0.0]);
    let padded: Vec<[f32; 2]> = std::iter::repeat_n(pad, VELOCITIES - tail.len())
        .chain(tail.iter().copied())
        .collect();
    let mut out = Vec::with_capacity(2 * VELOCITIES);
    out.extend(padded.iter().map(|p| p[0] / scale[0].max(1e-6)));
    out.extend(padded.iter().map(|p| p[1] / scale[1].max(1e-6)));
    out
}

impl CostModel {
    /// Build from verified weights; any mismatch with this build's architecture is an error.
    pub fn from_body(body: &WeightsBody) -> Result<Self, CostModelError> {
        if body.architecture != COST_NET_ARCHITECTURE {
            return Err(CostModelError::Architecture {
                got: body.architecture.clone(),
                expected: COST_NET_ARCHITECTURE.into(),
            });
        }
        if body.velocity_scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(CostModelError::Invalid(format!(
                "velocity_scale {:?} must be positive",
                body.velocity_scale
            )));
        }
        let device = Device::flex();
        let net = tensors::import(CostNet::new(&device), &body.tensors, &device)?;
        let novelty = match body.tensors.iter().find(|t| t.name == NOVELTY_PROTOTYPES) {
            Some(t) if body.novelty.radius > 0.0 => {
                let values = t.values().map_err(CostModelError::Invalid)?;
                if t.shape.len() != 2 || t.shape[1] as usize != IMAGE_FEATURES || values.is_empty() {
                    return Err(CostModelError::Invalid(format!(
                        "{NOVELTY_PROTOTYPES} has shape {:?}, needs [K > 0, {IMAGE_FEATURES}]",
                        t.shape
                    )));
                }
                let prototypes: Vec<[f32; IMAGE_FEATURES]> = values
                    .chunks_exact(IMAGE_FEATURES)
                    .map(|c| std::array::from_fn(|i| c[i]))
                    .collect();
                let radii = match body.tensors.iter().find(|t| t.name == NOVELTY_RADII) {
                    Some(r) => {
                        let radii = r.values().map_err(CostModelError::Invalid)?;
                        if radii.len() != prototypes.len()
                            || radii.iter().any(|x| !x.is_finite() || *x <= 0.0)
                        {
                            return Err(CostModelError::Invalid(format!(
                                "{NOVELTY_RADII}: {} positive radii needed, one per prototype",
                                prototypes.len()
                            )));
                        }
                        radii
                    }
                    None => vec![body.novelty.radius; prototypes.len()],
                };
                Some(Novelty {
                    prototypes,
                    radii,
                    params: body.novelty,
                })
            }
            _ => None,
        };
        let appearance = AppearanceModel::from_tensors(&body.tensors).map_err(CostModelError::Invalid)?;
        let appearance_neighbours =
            NeighbourModel::from_tensors(&body.tensors).map_err(CostModelError::Invalid)?;
        let felt_slip = FeltSlipMemory::from_tensors(&body.tensors).map_err(CostModelError::Invalid)?;
        Ok(Self {
            image_stream: DirectImageStream::new(&FoldedImageStream::new(&net))
                .map_err(CostModelError::Invalid)?,
            net,
            device,
            version: body.version,
            cost: CostFunction {
                label_scale: body.label_scale,
                cost_weights: body.cost_weights,
                calibration: body.calibration,
                slip: body.slip,
            },
            velocity_scale: body.velocity_scale,
            novelty,
            appearance,
            appearance_neighbours,
            felt_slip,
        })
    }

    /// Run the image stream once over `patches` (each n×n RGB, n = [`PATCH`]).
    pub fn features(&self, patches: &[&[u8]]) -> ImageFeatures {
        let count = patches.len();
        if count == 0 {
            return ImageFeatures {
                tensor: Tensor::<2>::zeros([0, IMAGE_FEATURES], &self.device),
                count,
                novelty_distance: Vec::new(),
                appearance_nll: Vec::new(),
                appearance_distance: Vec::new(),
                novelty_floor: Vec::new(),
                felt_slip_floor: Vec::new(),
            };
        }
        let values = self.image_stream.forward(patches);
        let (novelty_distance, mut novelty_floor) = match &self.novelty {
            Some(novelty) => values
                .chunks_exact(IMAGE_FEATURES)
                .map(|f| {
                    let r = novelty.ratio(f);
                    (r, novelty.cost_floor(r))
                })
                .unzip(),
            None => (vec![0.0; count], vec![0.0; count]),
        };
        let AppearanceScores {
            nll: appearance_nll,
            distance: appearance_distance,
            felt_slip_floor,
        } = self.appearance_scores(patches);
        if let Some(model) = &self.appearance {
            for (floor, nll) in novelty_floor.iter_mut().zip(&appearance_nll) {
                *floor = floor.max(model.cost_floor(*nll));
            }
        }
        if let Some(model) = &self.appearance_neighbours {
            for (floor, distance) in novelty_floor.iter_mut().zip(&appearance_distance) {
                *floor = floor.max(model.cost_floor(*distance));
            }
        }
        let tensor = Tensor::<2>::from_data(TensorData::new(values, [count, IMAGE_FEATURES]), &self.device);
        ImageFeatures {
            tensor,
            count,
            novelty_distance,
            appearance_nll,
            appearance_distance,
            novelty_floor,
            felt_slip_floor,
        }
    }

    /// Each patch's NLL under the appearance mixture, its distance to the neighbour model's
    /// reference patches and its felt-slip floor (zeros for a model the weights do not carry); the
    /// statistics are worked out once for all three.
    pub fn appearance_scores(&self, patches: &[&[u8]]) -> AppearanceScores {
        let zeros = || vec![0.0; patches.len()];
        if self.appearance.is_none() && self.appearance_neighbours.is_none() && self.felt_slip.is_none() {
            return AppearanceScores {
                nll: zeros(),
                distance: zeros(),
                felt_slip_floor: zeros(),
            };
        }
        let features: Vec<_> = patches.iter().map(|p| appearance_features(p, PATCH)).collect();
        AppearanceScores {
            nll: self.appearance.as_ref().map_or_else(zeros, |m| m.nlls(&features)),
            distance: self
                .appearance_neighbours
                .as_ref()
                .map_or_else(zeros, |m| m.distances(&features)),
            felt_slip_floor: self
                .felt_slip
                .as_ref()
                .map_or_else(zeros, |m| m.floors(&features)),
        }
    }

    /// λ̃ (network output, divided by the label scale) for every patch, all at one velocity history.
    pub fn scaled_lambda(&self, features: &ImageFeatures, history: &[[f32; 2]]) -> Vec<[f32; 4]> {
        let v = velocity_input(history, self.velocity_scale);
        let all: Vec<f32> = std::iter::repeat_n(v, features.count).flatten().collect();
        self.scaled_lambda_each(features, &all)
    }

    /// λ̃ for every patch, each with its own velocity input (row-major [len, 2·n/2], as
    /// [`velocity_input`] makes them). Wrong lengths give an empty result.
    pub fn scaled_lambda_each(&self, features: &ImageFeatures, velocity_inputs: &[f32]) -> Vec<[f32; 4]> {
        if features.is_empty() || velocity_inputs.len() != features.count * 2 * VELOCITIES {
            return Vec::new();
        }
        let velocities = Tensor::<2>::from_data(
            TensorData::new(velocity_inputs.to_vec(), [features.count, 2 * VELOCITIES]),
            &self.device,
        );
        let out = self.net.head(features.tensor.clone(), velocities);
        let values = out.into_data().try_to_vec::<f32>().unwrap_or_default();
        values.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()
    }

    /// The cost of λ̃ predicted at a history of mean |v| `speed`, with the patch's floor
    /// ([`CostFunction::cost`], [`ImageFeatures::floor`]).
    pub fn cost_of(&self, scaled: [f32; 4], speed: f32, floor: f32) -> f32 {
        self.cost.cost(scaled, speed, floor)
    }

    /// Cost in [0, π/2] of every patch at one velocity history, slip and novelty floor included.
    pub fn costs(&self, features: &ImageFeatures, history: &[[f32; 2]]) -> Vec<f32> {
        let speed = mean_speed(history);
        self.scaled_lambda(features, history)
            .into_iter()
            .enumerate()
            .map(|(i, l)| self.cost_of(l, speed, features.floor(i)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Weights that carry a neighbour model whose one reference patch is flat grey: a grey patch
    /// is familiar (no floor), a green one far off costs at least the unfamiliar price, and the
    /// cost the robot sees takes that floor. By hand: k = 1, identity standardisation, so the
    /// distance is the Euclidean one between the two patches' statistics.
    #[test]
    fn the_neighbour_floor_prices_a_patch_unlike_the_reference() {
        use crate::appearance_neighbours::NeighbourModel;
        let flat = |rgb: [u8; 3]| -> Vec<u8> { rgb.repeat(PATCH * PATCH) };
        let (grey, green) = (flat([120, 120, 120]), flat([40, 160, 40]));
        let grey_features = appearance_features(&grey, PATCH);
        let green_features = appearance_features(&green, PATCH);
        let apart: f32 = (0..crate::APPEARANCE_FEATURES)
            .map(|d| (grey_features[d] - green_features[d]).powi(2))
            .sum::<f32>()
            .sqrt();
        assert!(apart > 0.1, "the two patches' statistics must differ ({apart})");
        let neighbours = NeighbourModel {
            reference: vec![grey_features],
            mean: [0.0; crate::APPEARANCE_FEATURES],
            std: [1.0; crate::APPEARANCE_FEATURES],
            k: 1,
            threshold: crate::appearance::AppearanceThreshold {
                familiar: apart / 4.0,
                full: apart / 2.0,
                unfamiliar_cost: 1.2,
            },
        };
        let mut body = crate::examples::costnet_body(1, 1);
        body.tensors.extend(neighbours.to_tensors());
        let model = CostModel::from_body(&body).expect("weights with a neighbour model load");
        assert!(model.appearance_neighbours.is_some());
        let features = model.features(&[&grey, &green]);
        assert!(features.appearance_distance[0].abs() < 1e-5);
        assert!((features.appearance_distance[1] - apart).abs() < 1e-4);
        assert_eq!(features.novelty_floor[0], 0.0);
        assert_eq!(features.novelty_floor[1], std::f32::consts::FRAC_PI_2);
        let costs = model.costs(&features, &[[0.4, 0.0]; VELOCITIES]);
        assert_eq!(costs[1], std::f32::consts::FRAC_PI_2);
    }

    #[test]
    fn the_soft_calibration_is_the_line_inside_and_keeps_the_order_beyond() {
        let t = CALIBRATION_TAIL;
        // Hand-derived: the line between the joins; at the calibration's ends t/2 inside them; the
        // infinities at the ends.
        for x in [t, 0.2, 0.5, 0.8, 1.0 - t] {
            assert!((soft_unit(x) - x).abs() < 1e-6, "{x}");
        }
        assert!((soft_unit(0.0) - t / 2.0).abs() < 1e-7);
        assert!((soft_unit(1.0) - (1.0 - t / 2.0)).abs() < 1e-6);
        assert_eq!(soft_unit(f32::NEG_INFINITY), 0.0);
        assert_eq!(soft_unit(f32::INFINITY), 1.0);
        assert_eq!(soft_unit(f32::NAN), 0.0);
        // Slope 1 on both sides of each join (one-sided difference quotients).
        let h = 1e-3;
        for join in [t, 1.0 - t] {
            let left = (soft_unit(join) - soft_unit(join - h)) / h;
            let right = (soft_unit(join + h) - soft_unit(join)) / h;
            assert!(
                (left - 1.0).abs() < 0.05 && (right - 1.0).abs() < 0.05,
                "{join}: {left} {right}"
            );
        }
        // Strictly increasing and inside (0, 1) far beyond either end: a clamp would tie these.
        let xs: Vec<f32> = (-400..=400).map(|i| i as f32 * 0.025).collect();
        for w in xs.windows(2) {
            let (a, b) = (soft_unit(w[0]), soft_unit(w[1]));
            assert!(a < b && a > 0.0 && b < 1.0, "{} → {a}, {} → {b}", w[0], w[1]);
        }
    }

    #[test]
    fn costs_below_the_calibration_keep_their_order() {
        let f = CostFunction {
            label_scale: [1.0; 4],
            cost_weights: [1.0; 4],
            calibration: CostCalibration {
                c_low: 1.0,
                c_high: 3.0,
            },
            slip: SlipCostParams::default(),
        };
        // Raw 2 is the middle: π/4. Raw 0.2 and 0.6 are both below c_low, and stay apart and in order.
        assert!((f.calibrated(2.0) - FRAC_PI_2 / 2.0).abs() < 1e-6);
        let (a, b) = (f.calibrated(0.2), f.calibrated(0.6));
        assert!(0.0 < a && a < b && b < FRAC_PI_2 * CALIBRATION_TAIL, "{a} {b}");
    }

    /// A label scale of 0.05 for d_error, a 1.2 s window, 0.15 m of least travel, the term from
    /// ρ 0.2 to 0.5; calibration c_low 10, c_high 20, so every raw cost here calibrates near 0.
    fn slip_function() -> CostFunction {
        CostFunction {
            label_scale: [1.0, 1.0, 0.05, 1.0],
            cost_weights: [1.0; 4],
            calibration: CostCalibration {
                c_low: 10.0,
                c_high: 20.0,
            },
            slip: SlipCostParams {
                window_s: 1.2,
                min_travel_m: 0.15,
                from: 0.2,
                full: 0.5,
            },
        }
    }

    fn with_d_error(d_error: f32) -> [f32; 4] {
        [0.0, 0.0, (d_error / 0.05).asinh(), 0.0]
    }

    #[test]
    fn slip_prices_the_share_of_travel_lost_by_hand() {
        let f = slip_function();
        // 0.4 m/s for 1.2 s commands 0.48 m. Lost 0.168 m: ρ = 0.35, halfway from 0.2 to 0.5: π/4.
        let l = with_d_error(-0.168);
        assert!((f.slip_ratio(l, 0.4) - 0.35).abs() < 1e-5);
        assert!(
            (f.slip_cost(l, 0.4) - FRAC_PI_2 / 2.0).abs() < 1e-4,
            "{}",
            f.slip_cost(l, 0.4)
        );
        // The whole 0.48 m lost (stuck): π/2, above anything the calibration gives raw 0.
        let stuck = with_d_error(-0.48);
        assert!((f.cost(stuck, 0.4, 0.0) - FRAC_PI_2).abs() < 1e-5);
        // Slow: 0.05 m/s commands 0.06 m, below the 0.15 m judged: ρ = 0.03 / 0.15 = 0.2, no cost.
        let slow = with_d_error(-0.03);
        assert!((f.slip_ratio(slow, 0.05) - 0.2).abs() < 1e-5);
        assert_eq!(f.slip_cost(slow, 0.05), 0.0);
        // Travel beyond the wheels' (d_error > 0, pushed downhill) is not slip.
        assert_eq!(f.slip_cost(with_d_error(0.3), 0.4), 0.0);
        // Off: nothing, whatever the error.
        let off = CostFunction {
            slip: SlipCostParams::default(),
            ..f
        };
        assert_eq!(off.slip_cost(stuck, 0.4), 0.0);
        // Cost is the largest of the three: a novelty floor above the slip term wins.
        assert!((f.cost(l, 0.4, 1.5) - 1.5).abs() < 1e-6);
    }
}
