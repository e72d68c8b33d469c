//! Which samples are held out for validation: whole blocks of time, with a guard band around them.
//!
//! A sample is taken per camera frame (10 Hz), and its label is a 1.5 s IMU window: two samples
//! 0.1 s apart show the same ground shifted by a few centimetres and share over 90 % of their label's
//! window. A split that draws every sample on its own (the split before this one hashed each
//! sequence number) puts a near-copy of almost every held-out sample into training, so "held out"
//! measured memory, not generalisation: the validation loss equalled the training loss, and the
//! novelty radii fitted on those near-copies were so tight that one main job's weights ranked the
//! surfaces at ρ = 0.80 on their held-out samples and at 0.54–0.64 on a second drive
//! (`docs/training.md`, "A held-out split that holds out").
//!
//! Here time is cut into blocks of `block_s`; a fixed share of the blocks, spread evenly, is held
//! out. Training samples closer than `guard_s` to a held-out block are used for neither, so no
//! training window overlaps a held-out one. The split depends only on a sample's time, so the
//! trainer and `terrapn-trainer eval` agree on it without sharing state.

/// What a sample is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Train,
    Validation,
    /// Too close in time to a held-out block to train on without leaking it.
    Guard,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split {
    /// Share of the blocks held out, in (0, 0.9].
    pub fraction: f64,
    /// Length of a block (s).
    pub block_s: f64,
    /// Training samples this close (s) to a held-out block are left out.
    pub guard_s: f64,
}

impl From<&terrapn_core::config::TrainerConfig> for Split {
    fn from(c: &terrapn_core::config::TrainerConfig) -> Self {
        Self {
            fraction: c.validation_fraction,
            block_s: c.validation_block_s,
            guard_s: c.validation_guard_s,
        }
    }
}

impl Split {
    /// Whether block `k` is held out: the blocks where ⌊k·f + ½⌋ steps up, so exactly a share f of
    /// them, evenly spaced (a hash per block left the first held-out block to chance, and a small
    /// store without one never started training). The ½ puts the first one early: block 3 at
    /// f = 0.15.
    fn holds_out(&self, k: i64) -> bool {
        let f = self.fraction;
        ((k + 1) as f64 * f + 0.5).floor() > (k as f64 * f + 0.5).floor()
    }

    /// The block a time `t` (s) falls in: the unit that is held out whole, and that the publication
    /// gate measures its noise over ([`super::gate`]).
    pub fn block_of(&self, t: f64) -> i64 {
        (t / self.block_s).floor() as i64
    }

    /// The role of a sample taken at time `t` (s). A non-finite time trains nothing and validates
    /// nothing.
    pub fn role(&self, t: f64) -> Role {
        if !t.is_finite() || self.block_s.is_nan() || self.block_s <= 0.0 {
            return Role::Guard;
        }
        let k = self.block_of(t);
        if self.holds_out(k) {
            return Role::Validation;
        }
        let into = t - k as f64 * self.block_s;
        let near_previous = self.holds_out(k - 1) && into < self.guard_s;
        let near_next = self.holds_out(k + 1) && self.block_s - into < self.guard_s;
        if near_previous || near_next {
            Role::Guard
        } else {
            Role::Train
        }
    }

    pub fn is_validation(&self, t: f64) -> bool {
        self.role(t) == Role::Validation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPLIT: Split = Split {
        fraction: 0.15,
        block_s: 5.0,
        guard_s: 1.5,
    };

    /// Samples every 0.1 s over `seconds`, by role.
    fn count(split: Split, seconds: f64) -> [usize; 3] {
        let mut n = [0; 3];
        for i in 0..(seconds * 10.0) as usize {
            let role = split.role(i as f64 * 0.1 + 0.05);
            n[role as usize] += 1;
        }
        n
    }

    #[test]
    fn the_held_out_share_of_time_is_the_fraction() {
        // 2 000 blocks of 5 s: a share of exactly 0.15 of them is 300 blocks of 50 samples.
        let [_, val, _] = count(SPLIT, 10_000.0);
        assert_eq!(val, 300 * 50);
    }

    #[test]
    fn the_first_held_out_block_comes_early() {
        // ⌊k·0.15 + ½⌋ first steps up from k = 3 to 4 (0.95 → 1.1): the block [15 s, 20 s).
        assert!(!SPLIT.is_validation(14.99));
        assert!(SPLIT.is_validation(15.0));
        assert!(SPLIT.is_validation(19.99));
        assert!(!SPLIT.is_validation(20.0));
    }

    #[test]
    fn no_training_sample_lies_within_the_guard_of_a_held_out_one() {
        let times: Vec<f64> = (0..20_000).map(|i| i as f64 * 0.05).collect();
        let val: Vec<f64> = times
            .iter()
            .copied()
            .filter(|&t| SPLIT.is_validation(t))
            .collect();
        for &t in times.iter().filter(|&&t| SPLIT.role(t) == Role::Train) {
            let nearest = val.iter().map(|v| (v - t).abs()).fold(f64::INFINITY, f64::min);
            assert!(
                nearest >= SPLIT.guard_s - 0.05 - 1e-9,
                "train at {t} is {nearest} s from held-out"
            );
        }
        // The guard takes 1.5 s either side of each held-out 5 s block: 2 × 1.5 / 5 of 0.15 of
        // the time, 9 % of the samples.
        let [train, val, guard] = count(SPLIT, 10_000.0);
        assert_eq!(guard, 300 * 2 * 15);
        assert_eq!(train + val + guard, 100_000);
    }

    #[test]
    fn a_time_that_is_not_a_number_is_used_for_nothing() {
        assert_eq!(SPLIT.role(f64::NAN), Role::Guard);
        assert_eq!(SPLIT.role(f64::INFINITY), Role::Guard);
    }
}
