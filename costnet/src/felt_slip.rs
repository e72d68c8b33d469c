//! A memory of the slip the robot felt, looked up by appearance: a patch costs at least the slip
//! cost felt on the training patches that look most like it (their colour and texture statistics,
//! [`appearance_features`](crate::appearance::appearance_features)).
//!
//! Why beside the network's own slip term ([`crate::model::slip_cost`]): the network learns slip
//! from its image features, which it shares with every other surface, so a few hundred slip labels
//! of mud among thousands of tiles and concrete either move its prediction little (the mud of the
//! field runs was predicted at −0.04 m against its labels' −0.41 m) or, weighted up, spread the
//! slip to the concrete that looks alike in those features (`docs/training.md`, "Recent replay").
//! The appearance statistics separate mud from the trained surfaces once it is labelled (a
//! random forest shown them: AUROC 0.998), and a nearest-neighbour lookup needs no training: the
//! memory is rebuilt from the trainer's replay at every publish, so the robot feels the mud's price one
//! publish after the labels arrive, and a patch whose nearest neighbours drove freely keeps its
//! price.
//!
//! The reference set is a stratified draw: the last slipping patches to arrive (those whose felt
//! slip costs anything) up to half of it, the others drawn at random. Each reference patch carries the
//! number of training patches of its stratum it stands for, so the lookup (a weighted tail mean of
//! the k nearest) corrects for the stratified draw: the slipping patches, all kept, do not outvote
//! the free ones around them only because more of them were drawn. Bounded by [`MAX_REFERENCE`]
//! patches and k ≤ [`MAX_K`].

use crate::appearance::{finite_tensor, APPEARANCE_FEATURES};
use crate::appearance_neighbours::{k_nearest, standardisation, Feature, StandardisedSet, MAX_K};
use rand::seq::SliceRandom;
use rand::Rng;
use std::f32::consts::FRAC_PI_2;
use terrapn_protocol::NamedTensor;

/// Tensor names: the standardised reference set [N, D], the standardisation [2, D] (mean, std),
/// each reference patch's felt slip cost and weight [N, 2], and [k, quantile].
pub const FELT_SLIP_REFERENCE: &str = "felt_slip.reference";
pub const FELT_SLIP_STANDARDISATION: &str = "felt_slip.standardisation";
pub const FELT_SLIP_VALUES: &str = "felt_slip.values";
pub const FELT_SLIP_PARAMS: &str = "felt_slip.params";

/// Largest reference set a weights file may carry: the neighbour model's bound, checked by the
/// same parser.
pub use crate::appearance_neighbours::MAX_REFERENCE;
/// Largest weight a reference patch may carry: far above any replay (a weight is a count of
/// training samples), and small enough that k of them add up without overflowing.
pub const MAX_WEIGHT: f32 = 1e9;

/// Reference patches with the slip cost felt on each, and how to look a new patch up.
#[derive(Debug, Clone, PartialEq)]
pub struct FeltSlipMemory {
    /// Standardised appearance statistics.
    pub reference: Vec<Feature>,
    /// How a patch's statistics are standardised: (x − mean) / std.
    pub mean: Feature,
    pub std: Feature,
    /// The felt slip cost of each reference patch, in [0, π/2].
    pub cost: Vec<f32>,
    /// How many training patches each reference patch stands for (> 0).
    pub weight: Vec<f32>,
    /// Reference patches a lookup takes.
    pub k: usize,
    /// Where the tail of the k nearest patches' felt cost begins (by weight): a patch gets the
    /// mean of the worse `1 − quantile` of it, so above 0.5 it is priced by the worse of what was
    /// felt on ground that looks like it.
    pub quantile: f32,
}

/// How the memory is drawn.
#[derive(Debug, Clone, Copy)]
pub struct FeltSlipFit {
    /// Reference patches in all (at most [`MAX_REFERENCE`]); at most half of them slipping.
    pub reference: usize,
    pub k: usize,
    pub quantile: f32,
}

impl FeltSlipMemory {
    /// The least cost a patch of these statistics gets: the weighted mean of the worse
    /// `1 − quantile` of its k nearest reference patches' felt cost ([`weighted_tail_mean`]; π/2
    /// for statistics that cannot be compared: NaN or infinite).
    pub fn floor(&self, x: &Feature) -> f32 {
        let z: Feature = std::array::from_fn(|d| (x[d] - self.mean[d]) / self.std[d]);
        if z.iter().any(|v| !v.is_finite()) {
            return FRAC_PI_2;
        }
        let mut nearest: Vec<(f32, f32)> = k_nearest(&self.reference, &z, self.k)
            .into_iter()
            .filter_map(|(_, i)| Some((*self.cost.get(i)?, *self.weight.get(i)?)))
            .collect();
        weighted_tail_mean(&mut nearest, self.quantile)
    }

    /// [`Self::floor`] of every patch of a frame.
    pub fn floors(&self, xs: &[Feature]) -> Vec<f32> {
        xs.iter().map(|x| self.floor(x)).collect()
    }

    /// The memory as the named tensors a weights body carries ([`Self::from_tensors`] reads them).
    pub fn to_tensors(&self) -> Vec<NamedTensor> {
        let n = self.reference.len() as u32;
        let d = APPEARANCE_FEATURES as u32;
        let flat: Vec<f32> = self.reference.iter().flatten().copied().collect();
        let standardisation: Vec<f32> = self.mean.iter().chain(&self.std).copied().collect();
        let values: Vec<f32> = self
            .cost
            .iter()
            .zip(&self.weight)
            .flat_map(|(c, w)| [*c, *w])
            .collect();
        vec![
            NamedTensor::from_values(FELT_SLIP_REFERENCE, &[n, d], &flat),
            NamedTensor::from_values(FELT_SLIP_STANDARDISATION, &[2, d], &standardisation),
            NamedTensor::from_values(FELT_SLIP_VALUES, &[n, 2], &values),
            NamedTensor::from_values(FELT_SLIP_PARAMS, &[2], &[self.k as f32, self.quantile]),
        ]
    }

    /// The memory from a weights body's tensors: `Ok(None)` when it carries none, an error naming
    /// the tensor when one is malformed (wrong shape, non-finite, a std below the neighbour
    /// model's `MIN_STD`, a weight outside (0, [`MAX_WEIGHT`]], a cost outside [0, π/2], k, N or
    /// the quantile out of range).
    pub fn from_tensors(tensors: &[NamedTensor]) -> Result<Option<Self>, String> {
        let Some(set) =
            StandardisedSet::from_tensors(tensors, FELT_SLIP_REFERENCE, FELT_SLIP_STANDARDISATION)?
        else {
            return Ok(None);
        };
        let get = |name: &str| finite_tensor(tensors, name, FELT_SLIP_REFERENCE);
        let n = set.reference.len();
        let (vs, values) = get(FELT_SLIP_VALUES)?;
        let valid_values = vs == [n as u32, 2]
            && values
                .chunks_exact(2)
                .all(|cw| (0.0..=FRAC_PI_2).contains(&cw[0]) && cw[1] > 0.0 && cw[1] <= MAX_WEIGHT);
        if !valid_values {
            return Err(format!(
                "{FELT_SLIP_VALUES}: [{n}, 2] (a cost in [0, π/2], a weight in (0, {MAX_WEIGHT}] per reference patch) needed"
            ));
        }
        let (ps, params) = get(FELT_SLIP_PARAMS)?;
        let k = params.first().copied().unwrap_or(0.0);
        let quantile = params.get(1).copied().unwrap_or(-1.0);
        let valid_params = ps == [2]
            && k.fract() == 0.0
            && (1.0..=MAX_K as f32).contains(&k)
            && (0.0..=1.0).contains(&quantile);
        if !valid_params {
            return Err(format!(
                "{FELT_SLIP_PARAMS}: [k in 1..={MAX_K}, quantile in [0, 1]] needed, got {params:?}"
            ));
        }
        Ok(Some(Self {
            reference: set.reference,
            mean: set.mean,
            std: set.std,
            cost: values.chunks_exact(2).map(|cw| cw[0]).collect(),
            weight: values.chunks_exact(2).map(|cw| cw[1]).collect(),
            k: k as usize,
            quantile,
        }))
    }
}

/// The mean of the worse `1 − q` of (value, weight) pairs, by weight (the conditional value at
/// risk at level q; the largest value at q = 1, 0 for none). Why a tail mean and not the q quantile
/// itself: the quantile is all or nothing, so one free neighbour standing for many patches took a
/// mud patch's floor from the stuck price to 0 (a quarter of its nearest weight slipping or not),
/// and a surface kept a floor on part of its views only (docs/training.md, "The tail of what was
/// felt"). The tail mean grows with the share of similar ground that slipped: the whole felt
/// price once `1 − q` of the nearest weight felt it, that share of the price below.
/// Summed in f64, so large weights neither overflow nor swallow the small ones.
fn weighted_tail_mean(pairs: &mut [(f32, f32)], q: f32) -> f32 {
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let total: f64 = pairs.iter().map(|(_, w)| f64::from(*w)).sum();
    let tail = f64::from(1.0 - q) * total;
    if tail.is_nan() || tail <= 0.0 {
        return pairs.first().map_or(0.0, |(v, _)| *v);
    }
    let (mut taken, mut sum) = (0.0, 0.0);
    for (value, weight) in pairs.iter() {
        let w = f64::from(*weight).min(tail - taken);
        taken += w;
        sum += w * f64::from(*value);
        if taken >= tail {
            break;
        }
    }
    (sum / tail) as f32
}

/// Draw the memory from the patches the robot felt (the trainer passes all of replay's) in the order they arrived (`costs[i]` is the slip cost
/// of patch i's label, in [0, π/2], [`crate::model::slip_cost`]; `features_of(i)` its statistics,
/// asked only of the drawn ones). The slipping patches kept are the last to arrive, not the
/// latest by the robot's clock, which restarts with the robot. A cost that is not finite counts as
/// no slip. `None` when none of them slipped (nothing to remember: the weights then carry no memory
/// and cost the robot nothing) or there are no more than k patches.
pub fn fit(
    costs: &[f32],
    features_of: impl Fn(usize) -> Feature,
    fit: &FeltSlipFit,
    rng: &mut impl Rng,
) -> Option<FeltSlipMemory> {
    let k = fit.k.clamp(1, MAX_K);
    let total = fit.reference.clamp(k + 1, MAX_REFERENCE);
    let felt = |i: usize| {
        if costs[i].is_finite() {
            costs[i].clamp(0.0, FRAC_PI_2)
        } else {
            0.0
        }
    };
    let (mut slipping, mut others): (Vec<usize>, Vec<usize>) = (0..costs.len()).partition(|i| felt(*i) > 0.0);
    if slipping.is_empty() || costs.len() <= k {
        return None;
    }
    let (slipping_total, others_total) = (slipping.len(), others.len());
    // The last slipping patches to arrive: what the ground is like now.
    slipping.drain(..slipping_total.saturating_sub(total / 2));
    others.shuffle(rng);
    others.truncate(total - slipping.len());
    let stands_for = |all: usize, kept: usize| all as f32 / kept.max(1) as f32;
    let weight: Vec<f32> = std::iter::repeat_n(stands_for(slipping_total, slipping.len()), slipping.len())
        .chain(std::iter::repeat_n(
            stands_for(others_total, others.len()),
            others.len(),
        ))
        .collect();
    let chosen: Vec<usize> = slipping.into_iter().chain(others).collect();
    let raw: Vec<Feature> = chosen.iter().map(|i| features_of(*i)).collect();
    let (mean, std) = standardisation(&raw);
    Some(FeltSlipMemory {
        reference: raw
            .iter()
            .map(|x| std::array::from_fn(|d| (x[d] - mean[d]) / std[d]))
            .collect(),
        mean,
        std,
        cost: chosen.iter().map(|i| felt(*i)).collect(),
        weight,
        k,
        quantile: if fit.quantile.is_finite() {
            fit.quantile.clamp(0.0, 1.0)
        } else {
            0.5
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn on_axis(v: f32) -> Feature {
        let mut x = [0.0; APPEARANCE_FEATURES];
        x[0] = v;
        x
    }

    fn memory(points: &[(f32, f32, f32)], k: usize, quantile: f32) -> FeltSlipMemory {
        FeltSlipMemory {
            reference: points.iter().map(|(x, _, _)| on_axis(*x)).collect(),
            mean: [0.0; APPEARANCE_FEATURES],
            std: [1.0; APPEARANCE_FEATURES],
            cost: points.iter().map(|(_, c, _)| *c).collect(),
            weight: points.iter().map(|(_, _, w)| *w).collect(),
            k,
            quantile,
        }
    }

    /// Worked by hand: five reference points on one axis, identity standardisation.
    #[test]
    fn the_floor_is_the_weighted_tail_mean_of_the_nearest_by_hand() {
        // (position, felt cost, weight)
        let m = memory(&m_points(), 3, 0.75);
        let close = |got: f32, want: f32| (got - want).abs() < 1e-6;
        // From 1.0: nearest 1.0, 0.0 and 2.0 → costs {1.5, 1.0, 0.0}, equal weights; the worse
        // quarter is 0.75 of the first's weight → 1.5.
        assert_eq!(m.floor(&on_axis(1.0)), 1.5);
        // The worse half, 1.5 of weight: all of 1.5 and half of 1.0 → (1.5 + 0.5) / 1.5.
        let f = memory(&m_points(), 3, 0.5).floor(&on_axis(1.0));
        assert!(close(f, 2.0 / 1.5), "{f}");
        // From 10.4: nearest 10, 11, then 2 → {1.5, 0.2, 0.0} → the worse quarter → 1.5.
        assert_eq!(m.floor(&on_axis(10.4)), 1.5);
        // The weights: the free patch at 0 standing for 10 patches, two slipping ones for 1 each.
        // The worse quarter of 12 is 3: 1.5 + 1.0 + 1 of the free 0 → 2.5 / 3. The quantile
        // itself would be 0 (the free patch's cumulative 10 / 12 ≥ 0.75).
        let weighted = memory(&[(0.0, 0.0, 10.0), (1.0, 1.0, 1.0), (2.0, 1.5, 1.0)], 3, 0.75);
        let f = weighted.floor(&on_axis(1.0));
        assert!(close(f, 2.5 / 3.0), "{f}");
        // At quantile 1 the worst felt; at 0 the weighted mean of all, (1 + 1.5) / 12.
        assert_eq!(memory(&m_points(), 3, 1.0).floor(&on_axis(1.0)), 1.5);
        let all = memory(&[(0.0, 0.0, 10.0), (1.0, 1.0, 1.0), (2.0, 1.5, 1.0)], 3, 0.0).floor(&on_axis(1.0));
        assert!(close(all, 2.5 / 12.0), "{all}");
        // NaN or infinite statistics cannot be compared: the most.
        assert_eq!(m.floor(&on_axis(f32::NAN)), FRAC_PI_2);
        assert_eq!(m.floor(&on_axis(f32::INFINITY)), FRAC_PI_2);
        // A free patch at the largest weight a file may carry all but cancels two slipping ones.
        let heavy = memory(
            &[(0.0, 0.0, MAX_WEIGHT), (1.0, 1.0, 1.0), (2.0, 1.5, 1.0)],
            3,
            0.75,
        );
        assert!(heavy.floor(&on_axis(1.0)) < 1e-6);
    }

    fn m_points() -> Vec<(f32, f32, f32)> {
        vec![
            (0.0, 0.0, 1.0),
            (1.0, 1.0, 1.0),
            (2.0, 1.5, 1.0),
            (10.0, 0.2, 1.0),
            (11.0, 0.0, 1.0),
        ]
    }

    /// 10 slipping patches and 100 free ones, a reference of 8: the last 4 slipping ones (half),
    /// each standing for 10 / 4 patches, and 4 free ones standing for 100 / 4.
    #[test]
    fn the_draw_keeps_the_last_slipping_patches_to_arrive_and_weights_each_stratum() {
        // Patch i sits at i on the first axis and arrived i-th; the first 10 slipped.
        let costs: Vec<f32> = (0..110).map(|i| if i < 10 { 1.0 } else { 0.0 }).collect();
        let fit_params = FeltSlipFit {
            reference: 8,
            k: 3,
            quantile: 0.75,
        };
        let position = |i: usize| on_axis(i as f32);
        let m =
            fit(&costs, position, &fit_params, &mut ChaCha8Rng::seed_from_u64(1)).expect("something slipped");
        assert_eq!(m.reference.len(), 8);
        assert_eq!(m.cost.iter().filter(|c| **c > 0.0).count(), 4);
        // The slipping ones kept are the last to arrive: 6, 7, 8, 9 (standardised back to positions).
        let mut kept: Vec<f32> = (0..4).map(|i| m.reference[i][0] * m.std[0] + m.mean[0]).collect();
        kept.sort_by(f32::total_cmp);
        for (got, want) in kept.iter().zip([6.0, 7.0, 8.0, 9.0]) {
            assert!((got - want).abs() < 1e-4, "{kept:?}");
        }
        assert!(m.weight[..4].iter().all(|w| (w - 2.5).abs() < 1e-6));
        assert!(m.weight[4..].iter().all(|w| (w - 25.0).abs() < 1e-6));
        // Nothing slipped: no memory.
        assert!(fit(
            &[0.0; 110],
            position,
            &fit_params,
            &mut ChaCha8Rng::seed_from_u64(1)
        )
        .is_none());
    }

    /// Slipping ground between two free clusters in the statistics: it is priced, the free
    /// clusters are not, though every slipping patch is kept and the free ones are drawn 1 in 10.
    #[test]
    fn felt_ground_is_priced_and_ground_that_drove_freely_is_not() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut cluster = |centre: f32, n: usize| -> Vec<Feature> {
            (0..n)
                .map(|_| std::array::from_fn(|_| centre + rng.gen_range(-0.2f32..0.2)))
                .collect()
        };
        let mut features = cluster(0.0, 2000);
        features.extend(cluster(1.0, 100));
        features.extend(cluster(2.0, 2000));
        let costs: Vec<f32> = (0..features.len())
            .map(|i| if (2000..2100).contains(&i) { 1.4 } else { 0.0 })
            .collect();
        let fit_params = FeltSlipFit {
            reference: 500,
            k: 5,
            quantile: 0.75,
        };
        let m = fit(
            &costs,
            |i| features[i],
            &fit_params,
            &mut ChaCha8Rng::seed_from_u64(2),
        )
        .expect("fits");
        assert_eq!(m.reference.len(), 500);
        let share_priced =
            |floors: Vec<f32>| floors.iter().filter(|f| **f > 1.0).count() as f32 / floors.len() as f32;
        assert!(
            share_priced(m.floors(&cluster(1.0, 50))) > 0.9,
            "slipping ground not priced"
        );
        assert!(
            share_priced(m.floors(&cluster(0.0, 50))) < 0.05,
            "free ground priced"
        );
        assert!(
            share_priced(m.floors(&cluster(2.0, 50))) < 0.05,
            "free ground priced"
        );
    }

    #[test]
    fn the_memory_survives_its_tensors_and_malformed_ones_are_refused() {
        let m = memory(&m_points(), 3, 0.75);
        let tensors = m.to_tensors();
        assert_eq!(FeltSlipMemory::from_tensors(&tensors), Ok(Some(m.clone())));
        assert_eq!(FeltSlipMemory::from_tensors(&[]), Ok(None));
        let replaced = |name: &str, shape: &[u32], values: &[f32]| -> Vec<NamedTensor> {
            let mut t = tensors.clone();
            for x in t.iter_mut().filter(|x| x.name == name) {
                *x = NamedTensor::from_values(name, shape, values);
            }
            t
        };
        let d = APPEARANCE_FEATURES as u32;
        let good_values: Vec<f32> = m.cost.iter().zip(&m.weight).flat_map(|(c, w)| [*c, *w]).collect();
        let with_value = |i: usize, v: f32| {
            let mut values = good_values.clone();
            values[i] = v;
            replaced(FELT_SLIP_VALUES, &[5, 2], &values)
        };
        let bad = [
            replaced(FELT_SLIP_PARAMS, &[2], &[0.0, 0.75]),
            replaced(FELT_SLIP_PARAMS, &[2], &[2.5, 0.75]),
            replaced(FELT_SLIP_PARAMS, &[2], &[3.0, 1.5]),
            replaced(FELT_SLIP_PARAMS, &[1], &[3.0]),
            with_value(0, 2.0),
            with_value(0, -0.1),
            with_value(1, 0.0),
            replaced(FELT_SLIP_VALUES, &[4, 2], &good_values[..8]),
            replaced(
                FELT_SLIP_STANDARDISATION,
                &[2, d],
                &[0.0; 2 * APPEARANCE_FEATURES],
            ),
            replaced(
                FELT_SLIP_STANDARDISATION,
                &[2, d],
                &[1e-30; 2 * APPEARANCE_FEATURES],
            ),
            with_value(1, 1e38),
            replaced(FELT_SLIP_REFERENCE, &[1, d + 1], &[0.0; APPEARANCE_FEATURES + 1]),
            replaced(FELT_SLIP_REFERENCE, &[5, d], &[f32::NAN; 5 * APPEARANCE_FEATURES]),
            tensors
                .iter()
                .filter(|t| t.name != FELT_SLIP_VALUES)
                .cloned()
                .collect(),
        ];
        for (i, t) in bad.iter().enumerate() {
            assert!(
                FeltSlipMemory::from_tensors(t).is_err(),
                "malformed set {i} accepted"
            );
        }
        let too_many = vec![0.0; (MAX_REFERENCE + 1) * APPEARANCE_FEATURES];
        let t = replaced(FELT_SLIP_REFERENCE, &[MAX_REFERENCE as u32 + 1, d], &too_many);
        assert!(FeltSlipMemory::from_tensors(&t).is_err());
    }
}
