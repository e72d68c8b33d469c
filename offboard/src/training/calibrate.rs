//! What ships beside the network's parameters: the label scale, the cost calibration and the novelty
//! prototypes. All are fitted on training data once per publication, never per frame on the robot.

use super::dataset::Item;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use terrapn_costnet::model::{scale_label, CostFunction};
use terrapn_costnet::{CostNet, IMAGE_FEATURES, PATCH};
use terrapn_protocol::{CostCalibration, SlipCostParams};

/// The `p`-th percentile (0–100) of `values`, linearly interpolated; 0 for no values.
pub fn percentile(values: &[f32], p: f64) -> f32 {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    let at = (p / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    let frac = (at - lo as f64) as f32;
    v[lo] + (v[hi] - v[lo]) * frac
}

/// Per-component robust scale: the `p`-th percentile of |λ_k| (at least 1e-6).
pub fn label_scale<'a>(items: impl Iterator<Item = &'a Item> + Clone, p: f64) -> [f32; 4] {
    std::array::from_fn(|k| {
        let abs: Vec<f32> = items.clone().map(|i| i.label[k].abs()).collect();
        percentile(&abs, p).max(1e-6)
    })
}

/// Fewest labels at cruising speed the calibration is fitted on; with fewer it takes every label.
pub const MIN_CALIBRATION_LABELS: usize = 50;

/// How the cost's 0 and π/2 are fitted: raw costs at `percentiles` of the training labels felt at
/// `min_speed` (m/s) or faster set the calibration line's ends, 0 and π/2 (the cost bends into
/// order-keeping tails near each end: `terrapn_costnet::model::soft_unit`).
#[derive(Debug, Clone, Copy)]
pub struct CalibrationFit {
    pub label_scale: [f32; 4],
    pub cost_weights: [f32; 4],
    pub percentiles: [f64; 2],
    pub min_speed: f32,
}

/// Fit the calibration on the labels felt at cruising speed. Over every label, its ends moved with
/// the speeds the collection happened to drive: vibration grows steeply with speed, so a collection
/// with many slow samples put the low percentile at a slow label, and smooth ground at cruising
/// speed then cost 0.4 rad instead of ≈ 0 (the planner circled). Fewer than
/// [`MIN_CALIBRATION_LABELS`] fast labels: every label.
pub fn calibration<'a>(
    items: impl Iterator<Item = &'a Item> + Clone,
    fit: &CalibrationFit,
) -> CostCalibration {
    let fast = items.clone().filter(|i| i.speed >= fit.min_speed).count();
    let min_speed = if fast >= MIN_CALIBRATION_LABELS {
        fit.min_speed
    } else {
        f32::NEG_INFINITY
    };
    raw_percentiles(
        items.filter(|i| i.speed >= min_speed),
        fit.label_scale,
        fit.cost_weights,
        fit.percentiles,
    )
}

/// Raw costs of `items`' labels at the two percentiles: the calibration line's ends, 0 and π/2.
fn raw_percentiles<'a>(
    items: impl Iterator<Item = &'a Item>,
    label_scale: [f32; 4],
    cost_weights: [f32; 4],
    percentiles: [f64; 2],
) -> CostCalibration {
    let f = CostFunction {
        label_scale,
        cost_weights,
        calibration: CostCalibration {
            c_low: 0.0,
            c_high: 1.0,
        },
        // The calibration spans the raw cost alone; slip is priced beside it.
        slip: SlipCostParams::default(),
    };
    let raw: Vec<f32> = items.map(|i| f.raw(scale_label(i.label, label_scale))).collect();
    let c_low = percentile(&raw, percentiles[0]);
    let c_high = percentile(&raw, percentiles[1]).max(c_low + 1e-3);
    CostCalibration { c_low, c_high }
}

/// Image features [len, IMAGE_FEATURES] of `items` through the inference network.
pub fn features(net: &CostNet, items: &[&Item]) -> Vec<[f32; IMAGE_FEATURES]> {
    use burn::prelude::*;
    use terrapn_costnet::model::patch_input;
    let device = Device::flex();
    let mut out = Vec::with_capacity(items.len());
    for chunk in items.chunks(128) {
        let patches: Vec<&[u8]> = chunk.iter().map(|i| i.patch.as_slice()).collect();
        let input = Tensor::<4>::from_data(
            TensorData::new(patch_input(&patches), [chunk.len(), 3, PATCH, PATCH]),
            &device,
        );
        let values = net
            .image_features(input)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        out.extend(
            values
                .chunks_exact(IMAGE_FEATURES)
                .map(|c| std::array::from_fn(|i| c[i])),
        );
    }
    out
}

fn squared_distance(a: &[f32; IMAGE_FEATURES], b: &[f32; IMAGE_FEATURES]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The nearest prototype of a feature and the distance to it.
pub fn nearest(prototypes: &[[f32; IMAGE_FEATURES]], f: &[f32; IMAGE_FEATURES]) -> (usize, f32) {
    let (k, d2) = prototypes
        .iter()
        .enumerate()
        .map(|(k, p)| (k, squared_distance(p, f)))
        .fold((0, f32::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    (k, d2.sqrt())
}

/// k-means (Lloyd, k-means++-style farthest seeding from a random start), `iterations` rounds.
pub fn kmeans(
    points: &[[f32; IMAGE_FEATURES]],
    k: usize,
    iterations: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<[f32; IMAGE_FEATURES]> {
    if points.is_empty() || k == 0 {
        return Vec::new();
    }
    let k = k.min(points.len());
    let mut centres = vec![*points.choose(rng).unwrap_or(&points[0])];
    let mut d2: Vec<f32> = points.iter().map(|p| squared_distance(p, &centres[0])).collect();
    while centres.len() < k {
        let (far, _) = d2.iter().enumerate().fold(
            (0, -1.0f32),
            |best, (i, &d)| if d > best.1 { (i, d) } else { best },
        );
        centres.push(points[far]);
        for (d, p) in d2.iter_mut().zip(points) {
            *d = d.min(squared_distance(p, &points[far]));
        }
    }
    for _ in 0..iterations {
        let mut sums = vec![[0.0f32; IMAGE_FEATURES]; k];
        let mut counts = vec![0usize; k];
        for p in points {
            let (best, _) = centres
                .iter()
                .enumerate()
                .map(|(i, c)| (i, squared_distance(p, c)))
                .fold((0, f32::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            counts[best] += 1;
            for (s, x) in sums[best].iter_mut().zip(p) {
                *s += x;
            }
        }
        for ((c, s), n) in centres.iter_mut().zip(&sums).zip(&counts) {
            if *n > 0 {
                *c = std::array::from_fn(|i| s[i] / *n as f32);
            }
        }
    }
    centres
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn item(sigma: f32, speed: f32) -> Item {
        Item {
            patch: Vec::new(),
            velocities: Vec::new(),
            label: [sigma, 0.0, 0.0, 0.0],
            command: [speed, 0.0],
            speed,
            yaw_rate: 0.0,
            surface: None,
            t: 0.0,
            row: 0,
        }
    }

    /// 100 slow labels of σ = 0.01 and `fast` labels σ = 1 + i / 99 at 0.45 m/s.
    fn slow_and_fast(fast: usize) -> Vec<Item> {
        let mut items: Vec<Item> = (0..100).map(|_| item(0.01, 0.1)).collect();
        items.extend((0..fast).map(|i| item(1.0 + i as f32 / 99.0, 0.45)));
        items
    }

    /// With a label [σ, 0, 0, 0], scale s and weight 1 the raw cost is asinh(σ / s) (by hand from
    /// c = sqrt(λ̃ᵀWλ̃)); the fast labels' 2nd percentile is σ = 1 + 1.98 / 99 = 1.02, their 98th
    /// 1 + 97.02 / 99 = 1.98.
    #[test]
    fn the_calibration_is_fitted_on_the_labels_felt_at_cruising_speed() {
        let s = 0.5f32;
        let fit = CalibrationFit {
            label_scale: [s, 1.0, 1.0, 1.0],
            cost_weights: [1.0, 1.0, 0.5, 0.5],
            percentiles: [2.0, 98.0],
            min_speed: 0.35,
        };
        let items = slow_and_fast(100);
        let c = calibration(items.iter(), &fit);
        assert!((c.c_low - (1.02f32 / s).asinh()).abs() < 1e-4, "{c:?}");
        assert!((c.c_high - (1.98f32 / s).asinh()).abs() < 1e-4, "{c:?}");
        // Over every label (min_speed 0) the low end is a slow label's: what moved with the mix.
        let all = calibration(
            items.iter(),
            &CalibrationFit {
                min_speed: 0.0,
                ..fit
            },
        );
        assert!((all.c_low - (0.01f32 / s).asinh()).abs() < 1e-4, "{all:?}");
        // Too few fast labels: every label, not a percentile of a handful.
        let few = slow_and_fast(MIN_CALIBRATION_LABELS - 1);
        let c = calibration(few.iter(), &fit);
        assert!((c.c_low - (0.01f32 / s).asinh()).abs() < 1e-4, "{c:?}");
    }

    #[test]
    fn percentiles_interpolate() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert_eq!(percentile(&v, 100.0), 5.0);
        assert_eq!(percentile(&v, 12.5), 1.5);
    }

    #[test]
    fn kmeans_finds_two_well_separated_clusters() {
        let mut points = Vec::new();
        for i in 0..50 {
            let mut a = [0.0f32; IMAGE_FEATURES];
            a[0] = (i % 5) as f32 * 0.01;
            let mut b = [0.0f32; IMAGE_FEATURES];
            b[0] = 10.0 + (i % 5) as f32 * 0.01;
            points.push(a);
            points.push(b);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut centres = kmeans(&points, 2, 5, &mut rng);
        centres.sort_by(|a, b| a[0].total_cmp(&b[0]));
        assert!((centres[0][0] - 0.02).abs() < 1e-4 && (centres[1][0] - 10.02).abs() < 1e-4);
    }
}
