//! The replay dataset: samples read from the store, split into train and validation for good, with
//! the velocity spread that decides when training may start.
//!
//! The split is a function of the sample's time (whole blocks held out, [`super::split`]), so a
//! sample stays on its side across restarts and a resumed run validates on the same samples. Memory
//! is bounded by `max_replay_samples`: when full, the oldest samples leave replay (they stay in the
//! store).

use super::balance::Balance;
use super::split::{Role, Split};
use crate::store::{Store, StoreError};
use std::collections::VecDeque;
use terrapn_costnet::model::velocity_input;
use terrapn_costnet::{PATCH, VELOCITIES};

/// One sample ready for the network.
#[derive(Debug, Clone)]
pub struct Item {
    /// n×n RGB bytes, n = [`PATCH`].
    pub patch: Vec<u8>,
    /// The 2 × n/2 velocity input, already scaled.
    pub velocities: Vec<f32>,
    pub label: [f32; 4],
    /// The latest commanded (v, ω) of the history (unscaled): speed bins.
    pub command: [f32; 2],
    /// Mean |v| of the history (m/s, unscaled): the speed the label was felt at.
    pub speed: f32,
    /// Mean |ω| of the history (rad/s, unscaled): the turn it was felt in.
    pub yaw_rate: f32,
    pub surface: Option<String>,
    /// When the sample was taken (s, the robot's clock): which held-out block it belongs to, the
    /// unit the publication gate measures its noise over ([`super::gate`]).
    pub t: f64,
    /// The store's row id: the order the samples arrived in, across the training, held-out and
    /// guard sets (the robot's clock restarts with the robot, so `t` does not give it).
    pub row: i64,
}

/// How the data stands against the start thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Readiness {
    pub samples: usize,
    pub occupied_bins: usize,
    pub ready: bool,
}

pub struct Dataset {
    pub train: VecDeque<Item>,
    pub val: VecDeque<Item>,
    /// The samples of the guard bands: trained on by nothing, validated by nothing, and kept only
    /// for what the robot felt ([`Self::felt`]).
    pub guard: VecDeque<Item>,
    after_row: i64,
    capacity: usize,
    split: Split,
    velocity_scale: [f32; 2],
    /// Samples of another patch size (skipped) and rows that failed validation.
    pub skipped: u64,
    /// Samples left out because they lie in the guard band of a held-out block.
    pub guarded: u64,
    /// How replay draws the training samples; `None`: uniformly.
    balance: Option<Balance>,
    /// Each training sample's draw weight (empty when drawn uniformly), kept in step with `train`.
    pub train_weights: Vec<f64>,
}

impl Dataset {
    /// How the samples are split (their held-out blocks).
    pub fn split(&self) -> &Split {
        &self.split
    }

    pub fn new(capacity: usize, split: Split, velocity_scale: [f32; 2]) -> Self {
        Self {
            train: VecDeque::new(),
            val: VecDeque::new(),
            guard: VecDeque::new(),
            after_row: 0,
            capacity,
            split,
            velocity_scale,
            skipped: 0,
            guarded: 0,
            balance: None,
            train_weights: Vec::new(),
        }
    }

    /// Draw training samples by `balance` (an exponent of 0 keeps the uniform draw).
    pub fn with_balance(mut self, balance: Balance) -> Self {
        self.balance = (balance.exponent > 0.0).then_some(balance);
        self
    }

    pub fn len(&self) -> usize {
        self.train.len() + self.val.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Read whatever the store gained since the last refresh. Returns how many samples were added.
    pub fn refresh(&mut self, store: &Store) -> Result<usize, StoreError> {
        let mut added = 0;
        loop {
            let read = store.read_since(self.after_row, 2048)?;
            self.skipped += read.invalid;
            let done = read.samples.len() < 2048;
            self.after_row = read.last_row.max(self.after_row);
            for (row, stored) in read.samples {
                let s = stored.sample;
                if usize::from(s.patch_size) != PATCH || s.velocities.len() != VELOCITIES {
                    self.skipped += 1;
                    continue;
                }
                let command = s.velocities.last().copied().unwrap_or([0.0, 0.0]);
                let speed = s.speed() as f32;
                let yaw_rate = s.mean_yaw_rate() as f32;
                let item = Item {
                    velocities: velocity_input(&s.velocities, self.velocity_scale),
                    patch: s.patch_rgb,
                    label: s.label,
                    command,
                    speed,
                    yaw_rate,
                    surface: s.surface,
                    t: s.t,
                    row,
                };
                match self.split.role(s.t) {
                    Role::Validation => self.val.push_back(item),
                    Role::Train => self.train.push_back(item),
                    Role::Guard => {
                        self.guarded += 1;
                        self.guard.push_back(item);
                        continue;
                    }
                }
                added += 1;
            }
            if done {
                break;
            }
        }
        // The guard bands get the held-out set's room, out of the whole: they hold less than the
        // held-out share whenever a block's two bands are shorter than the block (3 s against 5 s
        // as shipped); beyond that their oldest leave first, as in the other two sets.
        let val_cap = ((self.capacity as f64 * self.split.fraction).ceil() as usize).max(1);
        let train_cap = self.capacity.saturating_sub(2 * val_cap).max(1);
        for (set, cap) in [
            (&mut self.train, train_cap),
            (&mut self.val, val_cap),
            (&mut self.guard, val_cap),
        ] {
            while set.len() > cap {
                set.pop_front();
            }
        }
        // Nothing added, nothing trimmed: the weights still match `train`.
        if let Some(b) = self.balance.filter(|_| added > 0) {
            let cells: Vec<_> = self
                .train
                .iter()
                .map(|i| b.cell_of(i.speed, i.yaw_rate))
                .collect();
            self.train_weights = b.weights(&cells);
        }
        Ok(added)
    }

    /// Every sample replay holds, training, held-out and guard alike, in the order they arrived:
    /// what the robot felt, for the felt-slip memory. Why all of them: the split holds out whole
    /// blocks of time, and a stuck episode lasts a few seconds, so about a quarter of them would fall
    /// in a held-out block or its guard bands and never be remembered; the robot would stick in the
    /// same mud again. The network still trains on the training set alone.
    pub fn felt(&self) -> Vec<&Item> {
        let mut all: Vec<&Item> = self.train.iter().chain(&self.val).chain(&self.guard).collect();
        all.sort_by_key(|i| i.row);
        all
    }

    /// Samples and occupied (v, ω) bins (each holding ≥ 5 samples) against the thresholds.
    pub fn readiness(&self, min_samples: usize, min_bins: usize, bins_per_axis: usize) -> Readiness {
        let occupied = occupied_bins(
            self.train.iter().chain(&self.val).map(|i| i.command),
            self.velocity_scale,
            bins_per_axis,
        );
        let samples = self.len();
        Readiness {
            samples,
            occupied_bins: occupied,
            ready: samples >= min_samples && occupied >= min_bins && !self.val.is_empty(),
        }
    }
}

/// Which of `per_axis` equal bins over [0, 1] holds `x`; outside [0, 1], the nearest end bin.
pub fn grid_bin(x: f32, per_axis: usize) -> usize {
    let n = per_axis.max(1);
    ((x.clamp(0.0, 0.9999) * n as f32) as usize).min(n - 1)
}

/// (v, ω) bins with at least 5 samples; v ∈ [0, v_max] and ω ∈ [−ω_max, ω_max] split evenly.
pub fn occupied_bins(commands: impl Iterator<Item = [f32; 2]>, scale: [f32; 2], per_axis: usize) -> usize {
    let per_axis = per_axis.max(1);
    let mut counts = vec![0u32; per_axis * per_axis];
    for [v, w] in commands {
        let i = grid_bin(v / scale[0].max(1e-6), per_axis);
        let j = grid_bin((w / scale[1].max(1e-6) + 1.0) / 2.0, per_axis);
        counts[i * per_axis + j] += 1;
    }
    counts.iter().filter(|&&c| c >= 5).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_count_only_well_filled_cells() {
        let mut commands = vec![[0.1, 0.0]; 5];
        commands.extend(vec![[0.55, 0.9]; 4]);
        assert_eq!(occupied_bins(commands.into_iter(), [0.6, 1.0], 4), 1);
    }
}
