//! The network and its optimiser: one training step, the validation loss, checkpoints.
//!
//! Loss is the mean absolute error on λ̃ = asinh(λ / label_scale) (the authors used MAE; asinh tames
//! the heavy tails of IMU variance, see `CostFunction`). Patches are flipped left–right at random: ground textures have no
//! handedness, and it doubles the look of a small dataset.

use super::dataset::Item;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::store::ModuleRecord;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use terrapn_costnet::model::{patch_input, scale_label};
use terrapn_costnet::{CostNet, PATCH, VELOCITIES};

#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    #[error("checkpoint {path}: {reason}")]
    Checkpoint { path: String, reason: String },
}

pub struct Trainer {
    net: CostNet,
    optim: ModuleOptimizer,
    device: Device,
    learning_rate: f64,
    pub label_scale: [f32; 4],
    rng: ChaCha8Rng,
}

/// Input tensors of a batch on `device`: patches [B, 3, n, n], velocities [B, n], targets [B, 4].
fn batch_tensors(
    items: &[&Item],
    label_scale: [f32; 4],
    flips: Option<&mut ChaCha8Rng>,
    device: &Device,
) -> (Tensor<4>, Tensor<2>, Tensor<2>) {
    let b = items.len();
    let flipped: Vec<Vec<u8>>;
    let patches: Vec<&[u8]> = match flips {
        Some(rng) => {
            flipped = items
                .iter()
                .map(|i| {
                    if rng.gen_bool(0.5) {
                        flip_left_right(&i.patch)
                    } else {
                        i.patch.clone()
                    }
                })
                .collect();
            flipped.iter().map(Vec::as_slice).collect()
        }
        None => items.iter().map(|i| i.patch.as_slice()).collect(),
    };
    let p = Tensor::<4>::from_data(
        TensorData::new(patch_input(&patches), [b, 3, PATCH, PATCH]),
        device,
    );
    let v: Vec<f32> = items.iter().flat_map(|i| i.velocities.iter().copied()).collect();
    let v = Tensor::<2>::from_data(TensorData::new(v, [b, 2 * VELOCITIES]), device);
    let y: Vec<f32> = items
        .iter()
        .flat_map(|i| scale_label(i.label, label_scale))
        .collect();
    let y = Tensor::<2>::from_data(TensorData::new(y, [b, 4]), device);
    (p, v, y)
}

fn flip_left_right(patch: &[u8]) -> Vec<u8> {
    let mut out = patch.to_vec();
    for (row_in, row_out) in patch.chunks_exact(PATCH * 3).zip(out.chunks_exact_mut(PATCH * 3)) {
        for x in 0..PATCH {
            let src = (PATCH - 1 - x) * 3;
            row_out[x * 3..x * 3 + 3].copy_from_slice(&row_in[src..src + 3]);
        }
    }
    out
}

impl Trainer {
    pub fn new(seed: u64, learning_rate: f64, label_scale: [f32; 4]) -> Self {
        let device = Device::flex().autodiff();
        device.seed(seed);
        Self {
            net: CostNet::new(&device),
            optim: AdamConfig::new().init(),
            device,
            learning_rate,
            label_scale,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// One optimiser step on `items`; returns the batch's training loss.
    pub fn step(&mut self, items: &[&Item]) -> f32 {
        let (p, v, y) = batch_tensors(items, self.label_scale, Some(&mut self.rng), &self.device);
        let pred = self.net.forward(p, v);
        let loss = (pred - y).abs().mean();
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        let net = std::mem::replace(&mut self.net, CostNet::new(&Device::flex()));
        self.net = self.optim.step(self.learning_rate, net, grads);
        value
    }

    /// Mean absolute error on λ̃ over `items`, in inference mode, in batches of `batch`.
    pub fn loss(&self, items: &[&Item], batch: usize) -> f32 {
        self.loss_with(&self.net.valid(), items, batch)
    }

    /// [`Self::loss`] of a [`Self::snapshot`] (the network as it was then) on today's `items`, with
    /// this trainer's label scale: to compare an earlier network with the current one on one split.
    pub fn loss_of(&self, record: ModuleRecord, items: &[&Item], batch: usize) -> Result<f32, TrainerError> {
        let net = CostNet::new(&Device::flex())
            .try_load_record(record)
            .map_err(|e| TrainerError::Checkpoint {
                path: "(in-memory snapshot)".into(),
                reason: e.to_string(),
            })?;
        Ok(self.loss_with(&net, items, batch))
    }

    fn loss_with(&self, net: &CostNet, items: &[&Item], batch: usize) -> f32 {
        let device = Device::flex();
        let (mut sum, mut count) = (0.0f64, 0usize);
        for chunk in items.chunks(batch.max(1)) {
            let (p, v, y) = batch_tensors(chunk, self.label_scale, None, &device);
            let err = (net.forward(p, v) - y).abs().mean().into_scalar::<f32>();
            sum += f64::from(err) * chunk.len() as f64;
            count += chunk.len();
        }
        if count == 0 {
            f32::NAN
        } else {
            (sum / count as f64) as f32
        }
    }

    /// The inference copy of the network.
    pub fn inference(&self) -> CostNet {
        self.net.valid()
    }

    /// The network's values as they are now, BatchNorm running statistics included. A deep copy (its
    /// record, ~1 ms): a clone of the module would share the running statistics, which later steps
    /// keep updating.
    pub fn snapshot(&self) -> ModuleRecord {
        self.net.clone().into_record()
    }

    /// Put back a [`Self::snapshot`] (the optimiser's moments stay those of the later steps: for
    /// exporting the snapshot, not for training on from it).
    pub fn restore(&mut self, record: ModuleRecord) -> Result<(), TrainerError> {
        self.net =
            CostNet::new(&self.device)
                .try_load_record(record)
                .map_err(|e| TrainerError::Checkpoint {
                    path: "(in-memory snapshot)".into(),
                    reason: e.to_string(),
                })?;
        Ok(())
    }

    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Write the network and optimiser state into `dir` (temporary files, flushed, then renamed).
    pub fn save(&self, dir: &Path) -> Result<(), TrainerError> {
        let fail = |path: &Path, reason: String| TrainerError::Checkpoint {
            path: path.display().to_string(),
            reason,
        };
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
        let (model, optim) = (dir.join("model.bpk"), dir.join("optim.bpk"));
        let (model_tmp, optim_tmp) = (dir.join("model.bpk.tmp"), dir.join("optim.bpk.tmp"));
        self.net
            .clone()
            .into_record()
            .save(&model_tmp)
            .map_err(|e| fail(&model_tmp, e.to_string()))?;
        self.optim
            .save(&optim_tmp)
            .map_err(|e| fail(&optim_tmp, e.to_string()))?;
        terrapn_core::durable::rename_durably(&model_tmp, &model).map_err(|e| fail(&model, e.to_string()))?;
        terrapn_core::durable::rename_durably(&optim_tmp, &optim).map_err(|e| fail(&optim, e.to_string()))?;
        Ok(())
    }

    /// Resume from [`Trainer::save`]'s files.
    pub fn load(
        dir: &Path,
        seed: u64,
        learning_rate: f64,
        label_scale: [f32; 4],
    ) -> Result<Self, TrainerError> {
        let mut t = Self::new(seed, learning_rate, label_scale);
        let model = dir.join("model.bpk");
        let fail = |path: &Path, reason: String| TrainerError::Checkpoint {
            path: path.display().to_string(),
            reason,
        };
        let record = ModuleRecord::load(&model).map_err(|e| fail(&model, e.to_string()))?;
        t.net = CostNet::new(&t.device)
            .try_load_record(record)
            .map_err(|e| fail(&model, e.to_string()))?;
        let optim = dir.join("optim.bpk");
        t.optim = AdamConfig::new()
            .init()
            .load(&optim)
            .map_err(|e| fail(&optim, e.to_string()))?;
        // A resumed run must not replay the same shuffles.
        let offset: u64 = t.rng.gen();
        t.rng = ChaCha8Rng::seed_from_u64(seed ^ offset);
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flipping_twice_is_the_identity() {
        let patch: Vec<u8> = (0..PATCH * PATCH * 3).map(|i| (i % 251) as u8).collect();
        let once = flip_left_right(&patch);
        assert_ne!(once, patch);
        assert_eq!(flip_left_right(&once), patch);
    }
}
