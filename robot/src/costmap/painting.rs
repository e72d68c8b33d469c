//! Each patch's cost painted over its own segment only.
//!
//! Eq. 8 lets one 4n patch stand for a block that one region fills by more than ξ; the rest of the
//! block (up to 1 − ξ of it, often a strip of the neighbouring surface) would take that patch's cost.
//! Here a pixel whose weak-segmentation region differs from its patch's dominant region takes the cost
//! of the nearest patch dominated by the pixel's own region instead. No extra inference: the map
//! follows the segmentation's boundaries (8 px) instead of the patch grid's (50–200 px). Where no
//! patch is dominated by the pixel's region (a sliver), the pixel keeps its patch's cost.
//!
//! A *mixed* patch (no region fills more than ξ of it: the n patches eq. 8 leaves along a boundary)
//! shows both surfaces, and the network's cost for it lies between theirs; its majority pixels, too,
//! take the cost of the nearest *pure* patch of their region when there is one. Measured on `bench`'s
//! 120 frames (docs/perception.md): boundary error 0.553 → 0.545 and MAE 0.325 → 0.318 on a main
//! job's weights.

use super::sampling::{Grid, PatchBox};
use super::weak_seg::Segmentation;

/// Which regions one box holds, which of them dominates, and whether it dominates by more than ξ.
struct BoxRegions {
    counts: Vec<u32>,
    dominant: u16,
    pure: bool,
}

impl BoxRegions {
    fn new((counts, total): (Vec<u32>, u32), xi: f64) -> Self {
        let (dominant, most) = counts
            .iter()
            .enumerate()
            .max_by_key(|(_, &c)| c)
            .map_or((0, 0), |(r, &c)| (r as u16, c));
        let pure = total > 0 && f64::from(most) / f64::from(total) > xi;
        Self {
            counts,
            dominant,
            pure,
        }
    }

    fn present(&self) -> impl Iterator<Item = u16> + '_ {
        self.counts
            .iter()
            .enumerate()
            .filter(|(_, &c)| c > 0)
            .map(|(r, _)| r as u16)
    }
}

pub struct SegmentPainting {
    /// Per box: (minority region found in it, box to take that region's cost from).
    substitutes: Vec<Vec<(u16, u32)>>,
}

impl SegmentPainting {
    /// `xi`: a box whose dominant region fills more than this share of it is *pure*: its patch shows
    /// one surface. A mixed box's patch shows two, and its cost lies between theirs; so every pixel
    /// of a mixed box, of whichever region, takes the cost of the nearest pure box of its own region
    /// when there is one, and a pixel of a minority region elsewhere that of the nearest box its
    /// region dominates.
    pub fn new(grid: &Grid, boxes: &[PatchBox], seg: &Segmentation, xi: f64) -> Self {
        let regions: Vec<BoxRegions> = boxes
            .iter()
            .map(|b| {
                let (x0, y0, x1, y1) = grid.to_original(b);
                BoxRegions::new(seg.region_counts(x0, y0, x1, y1), xi)
            })
            .collect();
        let centres: Vec<(f64, f64)> = boxes
            .iter()
            .map(|b| {
                let (x0, y0, x1, y1) = grid.to_original(b);
                ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
            })
            .collect();
        let nearest = |i: usize, region: u16, pure_only: bool| {
            let (cx, cy) = centres[i];
            (0..boxes.len())
                .filter(|&j| regions[j].dominant == region && (regions[j].pure || !pure_only))
                .min_by(|&a, &b| {
                    let da = (centres[a].0 - cx).hypot(centres[a].1 - cy);
                    let db = (centres[b].0 - cx).hypot(centres[b].1 - cy);
                    da.total_cmp(&db)
                })
        };
        let substitutes = regions
            .iter()
            .enumerate()
            .map(|(i, own)| {
                own.present()
                    .filter(|&r| !(own.pure && r == own.dominant))
                    .filter_map(|r| {
                        let j = nearest(i, r, true).or_else(|| nearest(i, r, false))?;
                        (j != i).then_some((r, j as u32))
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

    /// A `w`·10 × 100 frame (n = 50), labels at scale 10: region 0 left of label column `split`,
    /// region 1 from there; one 2n box every 100 px.
    fn split_scene(width: u32, split: usize) -> (Grid, Vec<PatchBox>, Segmentation) {
        let grid = Grid::new(width, 100, 50);
        let (w, h) = (width as usize / 10, 10usize);
        let seg = Segmentation {
            width: w,
            height: h,
            scale: 10,
            labels: (0..w * h).map(|i| u16::from(i % w >= split)).collect(),
            regions: 2,
            thresholds: vec![],
        };
        let boxes = (0..width / 100)
            .map(|k| PatchBox {
                x: 100 * k,
                y: 0,
                size: 100,
            })
            .collect();
        (grid, boxes, seg)
    }

    /// A 200 × 100 frame: the left box 70 % region 0 (x < 70), the right one all region 1.
    fn scene() -> (Grid, Vec<PatchBox>, Segmentation) {
        split_scene(200, 7)
    }

    #[test]
    fn a_pixel_of_the_minority_region_takes_the_cost_of_its_regions_patch() {
        let (grid, boxes, seg) = scene();
        let p = SegmentPainting::new(&grid, &boxes, &seg, 0.8);
        // Left box: x < 70 is its own region 0; 70 ≤ x < 100 is region 1, dominated by the right box.
        assert_eq!(p.box_for(&seg, 0, 30.0, 50.0), 0);
        assert_eq!(p.box_for(&seg, 0, 85.0, 50.0), 1);
        // The right box is all region 1: its own cost everywhere.
        assert_eq!(p.box_for(&seg, 1, 150.0, 20.0), 1);
    }

    /// A 300 × 100 frame, region 0 for x < 170 and region 1 from there: box 0 (x 0–100) is pure
    /// region 0, box 1 (x 100–200) is 70 % region 0 and so mixed at ξ = 0.8, box 2 (x 200–300) is
    /// pure region 1.
    fn three_boxes() -> (Grid, Vec<PatchBox>, Segmentation) {
        split_scene(300, 17)
    }

    #[test]
    fn every_pixel_of_a_mixed_box_takes_the_cost_of_a_pure_box_of_its_region() {
        let (grid, boxes, seg) = three_boxes();
        let p = SegmentPainting::new(&grid, &boxes, &seg, 0.8);
        // The mixed box's majority (region 0) goes to the pure region-0 box, its minority to the
        // pure region-1 box; the pure boxes keep their own.
        assert_eq!(p.box_for(&seg, 1, 130.0, 50.0), 0);
        assert_eq!(p.box_for(&seg, 1, 185.0, 50.0), 2);
        assert_eq!(p.box_for(&seg, 0, 50.0, 50.0), 0);
        assert_eq!(p.box_for(&seg, 2, 250.0, 50.0), 2);
        // With ξ below 0.7 the middle box counts as pure and keeps its majority.
        let lenient = SegmentPainting::new(&grid, &boxes, &seg, 0.6);
        assert_eq!(lenient.box_for(&seg, 1, 130.0, 50.0), 1);
        assert_eq!(lenient.box_for(&seg, 1, 185.0, 50.0), 2);
    }

    #[test]
    fn a_sliver_no_patch_is_dominated_by_keeps_its_patchs_cost() {
        // Region 1 now only in a strip of the left box (x 70–100): no box is dominated by it.
        let (grid, boxes, mut seg) = scene();
        seg.labels
            .iter_mut()
            .enumerate()
            .for_each(|(i, l)| *l = u16::from(i % 20 >= 7 && i % 20 < 10));
        let p = SegmentPainting::new(&grid, &boxes, &seg, 0.8);
        assert_eq!(p.box_for(&seg, 0, 85.0, 50.0), 0);
    }
}
