//! Novelty from appearance by nearest neighbours: a patch is unfamiliar when the mean distance from
//! its colour and texture statistics ([`appearance_features`](crate::appearance::appearance_features))
//! to their k nearest training patches exceeds the held-out patches' mean plus n standard deviations.
//!
//! Why beside the Gaussian mixture ([`crate::appearance`]): a density over these nine statistics
//! widens its components to cover every trained surface at every distance, and untrained ground
//! whose statistics fall between two trained surfaces (mud between brown tiles and leaves, gravel at
//! 8 m between concrete and leaves) lands in that wide density and looks familiar. Distances to the
//! training patches themselves keep the gaps between surfaces: on the same stores and views the
//! neighbours separated untrained ground better than the mixture in every distance band, and most at
//! 6–10 m (`docs/training.md`, issue 34). The price is a reference set of stored patches instead of a
//! few hundred numbers, bounded by [`MAX_REFERENCE`].

use crate::appearance::{finite_tensor, AppearanceThreshold, APPEARANCE_FEATURES};
use rand::seq::SliceRandom;
use rand::Rng;
use std::f32::consts::FRAC_PI_2;
use terrapn_protocol::NamedTensor;

pub(crate) type Feature = [f32; APPEARANCE_FEATURES];

/// Tensor names: the standardised reference set [N, D], the standardisation [2, D] (mean, std) and
/// [k, familiar_distance, full_distance, unfamiliar_cost].
pub const NEIGHBOURS_REFERENCE: &str = "appearance_neighbours.reference";
pub const NEIGHBOURS_STANDARDISATION: &str = "appearance_neighbours.standardisation";
pub const NEIGHBOURS_THRESHOLD: &str = "appearance_neighbours.threshold";

/// Largest reference set a weights file may carry: it bounds what an untrusted file can make the
/// robot score (N·D multiply-adds per patch) and hold (N·D floats).
pub const MAX_REFERENCE: usize = 4096;
/// Largest k: the search keeps k running minima per patch.
pub const MAX_K: usize = 32;

/// The reference patches' statistics (standardised), how to standardise a new one, and where it
/// turns unfamiliar.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourModel {
    pub reference: Vec<Feature>,
    pub mean: Feature,
    pub std: Feature,
    pub k: usize,
    /// Where the mean k-nearest distance turns a patch unfamiliar (the mixture's scheme).
    pub threshold: AppearanceThreshold,
}

/// How a neighbour model is built from training patches.
#[derive(Debug, Clone, Copy)]
pub struct NeighbourFit {
    /// Reference patches drawn from the training ones (at most [`MAX_REFERENCE`]).
    pub reference: usize,
    pub k: usize,
    pub familiar_sigmas: f32,
    pub full_sigmas: f32,
    pub unfamiliar_cost: f32,
}

impl NeighbourModel {
    fn standardise(&self, x: &Feature) -> Feature {
        std::array::from_fn(|d| (x[d] - self.mean[d]) / self.std[d])
    }

    /// Mean Euclidean distance (standardised units) from `x` to its k nearest reference patches.
    pub fn distance(&self, x: &Feature) -> f32 {
        let nearest = k_nearest(&self.reference, &self.standardise(x), self.k);
        if nearest.is_empty() {
            // No reference at all: nothing is familiar.
            return f32::INFINITY;
        }
        nearest.iter().map(|(d2, _)| d2.sqrt()).sum::<f32>() / nearest.len() as f32
    }

    pub fn distances(&self, xs: &[Feature]) -> Vec<f32> {
        xs.iter().map(|x| self.distance(x)).collect()
    }

    /// The least cost of a patch at this distance ([`AppearanceThreshold::cost_floor`]).
    pub fn cost_floor(&self, distance: f32) -> f32 {
        self.threshold.cost_floor(distance)
    }

    pub fn to_tensors(&self) -> Vec<NamedTensor> {
        let n = self.reference.len() as u32;
        let d = APPEARANCE_FEATURES as u32;
        let flat: Vec<f32> = self.reference.iter().flatten().copied().collect();
        let standardisation: Vec<f32> = self.mean.iter().chain(&self.std).copied().collect();
        vec![
            NamedTensor::from_values(NEIGHBOURS_REFERENCE, &[n, d], &flat),
            NamedTensor::from_values(NEIGHBOURS_STANDARDISATION, &[2, d], &standardisation),
            NamedTensor::from_values(
                NEIGHBOURS_THRESHOLD,
                &[4],
                &[
                    self.k as f32,
                    self.threshold.familiar,
                    self.threshold.full,
                    self.threshold.unfamiliar_cost,
                ],
            ),
        ]
    }

    /// The model from a weights body's tensors: `Ok(None)` when it carries none, an error naming
    /// the tensor when one is malformed (wrong shape, non-finite, a std below [`MIN_STD`], k or N
    /// out of range).
    pub fn from_tensors(tensors: &[NamedTensor]) -> Result<Option<Self>, String> {
        let Some(set) =
            StandardisedSet::from_tensors(tensors, NEIGHBOURS_REFERENCE, NEIGHBOURS_STANDARDISATION)?
        else {
            return Ok(None);
        };
        let (ts, threshold) = finite_tensor(tensors, NEIGHBOURS_THRESHOLD, NEIGHBOURS_REFERENCE)?;
        let k = threshold.first().copied().unwrap_or(0.0);
        let valid_threshold = ts == [4]
            && k.fract() == 0.0
            && (1.0..=MAX_K as f32).contains(&k)
            && threshold[2] >= threshold[1]
            && (0.0..=FRAC_PI_2).contains(&threshold[3]);
        if !valid_threshold {
            return Err(format!(
                "{NEIGHBOURS_THRESHOLD}: [k in 1..={MAX_K}, familiar, full ≥ familiar, unfamiliar_cost in [0, π/2]] needed, got {threshold:?}"
            ));
        }
        Ok(Some(Self {
            reference: set.reference,
            mean: set.mean,
            std: set.std,
            k: k as usize,
            threshold: AppearanceThreshold {
                familiar: threshold[1],
                full: threshold[2],
                unfamiliar_cost: threshold[3],
            },
        }))
    }
}

/// Least std a weights file may carry for a statistic: what a fit never goes below.
/// A smaller one would blow every standardised distance up to infinity, and a lookup would then take
/// whichever reference patches come first.
pub const MIN_STD: f32 = 1e-3;

/// A reference set of standardised statistics and its standardisation, as the neighbour model and
/// the felt-slip memory ([`crate::felt_slip`]) both ship them.
pub(crate) struct StandardisedSet {
    pub reference: Vec<Feature>,
    pub mean: Feature,
    pub std: Feature,
}

impl StandardisedSet {
    /// The set from tensors `reference` [N, D] and `standardisation` [2, D]: `Ok(None)` when the
    /// reference is absent, an error naming the tensor when either is malformed (N outside
    /// 1..=[`MAX_REFERENCE`], wrong shape, non-finite, a std below [`MIN_STD`]).
    pub fn from_tensors(
        tensors: &[NamedTensor],
        reference: &str,
        standardisation: &str,
    ) -> Result<Option<Self>, String> {
        let Some(reference_t) = tensors.iter().find(|t| t.name == reference) else {
            return Ok(None);
        };
        let d = APPEARANCE_FEATURES as u32;
        match reference_t.shape.as_slice() {
            [n, dd] if *dd == d && (1..=MAX_REFERENCE as u32).contains(n) => {}
            s => {
                return Err(format!(
                    "{reference} has shape {s:?}, needs [N in 1..={MAX_REFERENCE}, {d}]"
                ))
            }
        }
        let (_, values) = finite_tensor(tensors, reference, reference)?;
        let (ss, scale) = finite_tensor(tensors, standardisation, reference)?;
        if ss != [2, d] || scale[APPEARANCE_FEATURES..].iter().any(|s| *s < MIN_STD) {
            return Err(format!(
                "{standardisation}: [2, {d}] (means, then stds ≥ {MIN_STD}) needed"
            ));
        }
        let row = |c: &[f32]| -> Feature { std::array::from_fn(|i| c[i]) };
        Ok(Some(Self {
            reference: values.chunks_exact(APPEARANCE_FEATURES).map(row).collect(),
            mean: row(&scale[..APPEARANCE_FEATURES]),
            std: row(&scale[APPEARANCE_FEATURES..]),
        }))
    }
}

/// The k nearest of `reference` to `z` (both standardised) as (squared distance, index), nearest
/// first; fewer when the reference holds fewer (k is clamped to 1..=[`MAX_K`]). Shared by the
/// neighbour novelty test and the felt-slip memory ([`crate::felt_slip`]).
pub(crate) fn k_nearest(reference: &[Feature], z: &Feature, k: usize) -> Vec<(f32, usize)> {
    let k = k.clamp(1, MAX_K).min(reference.len());
    // The k smallest so far, ascending: an insertion keeps them sorted.
    let mut nearest: Vec<(f32, usize)> = Vec::with_capacity(k + 1);
    for (i, r) in reference.iter().enumerate() {
        let d2: f32 = (0..APPEARANCE_FEATURES).map(|d| (z[d] - r[d]).powi(2)).sum();
        if d2.is_nan() {
            // Not comparable: never among the nearest (a NaN patch is then nearest to nothing).
            continue;
        }
        if nearest.len() < k || d2 < nearest[k - 1].0 {
            let at = nearest.partition_point(|(n, _)| *n <= d2);
            nearest.insert(at, (d2, i));
            nearest.truncate(k);
        }
    }
    nearest
}

/// Mean and std (at least 1e-3) of each statistic over `points`: the standardisation a model ships.
pub(crate) fn standardisation(points: &[Feature]) -> (Feature, Feature) {
    let n = points.len().max(1) as f32;
    let mean: Feature = std::array::from_fn(|d| points.iter().map(|x| x[d]).sum::<f32>() / n);
    let std: Feature = std::array::from_fn(|d| {
        let var = points.iter().map(|x| (x[d] - mean[d]).powi(2)).sum::<f32>() / n;
        var.sqrt().max(MIN_STD)
    });
    (mean, std)
}

/// Build the model: a random draw of at most `fit.reference` of `train` as the reference set
/// (standardised by its own mean and std), the threshold from the mean k-nearest distances of
/// `held_out` (of the reference points themselves, less each one's own zero distance, when it has
/// fewer than 20).
/// `None` with fewer training points than k + 1.
pub fn fit(
    train: &[Feature],
    held_out: &[Feature],
    fit: &NeighbourFit,
    rng: &mut impl Rng,
) -> Option<NeighbourModel> {
    let k = fit.k.clamp(1, MAX_K);
    if train.len() <= k {
        return None;
    }
    let mut reference: Vec<Feature> = train.to_vec();
    reference.shuffle(rng);
    reference.truncate(fit.reference.clamp(k + 1, MAX_REFERENCE));
    let (mean, std) = standardisation(&reference);
    let mut model = NeighbourModel {
        reference: Vec::new(),
        mean,
        std,
        k,
        threshold: AppearanceThreshold {
            familiar: f32::INFINITY,
            full: f32::INFINITY,
            unfamiliar_cost: fit.unfamiliar_cost,
        },
    };
    model.reference = reference.iter().map(|x| model.standardise(x)).collect();
    let distances: Vec<f64> = if held_out.len() >= 20 {
        model.distances(held_out).into_iter().map(f64::from).collect()
    } else {
        // A reference point's own distance is 0: ask for one more neighbour and drop it.
        let wider = NeighbourModel {
            k: (k + 1).min(MAX_K),
            ..model.clone()
        };
        let kk = wider.k as f64;
        reference
            .iter()
            .map(|x| f64::from(wider.distance(x)) * kk / (kk - 1.0).max(1.0))
            .collect()
    };
    model.threshold = AppearanceThreshold::from_scores(
        &distances,
        fit.familiar_sigmas,
        fit.full_sigmas,
        fit.unfamiliar_cost,
    );
    Some(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn unit(d: usize, v: f32) -> Feature {
        let mut x = [0.0; APPEARANCE_FEATURES];
        x[d] = v;
        x
    }

    /// Three reference points on one axis, standardisation the identity: the mean distance to the
    /// two nearest, worked by hand.
    #[test]
    fn the_distance_is_the_mean_of_the_k_nearest_by_hand() {
        let model = NeighbourModel {
            reference: vec![unit(0, 0.0), unit(0, 1.0), unit(0, 5.0)],
            mean: [0.0; APPEARANCE_FEATURES],
            std: [1.0; APPEARANCE_FEATURES],
            k: 2,
            threshold: AppearanceThreshold {
                familiar: 1.0,
                full: 3.0,
                unfamiliar_cost: 1.2,
            },
        };
        // From x = 2 on axis 0: distances 2, 1, 3 → the two nearest 1 and 2, mean 1.5.
        assert!((model.distance(&unit(0, 2.0)) - 1.5).abs() < 1e-6);
        // From (0, 0, 4, …) on axis 2: distances 4, √17, √41 → (4 + √17) / 2.
        let expected = (4.0 + 17f32.sqrt()) / 2.0;
        assert!((model.distance(&unit(2, 4.0)) - expected).abs() < 1e-5);
        // With the standardisation: the std halves every distance along axis 0.
        let scaled = NeighbourModel {
            std: [2.0; APPEARANCE_FEATURES],
            ..model.clone()
        };
        assert!((scaled.distance(&unit(0, 4.0)) - 1.5).abs() < 1e-6);
        // The floor: 0 up to 1, 1.2 just beyond, π/2 from 3 on, π/2 for NaN.
        assert_eq!(model.cost_floor(1.0), 0.0);
        assert!((model.cost_floor(2.0) - (1.2 + (FRAC_PI_2 - 1.2) * 0.5)).abs() < 1e-6);
        assert_eq!(model.cost_floor(7.0), FRAC_PI_2);
        assert_eq!(model.cost_floor(f32::NAN), FRAC_PI_2);
        // A patch whose statistics are NaN is nearest to nothing: infinitely far, so unfamiliar.
        assert_eq!(model.distance(&unit(0, f32::NAN)), f32::INFINITY);
    }

    /// Two clusters of training points; a point between them and one far off score above the
    /// threshold, new points drawn from the clusters below it.
    #[test]
    fn ground_between_two_trained_surfaces_is_unfamiliar() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut cluster = |centre: f32, n: usize| -> Vec<Feature> {
            (0..n)
                .map(|_| std::array::from_fn(|_| centre + rng.gen_range(-0.1f32..0.1)))
                .collect()
        };
        let mut train = cluster(0.0, 300);
        train.extend(cluster(2.0, 300));
        let mut held = cluster(0.0, 50);
        held.extend(cluster(2.0, 50));
        let fit_params = NeighbourFit {
            reference: 400,
            k: 5,
            familiar_sigmas: 3.0,
            full_sigmas: 6.0,
            unfamiliar_cost: 1.2,
        };
        let model = fit(&train, &held, &fit_params, &mut ChaCha8Rng::seed_from_u64(4)).expect("fits");
        assert_eq!(model.reference.len(), 400);
        for x in cluster(0.0, 20).iter().chain(&cluster(2.0, 20)) {
            assert_eq!(
                model.cost_floor(model.distance(x)),
                0.0,
                "a trained point flagged"
            );
        }
        for x in [[1.0; APPEARANCE_FEATURES], [5.0; APPEARANCE_FEATURES]] {
            assert!(
                model.cost_floor(model.distance(&x)) >= 1.2,
                "{x:?} called familiar"
            );
        }
    }

    #[test]
    fn the_model_survives_its_tensors_and_malformed_ones_are_refused() {
        let train: Vec<Feature> = (0..50).map(|i| unit(i % 3, i as f32 * 0.1)).collect();
        let fit_params = NeighbourFit {
            reference: 30,
            k: 3,
            familiar_sigmas: 3.0,
            full_sigmas: 6.0,
            unfamiliar_cost: 1.0,
        };
        let model = fit(&train, &[], &fit_params, &mut ChaCha8Rng::seed_from_u64(1)).expect("fits");
        let tensors = model.to_tensors();
        assert_eq!(NeighbourModel::from_tensors(&tensors), Ok(Some(model.clone())));
        assert_eq!(NeighbourModel::from_tensors(&[]), Ok(None));
        let replaced = |name: &str, shape: &[u32], values: &[f32]| -> Vec<NamedTensor> {
            let mut t = tensors.clone();
            for x in t.iter_mut().filter(|x| x.name == name) {
                *x = NamedTensor::from_values(name, shape, values);
            }
            t
        };
        let d = APPEARANCE_FEATURES as u32;
        let bad = [
            replaced(NEIGHBOURS_THRESHOLD, &[4], &[0.0, 1.0, 2.0, 1.0]),
            replaced(NEIGHBOURS_THRESHOLD, &[4], &[2.5, 1.0, 2.0, 1.0]),
            replaced(NEIGHBOURS_THRESHOLD, &[4], &[3.0, 2.0, 1.0, 1.0]),
            replaced(NEIGHBOURS_THRESHOLD, &[4], &[3.0, 1.0, 2.0, 2.0]),
            replaced(
                NEIGHBOURS_STANDARDISATION,
                &[2, d],
                &[0.0; 2 * APPEARANCE_FEATURES],
            ),
            replaced(
                NEIGHBOURS_STANDARDISATION,
                &[2, d],
                &[1e-30; 2 * APPEARANCE_FEATURES],
            ),
            replaced(NEIGHBOURS_REFERENCE, &[1, d + 1], &[0.0; APPEARANCE_FEATURES + 1]),
            replaced(NEIGHBOURS_REFERENCE, &[1, d], &[f32::NAN; APPEARANCE_FEATURES]),
            tensors
                .iter()
                .filter(|t| t.name != NEIGHBOURS_THRESHOLD)
                .cloned()
                .collect(),
        ];
        for (i, t) in bad.iter().enumerate() {
            assert!(
                NeighbourModel::from_tensors(t).is_err(),
                "malformed set {i} accepted"
            );
        }
        let too_many = vec![0.0; (MAX_REFERENCE + 1) * APPEARANCE_FEATURES];
        let t = replaced(NEIGHBOURS_REFERENCE, &[MAX_REFERENCE as u32 + 1, d], &too_many);
        assert!(NeighbourModel::from_tensors(&t).is_err());
    }
}
