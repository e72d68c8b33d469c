//! How far the robot's camera cost map is from the truth, per ground pixel.
//!
//! The simulator knows the surface under every pixel: the camera model casts the pixel's ray onto the
//! ground, and the true pose places that point in the world. The true cost of that surface (the
//! oracle's) is compared with the cost the map gives the pixel. Two figures:
//! - mean absolute error over all ground pixels within `max_range_m`;
//! - `boundary_error`: the share of those ground pixels within `boundary_px` of a surface boundary
//!   (in the image) whose cost is off by more than `tolerance` rad — where a coarse patch spanning two
//!   surfaces paints one of them with the other's cost.
//!
//! Pixels are evaluated on a grid of `stride` px, so 120 frames take seconds, not minutes.

use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_robot::CostMap;
use terrapn_sim::world::World;

/// What counts, and how closely.
#[derive(Debug, Clone, Copy)]
pub struct FidelityOptions {
    pub stride: u32,
    /// Ground farther than this from the robot is left out (m).
    pub max_range_m: f64,
    pub boundary_px: u32,
    /// A pixel's cost is wrong when it is off by more than this (rad).
    pub tolerance: f64,
}

impl Default for FidelityOptions {
    fn default() -> Self {
        Self {
            stride: 2,
            max_range_m: 10.0,
            boundary_px: 20,
            tolerance: 0.3,
        }
    }
}

/// The true cost under every evaluated pixel of one frame, and which pixels lie near a boundary.
pub struct TruthImage {
    pub cols: u32,
    pub rows: u32,
    pub stride: u32,
    /// `None`: sky, or ground beyond range.
    pub cost: Vec<Option<f32>>,
    pub near_boundary: Vec<bool>,
}

impl TruthImage {
    /// The truth for a camera at robot pose `pose`; `costs` are the true costs by surface index.
    pub fn new(
        camera: &CameraModel,
        world: &World,
        pose: &Pose2,
        costs: &[f64],
        opts: &FidelityOptions,
    ) -> Self {
        let stride = opts.stride.max(1);
        let (cols, rows) = (camera.width.div_ceil(stride), camera.height.div_ceil(stride));
        let mut surface = vec![u8::MAX; (cols * rows) as usize];
        let mut cost = vec![None; (cols * rows) as usize];
        for r in 0..rows {
            for c in 0..cols {
                let (u, v) = (f64::from(c * stride) + 0.5, f64::from(r * stride) + 0.5);
                let Some((gx, gy)) = camera.pixel_to_ground(u, v) else {
                    continue;
                };
                if gx.hypot(gy) > opts.max_range_m {
                    continue;
                }
                let (wx, wy) = pose.transform_point(gx, gy);
                let s = world.surface_at(wx, wy);
                let i = (r * cols + c) as usize;
                surface[i] = s;
                cost[i] = costs.get(usize::from(s)).map(|&c| c as f32);
            }
        }
        let near_boundary = near_boundary(&surface, cols, rows, opts.boundary_px.div_ceil(stride));
        Self {
            cols,
            rows,
            stride,
            cost,
            near_boundary,
        }
    }
}

/// Cells within `reach` cells (Chebyshev distance) of a cell whose right or lower neighbour holds
/// another surface (sky and out-of-range ground are not a surface and make no boundary).
fn near_boundary(surface: &[u8], cols: u32, rows: u32, reach: u32) -> Vec<bool> {
    let (w, h) = (cols as usize, rows as usize);
    let mut edge = vec![false; w * h];
    for r in 0..h {
        for c in 0..w {
            let s = surface[r * w + c];
            if s == u8::MAX {
                continue;
            }
            let differs = |o: u8| o != u8::MAX && o != s;
            if (c + 1 < w && differs(surface[r * w + c + 1]))
                || (r + 1 < h && differs(surface[(r + 1) * w + c]))
            {
                edge[r * w + c] = true;
            }
        }
    }
    // Separable dilation: rows, then columns.
    let reach = reach as usize;
    let mut rows_done = vec![false; w * h];
    for r in 0..h {
        for c in 0..w {
            let (lo, hi) = (c.saturating_sub(reach), (c + reach + 1).min(w));
            rows_done[r * w + c] = edge[r * w + lo..r * w + hi].iter().any(|&e| e);
        }
    }
    let mut out = vec![false; w * h];
    for c in 0..w {
        for r in 0..h {
            let (lo, hi) = (r.saturating_sub(reach), (r + reach + 1).min(h));
            out[r * w + c] = (lo..hi).any(|k| rows_done[k * w + c]);
        }
    }
    out
}

/// Sums over frames, reported as means.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Fidelity {
    pub pixels: u64,
    pub abs_error_sum: f64,
    pub boundary_pixels: u64,
    pub boundary_wrong: u64,
}

impl Fidelity {
    /// Add one map of one frame against its truth.
    pub fn add(&mut self, map: &CostMap, truth: &TruthImage, tolerance: f64) {
        for r in 0..truth.rows {
            for c in 0..truth.cols {
                let i = (r * truth.cols + c) as usize;
                let Some(t) = truth.cost[i] else { continue };
                let (u, v) = (
                    f64::from(c * truth.stride) + 0.5,
                    f64::from(r * truth.stride) + 0.5,
                );
                let Some(m) = map.cost_at(u, v) else { continue };
                let err = f64::from((m - t).abs());
                self.pixels += 1;
                self.abs_error_sum += err;
                if truth.near_boundary[i] {
                    self.boundary_pixels += 1;
                    if err > tolerance {
                        self.boundary_wrong += 1;
                    }
                }
            }
        }
    }

    pub fn mae(&self) -> f64 {
        self.abs_error_sum / self.pixels.max(1) as f64
    }

    pub fn boundary_error(&self) -> f64 {
        self.boundary_wrong as f64 / self.boundary_pixels.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_near_a_vertical_boundary_are_marked_and_far_ones_are_not() {
        // 12 × 3 cells: surface 0 in columns 0–5, surface 1 in 6–11, a sky row on top.
        let (cols, rows) = (12u32, 3u32);
        let surface: Vec<u8> = (0..rows * cols)
            .map(|i| {
                if i < cols {
                    u8::MAX
                } else if i % cols < 6 {
                    0
                } else {
                    1
                }
            })
            .collect();
        let near = near_boundary(&surface, cols, rows, 2);
        let row = |r: u32| -> Vec<bool> { (0..cols).map(|c| near[(r * cols + c) as usize]).collect() };
        // The edge cell is column 5 (its right neighbour differs); within 2: columns 3–7, all rows
        // (the sky row is within 2 rows of the edge cells too, but it holds no ground to score).
        let expected: Vec<bool> = (0..cols).map(|c| (3..=7).contains(&c)).collect();
        assert_eq!(row(1), expected);
        assert_eq!(row(2), expected);
        // Sky above ground is no boundary: without the surface change nothing is marked.
        let flat: Vec<u8> = surface.iter().map(|&s| if s == 1 { 0 } else { s }).collect();
        assert!(near_boundary(&flat, cols, rows, 2).iter().all(|&b| !b));
    }
}
