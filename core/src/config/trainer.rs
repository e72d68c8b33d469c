use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `trainer.toml`: online training on the operator's workstation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerConfig {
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
    /// Fraction of samples held out for validation.
    pub validation_fraction: f64,
    /// Steps between checkpoints.
    pub checkpoint_every_steps: u32,
    pub seed: u64,
}

impl Validate for TrainerConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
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
        c.int_range(
            "checkpoint_every_steps",
            self.checkpoint_every_steps.into(),
            1,
            1_000_000,
        )
    }
}
