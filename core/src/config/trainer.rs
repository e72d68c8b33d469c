use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `trainer.toml`: online training on the operator's workstation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerConfig {
    /// Weights the trainer signs expire this many days after they are signed (`not_after`).
    pub weights_valid_days: f64,
    pub batch_size: u32,
    pub learning_rate: f64,
    /// Training starts once the store holds this many samples ...
    pub min_samples: u32,
    /// ... spread over at least this many occupied (v, ω) bins.
    pub min_velocity_bins: u32,
    /// Bins per axis of the (v, ω) grid used for the spread threshold.
    pub velocity_bins_per_axis: u32,
    /// Publish weights every this many steps (or sooner when validation improves).
    pub publish_every_steps: u32,
    /// Fraction of the time held out for validation, in whole blocks ...
    pub validation_fraction: f64,
    /// ... of this many seconds (consecutive samples are near-copies, so single samples held out
    /// would leak into training through their neighbours) ...
    #[serde(default = "default_validation_block_s")]
    pub validation_block_s: f64,
    /// ... and training samples this close (s) to a held-out block are left out (one label window).
    #[serde(default = "default_validation_guard_s")]
    pub validation_guard_s: f64,
    /// Steps between checkpoints.
    pub checkpoint_every_steps: u32,
    pub seed: u64,
    /// What is validated and published is the moving average of the network over the last
    /// ~1/(1 − decay) steps (0: the latest network). Absent from older folders: the shipped default.
    #[serde(default = "default_weight_average_decay")]
    pub weight_average_decay: f64,
    /// Replay draws a training sample with weight 1 / n^balance, n the training samples sharing its
    /// cell of the (mean speed, mean |ω|) grid (`velocity_bins_per_axis` cells per axis): 0 draws
    /// uniformly, 1 gives every occupied cell the same share. A collection is mostly cruising, and
    /// the planner costs patches at every speed of its dynamic window. Absent: the shipped 1.
    #[serde(default = "default_velocity_balance")]
    pub velocity_balance: f64,
    /// Share of every batch drawn from the newest `recent_replay_samples` training samples (0: none
    /// set apart; below 1, so the old ground stays in every batch). Absent from older folders: 0,
    /// as they behaved.
    #[serde(default)]
    pub recent_replay_share: f64,
    /// How many of the newest training samples that share is drawn from.
    #[serde(default = "default_recent_replay_samples")]
    pub recent_replay_samples: u32,
    /// Diagonal of W in c = sqrt(λ̃ᵀWλ̃), for [σ_PC1, σ_PC2, d_error, θ_error].
    pub cost_weights: [f64; 4],
    /// The label scale of each λ component is this percentile of |λ| on the training split.
    pub label_scale_percentile: f64,
    /// Calibration: raw costs at these percentiles of the training labels are the ends, 0 and π/2, of
    /// the calibration line (with soft tails near each end).
    pub calibration_percentiles: [f64; 2],
    /// ... of the training labels felt at this speed (m/s) or faster: the cost's scale is the
    /// cruising robot's, whatever mix of speeds the collection drove.
    pub calibration_min_speed: f64,
    /// Novelty prototypes: k-means centres of the training data's image features.
    pub novelty_prototypes: u32,
    /// A patch further from every prototype than this percentile of the training distances is novel ...
    pub novelty_radius_percentile: f64,
    /// ... and no prototype's radius is below this share of the radius of all held-out distances (a
    /// prototype's own percentile comes from a handful of points; `docs/training.md`).
    #[serde(default = "default_novelty_radius_floor")]
    pub novelty_radius_floor: f64,
    /// ... and costs π/2 at this multiple of that radius.
    pub novelty_full_ratio: f64,
    /// Novelty from appearance (colour and texture statistics of the raw patch): a Gaussian mixture
    /// of this many components fitted on the training patches at every publish (0: off). Absent from
    /// older folders: the shipped default.
    #[serde(default = "default_appearance_components")]
    pub appearance_components: u32,
    /// Novelty from appearance by nearest neighbours: this many training patches (at most the 3 000
    /// the mixture is fitted on) kept as a reference set in the weights, a patch judged by its mean
    /// distance to the `appearance_neighbours_k` nearest (0: off; `docs/training.md`). Absent from
    /// older folders: the shipped default.
    #[serde(default = "default_appearance_neighbours")]
    pub appearance_neighbours: u32,
    #[serde(default = "default_appearance_neighbours_k")]
    pub appearance_neighbours_k: u32,
    /// The felt-slip memory (`terrapn_costnet::felt_slip`): this many patches of replay (training,
    /// held-out and guard alike; at most half of them the last that slipped, by arrival) kept in the
    /// weights with the slip cost felt on each, a patch costing at least the mean of the worse
    /// `d_error_quantile` share of the slip felt on its `felt_slip_k` nearest in appearance (0:
    /// off). `config/trainer.toml` ships 3000; its field runs are in `docs/training.md` ("The tail
    /// of what was felt"). Nothing ships while nothing slipped. Absent from older folders: off.
    #[serde(default = "default_felt_slip_reference")]
    pub felt_slip_reference: u32,
    #[serde(default = "default_felt_slip_k")]
    pub felt_slip_k: u32,
    /// A patch is unfamiliar beyond the held-out patches' mean negative log-likelihood (for the
    /// neighbours: mean distance) plus this many standard deviations ...
    #[serde(default = "default_appearance_familiar_sigmas")]
    pub appearance_familiar_sigmas: f64,
    /// ... costs at least `appearance_unfamiliar_cost` (rad) there ...
    #[serde(default = "default_appearance_unfamiliar_cost")]
    pub appearance_unfamiliar_cost: f64,
    /// ... and π/2 at the mean plus this many.
    #[serde(default = "default_appearance_full_sigmas")]
    pub appearance_full_sigmas: f64,
    /// Ground where the wheels lose this share of the commanded travel starts to cost more than
    /// its vibration says (the no-progress term, `terrapn_protocol::SlipCostParams`) ...
    #[serde(default = "default_slip_cost_from")]
    pub slip_cost_from: f64,
    /// ... and costs π/2 from this share on (0: the term is off). Absent from older folders: the
    /// shipped defaults.
    #[serde(default = "default_slip_cost_full")]
    pub slip_cost_full: f64,
    /// The quantile of the odometry error d_error the network fits (0.5: the median, the authors'
    /// MAE; lower: the worse slip of what was felt on ground that looks alike). Absent from older
    /// folders: the shipped default.
    #[serde(default = "default_d_error_quantile")]
    pub d_error_quantile: f64,
    /// At most this many samples are kept in memory for replay (the newest win); 7.5 kB each.
    pub max_replay_samples: u32,
    /// Re-read new samples from the store every this many steps.
    pub refresh_every_steps: u32,
    /// Validation batches per evaluation (each of batch_size samples).
    pub validation_batches: u32,
    /// A due publication is held back when the candidate validates worse than the published
    /// network by more than this many standard errors of the difference, measured over the
    /// held-out blocks (`offboard::training::gate`): 0 holds back any worse candidate. Absent from
    /// older folders: 0, as they behaved.
    #[serde(default)]
    pub publish_gate_sigmas: f64,
    /// Robot ids the trainer keeps track of (heartbeats, weights). Ids seen beyond this are refused
    /// and counted: an unauthenticated peer must not grow the set without bound.
    pub max_robots: u32,
    /// Samples one robot may have in the store; its batches beyond are refused and not acked (they
    /// stay in its spool, which then drops its oldest). 7.5 kB each.
    pub max_samples_per_robot: u64,
}

fn default_weight_average_decay() -> f64 {
    0.99
}

fn default_recent_replay_samples() -> u32 {
    1000
}

fn default_velocity_balance() -> f64 {
    1.0
}

fn default_novelty_radius_floor() -> f64 {
    1.0
}

fn default_appearance_components() -> u32 {
    64
}

fn default_appearance_neighbours() -> u32 {
    2000
}

fn default_appearance_neighbours_k() -> u32 {
    5
}

fn default_felt_slip_reference() -> u32 {
    0
}

fn default_felt_slip_k() -> u32 {
    5
}

fn default_appearance_familiar_sigmas() -> f64 {
    3.0
}

fn default_appearance_unfamiliar_cost() -> f64 {
    1.2
}

fn default_appearance_full_sigmas() -> f64 {
    6.0
}

fn default_slip_cost_from() -> f64 {
    0.2
}

fn default_slip_cost_full() -> f64 {
    0.5
}

fn default_d_error_quantile() -> f64 {
    0.25
}

fn default_validation_block_s() -> f64 {
    5.0
}

fn default_validation_guard_s() -> f64 {
    1.5
}

impl Validate for TrainerConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        self.validate_schedule(c)?;
        self.validate_labels(c)?;
        self.validate_novelty(c)?;
        self.validate_limits(c)
    }
}

/// The checks in groups, in the order they report (the first failing key is the one named).
impl TrainerConfig {
    /// The optimiser, the start thresholds, the publication and checkpoint steps and the
    /// validation split: what decides when training runs and what it is measured on.
    fn validate_schedule(&self, c: &Check) -> Result<(), ConfigError> {
        c.range_open_low("weights_valid_days", self.weights_valid_days, 0.0, 3650.0)?;
        c.int_range("batch_size", self.batch_size.into(), 1, 4096)?;
        c.range_open_low("learning_rate", self.learning_rate, 0.0, 1.0)?;
        c.int_range("min_samples", self.min_samples.into(), 1, 10_000_000)?;
        c.int_range(
            "velocity_bins_per_axis",
            self.velocity_bins_per_axis.into(),
            1,
            64,
        )?;
        let cells = i64::from(self.velocity_bins_per_axis).pow(2);
        c.int_range("min_velocity_bins", self.min_velocity_bins.into(), 1, cells)?;
        c.int_range(
            "publish_every_steps",
            self.publish_every_steps.into(),
            1,
            1_000_000,
        )?;
        c.range_open_low("validation_fraction", self.validation_fraction, 0.0, 0.9)?;
        c.range("validation_block_s", self.validation_block_s, 0.5, 3600.0)?;
        c.range(
            "validation_guard_s",
            self.validation_guard_s,
            0.0,
            self.validation_block_s / 2.0,
        )?;
        c.int_range(
            "checkpoint_every_steps",
            self.checkpoint_every_steps.into(),
            1,
            1_000_000,
        )?;
        c.range("weight_average_decay", self.weight_average_decay, 0.0, 0.9999)?;
        c.range("velocity_balance", self.velocity_balance, 0.0, 1.0)?;
        c.range("recent_replay_share", self.recent_replay_share, 0.0, 0.9)?;
        c.int_range(
            "recent_replay_samples",
            self.recent_replay_samples.into(),
            1,
            1_000_000,
        )?;
        Ok(())
    }

    /// The label weights, their scale and the calibration: what turns a felt response into a cost.
    fn validate_labels(&self, c: &Check) -> Result<(), ConfigError> {
        for (i, w) in self.cost_weights.iter().enumerate() {
            c.range(&format!("cost_weights[{i}]"), *w, 0.0, 1000.0)?;
        }
        if self.cost_weights.iter().all(|w| *w == 0.0) {
            return Err(c.fail("cost_weights", "all zero", "at least one weight > 0"));
        }
        c.range_open_low("label_scale_percentile", self.label_scale_percentile, 0.0, 100.0)?;
        let [lo, hi] = self.calibration_percentiles;
        c.range("calibration_percentiles[0]", lo, 0.0, 100.0)?;
        c.range("calibration_percentiles[1]", hi, lo + 1.0, 100.0)?;
        c.range("calibration_min_speed", self.calibration_min_speed, 0.0, 10.0)?;
        Ok(())
    }

    /// The novelty prototypes and the appearance mixture: what prices a patch unlike the training data.
    fn validate_novelty(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("novelty_prototypes", self.novelty_prototypes.into(), 0, 1024)?;
        c.range_open_low(
            "novelty_radius_percentile",
            self.novelty_radius_percentile,
            0.0,
            100.0,
        )?;
        c.range("novelty_radius_floor", self.novelty_radius_floor, 0.0, 10.0)?;
        c.range_open_low("novelty_full_ratio", self.novelty_full_ratio, 1.0, 100.0)?;
        c.int_range("appearance_components", self.appearance_components.into(), 0, 256)?;
        c.int_range(
            "appearance_neighbours",
            self.appearance_neighbours.into(),
            0,
            3000,
        )?;
        c.int_range(
            "appearance_neighbours_k",
            self.appearance_neighbours_k.into(),
            1,
            32,
        )?;
        c.int_range("felt_slip_reference", self.felt_slip_reference.into(), 0, 4096)?;
        c.int_range("felt_slip_k", self.felt_slip_k.into(), 1, 32)?;
        c.range_open_low(
            "appearance_familiar_sigmas",
            self.appearance_familiar_sigmas,
            0.0,
            100.0,
        )?;
        c.range(
            "appearance_full_sigmas",
            self.appearance_full_sigmas,
            self.appearance_familiar_sigmas,
            1000.0,
        )?;
        c.range(
            "appearance_unfamiliar_cost",
            self.appearance_unfamiliar_cost,
            0.0,
            std::f64::consts::FRAC_PI_2,
        )?;
        c.range("slip_cost_from", self.slip_cost_from, 0.0, 1.0)?;
        if self.slip_cost_full != 0.0 {
            c.range_open_low("slip_cost_full", self.slip_cost_full, self.slip_cost_from, 2.0)?;
        }
        c.range_open_low("d_error_quantile", self.d_error_quantile, 0.0, 0.5)?;
        Ok(())
    }

    /// Memory, refresh and per-robot bounds: what keeps one trainer's footprint bounded.
    fn validate_limits(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range(
            "max_replay_samples",
            self.max_replay_samples.into(),
            100,
            2_000_000,
        )?;
        c.int_range(
            "refresh_every_steps",
            self.refresh_every_steps.into(),
            1,
            1_000_000,
        )?;
        c.int_range("validation_batches", self.validation_batches.into(), 1, 10_000)?;
        c.range("publish_gate_sigmas", self.publish_gate_sigmas, 0.0, 10.0)?;
        c.int_range("max_robots", self.max_robots.into(), 1, 100_000)?;
        c.int_range(
            "max_samples_per_robot",
            self.max_samples_per_robot as i64,
            1,
            1_000_000_000,
        )
    }
}
