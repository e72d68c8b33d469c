//! Each patch's cost painted over its own segment only.
//!
//! Eq. 8 lets one 4n patch stand for a block that one region fills by more than ξ; the rest of the
//! block (up to 1 − ξ of it, often a strip of the neighbouring surface) would take that patch's cost.
//! Here a pixel whose weak-segmentation region differs from its patch's dominant region takes the cost
//! of the nearest patch dominated by the pixel's own region instead. No extra inference: the map
//! follows the segmentation's boundaries (8 px) instead of the patch grid's (50–200 px). Where no
//! patch is dominated by the pixel's region (a sliver), the pixel keeps its patch's cost.

use super::sampling::{Grid, PatchBox};
use super::weak_seg::Segmentation;

pub struct SegmentPainting {
    /// Per box: (minority region found in it, box to take that region's cost from).
    substitutes: Vec<Vec<(u16, u32)>>,
}

impl SegmentPainting {
    pub fn new(grid: &Grid, boxes: &[PatchBox], seg: &Segmentation) -> Self {
        let regions: Vec<(Vec<u32>, u16)> = boxes
            .iter()
            .map(|b| {
                let (x0, y0, x1, y1) = grid.to_original(b);
                let (counts, _) = seg.region_counts(x0, y0, x1, y1);
                let dominant = counts
                    .iter()
                    .enumerate()
                    .max_by_key(|(_, &c)| c)
                    .map_or(0, |(r, _)| r as u16);
                (counts, dominant)
            })
            .collect();
        let centre = |b: &PatchBox| {
            let (x0, y0, x1, y1) = grid.to_original(b);
            ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
        };
        let substitutes = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let (cx, cy) = centre(b);
                let (counts, dominant) = &regions[i];
                counts
                    .iter()
                    .enumerate()
                    .filter(|&(r, &c)| c > 0 && r as u16 != *dominant)
                    .filter_map(|(r, _)| {
                        let nearest = boxes
                            .iter()
                            .enumerate()
                            .filter(|&(j, _)| regions[j].1 == r as u16)
                            .min_by(|a, b| {
                                let (ax, ay) = centre(a.1);
                                let (bx, by) = centre(b.1);
                                (ax - cx).hypot(ay - cy).total_cmp(&(bx - cx).hypot(by - cy))
                            })?;
                        Some((r as u16, nearest.0 as u32))
                    })
                    .collect()
            })
            .collect();
        Self { substitutes }
    }

    /// The box whose cost paints pixel (u, v), which lies in box `owner`.
    #[inline]
    pub fn box_for(&self, seg: &Segmentation, owner: usize, u: f64, v: f64) -> usize {
        let Some(subs) = self.substitutes.get(owner) else {
            return owner;
        };
        if subs.is_empty() || u < 0.0 || v < 0.0 {
            return owner;
        }
        let region = seg.label_at(u as usize, v as usize);
        subs.iter()
            .find(|(r, _)| *r == region)
            .map_or(owner, |&(_, b)| b as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 200 × 100 frame with n = 50 (4 × 2 cells), labels at scale 10: region 0 for x < 70, region 1
    /// from x = 70 on.
    fn scene() -> (Grid, Vec<PatchBox>, Segmentation) {
        let grid = Grid::new(200, 100, 50);
        let (w, h) = (20usize, 10usize);
        let labels = (0..w * h)
            .map(|i| {
                let x = i % w;
                u16::from(x >= 7)
            })
            .collect();
        let seg = Segmentation {
            width: w,
            height: h,
            scale: 10,
            labels,
            regions: 2,
            thresholds: vec![],
        };
        // Two 2n boxes: the left one 70 % region 0, the right one all region 1.
        let boxes = vec![
            PatchBox {
                x: 0,
                y: 0,
                size: 100,
            },
            PatchBox {
                x: 100,
                y: 0,
                size: 100,
            },
        ];
        (grid, boxes, seg)
    }

    #[test]
    fn a_pixel_of_the_minority_region_takes_the_cost_of_its_regions_patch() {
        let (grid, boxes, seg) = scene();
        let p = SegmentPainting::new(&grid, &boxes, &seg);
        // Left box: x < 70 is its own region 0; 70 ≤ x < 100 is region 1, dominated by the right box.
        assert_eq!(p.box_for(&seg, 0, 30.0, 50.0), 0);
        assert_eq!(p.box_for(&seg, 0, 85.0, 50.0), 1);
        // The right box is all region 1: its own cost everywhere.
        assert_eq!(p.box_for(&seg, 1, 150.0, 20.0), 1);
    }

    #[test]
    fn a_sliver_no_patch_is_dominated_by_keeps_its_patchs_cost() {
        // Region 1 now only in a strip of the left box (x 70–100): no box is dominated by it.
        let (grid, boxes, mut seg) = scene();
        seg.labels
            .iter_mut()
            .enumerate()
            .for_each(|(i, l)| *l = u16::from(i % 20 >= 7 && i % 20 < 10));
        let p = SegmentPainting::new(&grid, &boxes, &seg);
        assert_eq!(p.box_for(&seg, 0, 85.0, 50.0), 0);
    }
}
