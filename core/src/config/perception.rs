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
    /// The weak segmentation runs on a box-averaged image this many times smaller per axis.
    pub segmentation_scale: u32,
    /// Box blur radius (downscaled pixels) before Sobel, so texture does not split a surface.
    pub segmentation_blur_radius: u32,
    /// The weak segmentation's gradient also sees chromaticity, not only brightness: surfaces that
    /// differ in colour more than in brightness (concrete and grass) are split.
    pub segmentation_colour: bool,
    /// The watershed's ridges are the pixels above the mean of this many of the mixture's highest
    /// components (1: the highest alone).
    pub segmentation_ridge_components: u32,
    /// A watershed marker must cover at least this fraction of the (downscaled) image.
    pub min_marker_fraction: f64,
    /// Non-uniform (eq. 8) or uniform patch sampling for the robot's cost map.
    pub non_uniform: bool,
    /// In the non-uniform map, paint each patch's cost over its own segmentation region only
    /// (pixels of another region take the cost of the nearest patch of theirs).
    pub segment_painting: bool,
    /// Score a 2n / 4n patch from its centre n×n at the camera's scale (the scale the network was
    /// trained at) instead of the whole box averaged down to n×n as in the paper.
    pub native_scale_crops: bool,
    /// Non-uniform: a 2n / 4n block is one patch only if no two of its n-cells differ in mean luma
    /// or chromaticity (0..255 units) by more than this; 0 turns the check off (the paper's rule:
    /// the weak segmentation alone decides).
    #[serde(default)]
    pub patch_colour_step: f64,
}

impl Validate for PerceptionConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        c.int_range("patch_size", self.patch_size.into(), 8, 512)?;
        c.range_open_low("xi", self.xi, 0.0, 1.0)?;
        c.int_range("max_gmm_components", self.max_gmm_components.into(), 1, 16)?;
        c.int_range("segmentation_scale", self.segmentation_scale.into(), 1, 16)?;
        c.int_range(
            "segmentation_blur_radius",
            self.segmentation_blur_radius.into(),
            0,
            16,
        )?;
        c.int_range(
            "segmentation_ridge_components",
            self.segmentation_ridge_components.into(),
            1,
            self.max_gmm_components.max(1).into(),
        )?;
        c.range("patch_colour_step", self.patch_colour_step, 0.0, 255.0)?;
        c.range_open_low("min_marker_fraction", self.min_marker_fraction, 0.0, 0.5)
    }
}
