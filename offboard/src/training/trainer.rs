//! The network and its optimiser: one training step, the validation loss, checkpoints.
//!
//! What is validated, snapshotted and published is the [`WeightAverage`] of the recent steps when
//! `weight_average_decay` > 0, else the raw network (see [`super::average`] for why).
//!
//! Loss is the mean absolute error on λ̃ = asinh(λ / label_scale) (the authors used MAE; asinh tames
//! the heavy tails of IMU variance, see `CostFunction`), except that d_error may fit a lower
//! quantile than the median (`d_error_quantile`, [`quantile_loss`]). Patches are flipped left–right at random: ground textures have no
//! handedness, and it doubles the look of a small dataset.

use super::average::{AverageError, WeightAverage};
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
    #[error(transparent)]
    Average(#[from] AverageError),
}

/// What a trainer is made with, beside the label scale it is fitted to.
#[derive(Debug, Clone, Copy)]
pub struct TrainerParams {
    pub seed: u64,
    pub learning_rate: f64,
    /// Decay of the weight average (0: no average, the raw network is what goes out).
    pub average_decay: f32,
    /// The quantile of d_error the network predicts (`trainer.toml: d_error_quantile`): 0.5 is the
    /// authors' MAE; below it, the robot prices ground by the worse end of the slip it felt there.
    pub d_error_quantile: f32,
}

pub struct Trainer {
    net: CostNet,
    optim: ModuleOptimizer,
    device: Device,
    learning_rate: f64,
    pub label_scale: [f32; 4],
    /// Per-component quantile of λ̃ the loss fits ([`quantile_loss`]).
    quantiles: [f32; 4],
    rng: ChaCha8Rng,
    /// The average of the recent steps' networks; `None` when the decay is 0.
    average: Option<WeightAverage>,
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

/// Mean pinball loss of `pred` against `y` ([B, 4]), component k fitting its quantile q_k, scaled
/// by 2 so that q = 0.5 is exactly the mean absolute error: 2 · mean(q · (y − ŷ)⁺ + (1 − q) · (ŷ − y)⁺).
///
/// Why a quantile for d_error: the mud a robot can enter and then sinks in gives mostly partial-slip
/// labels (the start of the sinking) and a few stuck ones; the median follows the many, so mud seen
/// from the approach stayed cheap (docs/training.md, "The no-progress term"). A lower quantile of
/// d_error prices ground by the worse end of what the robot felt on ground that looks like it.
pub fn quantile_loss(pred: Tensor<2>, y: Tensor<2>, quantiles: [f32; 4]) -> Tensor<1> {
    quantile_loss_each(pred, y, quantiles).mean()
}

/// [`quantile_loss`] of each row (sample) of the batch: [B]. Their mean is the batch's loss.
pub fn quantile_loss_each(pred: Tensor<2>, y: Tensor<2>, quantiles: [f32; 4]) -> Tensor<1> {
    let [b, k] = pred.dims();
    let q: Vec<f32> = (0..b).flat_map(|_| quantiles).collect();
    let q = Tensor::<2>::from_data(TensorData::new(q, [b, k]), &pred.device());
    let e = y - pred;
    let under = e.clone().clamp_min(0.0);
    let over = e.neg().clamp_min(0.0);
    let each: Tensor<2> = (under * q.clone() + over * (q.neg() + 1.0)).mean_dim(1) * 2.0;
    each.reshape([b])
}

/// The quantile each component of λ̃ is fitted at: the median, but d_error at `d_error_quantile`.
pub fn component_quantiles(d_error_quantile: f32) -> [f32; 4] {
    let mut q = [0.5; 4];
    q[terrapn_protocol::D_ERROR] = d_error_quantile;
    q
}

/// The mean of per-item losses; NaN for none (no validation split yet).
pub fn mean_loss(losses: &[f32]) -> f32 {
    if losses.is_empty() {
        return f32::NAN;
    }
    (losses.iter().map(|&l| f64::from(l)).sum::<f64>() / losses.len() as f64) as f32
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
    pub fn new(params: TrainerParams, label_scale: [f32; 4]) -> Result<Self, TrainerError> {
        let device = Device::flex().autodiff();
        device.seed(params.seed);
        let net = CostNet::new(&device);
        let average = Self::average_of(&net, params.average_decay, WeightAverage::start)?;
        Ok(Self {
            net,
            optim: AdamConfig::new().init(),
            device,
            learning_rate: params.learning_rate,
            label_scale,
            quantiles: component_quantiles(params.d_error_quantile),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            average,
        })
    }

    fn average_of(
        net: &CostNet,
        decay: f32,
        begin: fn(&CostNet, f32) -> Result<WeightAverage, AverageError>,
    ) -> Result<Option<WeightAverage>, TrainerError> {
        if decay > 0.0 {
            Ok(Some(begin(net, decay)?))
        } else {
            Ok(None)
        }
    }

    /// One optimiser step on `items`; returns the batch's training loss.
    pub fn step(&mut self, items: &[&Item]) -> Result<f32, TrainerError> {
        let (p, v, y) = batch_tensors(items, self.label_scale, Some(&mut self.rng), &self.device);
        let pred = self.net.forward(p, v);
        let loss = quantile_loss(pred, y, self.quantiles);
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        let net = std::mem::replace(&mut self.net, CostNet::new(&Device::flex()));
        self.net = self.optim.step(self.learning_rate, net, grads);
        if let Some(average) = &mut self.average {
            average.update(&self.net)?;
        }
        Ok(value)
    }

    /// Each item's loss ([`quantile_loss`]; the absolute error when every quantile is 0.5) on λ̃
    /// under [`Self::inference`]'s network (the average when there is one), in inference mode, in
    /// batches of `batch`. Their [`mean_loss`] is the validation loss; the publication gate
    /// compares them item by item.
    pub fn losses(&self, items: &[&Item], batch: usize) -> Result<Vec<f32>, TrainerError> {
        Ok(self.losses_with(&self.inference()?, items, batch))
    }

    /// [`Self::losses`] of a [`Self::snapshot`] (the network as it was then) on today's `items`,
    /// with this trainer's label scale: to compare an earlier network with the current one on one
    /// split.
    pub fn losses_of(
        &self,
        record: ModuleRecord,
        items: &[&Item],
        batch: usize,
    ) -> Result<Vec<f32>, TrainerError> {
        let net = CostNet::new(&Device::flex())
            .try_load_record(record)
            .map_err(|e| TrainerError::Checkpoint {
                path: "(in-memory snapshot)".into(),
                reason: e.to_string(),
            })?;
        Ok(self.losses_with(&net, items, batch))
    }

    fn losses_with(&self, net: &CostNet, items: &[&Item], batch: usize) -> Vec<f32> {
        let device = Device::flex();
        let mut out = Vec::with_capacity(items.len());
        for chunk in items.chunks(batch.max(1)) {
            let (p, v, y) = batch_tensors(chunk, self.label_scale, None, &device);
            let each = quantile_loss_each(net.forward(p, v), y, self.quantiles);
            match each.into_data().try_to_vec::<f32>() {
                Ok(values) => out.extend(values),
                // A tensor of this build's own making always reads back; if not, the losses are unknown.
                Err(_) => out.extend(std::iter::repeat_n(f32::NAN, chunk.len())),
            }
        }
        out
    }

    /// The network that goes out, for inference: the weight average, or the raw network without one.
    pub fn inference(&self) -> Result<CostNet, TrainerError> {
        match &self.average {
            Some(average) => Ok(average.network(&Device::flex())?),
            None => Ok(self.net.valid()),
        }
    }

    /// The values of [`Self::inference`] as they are now, BatchNorm running statistics included. A
    /// deep copy (its record, ~1 ms): a clone of the module would share the running statistics, which
    /// later steps keep updating.
    pub fn snapshot(&self) -> Result<ModuleRecord, TrainerError> {
        match &self.average {
            Some(average) => Ok(average.network(&Device::flex())?.into_record()),
            None => Ok(self.net.clone().into_record()),
        }
    }

    /// Put back a [`Self::snapshot`] as both the network and its average (the optimiser's moments
    /// stay those of the later steps: for exporting the snapshot, not for training on from it).
    pub fn restore(&mut self, record: ModuleRecord) -> Result<(), TrainerError> {
        self.net =
            CostNet::new(&self.device)
                .try_load_record(record)
                .map_err(|e| TrainerError::Checkpoint {
                    path: "(in-memory snapshot)".into(),
                    reason: e.to_string(),
                })?;
        if let Some(average) = &self.average {
            let decay = average.decay();
            self.average = Some(WeightAverage::resume(&self.net, decay)?);
        }
        Ok(())
    }

    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Write the network, its average and the optimiser state into `dir` (temporary files, flushed,
    /// then renamed).
    pub fn save(&self, dir: &Path) -> Result<(), TrainerError> {
        std::fs::create_dir_all(dir).map_err(|e| checkpoint_error(dir, e))?;
        save_durably(&dir.join(MODEL_FILE), |tmp| {
            self.net
                .clone()
                .into_record()
                .save(tmp)
                .map_err(|e| e.to_string())
        })?;
        if let Some(average) = &self.average {
            let record = average.network(&Device::flex())?.into_record();
            save_durably(&dir.join(AVERAGE_FILE), |tmp| {
                record.save(tmp).map_err(|e| e.to_string())
            })?;
        }
        save_durably(&dir.join(OPTIM_FILE), |tmp| {
            self.optim.save(tmp).map_err(|e| e.to_string())
        })
    }

    /// Resume from [`Trainer::save`]'s files. A checkpoint without an average (written before there
    /// was one, or with the average off) starts the average at the saved network.
    pub fn load(dir: &Path, params: TrainerParams, label_scale: [f32; 4]) -> Result<Self, TrainerError> {
        let mut t = Self::new(params, label_scale)?;
        t.net = load_net(&dir.join(MODEL_FILE), &t.device)?;
        let averaged = dir.join(AVERAGE_FILE);
        t.average = if params.average_decay > 0.0 && averaged.exists() {
            let net = load_net(&averaged, &Device::flex())?;
            Some(WeightAverage::resume(&net, params.average_decay)?)
        } else {
            Self::average_of(&t.net, params.average_decay, WeightAverage::resume)?
        };
        let optim = dir.join(OPTIM_FILE);
        t.optim = AdamConfig::new()
            .init()
            .load(&optim)
            .map_err(|e| checkpoint_error(&optim, e))?;
        // A resumed run must not replay the same shuffles.
        let offset: u64 = t.rng.gen();
        t.rng = ChaCha8Rng::seed_from_u64(params.seed ^ offset);
        Ok(t)
    }
}

const MODEL_FILE: &str = "model.bpk";
const AVERAGE_FILE: &str = "average.bpk";
const OPTIM_FILE: &str = "optim.bpk";

fn checkpoint_error(path: &Path, reason: impl std::fmt::Display) -> TrainerError {
    TrainerError::Checkpoint {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

/// Write `file` through `write` into `file.tmp`, then rename it over `file` durably.
fn save_durably(file: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), TrainerError> {
    let mut tmp = file.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    write(&tmp).map_err(|e| checkpoint_error(&tmp, e))?;
    terrapn_core::durable::rename_durably(&tmp, file).map_err(|e| checkpoint_error(file, e))
}

fn load_net(file: &Path, device: &Device) -> Result<CostNet, TrainerError> {
    let record = ModuleRecord::load(file).map_err(|e| checkpoint_error(file, e))?;
    CostNet::new(device)
        .try_load_record(record)
        .map_err(|e| checkpoint_error(file, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_costnet::tensors;

    #[test]
    fn the_quantile_loss_weighs_each_side_by_hand() {
        let device = Device::flex();
        let loss = |y: [f32; 4], q: [f32; 4]| {
            let t = |v: [f32; 4]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [1, 4]), &device);
            quantile_loss(t([0.0; 4]), t(y), q).into_scalar::<f32>()
        };
        let q = [0.5, 0.5, 0.25, 0.5];
        // λ = [σ_PC1, σ_PC2, d_error, θ_error]: only d_error's component leaves the median.
        assert_eq!(component_quantiles(0.25), q);
        // d_error's target above the prediction: 2 · 0.25 · 1 / 4; below it: 2 · 0.75 · 1 / 4.
        assert!((loss([0.0, 0.0, 1.0, 0.0], q) - 0.125).abs() < 1e-6);
        assert!((loss([0.0, 0.0, -1.0, 0.0], q) - 0.375).abs() < 1e-6);
        // Every quantile 0.5 is the mean absolute error: (2 + 1 + 3 + 0.5) / 4.
        assert!((loss([2.0, -1.0, 3.0, -0.5], [0.5; 4]) - 1.625).abs() < 1e-6);
    }

    /// What goes out is the average of the steps' networks: checked against an average kept here, by
    /// hand, of the raw network after each step (the trainer's own `net`, exported independently).
    #[test]
    fn the_network_that_goes_out_is_the_average_of_the_steps() {
        let _rng = crate::training::burn_rng_guard();
        let items: Vec<Item> = (0..8u8)
            .map(|k| Item {
                patch: vec![k.wrapping_mul(29); PATCH * PATCH * 3],
                velocities: vec![0.1 * f32::from(k); 2 * VELOCITIES],
                label: [f32::from(k), 0.5, 0.01, 0.02],
                command: [0.3, 0.0],
                speed: 0.3,
                yaw_rate: 0.0,
                surface: None,
                t: f64::from(k),
                row: i64::from(k),
            })
            .collect();
        let refs: Vec<&Item> = items.iter().collect();
        let params = TrainerParams {
            seed: 3,
            learning_rate: 0.01,
            average_decay: 0.5,
            d_error_quantile: 0.5,
        };
        let mut trainer = Trainer::new(params, [1.0; 4]).expect("trainer");
        let raw = |t: &Trainer| {
            tensors::export(&t.net).expect("export")[0]
                .values()
                .expect("values")
        };
        let mut by_hand = raw(&trainer);
        for n in 0..4u32 {
            trainer.step(&refs).expect("step");
            let d = 0.5f32.min((1.0 + n as f32) / (10.0 + n as f32));
            for (a, x) in by_hand.iter_mut().zip(raw(&trainer)) {
                *a = d * *a + (1.0 - d) * x;
            }
        }
        let out = tensors::export(&trainer.inference().expect("inference")).expect("export")[0]
            .values()
            .expect("values");
        let latest = raw(&trainer);
        assert!(
            out.iter().zip(&latest).any(|(o, l)| (o - l).abs() > 1e-4),
            "it is the latest network"
        );
        for (o, h) in out.iter().zip(&by_hand) {
            assert!((o - h).abs() < 1e-5, "{o} vs {h}");
        }
    }

    #[test]
    fn flipping_twice_is_the_identity() {
        let patch: Vec<u8> = (0..PATCH * PATCH * 3).map(|i| (i % 251) as u8).collect();
        let once = flip_left_right(&patch);
        assert_ne!(once, patch);
        assert_eq!(flip_left_right(&once), patch);
    }
}
