//! Camera frame → surface cost map: patch layout (uniform grid or weak segmentation + eq. 8), the
//! image stream once per patch, the velocity head, calibrated costs in [0, π/2].
//!
//! A [`CostMap`] keeps the model it was made with (an `Arc`), so a hot swap of the weights takes effect
//! at the next frame and never mixes two models in one map. It also keeps the patches' image
//! features: [`CostMap::costs_at`] re-scores the same ground at another velocity with the head alone.

pub mod gmm;
pub mod painting;
pub mod patches;
pub mod picture;
pub mod sampling;
pub mod weak_seg;

use image::RgbImage;
use painting::SegmentPainting;
use sampling::{Grid, PatchBox};
use std::sync::Arc;
use std::time::Instant;
use terrapn_core::config::PerceptionConfig;
use terrapn_costnet::{CostModel, ImageFeatures};
use weak_seg::{Segmentation, WeakSegParams};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    Uniform,
    NonUniform,
}

/// Milliseconds spent in each stage of one map.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    pub segmentation_ms: f64,
    pub extract_ms: f64,
    pub inference_ms: f64,
}

pub struct CostMapper {
    pub n: u32,
    pub xi: f64,
    pub segment_painting: bool,
    /// A 2n / 4n patch is scored from its centre n×n at native scale, not averaged down.
    pub native_scale_crops: bool,
    /// A block is one patch only if its n-cells agree in colour within this (0: not checked).
    pub patch_colour_step: f32,
    pub seg: WeakSegParams,
}

/// Where the patches of one frame go.
pub struct Layout {
    pub grid: Grid,
    pub boxes: Vec<PatchBox>,
    pub segmentation: Option<Segmentation>,
}

pub struct CostMap {
    pub grid: Grid,
    pub boxes: Vec<PatchBox>,
    /// Cost of each box in [0, π/2] at the velocity history it was built with (0 without a model).
    pub costs: Vec<f32>,
    pub segmentation: Option<Segmentation>,
    pub model: Option<Arc<CostModel>>,
    pub timings: Timings,
    features: Option<ImageFeatures>,
    owners: Vec<u32>,
    painting: Option<SegmentPainting>,
}

impl CostMapper {
    pub fn from_config(p: &PerceptionConfig) -> Self {
        Self {
            n: p.patch_size,
            xi: p.xi,
            segment_painting: p.segment_painting,
            native_scale_crops: p.native_scale_crops,
            patch_colour_step: p.patch_colour_step as f32,
            seg: WeakSegParams {
                max_components: p.max_gmm_components as usize,
                scale: p.segmentation_scale as usize,
                min_marker_fraction: p.min_marker_fraction,
                blur_radius: p.segmentation_blur_radius as usize,
                colour: p.segmentation_colour,
                ridge_components: p.segmentation_ridge_components as usize,
            },
        }
    }

    pub fn layout(&self, image: &RgbImage, sampling: Sampling) -> Layout {
        let grid = Grid::new(image.width(), image.height(), self.n);
        match sampling {
            Sampling::Uniform => Layout {
                grid,
                boxes: sampling::uniform(&grid),
                segmentation: None,
            },
            Sampling::NonUniform => {
                let seg = weak_seg::segment(image, &self.seg);
                let colours =
                    (self.patch_colour_step > 0.0).then(|| sampling::CellColours::new(image, &grid));
                let purity = sampling::Purity {
                    seg: &seg,
                    xi: self.xi,
                    colours: colours.as_ref().map(|c| (c, self.patch_colour_step)),
                };
                Layout {
                    grid,
                    boxes: sampling::non_uniform(&grid, &purity),
                    segmentation: Some(seg),
                }
            }
        }
    }

    /// The whole map of one frame. Without a model every cost is 0 (plain DWA's view of the ground).
    pub fn build(
        &self,
        image: &RgbImage,
        sampling: Sampling,
        model: Option<Arc<CostModel>>,
        history: &[[f32; 2]],
    ) -> CostMap {
        let t0 = Instant::now();
        let layout = self.layout(image, sampling);
        let segmentation_ms = t0.elapsed().as_secs_f64() * 1e3;
        let owners = sampling::cell_owners(&layout.grid, &layout.boxes);
        let painting = match (&layout.segmentation, self.segment_painting) {
            (Some(seg), true) => Some(SegmentPainting::new(&layout.grid, &layout.boxes, seg, self.xi)),
            _ => None,
        };
        let mut timings = Timings {
            segmentation_ms,
            ..Default::default()
        };
        let (costs, features) = match &model {
            Some(m) => {
                let t1 = Instant::now();
                let n = self.n as usize;
                let mut pixels = Vec::with_capacity(layout.boxes.len() * n * n * 3);
                for b in &layout.boxes {
                    let input = if self.native_scale_crops {
                        patches::centre_crop(b, self.n)
                    } else {
                        *b
                    };
                    patches::extract(image, &layout.grid, &input, n, &mut pixels);
                }
                timings.extract_ms = t1.elapsed().as_secs_f64() * 1e3;
                let t2 = Instant::now();
                let refs: Vec<&[u8]> = pixels.chunks_exact(n * n * 3).collect();
                let features = m.features(&refs);
                let costs = m.costs(&features, history);
                timings.inference_ms = t2.elapsed().as_secs_f64() * 1e3;
                (costs, Some(features))
            }
            None => (vec![0.0; layout.boxes.len()], None),
        };
        CostMap {
            grid: layout.grid,
            boxes: layout.boxes,
            costs,
            segmentation: layout.segmentation,
            model,
            timings,
            features,
            owners,
            painting,
        }
    }
}

impl CostMap {
    /// The map for viewing (a mono8 image, `divisor` times smaller than the camera's): 0 free …
    /// 254 at π/2, 255 where no patch was costed. Recordings and the ROS 2 output both show it.
    pub fn mono8_view(&self, divisor: u32) -> (u32, u32, Vec<u8>) {
        let divisor = divisor.max(1);
        let (w, h) = (
            (self.grid.width / divisor).max(1),
            (self.grid.height / divisor).max(1),
        );
        let scale = f64::from(divisor);
        let mut data = Vec::with_capacity((w * h) as usize);
        for j in 0..h {
            for i in 0..w {
                let (u, v) = ((f64::from(i) + 0.5) * scale, (f64::from(j) + 0.5) * scale);
                data.push(match self.cost_at(u, v) {
                    Some(c) => {
                        ((f64::from(c) / std::f64::consts::FRAC_PI_2).clamp(0.0, 1.0) * 254.0).round() as u8
                    }
                    None => 255,
                });
            }
        }
        (w, h, data)
    }

    /// Index of the box holding original pixel (u, v); `None` outside the image.
    pub fn box_at(&self, u: f64, v: f64) -> Option<usize> {
        let (c, r) = self.grid.cell_of(u, v)?;
        let owner = *self.owners.get((r * self.grid.cols + c) as usize)?;
        (owner != u32::MAX).then_some(owner as usize)
    }

    /// The cost at original pixel (u, v), from `costs` (one per box); `None` outside the image.
    /// With segment painting, the pixel's own region decides which box's cost it takes.
    pub fn lookup(&self, costs: &[f32], u: f64, v: f64) -> Option<f32> {
        let owner = self.box_at(u, v)?;
        let i = match (&self.painting, &self.segmentation) {
            (Some(p), Some(seg)) => p.box_for(seg, owner, u, v),
            _ => owner,
        };
        costs.get(i).copied()
    }

    pub fn cost_at(&self, u: f64, v: f64) -> Option<f32> {
        self.lookup(&self.costs, u, v)
    }

    /// Every box's cost at another velocity history, with the head alone (the image stream is not
    /// re-run). `None` without a model.
    pub fn costs_at(&self, history: &[[f32; 2]]) -> Option<Vec<f32>> {
        let (model, features) = (self.model.as_ref()?, self.features.as_ref()?);
        Some(model.costs(features, history))
    }

    /// Each box's image features and floors (novelty, felt slip), when a model costed them.
    pub fn features(&self) -> Option<&ImageFeatures> {
        self.features.as_ref()
    }

    /// Version of the model the map was made with (0: none).
    pub fn model_version(&self) -> u64 {
        self.model.as_ref().map_or(0, |m| m.version)
    }
}

#[cfg(test)]
mod tests;
