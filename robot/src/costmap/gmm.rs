//! A 1-D Gaussian mixture fitted by EM to a weighted histogram, with the number of components chosen
//! by BIC. Working on the histogram (64 bins) instead of the pixels keeps the fit in microseconds.

/// One fitted mixture.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture {
    /// Components sorted by mean: (weight, mean, variance).
    pub components: Vec<(f64, f64, f64)>,
    pub log_likelihood: f64,
    pub bic: f64,
}

impl Mixture {
    pub fn means(&self) -> Vec<f64> {
        self.components.iter().map(|c| c.1).collect()
    }
}

/// A histogram of `values` over [0, max] with `bins` bins: (bin centres, counts, bin width).
pub fn histogram(values: &[f32], bins: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let max = values.iter().copied().fold(0.0f32, f32::max).max(1e-6) as f64;
    let width = max / bins as f64;
    let mut counts = vec![0.0; bins];
    for &v in values {
        let b = ((f64::from(v) / width) as usize).min(bins - 1);
        counts[b] += 1.0;
    }
    let centres = (0..bins).map(|b| (b as f64 + 0.5) * width).collect();
    (centres, counts, width)
}

fn normal_pdf(x: f64, mean: f64, var: f64) -> f64 {
    (-(x - mean).powi(2) / (2.0 * var)).exp() / (2.0 * std::f64::consts::PI * var).sqrt()
}

/// EM for `k` components on (x, weight) pairs; `min_var` keeps a component from collapsing onto a bin.
pub fn fit(x: &[f64], w: &[f64], k: usize, min_var: f64, iterations: usize) -> Option<Mixture> {
    let total: f64 = w.iter().sum();
    if k == 0 || total <= 0.0 || x.len() != w.len() {
        return None;
    }
    // Initialise the means at evenly spaced quantiles of the weighted data.
    let mut cumulative = 0.0;
    let mut means = Vec::with_capacity(k);
    let mut next_q = 1;
    for (xi, wi) in x.iter().zip(w) {
        cumulative += wi;
        while next_q <= k && cumulative >= total * (next_q as f64 - 0.5) / k as f64 {
            means.push(*xi);
            next_q += 1;
        }
    }
    while means.len() < k {
        means.push(*x.last()?);
    }
    let mean_all = x.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / total;
    let var_all = (x
        .iter()
        .zip(w)
        .map(|(a, b)| b * (a - mean_all).powi(2))
        .sum::<f64>()
        / total)
        .max(min_var);
    let mut comps: Vec<(f64, f64, f64)> = means
        .into_iter()
        .map(|m| (1.0 / k as f64, m, var_all / k as f64))
        .collect();
    let mut resp = vec![0.0; x.len() * k];
    let mut log_likelihood = f64::NEG_INFINITY;
    for _ in 0..iterations {
        // E step
        let mut ll = 0.0;
        for (i, xi) in x.iter().enumerate() {
            let row = &mut resp[i * k..(i + 1) * k];
            let mut sum = 0.0;
            for (r, (pi, mu, var)) in row.iter_mut().zip(&comps) {
                *r = pi * normal_pdf(*xi, *mu, *var);
                sum += *r;
            }
            let sum = sum.max(1e-300);
            for r in row.iter_mut() {
                *r /= sum;
            }
            ll += w[i] * sum.ln();
        }
        // M step
        for (j, comp) in comps.iter_mut().enumerate() {
            let nj: f64 = (0..x.len()).map(|i| w[i] * resp[i * k + j]).sum();
            if nj <= 1e-9 {
                continue;
            }
            let mu = (0..x.len()).map(|i| w[i] * resp[i * k + j] * x[i]).sum::<f64>() / nj;
            let var = (0..x.len())
                .map(|i| w[i] * resp[i * k + j] * (x[i] - mu).powi(2))
                .sum::<f64>()
                / nj;
            *comp = (nj / total, mu, var.max(min_var));
        }
        let converged = (ll - log_likelihood).abs() < 1e-5 * ll.abs().max(1.0);
        log_likelihood = ll;
        if converged {
            break;
        }
    }
    comps.sort_by(|a, b| a.1.total_cmp(&b.1));
    let params = (3 * k - 1) as f64;
    Some(Mixture {
        components: comps,
        log_likelihood,
        bic: -2.0 * log_likelihood + params * total.ln(),
    })
}

/// The mixture with the lowest BIC among k = 1..=max_k.
pub fn best_by_bic(x: &[f64], w: &[f64], max_k: usize, min_var: f64) -> Option<Mixture> {
    (1..=max_k.max(1))
        .filter_map(|k| fit(x, w, k, min_var, 60))
        .min_by(|a, b| a.bic.total_cmp(&b.bic))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn mixture_sample(parts: &[(f64, f64, usize)], seed: u64) -> Vec<f32> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        parts
            .iter()
            .flat_map(|&(mean, sd, n)| {
                let d = Normal::new(mean, sd).expect("normal");
                (0..n)
                    .map(|_| d.sample(&mut rng).max(0.0) as f32)
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    fn chosen_k(values: &[f32]) -> usize {
        let (x, w, width) = histogram(values, 64);
        best_by_bic(&x, &w, 5, width * width / 12.0)
            .expect("fit")
            .components
            .len()
    }

    #[test]
    fn bic_picks_the_number_of_components_that_generated_the_data() {
        for seed in 0..3 {
            assert_eq!(chosen_k(&mixture_sample(&[(50.0, 6.0, 4000)], seed)), 1);
            assert_eq!(
                chosen_k(&mixture_sample(&[(20.0, 4.0, 3000), (70.0, 6.0, 2000)], seed)),
                2
            );
            assert_eq!(
                chosen_k(&mixture_sample(
                    &[(15.0, 3.0, 2000), (50.0, 4.0, 2000), (90.0, 5.0, 2000)],
                    seed
                )),
                3
            );
        }
    }

    #[test]
    fn two_components_recover_their_means() {
        let v = mixture_sample(&[(20.0, 3.0, 3000), (80.0, 3.0, 3000)], 9);
        let (x, w, width) = histogram(&v, 64);
        let m = fit(&x, &w, 2, width * width / 12.0, 200).expect("fit");
        let means = m.means();
        assert!(
            (means[0] - 20.0).abs() < 1.5 && (means[1] - 80.0).abs() < 1.5,
            "{means:?}"
        );
    }
}
