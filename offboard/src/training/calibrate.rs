//! What ships beside the network's parameters: the label scale, the cost calibration and the novelty
//! prototypes. All are fitted on training data once per publication, never per frame on the robot.

use super::dataset::Item;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use terrapn_costnet::model::{scale_label, CostFunction};
use terrapn_costnet::{CostNet, IMAGE_FEATURES, PATCH};
use terrapn_protocol::CostCalibration;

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

/// Raw costs of the training labels at the two percentiles map to 0 and π/2.
pub fn calibration<'a>(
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
