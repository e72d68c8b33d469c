//! Small statistics every crate reports with.

/// The median (mean of the middle two for an even count); NaN for no values. Sorts `values`.
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

/// The `q`-quantile (0–1) of `values` by the nearest rank (the smallest value with at least a share
/// q of the values at or below it); NaN for no values.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

/// Ranks (1-based) with ties given their average rank.
fn ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = rank;
        }
        i = j + 1;
    }
    ranks
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    if a.len() < 2 || a.len() != b.len() {
        return None;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    (va > 0.0 && vb > 0.0).then(|| cov / (va * vb).sqrt())
}

/// Spearman's ρ (ties averaged); `None` with fewer than 2 points or a constant input.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    pearson(&ranks(a), &ranks(b))
}

/// Area under the ROC curve of `scores` for telling `positives` from `negatives` (higher = more
/// positive): the Mann–Whitney probability that a random positive outscores a random negative, ties
/// counted half. `None` when either side is empty or a score is NaN.
pub fn auroc(positives: &[f64], negatives: &[f64]) -> Option<f64> {
    if positives.is_empty() || negatives.is_empty() {
        return None;
    }
    let all: Vec<f64> = positives.iter().chain(negatives).copied().collect();
    if all.iter().any(|x| x.is_nan()) {
        return None;
    }
    let r = ranks(&all);
    let (p, n) = (positives.len() as f64, negatives.len() as f64);
    let rank_sum: f64 = r[..positives.len()].iter().sum();
    Some((rank_sum - p * (p + 1.0) / 2.0) / (p * n))
}

/// Fisher's z variance factor for Spearman's ρ (Fieller, Hartley & Pearson 1957): var z ≈ 1.06/(n − 3).
const SPEARMAN_Z_VARIANCE: f64 = 1.06;

/// The standard normal's 97.5th percentile: a two-sided 95 % interval.
const Z_975: f64 = 1.959_963_984_540_054;

/// The 95 % interval of a Spearman ρ measured on `n` independent pairs (Fisher's z with the
/// variance of [`SPEARMAN_Z_VARIANCE`]); `None` below 4 pairs or for a non-finite ρ. Why: a speed
/// bin holds 40–200 held-out samples, and two networks trained on one store differed by more than
/// a goal's margin in one bin; the interval says whether a figure can tell a goal met from one
/// missed. Samples that share an IMU window or a stretch of ground are not independent, so read it
/// as the least the figure is uncertain by.
pub fn spearman_interval95(rho: f64, n: usize) -> Option<[f64; 2]> {
    if n < 4 || !rho.is_finite() {
        return None;
    }
    let z = rho.clamp(-1.0, 1.0).atanh();
    let half = Z_975 * (SPEARMAN_Z_VARIANCE / (n - 3) as f64).sqrt();
    Some([(z - half).tanh(), (z + half).tanh()])
}

/// The exponent k of a power law y ≈ c·x^k: the least-squares slope of ln y on ln x over the pairs
/// where both are positive and finite. `None` with fewer than 3 such pairs or with x spanning less
/// than 10 %, where a slope says nothing. Why: vibration against speed is a power law, and its
/// exponent (the simulator's against the real robot's) decides how much a speed bin's spread of
/// speeds moves the labels.
pub fn log_log_slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite() && **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    let (lo, hi) = pairs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    if pairs.len() < 3 || hi - lo < 1.1_f64.ln() {
        return None;
    }
    let n = pairs.len() as f64;
    let mx = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pairs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pairs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pairs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some(sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::{auroc, log_log_slope, median, quantile, ranks, spearman, spearman_interval95};

    /// Nearest rank by hand: of 1..=8, the quarter is the 2nd value, the median the 4th, 0.3 the
    /// 3rd (2.4 rounds up), 0 and 1 the ends, and one value is every quantile.
    #[test]
    fn the_quantile_is_the_nearest_rank() {
        let v = [8.0, 3.0, 1.0, 6.0, 2.0, 7.0, 5.0, 4.0];
        assert_eq!(quantile(&v, 0.25), 2.0);
        assert_eq!(quantile(&v, 0.5), 4.0);
        // Between ranks the next one up: 0.3 · 8 = 2.4 → the 3rd value.
        assert_eq!(quantile(&v, 0.3), 3.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 8.0);
        // 1..=200: rank ⌈0.99 × 200⌉ = 198.
        let long: Vec<f64> = (1..=200).rev().map(f64::from).collect();
        assert_eq!(quantile(&long, 0.99), 198.0);
        assert_eq!(quantile(&[5.0], 0.3), 5.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    /// y = 3 x^1.5 exactly gives 1.5; ln-symmetric scatter around y = x² (×e and ×1/e at two
    /// x of the same log-distance from the centre) leaves the slope 2 by hand; non-positive pairs
    /// are left out and too narrow a spread of x gives no slope.
    #[test]
    fn the_exponent_of_a_power_law_by_hand() {
        let x = [0.1, 0.2, 0.4, 0.8];
        let y: Vec<f64> = x.iter().map(|v: &f64| 3.0 * v.powf(1.5)).collect();
        assert!((log_log_slope(&x, &y).expect("slope") - 1.5).abs() < 1e-12);
        let e = std::f64::consts::E;
        let (x, y) = ([1.0, 2.0, 4.0, 0.0], [1.0 * e, 4.0, 16.0 * e, 5.0]);
        // ln x = 0, ln 2, 2 ln 2 with residuals +1, 0, +1 around 2 ln x: the residuals are
        // symmetric in ln x, so the slope stays 2.
        assert!((log_log_slope(&x, &y).expect("slope") - 2.0).abs() < 1e-12);
        assert_eq!(log_log_slope(&[0.40, 0.41, 0.42], &[1.0, 2.0, 3.0]), None);
        assert_eq!(log_log_slope(&[0.1, 0.2], &[1.0, 2.0]), None);
    }

    #[test]
    fn odd_even_and_empty() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn spearman_of_hand_computed_cases() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 35.0]), Some(1.0));
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), Some(-1.0));
        // x ranks 1 2 3 4 5, y ranks 2 1 4 3 5: d² = 1+1+1+1+0 = 4, ρ = 1 − 6·4/(5·24) = 0.8
        let r = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]).expect("rho");
        assert!((r - 0.8).abs() < 1e-12, "{r}");
        assert_eq!(spearman(&[1.0, 1.0], &[1.0, 2.0]), None);
    }

    #[test]
    fn ties_share_their_average_rank() {
        assert_eq!(ranks(&[5.0, 1.0, 5.0, 3.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }

    #[test]
    fn the_interval_matches_a_hand_computation() {
        // ρ = 0.75, n = 42: z = atanh 0.75 = 0.97296, half = 1.95996·sqrt(1.06/39) = 0.32313,
        // tanh(0.64983) = 0.57156, tanh(1.29609) = 0.86071 (Python's math module, by hand).
        let [lo, hi] = spearman_interval95(0.75, 42).expect("interval");
        assert!(
            (lo - 0.571_556).abs() < 1e-5 && (hi - 0.860_710).abs() < 1e-5,
            "{lo} {hi}"
        );
        assert_eq!(spearman_interval95(0.5, 3), None);
        assert_eq!(spearman_interval95(f64::NAN, 50), None);
        assert_eq!(spearman_interval95(1.0, 50), Some([1.0, 1.0]));
    }

    /// Independent of the formula: pairs drawn from a bivariate normal of correlation r have the
    /// population Spearman ρ = (6/π)·asin(r/2) (Pearson 1907), so about 95 % of intervals measured
    /// on fresh draws must hold it. A 32-bit xorshift with Box–Muller keeps the test free of crates.
    #[test]
    fn about_95_percent_of_intervals_hold_the_true_rank_correlation() {
        let mut state = 0x9e37_79b9_u32;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (f64::from(state) + 0.5) / 4_294_967_296.0
        };
        let mut normal = move || {
            let (u, v) = (uniform(), uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let (r, n, trials) = (0.7_f64, 50, 600);
        let truth = 6.0 / std::f64::consts::PI * (r / 2.0).asin();
        let mut held = 0;
        for _ in 0..trials {
            let (a, b): (Vec<f64>, Vec<f64>) = (0..n)
                .map(|_| {
                    let (x, e) = (normal(), normal());
                    (x, r * x + (1.0 - r * r).sqrt() * e)
                })
                .unzip();
            let rho = spearman(&a, &b).expect("rho");
            let [lo, hi] = spearman_interval95(rho, n).expect("interval");
            held += usize::from(lo <= truth && truth <= hi);
        }
        let coverage = held as f64 / trials as f64;
        // 600 trials at 95 %: the binomial's standard deviation is 0.9 %; 3.5 σ either side.
        assert!((0.918..=0.982).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn auroc_counts_the_pairs_a_positive_wins_by_hand() {
        // Positives {3, 5}, negatives {1, 3, 4}: of the 6 pairs, 5 > 1, 5 > 3, 5 > 4, 3 > 1 win and
        // 3 = 3 ties (half): (4 + 0.5) / 6.
        let a = auroc(&[3.0, 5.0], &[1.0, 3.0, 4.0]).expect("both sides");
        assert!((a - 4.5 / 6.0).abs() < 1e-12, "{a}");
        assert_eq!(auroc(&[2.0], &[1.0]), Some(1.0));
        assert_eq!(auroc(&[1.0], &[2.0]), Some(0.0));
        assert_eq!(auroc(&[], &[1.0]), None);
        assert_eq!(auroc(&[f64::NAN], &[1.0]), None);
    }
}
