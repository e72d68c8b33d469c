//! Velocity-balanced replay: how often each training sample is drawn.
//!
//! A collection spends most of its time cruising (in the shipped one 60–70 % of the labels are felt
//! at 0.4–0.6 m/s driving straight), so a uniform draw teaches the network the slow, turning and
//! in-between histories from a few percent of its batches, while the planner costs the ground at
//! every velocity of its dynamic window. Each sample is drawn with weight 1 / n^exponent, n the
//! training samples sharing its cell of a (mean speed, mean |ω|) grid: the velocity the label was
//! felt at, known to the robot (no ground truth). 0 is the uniform draw; 1 gives every occupied cell
//! the same share of the batches, however few samples it holds.

use super::dataset::grid_bin;
use rand::seq::index;
use rand::Rng;
use std::collections::HashMap;

/// Which cell of the grid, and how hard to even them out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Balance {
    /// 0 (uniform) to 1 (every occupied cell equal).
    pub exponent: f64,
    /// Cells per axis over [0, v_max] and [0, ω_max].
    pub per_axis: usize,
    /// (v_max, ω_max): the velocity input's scale.
    pub scale: [f32; 2],
}

impl Balance {
    /// The cell of a history with mean speed `speed` (m/s) and mean |ω| `yaw_rate` (rad/s).
    pub fn cell_of(&self, speed: f32, yaw_rate: f32) -> (usize, usize) {
        let bin = |x: f32, max: f32| grid_bin(x.abs() / max.max(1e-6), self.per_axis);
        (bin(speed, self.scale[0]), bin(yaw_rate, self.scale[1]))
    }

    /// Draw weights of samples in these cells: 1 / (samples in the cell)^exponent each.
    pub fn weights(&self, cells: &[(usize, usize)]) -> Vec<f64> {
        let mut counts: HashMap<(usize, usize), usize> = HashMap::new();
        for c in cells {
            *counts.entry(*c).or_default() += 1;
        }
        cells
            .iter()
            .map(|c| (counts[c] as f64).powf(-self.exponent))
            .collect()
    }
}

/// `amount` distinct indices of `0..len` (at most `len`), drawn by `weights` when there is one per
/// index, else uniformly (also when the weights cannot be drawn from, e.g. all zero).
pub fn draw<R: Rng>(rng: &mut R, weights: &[f64], len: usize, amount: usize) -> Vec<usize> {
    let amount = amount.min(len);
    let weighted = (weights.len() == len)
        .then(|| index::sample_weighted(rng, len, |i| weights[i], amount).ok())
        .flatten();
    weighted
        .unwrap_or_else(|| index::sample(rng, len, amount))
        .into_vec()
}

/// A share of every batch kept for the newest training samples: what the robot felt last is
/// learned within a trial or two, not diluted in the whole replay.
///
/// Why: in the field the store already holds the job's thousands of samples when the robot first
/// sticks in mud, and the few hundred labels of that episode arrive in the last minute of the run.
/// Drawn in proportion, they were 2–4 % of a batch, and after the ~400 steps the trainer made
/// before the next trials mud's predicted slip stood at −0.04 to −0.06 m against its labels' −0.4 m
/// (docs/training.md, "What the robot felt last"). A replay that mixes fresh and old experience is
/// what learners that adapt online do (Wild Visual Navigation trains on a recent buffer); the old
/// share keeps the rest of the ground in every batch. Shipped off: at half of every batch, mud's
/// slip was learned offline, but in scenario 3's field runs the concrete beside the mud rose with
/// it (the network spread the slip to ground that looks alike in its features) and the robot stuck
/// more (docs/training.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recent {
    /// Share of each batch (0 to 1) drawn from the newest samples; 0: every draw over all.
    pub share: f64,
    /// How many of the newest training samples count as recent.
    pub samples: usize,
}

/// [`draw`] with a share of the batch from the last `recent.samples` indices (the newest: the
/// replay keeps samples in arrival order), by their weights; the rest of the batch from all
/// indices. A sample can then come up twice in one batch. With fewer samples than the recent
/// window, or a share of 0, this is [`draw`].
pub fn draw_with_recent<R: Rng>(
    rng: &mut R,
    weights: &[f64],
    len: usize,
    amount: usize,
    recent: Recent,
) -> Vec<usize> {
    let window = recent.samples.min(len);
    let from_recent = ((recent.share.clamp(0.0, 1.0) * amount as f64).round() as usize).min(window);
    if window == len || from_recent == 0 {
        return draw(rng, weights, len, amount);
    }
    let start = len - window;
    let recent_weights = if weights.len() == len {
        &weights[start..]
    } else {
        &[]
    };
    let mut picks: Vec<usize> = draw(rng, recent_weights, window, from_recent)
        .into_iter()
        .map(|i| start + i)
        .collect();
    picks.extend(draw(rng, weights, len, amount - from_recent));
    picks
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn balance(exponent: f64) -> Balance {
        Balance {
            exponent,
            per_axis: 4,
            scale: [0.6, 1.0],
        }
    }

    /// Cells by hand: 0.6 m/s over 4 cells is 0.15 m/s each, 1 rad/s is 0.25 rad/s each; the
    /// maxima and beyond fall in the last cell, the sign of ω does not count.
    #[test]
    fn cells_by_hand() {
        let b = balance(1.0);
        assert_eq!(b.cell_of(0.0, 0.0), (0, 0));
        assert_eq!(b.cell_of(0.16, -0.3), (1, 1));
        assert_eq!(b.cell_of(0.46, 0.74), (3, 2));
        assert_eq!(b.cell_of(0.7, 2.0), (3, 3));
    }

    /// 9 samples in one cell and 1 in another: at exponent 1 each cell's weights sum to 1 (the lone
    /// sample is drawn as often as the other nine together); at 0.5 the cells get 9/3 = 3 against 1;
    /// at 0 every sample weighs 1.
    #[test]
    fn a_cells_share_of_the_draw_is_its_count_to_the_power_one_minus_the_exponent() {
        let mut cells = vec![(3, 0); 9];
        cells.push((0, 2));
        let share = |w: &[f64]| (w[..9].iter().sum::<f64>(), w[9]);
        let (big, lone) = share(&balance(1.0).weights(&cells));
        assert!(
            (big - 1.0).abs() < 1e-12 && (lone - 1.0).abs() < 1e-12,
            "{big} {lone}"
        );
        let (big, lone) = share(&balance(0.5).weights(&cells));
        assert!(
            (big - 3.0).abs() < 1e-12 && (lone - 1.0).abs() < 1e-12,
            "{big} {lone}"
        );
        assert!(balance(0.0).weights(&cells).iter().all(|&w| w == 1.0));
    }

    /// 1 000 samples, the newest 100 recent, half of each batch of 64 from them. By hand: a batch
    /// holds 32 recent picks plus, of its 32 drawn over all, a tenth recent (binomial: 3.2 ± 1.7),
    /// so over 200 batches 35.2 ± 0.13 recent per batch on average (±1 is > 7σ). With the share at 0,
    /// or a window as large as the replay, a tenth (6.4). Every recent pick is in the window.
    #[test]
    fn the_recent_share_of_a_batch_comes_from_the_newest_samples() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mean_recent = |rng: &mut rand_chacha::ChaCha8Rng, recent: Recent| {
            let total: usize = (0..200)
                .map(|_| {
                    let picks = draw_with_recent(rng, &[], 1000, 64, recent);
                    assert_eq!(picks.len(), 64);
                    assert!(picks.iter().all(|&i| i < 1000));
                    picks.iter().filter(|&&i| i >= 900).count()
                })
                .sum();
            total as f64 / 200.0
        };
        let half = Recent {
            share: 0.5,
            samples: 100,
        };
        let m = mean_recent(&mut rng, half);
        assert!((m - 35.2).abs() < 1.0, "{m}");
        let off = mean_recent(&mut rng, Recent { share: 0.0, ..half });
        assert!((off - 6.4).abs() < 1.0, "{off}");
        let whole = mean_recent(
            &mut rng,
            Recent {
                share: 0.5,
                samples: 5000,
            },
        );
        assert!((whole - 6.4).abs() < 1.0, "{whole}");
    }

    /// One draw at a time from those ten: balanced, the lone sample comes up half the time
    /// (binomial, 4 000 draws: 2 000 ± 32, so 1 800–2 200 is > 6σ); uniformly, a tenth; without a
    /// weight per sample the draw is uniform, and a batch is never larger than the replay.
    #[test]
    fn the_draw_follows_the_weights() {
        let mut cells = vec![(3, 0); 9];
        cells.push((0, 2));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut lone = |w: &[f64]| (0..4000).filter(|_| draw(&mut rng, w, 10, 1) == [9]).count();
        let balanced = lone(&balance(1.0).weights(&cells));
        assert!((1800..=2200).contains(&balanced), "{balanced}");
        let uniform = lone(&[]);
        assert!((250..=550).contains(&uniform), "{uniform}");
        let mut all = draw(&mut rng, &balance(1.0).weights(&cells), 10, 64);
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }
}
