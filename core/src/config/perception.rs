use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `perception.toml`: patches and cost-map sampling.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Patch side n (px). The network's input size.
    pub patch_size: u32,
    /// ξ: a larger patch is kept when one weak-segmentation region fills more than this fraction.
    pub xi: f64,
    /// Largest GMM component count tried by BIC in the weak segmentation.
    pub max_gmm_components: u32,
}

impl Validate for PerceptionConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("patch_size", self.patch_size.into(), 8, 512)?;
        c.range_open_low("xi", self.xi, 0.0, 1.0)?;
        c.int_range("max_gmm_components", self.max_gmm_components.into(), 1, 16)
    }
}
