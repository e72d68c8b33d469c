//! Rank correlation and error figures for `terrapn-trainer eval`.

pub use terrapn_core::stats::spearman;

/// Spearman's ρ with nuisance variables held (nearly) fixed: the points are grouped by their stratum
/// (`None`: left out), ρ is taken within every stratum of at least [`MIN_STRATUM`] points where it is
/// defined, and the strata's ρ are averaged weighted by their points.
///
/// Why: the speed bins of `eval` are wide (0.2 m/s) and vibration grows as a power of speed and with
/// the turn, so a rank within one bin mixes the maneuver into roughness. Ranking only among samples
/// of one speed (and yaw rate) separates "the labels do not carry the ground" from "the bin mixes
/// maneuvers".
pub fn stratified_spearman<K: Ord + Copy>(a: &[f64], b: &[f64], strata: &[Option<K>]) -> Option<Stratified> {
    if a.len() != b.len() || a.len() != strata.len() {
        return None;
    }
    let mut groups: std::collections::BTreeMap<K, (Vec<f64>, Vec<f64>)> = Default::default();
    for ((&x, &y), k) in a.iter().zip(b).zip(strata) {
        if let Some(k) = k {
            let g = groups.entry(*k).or_default();
            g.0.push(x);
            g.1.push(y);
        }
    }
    let (mut sum, mut points, mut used) = (0.0, 0usize, 0usize);
    for (x, y) in groups.values().filter(|(x, _)| x.len() >= MIN_STRATUM) {
        if let Some(rho) = spearman(x, y) {
            sum += rho * x.len() as f64;
            points += x.len();
            used += 1;
        }
    }
    (points > 0).then(|| Stratified {
        rho: sum / points as f64,
        samples: points,
        strata: used,
    })
}

/// The log-spaced stratum of a positive `value`: values in one stratum lie within a factor `ratio`
/// of each other (`⌊ln value / ln ratio⌋`). `None` for a value ≤ 0 or not finite, or a ratio ≤ 1.
pub fn log_stratum(value: f64, ratio: f64) -> Option<i64> {
    (value > 0.0 && value.is_finite() && ratio > 1.0 && ratio.is_finite())
        .then(|| (value.ln() / ratio.ln()).floor() as i64)
}

/// Fewest points a stratum needs to count in [`stratified_spearman`].
pub const MIN_STRATUM: usize = 5;

/// A within-strata rank correlation and what it covers.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stratified {
    pub rho: f64,
    /// Points in the strata that counted (the rest sat in strata too small or constant).
    pub samples: usize,
    pub strata: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Label = roughness × v⁴ at 14 speeds 5 % apart over 0.2–0.4 m/s (one of eval's bins): across the
    /// bin the speed's factor of 12 swamps the roughness ratios (1.33–1.5); at one speed it cannot.
    #[test]
    fn holding_speed_fixed_recovers_a_ranking_that_speed_hides() {
        let (mut label, mut rough, mut speed) = (vec![], vec![], vec![]);
        for i in 0..200 {
            let r = [1.0, 1.5, 2.0, 3.0][i % 4];
            let v = 0.2 * 1.05f64.powf(((i / 4) % 14) as f64 + 0.5);
            label.push(r * v.powi(4));
            rough.push(r);
            speed.push(v);
        }
        let pooled = spearman(&label, &rough).expect("pooled");
        let strata: Vec<_> = speed.iter().map(|&v| log_stratum(v, 1.05)).collect();
        let matched = stratified_spearman(&label, &rough, &strata).expect("matched");
        assert!(pooled < 0.6, "speed mixes in across the bin: {pooled}");
        // Each speed sits in its own stratum, where the label is roughness times one constant.
        assert!((matched.rho - 1.0).abs() < 1e-12, "{matched:?}");
        assert_eq!((matched.samples, matched.strata), (200, 14));
    }

    #[test]
    fn strata_weigh_by_their_points_and_small_ones_are_left_out() {
        // Stratum A (speed 1.0): 6 points ranked perfectly; stratum B (speed 2.0): 5 points reversed;
        // stratum C (speed 4.0): 2 points, too few to count.
        let a = [1., 2., 3., 4., 5., 6., 5., 4., 3., 2., 1., 1., 2.];
        let b = [1., 2., 3., 4., 5., 6., 1., 2., 3., 4., 5., 1., 2.];
        let key = [1., 1., 1., 1., 1., 1., 2., 2., 2., 2., 2., 4., 4.];
        let strata: Vec<_> = key.iter().map(|&k| log_stratum(k, 1.1)).collect();
        let s = stratified_spearman(&a, &b, &strata).expect("strata");
        assert_eq!((s.samples, s.strata), (11, 2));
        assert!((s.rho - (6.0 - 5.0) / 11.0).abs() < 1e-12, "{s:?}");
        assert_eq!(log_stratum(1.0, 1.0), None);
        assert_eq!(log_stratum(0.0, 1.1), None);
        assert_eq!(
            (log_stratum(2.0, 1.1), log_stratum(4.0, 1.1)),
            (Some(7), Some(14))
        );
    }
}
