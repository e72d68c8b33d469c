//! A training run: replay data, the trainer, and the bookkeeping that decides when to validate,
//! publish and checkpoint. Shared by `serve` (online) and `train` (offline).

use super::balance::{self, Balance};
use super::calibrate;
use super::dataset::{Dataset, Item, Readiness};
use super::export;
use super::gate;
use super::robot_facts::RobotFacts;
use super::split::Split;
use super::trainer::{mean_loss, Trainer, TrainerError, TrainerParams};
use crate::store::{Store, StoreError};
use burn::store::ModuleRecord;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use terrapn_core::config::TrainerConfig;
use terrapn_protocol::{TrainingMetrics, WeightsBody};

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Trainer(#[from] TrainerError),
    #[error("checkpoint state {path}: {reason}")]
    State { path: String, reason: String },
    #[error("weights: {0}")]
    Export(String),
}

/// One point of the training curve.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct CurvePoint {
    pub step: u64,
    /// Seconds of training since the run first started (summed over restarts).
    pub train_s: f64,
    pub train_loss: f32,
    pub val_loss: f32,
    pub samples: u64,
    /// The weights version published at this point (0: none).
    pub published: u64,
    /// Wall clock (Unix ms), to line the curve up with when versions reached a robot.
    #[serde(default)]
    pub unix_ms: u64,
}

/// What survives a restart, beside the network and optimiser files.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunState {
    pub step: u64,
    pub version: u64,
    pub best_val: Option<f32>,
    pub label_scale: Option<[f32; 4]>,
    pub train_s: f64,
    pub curve: Vec<CurvePoint>,
    /// Publications held back because the candidate validated worse than the published network.
    #[serde(default)]
    pub held_back: u64,
}

/// The highest weights version ever handed out, kept beside the checkpoint.
const PUBLISHED_VERSION_FILE: &str = "published-version";

/// The version in `dir`'s `published-version` (0 when there is none yet).
fn read_published_version(dir: &Path) -> Result<u64, RunError> {
    let file = dir.join(PUBLISHED_VERSION_FILE);
    match std::fs::read_to_string(&file) {
        Ok(text) => text.trim().parse().map_err(|e| RunError::State {
            path: file.display().to_string(),
            reason: format!("not a version number: {e}"),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(0),
        Err(e) => Err(RunError::State {
            path: file.display().to_string(),
            reason: e.to_string(),
        }),
    }
}

/// Curve points kept (older ones are thinned to every other point when full).
const MAX_CURVE_POINTS: usize = 4000;

/// Both validation losses of a held-back publication, on the same split.
#[derive(Debug, Clone, Copy)]
pub struct HeldBack {
    pub candidate: f32,
    pub published: f32,
    /// The difference's standard error over the held-out blocks ([`gate`]).
    pub standard_error: f32,
}

#[derive(Debug, Clone, Copy, Default)]
pub struct StepReport {
    pub step: u64,
    pub train_loss: f32,
    /// Set when this step ran a validation.
    pub val_loss: Option<f32>,
    /// Validation improved, or K steps passed since the last publication, and the candidate
    /// validates no worse than the network last published (both measured now, on one split).
    pub publish_due: bool,
    /// A publication was due but the candidate validated worse than the published network.
    pub held_back: Option<HeldBack>,
    pub checkpoint_due: bool,
}

pub struct TrainingRun {
    pub config: TrainerConfig,
    /// The robots' facts the weights carry (velocity scale, the slip term's window).
    pub robot: RobotFacts,
    pub data: Dataset,
    trainer: Option<Trainer>,
    /// The network at its lowest validation loss so far, with that loss.
    best_net: Option<(f32, ModuleRecord)>,
    /// The network last published by this process: a candidate must validate no worse than it.
    /// (After a restart there is none until the first publication: the checkpoint keeps the
    /// latest network, not the published one.)
    published_net: Option<ModuleRecord>,
    pub state: RunState,
    checkpoint_dir: Option<PathBuf>,
    train_loss_ema: Option<f32>,
    last_val: f32,
    last_published_step: u64,
    resumed: bool,
    session_started: Instant,
    session_base_s: f64,
}

impl TrainingRun {
    /// A run that resumes from `checkpoint_dir` when it holds a checkpoint.
    pub fn open(
        config: TrainerConfig,
        robot: RobotFacts,
        checkpoint_dir: Option<&Path>,
    ) -> Result<Self, RunError> {
        let velocity_scale = robot.velocity_scale;
        let data = Dataset::new(
            config.max_replay_samples as usize,
            Split::from(&config),
            velocity_scale,
        )
        .with_balance(Balance {
            exponent: config.velocity_balance,
            per_axis: config.velocity_bins_per_axis as usize,
            scale: velocity_scale,
        });
        let mut run = Self {
            data,
            trainer: None,
            state: RunState::default(),
            checkpoint_dir: checkpoint_dir.map(Path::to_path_buf),
            train_loss_ema: None,
            last_val: f32::NAN,
            best_net: None,
            published_net: None,
            last_published_step: 0,
            resumed: false,
            session_started: Instant::now(),
            session_base_s: 0.0,
            config,
            robot,
        };
        if let Some(top) = checkpoint_dir {
            let dir = &terrapn_core::durable::current_generation(top);
            let state_file = dir.join("state.json");
            if state_file.exists() {
                let fail = |reason: String| RunError::State {
                    path: state_file.display().to_string(),
                    reason,
                };
                let text = std::fs::read_to_string(&state_file).map_err(|e| fail(e.to_string()))?;
                let state: RunState = serde_json::from_str(&text).map_err(|e| fail(e.to_string()))?;
                if let Some(scale) = state.label_scale {
                    let params = TrainerParams {
                        seed: run.config.seed ^ state.step,
                        ..run.trainer_params()
                    };
                    run.trainer = Some(Trainer::load(dir, params, scale)?);
                }
                run.last_published_step = state.step;
                run.session_base_s = state.train_s;
                run.last_val = state.best_val.unwrap_or(f32::NAN);
                run.state = state;
                run.resumed = true;
            }
            run.state.version = run.state.version.max(read_published_version(top)?);
        }
        Ok(run)
    }

    /// Whether this run continued from a checkpoint.
    pub fn resumed(&self) -> bool {
        self.resumed
    }

    pub fn refresh(&mut self, store: &Store) -> Result<usize, RunError> {
        Ok(self.data.refresh(store)?)
    }

    pub fn readiness(&self) -> Readiness {
        self.data.readiness(
            self.config.min_samples as usize,
            self.config.min_velocity_bins as usize,
            self.config.velocity_bins_per_axis as usize,
        )
    }

    pub fn started(&self) -> bool {
        self.trainer.is_some()
    }

    pub fn last_val_loss(&self) -> f32 {
        self.last_val
    }

    pub fn train_loss(&self) -> f32 {
        self.train_loss_ema.unwrap_or(f32::NAN)
    }

    fn trainer_params(&self) -> TrainerParams {
        TrainerParams {
            seed: self.config.seed,
            learning_rate: self.config.learning_rate,
            average_decay: self.config.weight_average_decay as f32,
            d_error_quantile: self.config.d_error_quantile as f32,
        }
    }

    /// Create the trainer (fixing the label scale) if it does not exist yet.
    fn ensure_trainer(&mut self) -> Result<(), RunError> {
        if self.trainer.is_none() {
            let scale = calibrate::label_scale(self.data.train.iter(), self.config.label_scale_percentile);
            self.state.label_scale = Some(scale);
            self.trainer = Some(Trainer::new(self.trainer_params(), scale)?);
        }
        Ok(())
    }

    fn validation_every(&self) -> u64 {
        u64::from((self.config.publish_every_steps / 4).max(1))
    }

    /// One step on a shuffled batch of the replay. Call only when [`Self::readiness`] is ready.
    pub fn step(&mut self) -> Result<StepReport, RunError> {
        let batch = self.config.batch_size as usize;
        let train_len = self.data.train.len();
        if train_len == 0 {
            return Ok(StepReport::default());
        }
        self.ensure_trainer()?;
        let Some(trainer) = self.trainer.as_mut() else {
            return Ok(StepReport::default());
        };
        let recent = balance::Recent {
            share: self.config.recent_replay_share,
            samples: self.config.recent_replay_samples as usize,
        };
        let picks =
            balance::draw_with_recent(trainer.rng(), &self.data.train_weights, train_len, batch, recent);
        let items: Vec<&Item> = picks.iter().map(|&i| &self.data.train[i]).collect();
        let loss = trainer.step(&items)?;
        self.state.step += 1;
        self.train_loss_ema = Some(match self.train_loss_ema {
            Some(e) if loss.is_finite() => 0.95 * e + 0.05 * loss,
            _ => loss,
        });
        let step = self.state.step;
        let mut report = StepReport {
            step,
            train_loss: loss,
            ..Default::default()
        };
        if step.is_multiple_of(self.validation_every()) {
            let losses = self.validation_losses();
            let val = mean_loss(&losses);
            self.last_val = val;
            report.val_loss = Some(val);
            let improved = self.state.best_val.is_none_or(|b| val < 0.99 * b);
            if improved {
                self.state.best_val = Some(val);
            }
            if val.is_finite() && self.best_net.as_ref().is_none_or(|(b, _)| val < *b) {
                if let Some(t) = &self.trainer {
                    self.best_net = Some((val, t.snapshot()?));
                }
            }
            let k = u64::from(self.config.publish_every_steps);
            if improved || step - self.last_published_step >= k {
                match self.gate(&losses) {
                    Some(verdict) if verdict.held_back => {
                        // The periodic clock restarts: the next try is K steps on (or sooner, on
                        // an improvement), not at every validation.
                        self.last_published_step = step;
                        self.state.held_back += 1;
                        report.held_back = Some(HeldBack {
                            candidate: verdict.candidate,
                            published: verdict.published,
                            standard_error: verdict.standard_error,
                        });
                    }
                    _ => report.publish_due = true,
                }
            }
            self.push_curve(0);
        }
        report.checkpoint_due = step.is_multiple_of(u64::from(self.config.checkpoint_every_steps));
        Ok(report)
    }

    /// Put back the validated network (the weight average when there is one) of the lowest
    /// validation loss seen in this process, when it is lower than the current one; returns that
    /// loss. Offline training ends on it: the validation loss can rise again with more steps
    /// (measured: 0.38 at 300 steps, 0.69 at 700 on one collection).
    pub fn restore_best(&mut self) -> Option<f32> {
        let current = self.validation_loss();
        let (best, net) = self.best_net.take()?;
        // A NaN current loss (no validation split) counts as worse than any finite best.
        let better = current.is_nan() || best < current;
        if !better {
            return None;
        }
        let trainer = self.trainer.as_mut()?;
        // A snapshot of this very network always loads; if it did not, keep the current one.
        trainer.restore(net).ok()?;
        self.last_val = best;
        Some(best)
    }

    /// Validation loss over up to `validation_batches` batches of the validation split (NaN before
    /// there is a trainer, or if the network to validate cannot be had).
    pub fn validation_loss(&self) -> f32 {
        mean_loss(&self.validation_losses())
    }

    /// Each validation item's loss under the current network (none before there is a trainer, or
    /// if the network cannot be had).
    fn validation_losses(&self) -> Vec<f32> {
        let Some(trainer) = &self.trainer else {
            return Vec::new();
        };
        trainer
            .losses(&self.validation_items(), self.config.batch_size as usize)
            .unwrap_or_default()
    }

    /// The gate's verdict on the current network, whose validation losses are `candidate`, against
    /// the published one on the same items now ([`gate::judge`]); `None` when nothing was published
    /// yet in this process (or its losses cannot be had: then the candidate is not held back, as
    /// before this check existed).
    fn gate(&self, candidate: &[f32]) -> Option<gate::Verdict> {
        let (trainer, record) = (self.trainer.as_ref()?, self.published_net.clone()?);
        let items = self.validation_items();
        let published = trainer
            .losses_of(record, &items, self.config.batch_size as usize)
            .ok()?;
        let blocks: Vec<i64> = items.iter().map(|i| self.data.split().block_of(i.t)).collect();
        Some(gate::judge(
            candidate,
            &published,
            &blocks,
            self.config.publish_gate_sigmas,
        ))
    }

    fn validation_items(&self) -> Vec<&Item> {
        let n = (self.config.validation_batches * self.config.batch_size) as usize;
        self.data.val.iter().rev().take(n).collect()
    }

    fn train_seconds(&self) -> f64 {
        self.session_base_s + self.session_started.elapsed().as_secs_f64()
    }

    fn push_curve(&mut self, published: u64) {
        let point = CurvePoint {
            step: self.state.step,
            train_s: self.train_seconds(),
            train_loss: self.train_loss(),
            val_loss: self.last_val,
            samples: self.data.len() as u64,
            published,
            unix_ms: terrapn_protocol::wire::now_unix_ms(),
        };
        let curve = &mut self.state.curve;
        if curve.len() >= MAX_CURVE_POINTS {
            let mut i = 0;
            curve.retain(|p| {
                i += 1;
                i % 2 == 0 || p.published > 0
            });
        }
        match curve.last_mut() {
            Some(last) if last.step == point.step => *last = CurvePoint { published, ..point },
            _ => curve.push(point),
        }
    }

    /// The next weights version, fitted on the current data. Marks the curve.
    pub fn publish_body(&mut self) -> Result<WeightsBody, RunError> {
        let metrics = TrainingMetrics {
            step: self.state.step,
            train_loss: self.train_loss(),
            val_loss: self.last_val,
            samples: self.data.len() as u64,
        };
        let version = self.state.version + 1;
        // Durable before anything leaves: a crash after publishing and before the next
        // checkpoint must not hand the same version number to different weights.
        self.persist_published_version(version)?;
        let (config, robot) = (self.config.clone(), self.robot);
        let Some(trainer) = self.trainer.as_mut() else {
            return Err(RunError::Export("no trainer yet: nothing to publish".into()));
        };
        let body = export::weights_body(trainer, &self.data, &config, &robot, version, metrics)
            .map_err(RunError::Export)?;
        self.state.version = version;
        self.published_net = Some(trainer.snapshot()?);
        self.last_published_step = self.state.step;
        self.push_curve(version);
        Ok(body)
    }

    /// Record `version` as taken, in the checkpoint folder (`published-version`), flushed to disk.
    fn persist_published_version(&self, version: u64) -> Result<(), RunError> {
        let Some(dir) = &self.checkpoint_dir else {
            return Ok(());
        };
        let file = dir.join(PUBLISHED_VERSION_FILE);
        let fail = |reason: String| RunError::State {
            path: file.display().to_string(),
            reason,
        };
        std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
        terrapn_core::durable::write_atomic(&file, format!("{version}\n").as_bytes())
            .map_err(|e| fail(e.to_string()))
    }

    /// Write the checkpoint as one unit: network, optimiser and state.json into a fresh generation
    /// folder, each file flushed, then `CURRENT` switched to it atomically (and flushed). A crash at
    /// any point leaves `CURRENT` naming a complete earlier generation, never a mix of two.
    pub fn checkpoint(&mut self) -> Result<(), RunError> {
        let (Some(top), Some(trainer)) = (&self.checkpoint_dir, &self.trainer) else {
            return Ok(());
        };
        let name = format!(
            "gen-{:010}-{}",
            self.state.step,
            terrapn_protocol::wire::now_unix_ms()
        );
        let dir = top.join(&name);
        trainer.save(&dir)?;
        self.state.train_s = self.train_seconds();
        let file = dir.join("state.json");
        let fail = |path: &Path, reason: String| RunError::State {
            path: path.display().to_string(),
            reason,
        };
        let text = serde_json::to_string(&self.state).map_err(|e| fail(&file, e.to_string()))?;
        terrapn_core::durable::write_atomic(&file, text.as_bytes())
            .map_err(|e| fail(&file, e.to_string()))?;
        terrapn_core::durable::commit_generation(top, &name).map_err(|e| fail(top, e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::training::split::Role;
    use rand::{Rng, SeedableRng};
    use std::collections::VecDeque;
    use terrapn_protocol::{Sample, SampleBatch};

    /// A small simulated dataset: 50×50 crops of three real ground photos, with labels that grow
    /// with the surface's roughness and the speed (plus noise), as the IMU's do.
    fn simulated_store(path: &Path) -> Store {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/textures");
        let surfaces = [("concrete", 0.05f32), ("tiles", 0.6), ("leaves", 3.0)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut store = Store::open(path).expect("store");
        let mut samples = Vec::new();
        for (k, (name, base)) in surfaces.iter().enumerate() {
            let img = image::open(root.join(format!("{name}/{name}_00.png")))
                .expect("texture")
                .to_rgb8();
            for i in 0..120u64 {
                let (x, y) = (
                    rng.gen_range(0..img.width() - 50),
                    rng.gen_range(0..img.height() - 50),
                );
                let patch = image::imageops::crop_imm(&img, x, y, 50, 50)
                    .to_image()
                    .into_raw();
                let v: f32 = rng.gen_range(0.05..0.6);
                let noise: f32 = rng.gen_range(0.8..1.25);
                samples.push(Sample {
                    seq: k as u64 * 1000 + i + 1,
                    t: i as f64 * 0.1,
                    patch_size: 50,
                    patch_rgb: patch,
                    velocities: vec![[v, rng.gen_range(-0.5..0.5)]; 25],
                    label: [
                        base * (0.3 + v) * noise,
                        base * 0.1 * noise,
                        0.002 * (k as f32 + 1.0),
                        0.01,
                    ],
                    surface: Some(name.to_string()),
                });
            }
        }
        for chunk in samples.chunks(100) {
            store
                .insert_batch(&SampleBatch {
                    robot_id: "sim".into(),
                    epoch: 1,
                    floor_seq: 1,
                    samples: chunk.to_vec(),
                })
                .expect("insert");
        }
        store
    }

    fn config() -> TrainerConfig {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let mut c = terrapn_core::config::ConfigSet::load(&dir)
            .expect("config")
            .trainer;
        c.batch_size = 24;
        c.min_samples = 100;
        c.min_velocity_bins = 2;
        c.publish_every_steps = 20;
        c.validation_fraction = 0.2;
        c.seed = 11;
        c
    }

    /// A run without checkpoints over the simulated store, ready to train. Keep the guard (burn's
    /// generator) and the folder alive while the run is used.
    fn ready_run() -> (std::sync::MutexGuard<'static, ()>, tempfile::TempDir, TrainingRun) {
        ready_run_with(config())
    }

    fn ready_run_with(
        config: TrainerConfig,
    ) -> (std::sync::MutexGuard<'static, ()>, tempfile::TempDir, TrainingRun) {
        let guard = crate::training::burn_rng_guard();
        let dir = tempfile::tempdir().expect("tmp");
        let store = simulated_store(&dir.path().join("s.sqlite"));
        let mut run = TrainingRun::open(config, RobotFacts::shipped(), None).expect("run");
        run.refresh(&store).expect("refresh");
        (guard, dir, run)
    }

    /// The run's validated network as it is now.
    fn snapshot(run: &TrainingRun) -> ModuleRecord {
        let trainer = run.trainer.as_ref().expect("trainer");
        trainer.snapshot().expect("snapshot")
    }

    /// Steps until one that validates, returning its report.
    fn step_to_validation(run: &mut TrainingRun) -> StepReport {
        loop {
            let report = run.step().expect("step");
            if report.val_loss.is_some() {
                return report;
            }
        }
    }

    #[test]
    fn a_candidate_better_than_the_published_network_goes_out_and_a_worse_one_is_held_back() {
        // 1 s blocks: the simulated store's 12 s then hold three held-out blocks, not one, and the
        // gate measures its noise over them.
        let mut cfg = config();
        cfg.validation_block_s = 1.0;
        cfg.validation_guard_s = 0.2;
        let (_rng, _dir, mut run) = ready_run_with(cfg);
        run.step().expect("step");
        let untrained = snapshot(&run);
        run.publish_body().expect("v1, untrained");
        for _ in 0..80 {
            run.step().expect("step");
        }
        run.last_published_step = 0; // the periodic publication is due at the next validation
        let report = step_to_validation(&mut run);
        assert!(report.publish_due && report.held_back.is_none(), "{report:?}");
        run.publish_body().expect("v2, trained");
        // Measured independently of the check: the published network's loss while it was current.
        let published = run.validation_loss();
        // The training goes wrong: the network falls back to its untrained state.
        run.trainer
            .as_mut()
            .expect("trainer")
            .restore(untrained)
            .expect("restore");
        run.last_published_step = 0;
        let report = step_to_validation(&mut run);
        let held = report.held_back.expect("the worse candidate was held back");
        assert!(!report.publish_due, "{report:?}");
        assert!(
            (held.published - published).abs() < 1e-4 * published.max(1.0),
            "{held:?} vs {published}"
        );
        assert!(held.candidate > held.published, "{held:?}");
        // The noise is measured over the held-out blocks of the samples' own times: with them all
        // in one block (a time not read) it would be 0.
        assert!(held.standard_error > 0.0, "{held:?}");
        assert!(
            held.candidate - held.published > 2.0 * held.standard_error,
            "held back by the shipped gate (2 SE): {held:?}"
        );
        assert_eq!((run.state.held_back, run.state.version), (1, 2));
    }

    #[test]
    fn training_on_a_small_simulated_dataset_lowers_the_validation_loss() {
        let (_rng, _dir, mut run) = ready_run();
        assert!(run.readiness().ready, "{:?}", run.readiness());
        run.step().expect("step");
        let before = run.validation_loss();
        for _ in 0..80 {
            run.step().expect("step");
        }
        let after = run.validation_loss();
        assert!(after < 0.8 * before, "validation loss {before} → {after}");
        // The published weights rank the surfaces as their labels do.
        let body = run.publish_body().expect("body");
        let model = terrapn_costnet::CostModel::from_body(&body).expect("model");
        let cost = |name: &str| {
            let items: Vec<&Item> = run
                .data
                .val
                .iter()
                .filter(|i| i.surface.as_deref() == Some(name))
                .collect();
            let patches: Vec<&[u8]> = items.iter().map(|i| i.patch.as_slice()).collect();
            let f = model.features(&patches);
            let c = model.costs(&f, &[[0.3, 0.0]; 25]);
            c.iter().sum::<f32>() / c.len().max(1) as f32
        };
        assert!(
            cost("concrete") < cost("leaves"),
            "concrete {} leaves {}",
            cost("concrete"),
            cost("leaves")
        );
    }

    /// The patches of `surface` in one set of the replay (at least 10 of them).
    fn patches_of<'a>(set: &'a VecDeque<Item>, surface: &str) -> Vec<&'a [u8]> {
        let patches: Vec<&[u8]> = set
            .iter()
            .filter(|i| i.surface.as_deref() == Some(surface))
            .map(|i| i.patch.as_slice())
            .collect();
        assert!(patches.len() >= 10, "{surface}: {} patches", patches.len());
        patches
    }

    /// A label of ground that lost its travel: d_error −0.6 m at 0.4 m/s.
    fn felt_slipping(item: &mut Item) {
        item.label[terrapn_protocol::D_ERROR] = -0.6;
        item.speed = 0.4;
    }

    /// Share of felt-slip floors at the slip term's full cost (≥ 1.5 rad).
    fn share_at_full(floors: &[f32]) -> f32 {
        floors.iter().filter(|c| **c >= 1.5).count() as f32 / floors.len() as f32
    }

    /// A ready run with the felt-slip memory on, one step trained.
    fn run_with_memory() -> (std::sync::MutexGuard<'static, ()>, tempfile::TempDir, TrainingRun) {
        let (lock, dir, mut run) = ready_run_with(TrainerConfig {
            felt_slip_reference: 3000,
            ..config()
        });
        run.step().expect("step");
        (lock, dir, run)
    }

    /// The robot's cost model from the run's next publication.
    fn published_model(run: &mut TrainingRun) -> terrapn_costnet::CostModel {
        let body = run.publish_body().expect("body");
        terrapn_costnet::CostModel::from_body(&body).expect("model")
    }

    /// Whether a replay item is of `surface`.
    fn on(surface: &str) -> impl Fn(&&mut Item) -> bool + '_ {
        move |i| i.surface.as_deref() == Some(surface)
    }

    /// The felt-slip memory, wired from the store to the robot's cost: with no label slipping the
    /// weights carry none; once every leaves sample is relabelled as ground that lost its travel
    /// (d_error −0.6 m at its own speed), the next weights price held-out leaves patches, whose own
    /// labels (not relabelled: free driving) the memory holds too, at the slip cost, and concrete at
    /// nothing.
    #[test]
    fn ground_felt_slipping_is_priced_by_the_next_weights_and_other_ground_is_not() {
        let (_rng, _dir, mut run) = run_with_memory();
        assert!(
            published_model(&mut run).felt_slip.is_none(),
            "a memory shipped with nothing slipping"
        );
        for item in run.data.train.iter_mut().filter(on("leaves")) {
            felt_slipping(item);
        }
        let model = published_model(&mut run);
        assert!(model.felt_slip.is_some(), "no memory with leaves slipping");
        let floors = |name: &str| -> Vec<f32> {
            let features = model.features(&patches_of(&run.data.val, name));
            // The cost the robot plans with takes the floor, at any speed (slow here, where the
            // network's own slip term judges nothing).
            let costs = model.costs(&features, &[[0.05, 0.0]; terrapn_costnet::VELOCITIES]);
            for (cost, floor) in costs.iter().zip(&features.felt_slip_floor) {
                assert!(
                    cost >= floor,
                    "{name}: cost {cost} below its felt-slip floor {floor}"
                );
            }
            features.felt_slip_floor
        };
        let (leaves, concrete) = (floors("leaves"), floors("concrete"));
        assert!(share_at_full(&leaves) > 0.8, "leaves {leaves:?}");
        assert!(share_at_full(&concrete) < 0.1, "concrete {concrete:?}");
    }

    /// A stuck episode lasts seconds, and the split holds out whole blocks of time: here the robot
    /// met leaves only in the held-out block and its guard band (the training leaves are taken
    /// out), and slipped on all of them. The next weights still remember it: those leaves patches
    /// cost the slip, concrete nothing.
    #[test]
    fn slip_felt_only_in_held_out_time_is_still_remembered() {
        let (_rng, _dir, mut run) = run_with_memory();
        let data = &mut run.data;
        data.train.retain(|i| i.surface.as_deref() != Some("leaves"));
        for item in data
            .val
            .iter_mut()
            .chain(data.guard.iter_mut())
            .filter(on("leaves"))
        {
            felt_slipping(item);
        }
        let model = published_model(&mut run);
        assert!(
            model.felt_slip.is_some(),
            "no memory of slip felt in held-out time"
        );
        let floors =
            |name: &str, set: &VecDeque<Item>| model.features(&patches_of(set, name)).felt_slip_floor;
        let (held_out, guard) = (floors("leaves", &run.data.val), floors("leaves", &run.data.guard));
        assert!(share_at_full(&held_out) > 0.8, "held-out leaves {held_out:?}");
        assert!(share_at_full(&guard) > 0.8, "guard-band leaves {guard:?}");
        let concrete = floors("concrete", &run.data.train);
        assert!(share_at_full(&concrete) < 0.1, "concrete {concrete:?}");
    }

    /// The guard bands alone: leaves met only there (taken out of the training and held-out
    /// sets), all slipping. The memory holds them (it was drawn without the guard bands before:
    /// then no memory at all).
    #[test]
    fn slip_felt_only_in_a_guard_band_is_still_remembered() {
        let (_rng, _dir, mut run) = run_with_memory();
        let data = &mut run.data;
        data.train.retain(|i| i.surface.as_deref() != Some("leaves"));
        data.val.retain(|i| i.surface.as_deref() != Some("leaves"));
        for item in data.guard.iter_mut().filter(on("leaves")) {
            felt_slipping(item);
        }
        let model = published_model(&mut run);
        assert!(
            model.felt_slip.is_some(),
            "no memory of slip felt in a guard band"
        );
        let guard = model
            .features(&patches_of(&run.data.guard, "leaves"))
            .felt_slip_floor;
        assert!(share_at_full(&guard) > 0.8, "guard-band leaves {guard:?}");
    }

    #[test]
    fn restoring_the_best_puts_back_the_lowest_validation_loss_seen() {
        let (_rng, _dir, mut run) = ready_run();
        run.step().expect("step");
        let untrained = snapshot(&run);
        // Every validation the run did, as it reported them (every 5 steps with this config).
        let mut seen = Vec::new();
        for _ in 0..60 {
            if let Some(v) = run.step().expect("step").val_loss {
                seen.push(v);
            }
        }
        let lowest = seen.iter().copied().fold(f32::INFINITY, f32::min);
        assert!(seen.len() >= 10, "{seen:?}");
        // Put the barely trained network back as the current one: later than the best, and worse.
        run.trainer
            .as_mut()
            .expect("trainer")
            .restore(untrained)
            .expect("restore");
        let worse = run.validation_loss();
        assert!(worse > lowest, "{worse} vs {lowest}");
        assert_eq!(run.restore_best(), Some(lowest), "{seen:?}");
        // The network now scores what it scored at its best validation.
        let now = run.validation_loss();
        assert!((now - lowest).abs() < 1e-5, "{now} vs {lowest}");
        // Nothing better than the current network left: a second call changes nothing.
        assert_eq!(run.restore_best(), None);
    }

    /// `eval`'s `held_out_loss` (CostModel inference on the store, f64) against the trainer's own
    /// loss (burn on the dataset's validation split): two implementations of the same objective on
    /// λ̃, at the shipped d_error quantile and at the L1's 0.5.
    #[test]
    fn eval_held_out_loss_matches_the_trainers_validation_loss() {
        let _rng = crate::training::burn_rng_guard();
        for quantile in [config().d_error_quantile, 0.5] {
            held_out_loss_agrees_at(quantile);
        }
    }

    fn held_out_loss_agrees_at(quantile: f64) {
        let dir = tempfile::tempdir().expect("tmp");
        let store = simulated_store(&dir.path().join("s.sqlite"));
        let mut cfg = config();
        cfg.d_error_quantile = quantile;
        cfg.validation_batches = 1000; // the whole split, as eval reads it
        let mut run = TrainingRun::open(cfg.clone(), RobotFacts::shipped(), None).expect("run");
        run.refresh(&store).expect("refresh");
        for _ in 0..10 {
            run.step().expect("step");
        }
        let trainer_loss = f64::from(run.validation_loss());
        let model = terrapn_costnet::CostModel::from_body(&run.publish_body().expect("body")).expect("model");
        let report = super::super::eval::evaluate(
            &model,
            &store,
            &super::super::eval::EvalOptions {
                split: Split::from(&cfg),
                roughness: &std::collections::HashMap::new(),
                v_max: 0.6,
                speed_bins: 1,
                all_samples: false,
                d_error_quantile: quantile,
            },
        )
        .expect("eval");
        assert_eq!(report.held_out_samples, run.data.val.len());
        assert!(
            (report.held_out_loss - trainer_loss).abs() < 1e-3 * trainer_loss.max(1.0),
            "at quantile {quantile}: eval {} vs trainer {trainer_loss}",
            report.held_out_loss
        );
    }

    /// The simulated store's samples lie at t = 0.0, 0.1, … 11.9 s for each of three surfaces. With
    /// the test config's fraction 0.2 and the shipped 5 s blocks, block 2 ([10 s, 15 s)) is the
    /// first held out (⌊3·0.2 + ½⌋ = 1 > ⌊2·0.2 + ½⌋ = 0): 20 samples a surface. The 1.5 s guard
    /// before it keeps those closer than 1.5 s, 8.6–9.9 s, out of both sets (14 a surface, kept only
    /// for what the robot felt); the other 86 train.
    #[test]
    fn the_replay_holds_out_whole_blocks_and_trains_on_neither_them_nor_their_guard() {
        let (_rng, _dir, run) = ready_run();
        assert_eq!(run.data.val.len(), 3 * 20);
        assert_eq!(run.data.guarded, 3 * 14);
        assert_eq!(run.data.guard.len(), 3 * 14);
        assert_eq!(run.data.train.len(), 3 * 86);
        // What the robot felt is all of them, once each, in the order they arrived.
        let rows: Vec<i64> = run.data.felt().iter().map(|i| i.row).collect();
        assert_eq!(rows, (1..=3 * 120).collect::<Vec<i64>>());
    }

    /// A replay bound of 50 at the test's held-out share 0.2: 10 held-out samples, 10 of the guard
    /// bands and 30 training ones (50 − 2 · 10), each set keeping its newest (the simulated store's
    /// 360 samples hold 60, 42 and 258 of them).
    #[test]
    fn each_set_of_the_replay_keeps_its_newest_within_its_share_of_the_bound() {
        let (_rng, dir, run) = ready_run_with(TrainerConfig {
            max_replay_samples: 50,
            ..config()
        });
        let data = &run.data;
        assert_eq!((data.val.len(), data.guard.len(), data.train.len()), (10, 10, 30));
        let split = *data.split();
        let store = simulated_store(&dir.path().join("again.sqlite"));
        let read = store.read_since(0, 1000).expect("read");
        for (set, role) in [
            (&data.val, Role::Validation),
            (&data.guard, Role::Guard),
            (&data.train, Role::Train),
        ] {
            let newest: Vec<i64> = read
                .samples
                .iter()
                .filter(|(_, s)| split.role(s.sample.t) == role)
                .map(|(row, _)| *row)
                .rev()
                .take(set.len())
                .collect();
            let kept: Vec<i64> = set.iter().rev().map(|i| i.row).collect();
            assert_eq!(kept, newest, "{role:?}");
        }
    }

    /// With the shipped `velocity_balance = 1` every training sample weighs 1 / (samples in its
    /// cell): cells of 0.15 m/s × 0.25 rad/s (4 per axis over 0.6 m/s and 1 rad/s), counted here
    /// by hand over the replay; at 0 the draw is uniform (no weights).
    #[test]
    fn replay_weighs_each_sample_by_its_velocity_cell() {
        let (_rng, dir, run) = ready_run();
        assert_eq!(run.config.velocity_balance, 1.0, "the shipped setting");
        let cell = |i: &Item| ((i.speed / 0.15) as usize, (i.yaw_rate.abs() / 0.25) as usize);
        let mut counts = std::collections::HashMap::new();
        for i in &run.data.train {
            *counts.entry(cell(i)).or_insert(0usize) += 1;
        }
        assert!(counts.len() > 3, "the store spans several cells: {counts:?}");
        assert_eq!(run.data.train_weights.len(), run.data.train.len());
        for (i, w) in run.data.train.iter().zip(&run.data.train_weights) {
            assert!(
                (w - 1.0 / counts[&cell(i)] as f64).abs() < 1e-12,
                "{w} {:?}",
                cell(i)
            );
        }
        let mut uniform = config();
        uniform.velocity_balance = 0.0;
        let mut run = TrainingRun::open(uniform, RobotFacts::shipped(), None).expect("run");
        let store = simulated_store(&dir.path().join("uniform.sqlite"));
        run.refresh(&store).expect("refresh");
        assert!(run.data.train_weights.is_empty());
    }

    #[test]
    fn a_run_resumes_from_its_checkpoint() {
        let _rng = crate::training::burn_rng_guard();
        let dir = tempfile::tempdir().expect("tmp");
        let store = simulated_store(&dir.path().join("s.sqlite"));
        let ckpt = dir.path().join("ckpt");
        let mut run = TrainingRun::open(config(), RobotFacts::shipped(), Some(&ckpt)).expect("run");
        run.refresh(&store).expect("refresh");
        for _ in 0..20 {
            run.step().expect("step");
        }
        let body = run.publish_body().expect("body");
        run.checkpoint().expect("checkpoint");
        let val = run.validation_loss();
        drop(run);
        let mut resumed = TrainingRun::open(config(), RobotFacts::shipped(), Some(&ckpt)).expect("resume");
        assert!(resumed.resumed());
        assert_eq!((resumed.state.step, resumed.state.version), (20, body.version));
        resumed.refresh(&store).expect("refresh");
        // Same network, same validation split: the same loss.
        assert!((resumed.validation_loss() - val).abs() < 1e-5);
        resumed.step().expect("step");
        assert_eq!(resumed.publish_body().expect("body").version, body.version + 1);
    }

    #[test]
    fn a_crash_between_publish_and_checkpoint_never_reuses_a_version() {
        let _rng = crate::training::burn_rng_guard();
        let dir = tempfile::tempdir().expect("tmp");
        let store = simulated_store(&dir.path().join("s.sqlite"));
        let ckpt = dir.path().join("ckpt");
        let mut run = TrainingRun::open(config(), RobotFacts::shipped(), Some(&ckpt)).expect("run");
        run.refresh(&store).expect("refresh");
        for _ in 0..5 {
            run.step().expect("step");
        }
        run.checkpoint().expect("checkpoint");
        run.step().expect("step");
        let first = run.publish_body().expect("body").version;
        let second = run.publish_body().expect("body").version;
        drop(run); // killed: the last checkpoint predates both versions
        let mut resumed = TrainingRun::open(config(), RobotFacts::shipped(), Some(&ckpt)).expect("resume");
        assert_eq!(resumed.state.step, 5, "the checkpoint is the older one");
        resumed.refresh(&store).expect("refresh");
        resumed.step().expect("step");
        let next = resumed.publish_body().expect("body").version;
        assert!(
            next > second && second > first,
            "versions {first}, {second}, then {next} after the crash"
        );
    }
}
