//! Whether a due publication goes out: the candidate against the published network, on the same
//! held-out samples, with the noise of that comparison taken into account.
//!
//! Why not "never publish a candidate that validates worse": the validation set, the newest few
//! hundred held-out samples, is a few 5 s blocks of time, and what a block holds is chance (a stuck
//! episode in mud is a handful of seconds). Held back by any margin, 19 candidates in a row scored
//! 1–16 % above the published network in one field run, and the robot drove ten trials on a
//! version from the first 13 s (docs/training.md, "the publication gate froze it"); with this gate
//! six runs of the same scenario held back none. Here the candidate is held back only when it is
//! worse by more than `sigmas` standard errors of the mean difference, and that error is measured
//! over the blocks, not the samples: neighbouring samples of one block share most of their label's
//! window, so counted one by one they would make any difference look certain.

use super::trainer::mean_loss;

/// What the gate saw and decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// Mean loss of the candidate and of the published network over the same samples.
    pub candidate: f32,
    pub published: f32,
    /// Standard error of the mean of the per-sample differences, clustered by block (0 with fewer
    /// than two blocks: then nothing measures the noise and the gate is strict).
    pub standard_error: f32,
    pub held_back: bool,
}

/// Judge a candidate from each sample's loss under the candidate and under the published network
/// (same samples, same order) and the held-out block each sample belongs to. A candidate whose
/// loss cannot be had (NaN) is held back; a published network whose loss cannot be had never holds
/// a candidate back.
pub fn judge(candidate: &[f32], published: &[f32], blocks: &[i64], sigmas: f64) -> Verdict {
    let (c, p) = (mean_loss(candidate), mean_loss(published));
    let standard_error = clustered_standard_error(candidate, published, blocks);
    let held_back = if c.is_nan() {
        true
    } else if !p.is_finite() || candidate.len() != published.len() {
        false
    } else {
        f64::from(c) - f64::from(p) > sigmas * standard_error
    };
    Verdict {
        candidate: c,
        published: p,
        standard_error: standard_error as f32,
        held_back,
    }
}

/// The cluster-robust standard error of mean(c − p): √(G/(G−1) · Σ_b (Σ_{i∈b} (d_i − d̄))²) / N over
/// G blocks and N samples. 0 with fewer than two blocks, or mismatched inputs.
fn clustered_standard_error(candidate: &[f32], published: &[f32], blocks: &[i64]) -> f64 {
    let n = candidate.len();
    if n == 0 || published.len() != n || blocks.len() != n {
        return 0.0;
    }
    let d: Vec<f64> = candidate
        .iter()
        .zip(published)
        .map(|(&c, &p)| f64::from(c) - f64::from(p))
        .collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let mut sums: std::collections::HashMap<i64, f64> = std::collections::HashMap::new();
    for (di, b) in d.iter().zip(blocks) {
        *sums.entry(*b).or_default() += di - mean;
    }
    let g = sums.len() as f64;
    if sums.len() < 2 || !mean.is_finite() {
        return 0.0;
    }
    let ss: f64 = sums.values().map(|s| s * s).sum();
    (g / (g - 1.0) * ss).sqrt() / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four blocks of two samples; the candidate is worse by 0.1, 0.3, −0.1, 0.1 per block (both
    /// samples alike). By hand: d̄ = 0.1, block sums of d − d̄ = 0, 0.4, −0.4, 0, so
    /// SE = √(4/3 · 0.32) / 8 = 0.0816…; the candidate is worse by 1.22 SE.
    #[test]
    fn the_standard_error_is_measured_over_blocks_by_hand() {
        let published = [1.0f32; 8];
        let candidate = [1.1f32, 1.1, 1.3, 1.3, 0.9, 0.9, 1.1, 1.1];
        let blocks = [0, 0, 1, 1, 2, 2, 3, 3];
        let strict = judge(&candidate, &published, &blocks, 0.0);
        let expected_se = (4.0f64 / 3.0 * 0.32).sqrt() / 8.0;
        assert!(
            (f64::from(strict.standard_error) - expected_se).abs() < 1e-6,
            "{strict:?}"
        );
        assert!((strict.candidate - 1.1).abs() < 1e-6 && (strict.published - 1.0).abs() < 1e-6);
        assert!(strict.held_back, "worse at all, held back by the strict gate");
        assert!(
            judge(&candidate, &published, &blocks, 1.0).held_back,
            "1.22 SE > 1"
        );
        assert!(
            !judge(&candidate, &published, &blocks, 2.0).held_back,
            "1.22 SE < 2"
        );
    }

    /// The blocks given decide the error, not the samples' order: in one block nothing measures
    /// the noise (the gate is strict); with every sample its own block the error is that of eight
    /// single differences, by hand.
    #[test]
    fn the_same_samples_in_other_blocks_give_another_error() {
        let published = [1.0f32; 8];
        let candidate = [1.1f32, 1.1, 1.3, 1.3, 0.9, 0.9, 1.1, 1.1];
        let one_block: Vec<i64> = vec![7; 8];
        let v = judge(&candidate, &published, &one_block, 2.0);
        assert_eq!(v.standard_error, 0.0, "one block: no noise measured");
        assert!(v.held_back, "and then the gate is strict");
        let each_own: Vec<i64> = (0..8).collect();
        let v = judge(&candidate, &published, &each_own, 0.0);
        // d − d̄ = 0, 0, .2, .2, −.2, −.2, 0, 0: SE = √(8/7 · 0.16) / 8.
        let expected = (8.0f64 / 7.0 * 0.16).sqrt() / 8.0;
        assert!((f64::from(v.standard_error) - expected).abs() < 1e-6, "{v:?}");
    }

    #[test]
    fn a_better_candidate_always_goes_out_and_an_unknown_one_never_does() {
        let published = [1.0f32, 1.0, 1.0, 1.0];
        let better = [0.9f32, 0.8, 0.95, 0.9];
        let blocks = [0, 0, 1, 1];
        assert!(!judge(&better, &published, &blocks, 0.0).held_back);
        let unknown = [f32::NAN, 0.8, 0.95, 0.9];
        assert!(judge(&unknown, &published, &blocks, 10.0).held_back);
        let no_reference = [f32::NAN; 4];
        assert!(!judge(&[2.0; 4], &no_reference, &blocks, 0.0).held_back);
    }
}
