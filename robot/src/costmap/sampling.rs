//! Where the patches go: the uniform n×n grid of the paper's baseline, and the non-uniform 4n / 2n / n
//! quadtree of eq. 8, both on the frame resized to w' = ⌊w/n⌉·n, h' = ⌊h/n⌉·n.

use super::weak_seg::{luma_and_chromaticity, Segmentation};
use image::RgbImage;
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

/// Each n-cell's mean colour as the weak segmentation sees it (the mean over its pixels of
/// [`luma_and_chromaticity`]), for eq. 8's second purity test.
#[derive(Debug, Clone)]
pub struct CellColours {
    cols: u32,
    /// Per cell (row-major): [luma, 255·r, 255·g].
    means: Vec<[f32; 3]>,
}

impl CellColours {
    /// Means over every original pixel whose centre falls in the cell.
    pub fn new(image: &RgbImage, grid: &Grid) -> Self {
        let cells = (grid.cols * grid.rows) as usize;
        let mut sums = vec![[0.0f64; 3]; cells];
        let mut counts = vec![0u32; cells];
        // The cell of each column and each row once, not a float division per pixel: this runs
        // on every frame of the 10 Hz loop.
        let col_of: Vec<Option<u32>> = (0..image.width())
            .map(|u| grid.cell_of(f64::from(u) + 0.5, 0.0).map(|(c, _)| c))
            .collect();
        let row_of: Vec<Option<u32>> = (0..image.height())
            .map(|v| grid.cell_of(0.0, f64::from(v) + 0.5).map(|(_, r)| r))
            .collect();
        for (u, v, px) in image.enumerate_pixels() {
            let (Some(c), Some(r)) = (col_of[u as usize], row_of[v as usize]) else {
                continue;
            };
            let i = (r * grid.cols + c) as usize;
            for (sum, value) in sums[i].iter_mut().zip(luma_and_chromaticity(px.0.map(f32::from))) {
                *sum += f64::from(value);
            }
            counts[i] += 1;
        }
        let means = sums
            .iter()
            .zip(&counts)
            .map(|(s, &n)| s.map(|x| (x / f64::from(n.max(1))) as f32))
            .collect();
        Self {
            cols: grid.cols,
            means,
        }
    }

    /// The largest difference, over the three channels, between the means of any two cells of the
    /// `cells`×`cells` block whose top-left cell is (c, r).
    pub fn spread(&self, c: u32, r: u32, cells: u32) -> f32 {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for rr in r..r + cells {
            for cc in c..(c + cells).min(self.cols) {
                let Some(m) = self.means.get((rr * self.cols + cc) as usize) else {
                    continue;
                };
                for k in 0..3 {
                    lo[k] = lo[k].min(m[k]);
                    hi[k] = hi[k].max(m[k]);
                }
            }
        }
        (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max)
    }
}

/// When one patch may stand for a whole 2n or 4n block.
pub struct Purity<'a> {
    pub seg: &'a Segmentation,
    /// ξ of eq. 8: one region must fill more than this share of the block.
    pub xi: f64,
    /// With `Some`, the block's n-cells must also agree in colour: no two cells' mean luma or
    /// chromaticity may differ by more than `max_colour_step` (0..255 units).
    ///
    /// Why: the weak segmentation can merge surfaces (on a far, textured field, ridges everywhere
    /// leave one basin for mud, tiles and sky together), and one centre crop then prices them all.
    /// Cells of one surface agree in mean colour; a block holding two surfaces does not.
    pub colours: Option<(&'a CellColours, f32)>,
}

impl Purity<'_> {
    fn holds(&self, grid: &Grid, c: u32, r: u32, cells: u32) -> bool {
        let n = grid.n;
        let b = PatchBox {
            x: c * n,
            y: r * n,
            size: cells * n,
        };
        let (x0, y0, x1, y1) = grid.to_original(&b);
        self.seg.dominant_fraction(x0, y0, x1, y1) > self.xi
            && self
                .colours
                .is_none_or(|(colours, max_step)| colours.spread(c, r, cells) <= max_step)
    }
}

/// Eq. 8: a 4n block is one patch when it is pure ([`Purity`]: one region fills more than ξ of it,
/// and optionally its cells agree in colour); otherwise each of its 2n quarters is, under the same
/// rule; otherwise n patches. Blocks cut by the frame's edge use the sizes that fit. Every pixel of
/// the resized frame is covered exactly once.
pub fn non_uniform(grid: &Grid, purity: &Purity) -> Vec<PatchBox> {
    let n = grid.n;
    let mut out = Vec::new();
    for br in (0..grid.rows).step_by(4) {
        for bc in (0..grid.cols).step_by(4) {
            if bc + 4 <= grid.cols && br + 4 <= grid.rows && purity.holds(grid, bc, br, 4) {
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
                if c + 2 <= grid.cols && r + 2 <= grid.rows && purity.holds(grid, c, r, 2) {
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

    /// One region everywhere, as a weak segmentation that merged every surface gives.
    fn one_region(width: usize, height: usize) -> Segmentation {
        Segmentation {
            width,
            height,
            scale: 10,
            labels: vec![0; width * height],
            regions: 1,
            thresholds: vec![],
        }
    }

    #[test]
    fn cell_colours_are_each_cells_mean_colour_as_the_segmentation_sees_it() {
        // Two 50 px cells: the left flat (200, 100, 50), the right half black, half grey 100.
        let img = RgbImage::from_fn(100, 50, |x, y| match (x < 50, y < 25) {
            (true, _) => image::Rgb([200, 100, 50]),
            (false, true) => image::Rgb([0, 0, 0]),
            (false, false) => image::Rgb([100, 100, 100]),
        });
        let grid = Grid::new(100, 50, 50);
        let colours = CellColours::new(&img, &grid);
        // By hand: luma 0.299·200 + 0.587·100 + 0.114·50 = 124.2 against (0 + 100) / 2 = 50;
        // 255·r = 255·200/380 = 134.21 against (0 + 255·100/330) / 2 = 38.64 (a black pixel's
        // chromaticity is 0: the dark floor); 255·g = 255·100/380 = 67.11 against 38.64. The
        // largest step is r's, 95.57.
        assert!((colours.spread(0, 0, 1)).abs() < 1e-6);
        assert!(
            (colours.spread(0, 0, 2) - 95.57).abs() < 0.01,
            "{}",
            colours.spread(0, 0, 2)
        );
        // Flat cells: dark red (90, 0, 0) beside grey (40, 40, 40):
        // luma 26.91 against 40 (13.09), 255·r = 255·90/120 = 191.25 against 255·40/150 = 68.0
        // (123.25).
        let red = RgbImage::from_fn(100, 50, |x, _| {
            image::Rgb(if x < 50 { [90, 0, 0] } else { [40; 3] })
        });
        let spread = CellColours::new(&red, &grid).spread(0, 0, 2);
        assert!((spread - 123.25).abs() < 0.01, "{spread}");
    }

    #[test]
    fn each_pixel_counts_in_the_cell_of_its_row_and_column() {
        // 100 × 100 px, n = 50: four quadrants of grey 10, 20 (top) and 30, 40 (bottom). A grey's
        // luma is its level (0.299 + 0.587 + 0.114 = 1).
        let img = RgbImage::from_fn(100, 100, |x, y| {
            image::Rgb([(10 + 10 * (x / 50) + 20 * (y / 50)) as u8; 3])
        });
        let colours = CellColours::new(&img, &Grid::new(100, 100, 50));
        let luma: Vec<f32> = colours.means.iter().map(|m| m[0]).collect();
        for (got, want) in luma.iter().zip([10.0, 20.0, 30.0, 40.0]) {
            assert!((got - want).abs() < 1e-3, "{luma:?}");
        }
    }

    #[test]
    fn a_block_the_segmentation_calls_pure_is_split_where_its_cells_differ_in_colour() {
        // 200 × 200 px, n = 50: one 4n block; left half grey 80, right half grey 160.
        let img = RgbImage::from_fn(200, 200, |x, _| {
            image::Rgb(if x < 100 { [80; 3] } else { [160; 3] })
        });
        let grid = Grid::new(200, 200, 50);
        let seg = one_region(20, 20);
        let colours = CellColours::new(&img, &grid);
        let segmentation_alone = Purity {
            seg: &seg,
            xi: 0.8,
            colours: None,
        };
        assert_eq!(
            non_uniform(&grid, &segmentation_alone),
            vec![PatchBox {
                x: 0,
                y: 0,
                size: 200
            }]
        );
        // Luma differs by 80 between the halves, chromaticity not at all: a step of 10 splits the
        // block into its four 2n quarters, each flat; a step of 80 keeps it whole.
        let strict = Purity {
            colours: Some((&colours, 10.0)),
            ..segmentation_alone
        };
        let boxes = non_uniform(&grid, &strict);
        assert_eq!(boxes.len(), 4);
        assert!(boxes.iter().all(|b| b.size == 100));
        let lenient = Purity {
            colours: Some((&colours, 80.0)),
            ..strict
        };
        assert_eq!(non_uniform(&grid, &lenient).len(), 1);
    }
}
