//! The vibration in an IMU stream: what the ground does to the robot, without what the robot does.
//!
//! The paper takes σ_PC1, σ_PC2 of the raw 6-D IMU window. At low speed the raw window's variance is
//! mostly the maneuver: a turn's yaw rate, the centripetal v·ω, the commanded accelerations. These
//! change over seconds, while the ground's shaking at the speeds a robot drives is faster. So each
//! channel is high-passed first: minus its centred moving average over 1 / `cutoff_hz` seconds (a
//! moving average of width T removes everything slower than about 1/T and passes the rest). The PCA
//! then runs on the remainder, unchanged. The moving average reaches half its width beyond the label
//! window on either side, so callers pass that much context.

use super::pca::{principal_variances, ImuVector};

/// Samples in the moving average for an IMU at `rate_hz` (odd, so it is centred); 0 = no filter.
pub fn high_pass_width(rate_hz: f64, cutoff_hz: f64) -> usize {
    if cutoff_hz <= 0.0 || !rate_hz.is_finite() || rate_hz <= 0.0 {
        return 0;
    }
    ((rate_hz / cutoff_hz).round() as usize).max(1) | 1
}

/// Each channel minus its centred moving average of `width` samples (truncated at the ends of
/// `samples`). `width` 0 or 1 leaves the samples as they are.
pub fn high_pass(samples: &[ImuVector], width: usize) -> Vec<ImuVector> {
    if width <= 1 {
        return samples.to_vec();
    }
    let mut prefix = vec![[0.0; 6]; samples.len() + 1];
    for (i, s) in samples.iter().enumerate() {
        prefix[i + 1] = std::array::from_fn(|c| prefix[i][c] + s[c]);
    }
    let half = width / 2;
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(samples.len()));
            let n = (hi - lo) as f64;
            std::array::from_fn(|c| s[c] - (prefix[hi][c] - prefix[lo][c]) / n)
        })
        .collect()
}

/// (σ_PC1, σ_PC2) of the vibration in `context[window]`: the whole context is filtered, then the
/// window's part is analysed.
pub fn vibration_variances(
    context: &[ImuVector],
    window: std::ops::Range<usize>,
    width: usize,
) -> (f64, f64) {
    let filtered = high_pass(context, width);
    filtered.get(window).map_or((0.0, 0.0), principal_variances)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// 100 Hz samples: a maneuver (a 0.15 Hz serpentine, a yaw-rate step, the centripetal v·ω at
    /// 0.5 m/s) plus a 6 Hz vertical shake of known amplitude.
    fn drive(shake: f64, n: usize) -> Vec<ImuVector> {
        (0..n)
            .map(|i| {
                let t = i as f64 / 100.0;
                let yaw = (TAU * 0.15 * t).sin() + if t > 1.5 { 0.4 } else { 0.0 };
                let lateral = 0.5 * yaw;
                [0.0, lateral, 9.81 + shake * (TAU * 6.0 * t).sin(), 0.0, 0.0, yaw]
            })
            .collect()
    }

    #[test]
    fn the_maneuver_is_removed_and_the_shake_is_kept() {
        let width = high_pass_width(100.0, 1.0);
        assert_eq!(width, 101);
        let context = drive(0.3, 1000);
        let window = 250..400; // 2.5–4 s: the serpentine swings through zero
        let (raw, _) = principal_variances(&context[window.clone()]);
        let (vib, _) = vibration_variances(&context, window.clone(), width);
        // A sinusoid of amplitude A has variance A²/2 = 0.045; the maneuver alone is far larger.
        let shake_only = 0.3f64.powi(2) / 2.0;
        assert!(raw > 2.0 * shake_only, "raw {raw}");
        // The moving average of a 6 Hz sine over 1.01 s is under 3 % of it, so the shake is kept; the
        // yaw step at t = 1.5 s lies in the context, outside the window.
        assert!(
            (vib / shake_only - 1.0).abs() < 0.15,
            "vibration {vib} vs {shake_only}"
        );
        // Without a shake, what is left of the maneuver is a small fraction of what it was.
        let (still, _) = vibration_variances(&drive(0.0, 1000), window, width);
        assert!(still < 0.05 * raw, "maneuver left {still} of {raw}");
    }

    #[test]
    fn zero_cutoff_is_the_papers_raw_window() {
        assert_eq!(high_pass_width(100.0, 0.0), 0);
        let context = drive(0.3, 300);
        assert_eq!(
            vibration_variances(&context, 50..200, 0),
            principal_variances(&context[50..200])
        );
    }
}
