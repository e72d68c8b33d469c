//! Where the patches go: the uniform n×n grid of the paper's baseline, and the non-uniform 4n / 2n / n
//! quadtree of eq. 8, both on the frame resized to w' = ⌊w/n⌉·n, h' = ⌊h/n⌉·n.

use super::weak_seg::Segmentation;
use serde::Serialize;

/// A square patch in resized-frame pixels; `size` is n, 2n or 4n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PatchBox {
    pub x: u32,
    pub y: u32,
    pub size: u32,
}

/// The resized frame's n-cell grid and its mapping back to the original image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub n: u32,
    pub cols: u32,
    pub rows: u32,
    pub width: u32,
    pub height: u32,
    /// Original pixels per resized pixel, per axis.
    pub sx: f64,
    pub sy: f64,
}

impl Grid {
    pub fn new(width: u32, height: u32, n: u32) -> Self {
        let n = n.max(1);
        let cols = ((f64::from(width) / f64::from(n)).round() as u32).max(1);
        let rows = ((f64::from(height) / f64::from(n)).round() as u32).max(1);
        Self {
            n,
            cols,
            rows,
            width,
            height,
            sx: f64::from(width) / f64::from(cols * n),
            sy: f64::from(height) / f64::from(rows * n),
        }
    }

    /// The box in original-image pixels: (x0, y0, x1, y1), half-open.
    pub fn to_original(self, b: &PatchBox) -> (f64, f64, f64, f64) {
        (
            f64::from(b.x) * self.sx,
            f64::from(b.y) * self.sy,
            f64::from(b.x + b.size) * self.sx,
            f64::from(b.y + b.size) * self.sy,
        )
    }

    /// The n-cell (col, row) holding original pixel (u, v), if inside the image.
    pub fn cell_of(&self, u: f64, v: f64) -> Option<(u32, u32)> {
        if !(u >= 0.0 && v >= 0.0 && u < f64::from(self.width) && v < f64::from(self.height)) {
            return None;
        }
        let col = ((u / self.sx) as u32 / self.n).min(self.cols - 1);
        let row = ((v / self.sy) as u32 / self.n).min(self.rows - 1);
        Some((col, row))
    }
}

pub fn uniform(grid: &Grid) -> Vec<PatchBox> {
    (0..grid.rows)
        .flat_map(|r| {
            (0..grid.cols).map(move |c| PatchBox {
                x: c * grid.n,
                y: r * grid.n,
                size: grid.n,
            })
        })
        .collect()
}

/// Eq. 8: a 4n block is one patch when one region fills more than ξ of it; otherwise each of its 2n
/// quarters is, under the same rule; otherwise n patches. Blocks cut by the frame's edge use the
/// sizes that fit. Every pixel of the resized frame is covered exactly once.
pub fn non_uniform(grid: &Grid, seg: &Segmentation, xi: f64) -> Vec<PatchBox> {
    let n = grid.n;
    let dominant = |c: u32, r: u32, cells: u32| {
        let b = PatchBox {
            x: c * n,
            y: r * n,
            size: cells * n,
        };
        let (x0, y0, x1, y1) = grid.to_original(&b);
        seg.dominant_fraction(x0, y0, x1, y1) > xi
    };
    let mut out = Vec::new();
    for br in (0..grid.rows).step_by(4) {
        for bc in (0..grid.cols).step_by(4) {
            if bc + 4 <= grid.cols && br + 4 <= grid.rows && dominant(bc, br, 4) {
                out.push(PatchBox {
                    x: bc * n,
                    y: br * n,
                    size: 4 * n,
                });
                continue;
            }
            for (dc, dr) in [(0, 0), (2, 0), (0, 2), (2, 2)] {
                let (c, r) = (bc + dc, br + dr);
                if c >= grid.cols || r >= grid.rows {
                    continue;
                }
                if c + 2 <= grid.cols && r + 2 <= grid.rows && dominant(c, r, 2) {
                    out.push(PatchBox {
                        x: c * n,
                        y: r * n,
                        size: 2 * n,
                    });
                    continue;
                }
                for (ec, er) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    if c + ec < grid.cols && r + er < grid.rows {
                        out.push(PatchBox {
                            x: (c + ec) * n,
                            y: (r + er) * n,
                            size: n,
                        });
                    }
                }
            }
        }
    }
    out
}

/// For each n-cell (row-major), the index of the box covering it.
pub fn cell_owners(grid: &Grid, boxes: &[PatchBox]) -> Vec<u32> {
    let mut owners = vec![u32::MAX; (grid.cols * grid.rows) as usize];
    for (i, b) in boxes.iter().enumerate() {
        let cells = b.size / grid.n;
        for r in b.y / grid.n..(b.y / grid.n + cells).min(grid.rows) {
            for c in b.x / grid.n..(b.x / grid.n + cells).min(grid.cols) {
                owners[(r * grid.cols + c) as usize] = i as u32;
            }
        }
    }
    owners
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_rounds_to_the_nearest_multiple_of_n() {
        let g = Grid::new(640, 480, 50);
        assert_eq!((g.cols, g.rows), (13, 10));
        assert!((g.sx - 640.0 / 650.0).abs() < 1e-12 && (g.sy - 0.96).abs() < 1e-12);
        assert_eq!(uniform(&g).len(), 130);
        assert_eq!(g.cell_of(639.9, 479.9), Some((12, 9)));
        assert_eq!(g.cell_of(640.0, 10.0), None);
    }
}
