//! Weak segmentation (the paper's section IV-C): Sobel on the luma and chromaticity channels (the
//! paper: the grey image) → histogram → a Gaussian mixture whose k is chosen by BIC → the component
//! means as thresholds → watershed → region labels.
//!
//! It runs at 1/`scale` resolution (box-averaged; 8 in `perception.toml`): the regions only decide
//! patch sizes, and averaging removes the fine texture of grass or gravel that would otherwise split
//! one surface into many regions. The pixels above the mean of the `ridge_components`-th highest
//! component are the ridges; markers are the connected areas below them that cover at least
//! `min_marker_fraction` of the image, and everything else is flooded from them in threshold order.
//! With k = 1 there are no edges and the frame is one region.

use super::gmm;
use image::RgbImage;
use std::collections::VecDeque;

/// Labels per low-resolution pixel, 0..regions.
#[derive(Debug, Clone)]
pub struct Segmentation {
    pub width: usize,
    pub height: usize,
    /// Original image pixels per label pixel (each axis).
    pub scale: usize,
    pub labels: Vec<u16>,
    pub regions: usize,
    /// The thresholds (means of the chosen mixture), ascending.
    pub thresholds: Vec<f64>,
}

impl Segmentation {
    /// The label at original-image pixel (u, v).
    pub fn label_at(&self, u: usize, v: usize) -> u16 {
        let x = (u / self.scale).min(self.width - 1);
        let y = (v / self.scale).min(self.height - 1);
        self.labels[y * self.width + x]
    }

    /// Label pixels of each region inside a rectangle (original pixels, half-open), and their total.
    pub fn region_counts(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> (Vec<u32>, u32) {
        let s = self.scale as f64;
        let (lx0, ly0) = ((x0 / s).round() as usize, (y0 / s).round() as usize);
        let lx1 = ((x1 / s).round() as usize).clamp(lx0 + 1, self.width.max(lx0 + 1));
        let ly1 = ((y1 / s).round() as usize).clamp(ly0 + 1, self.height.max(ly0 + 1));
        let mut counts = vec![0u32; self.regions.max(1)];
        let mut total = 0u32;
        for y in ly0..ly1.min(self.height) {
            for x in lx0..lx1.min(self.width) {
                let l = usize::from(self.labels[y * self.width + x]);
                if let Some(c) = counts.get_mut(l) {
                    *c += 1;
                }
                total += 1;
            }
        }
        (counts, total)
    }

    /// Fraction of a rectangle (original pixels, half-open) covered by its most common region.
    pub fn dominant_fraction(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        let (counts, total) = self.region_counts(x0, y0, x1, y1);
        if total == 0 {
            return 0.0;
        }
        f64::from(counts.iter().copied().max().unwrap_or(0)) / f64::from(total)
    }
}

#[derive(Debug, Clone, Copy)]
pub struct WeakSegParams {
    pub max_components: usize,
    pub scale: usize,
    pub min_marker_fraction: f64,
    /// Box blur radius (downscaled pixels) before Sobel: wide enough to average texture away.
    pub blur_radius: usize,
    /// The gradient also sees chromaticity, not only luma (`channels_downsampled`).
    pub colour: bool,
    /// How many of the mixture's highest components are ridge (`ridge_level`).
    pub ridge_components: usize,
}

/// The quantised level from which a pixel is ridge: above the mean of the `ridge_components`-th
/// highest of `k` components (never below the lowest mean, so some pixels are basins).
///
/// Why not only the highest component: on camera frames the highest component holds the strongest
/// edges (the horizon, obstacles), and the step between two surfaces, blurred, lies one component
/// lower; with the highest alone as ridge, concrete and grass flooded into one region (docs/perception.md).
fn ridge_level(k: usize, ridge_components: usize) -> u8 {
    let from_top = ridge_components.clamp(1, k.max(1)) - 1;
    (k - from_top).clamp(1, usize::from(u8::MAX)) as u8
}

/// The channels the gradient is taken over, at 1/scale, box-averaged: luma, and with `colour` the
/// chromaticity r = R/(R+G+B), g = G/(R+G+B) scaled to luma's 0..255 range.
///
/// Why chromaticity: two surfaces often differ in colour where their brightness is alike (grey
/// concrete and sunlit grass), while shading, shadows and the brightness patches of one surface
/// change brightness and barely change chromaticity. Luma stays in, for grey-on-grey boundaries
/// (asphalt and concrete).
fn channels_downsampled(image: &RgbImage, scale: usize, colour: bool) -> (Vec<Vec<f32>>, usize, usize) {
    let (w, h) = (image.width() as usize / scale, image.height() as usize / scale);
    let raw = image.as_raw();
    let stride = image.width() as usize * 3;
    let channels = if colour { 3 } else { 1 };
    let mut out = vec![vec![0.0f32; w * h]; channels];
    let norm = 1.0 / (scale * scale) as f32;
    for y in 0..h {
        for x in 0..w {
            let mut rgb = [0u32; 3];
            for dy in 0..scale {
                let row = (y * scale + dy) * stride;
                for dx in 0..scale {
                    let i = row + (x * scale + dx) * 3;
                    for (c, acc) in rgb.iter_mut().enumerate() {
                        *acc += u32::from(raw[i + c]);
                    }
                }
            }
            let [luma, r, g] = luma_and_chromaticity(rgb.map(|c| c as f32 * norm));
            out[0][y * w + x] = luma;
            if colour {
                out[1][y * w + x] = r;
                out[2][y * w + x] = g;
            }
        }
    }
    (out, w, h)
}

/// A colour as the segmentation sees it: [luma, 255·R/(R+G+B), 255·G/(R+G+B)] (the chromaticity
/// with [`CHROMA_DARK_FLOOR`] added to the sum), all in 0..255.
pub fn luma_and_chromaticity([r, g, b]: [f32; 3]) -> [f32; 3] {
    let sum = r + g + b + CHROMA_DARK_FLOOR;
    [
        0.299 * r + 0.587 * g + 0.114 * b,
        255.0 * r / sum,
        255.0 * g / sum,
    ]
}

/// Added to R+G+B (0..765) before dividing: in near-black pixels chromaticity is sensor noise, and
/// this keeps it near zero there instead of letting it swing over the full range.
const CHROMA_DARK_FLOOR: f32 = 30.0;

/// Gradient magnitude over the channels: the root of the sum of each blurred channel's squared Sobel
/// magnitude (a multi-channel edge strength; a boundary in any channel shows).
fn gradient(channels: &[Vec<f32>], w: usize, h: usize, blur_radius: usize) -> Vec<f32> {
    let mut sum = vec![0.0f32; w * h];
    for channel in channels {
        for (s, g) in sum.iter_mut().zip(sobel(&blur(channel, w, h, blur_radius), w, h)) {
            *s += g * g;
        }
    }
    sum.iter_mut().for_each(|s| *s = s.sqrt());
    sum
}

/// Separable box blur of radius `r` (edges clamped): a (2r+1)² mean.
fn blur(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let r = r as i64;
    let norm = 1.0 / (2 * r + 1) as f32;
    let mut tmp = vec![0.0f32; src.len()];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        for x in 0..w as i64 {
            let acc: f32 = (-r..=r)
                .map(|d| row[(x + d).clamp(0, w as i64 - 1) as usize])
                .sum();
            tmp[y * w + x as usize] = acc * norm;
        }
    }
    let mut out = vec![0.0f32; src.len()];
    for y in 0..h as i64 {
        for x in 0..w {
            let acc: f32 = (-r..=r)
                .map(|d| tmp[(y + d).clamp(0, h as i64 - 1) as usize * w + x])
                .sum();
            out[y as usize * w + x] = acc * norm;
        }
    }
    out
}

/// Sobel gradient magnitude (edges clamped).
pub fn sobel(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let at =
        |x: i64, y: i64| src[(y.clamp(0, h as i64 - 1) as usize) * w + x.clamp(0, w as i64 - 1) as usize];
    let mut out = vec![0.0f32; src.len()];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let gx = at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1)
                - at(x - 1, y - 1)
                - 2.0 * at(x - 1, y)
                - at(x - 1, y + 1);
            let gy = at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1)
                - at(x - 1, y - 1)
                - 2.0 * at(x, y - 1)
                - at(x + 1, y - 1);
            out[(y as usize) * w + x as usize] = (gx * gx + gy * gy).sqrt();
        }
    }
    out
}

const UNLABELLED: u16 = u16::MAX;
/// Bins of the gradient histogram the mixture is fitted to.
const HISTOGRAM_BINS: usize = 48;

/// Meyer's flooding on quantised levels: markers keep their labels, every other pixel takes the label
/// of the first marker whose flood reaches it, lowest level first. The label travels with the queue
/// entry, so where two floods meet, the one that queued a pixel first keeps it. A fixed neighbour
/// order would hand it to whichever flood lies to its left.
fn watershed(levels: &[u8], w: usize, h: usize, ridge: u8, min_marker: usize) -> (Vec<u16>, usize) {
    let n = levels.len();
    let mut labels = vec![UNLABELLED; n];
    let mut regions = 0usize;
    let mut component = Vec::new();
    let mut stack = Vec::new();
    let mut seen = vec![false; n];
    let neighbours = |i: usize| {
        let (x, y) = (i % w, i / w);
        [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ]
    };
    for start in 0..n {
        if seen[start] || levels[start] >= ridge {
            continue;
        }
        component.clear();
        stack.push(start);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            component.push(i);
            for j in neighbours(i).into_iter().flatten() {
                if !seen[j] && levels[j] < ridge {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if component.len() >= min_marker && regions < usize::from(UNLABELLED) - 1 {
            for &i in &component {
                labels[i] = regions as u16;
            }
            regions += 1;
        }
    }
    if regions == 0 {
        return (vec![0; n], 1);
    }
    let max_level = usize::from(levels.iter().copied().max().unwrap_or(0));
    // Each queued pixel carries the label of the flood that reached it first.
    let mut queues: Vec<VecDeque<(usize, u16)>> = vec![VecDeque::new(); max_level + 1];
    let mut queued = vec![false; n];
    for i in 0..n {
        if labels[i] != UNLABELLED {
            for j in neighbours(i).into_iter().flatten() {
                if labels[j] == UNLABELLED && !queued[j] {
                    queued[j] = true;
                    queues[usize::from(levels[j])].push_back((j, labels[i]));
                }
            }
        }
    }
    let mut level = 0;
    while level <= max_level {
        let Some((i, label)) = queues[level].pop_front() else {
            level += 1;
            continue;
        };
        labels[i] = label;
        for j in neighbours(i).into_iter().flatten() {
            if labels[j] == UNLABELLED && !queued[j] {
                queued[j] = true;
                // Never flood back to a lower level than the current one.
                let l = usize::from(levels[j]).max(level);
                queues[l].push_back((j, label));
            }
        }
    }
    (labels, regions)
}

#[cfg(test)]
pub(crate) fn debug_gradient(image: &RgbImage, p: &WeakSegParams) -> (Vec<f32>, usize, usize) {
    let (channels, w, h) = channels_downsampled(image, p.scale.max(1), p.colour);
    (gradient(&channels, w, h, p.blur_radius), w, h)
}

pub fn segment(image: &RgbImage, p: &WeakSegParams) -> Segmentation {
    let scale = p.scale.max(1);
    let (channels, w, h) = channels_downsampled(image, scale, p.colour);
    if w == 0 || h == 0 {
        return Segmentation {
            width: 1,
            height: 1,
            scale,
            labels: vec![0],
            regions: 1,
            thresholds: Vec::new(),
        };
    }
    let grad = gradient(&channels, w, h, p.blur_radius);
    let (x, weights, width) = gmm::histogram(&grad, HISTOGRAM_BINS);
    let thresholds = gmm::best_by_bic(&x, &weights, p.max_components, width * width / 12.0)
        .map(|m| m.means())
        .unwrap_or_default();
    let levels: Vec<u8> = grad
        .iter()
        .map(|&g| thresholds.iter().filter(|&&t| f64::from(g) > t).count() as u8)
        .collect();
    let min_marker = ((w * h) as f64 * p.min_marker_fraction).ceil() as usize;
    if thresholds.len() < 2 {
        return Segmentation {
            width: w,
            height: h,
            scale,
            labels: vec![0; w * h],
            regions: 1,
            thresholds,
        };
    }
    let ridge = ridge_level(thresholds.len(), p.ridge_components);
    let (labels, regions) = watershed(&levels, w, h, ridge, min_marker.max(1));
    Segmentation {
        width: w,
        height: h,
        scale,
        labels,
        regions,
        thresholds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watershed_splits_two_basins_at_the_ridge() {
        // Levels: 0 on both sides, a ridge of 2 in column 5.
        let (w, h) = (11, 4);
        let levels: Vec<u8> = (0..w * h).map(|i| if i % w == 5 { 2 } else { 0 }).collect();
        let (labels, regions) = watershed(&levels, w, h, 2, 3);
        assert_eq!(regions, 2);
        assert_ne!(labels[0], labels[w - 1]);
        assert!(labels.iter().all(|&l| l != UNLABELLED));
        for y in 0..h {
            assert!((0..5).all(|x| labels[y * w + x] == labels[0]));
            assert!((6..w).all(|x| labels[y * w + x] == labels[w - 1]));
        }
    }

    /// A ridge band 6 px wide along a diagonal, all at one level, between two basins. Both floods
    /// climb into it from their sides at the same pace, so each takes about half of it.
    #[test]
    fn two_floods_share_a_diagonal_ridge_band() {
        let (w, h) = (24usize, 24usize);
        let offset = |i: usize| (i % w) as i64 - (i / w) as i64;
        let in_band = |i: usize| (-3..=2).contains(&offset(i));
        let levels: Vec<u8> = (0..w * h).map(|i| if in_band(i) { 5 } else { 0 }).collect();
        let (labels, regions) = watershed(&levels, w, h, 2, 1);
        assert_eq!(regions, 2);
        let above_right = labels[w - 1];
        let below_left = labels[(h - 1) * w];
        assert_ne!(above_right, below_left);
        let band: Vec<u16> = (0..w * h).filter(|&i| in_band(i)).map(|i| labels[i]).collect();
        let share = band.iter().filter(|&&l| l == below_left).count() as f64 / band.len() as f64;
        assert!(
            (0.3..=0.7).contains(&share),
            "the basin below-left took {:.0} % of the band",
            share * 100.0
        );
    }

    /// 3 × 3 levels, markers B at the top right and A at the bottom left, the rest a ridge of 9 except
    /// a pass of 3 below B and of 4 right of A, both next to the corner pixel p (level 5):
    ///
    /// ```text
    /// 9 9 B
    /// 9 9 3
    /// A 4 p
    /// ```
    /// B's flood reaches p's neighbour at level 3, A's at level 4, so B queues p first and p is B's.
    /// Labelling p by its first labelled neighbour in a fixed left, right, up, down order (an earlier
    /// version) gave it to A, the flood that came later.
    #[test]
    fn a_pixel_takes_the_label_of_the_flood_that_queued_it_first() {
        let levels = vec![9, 9, 0, 9, 9, 3, 0, 4, 5];
        let (labels, regions) = watershed(&levels, 3, 3, 2, 1);
        assert_eq!(regions, 2);
        let (b, a) = (labels[2], labels[6]);
        assert_ne!(a, b);
        assert_eq!(labels[5], b, "the pass below B");
        assert_eq!(labels[7], a, "the pass right of A");
        assert_eq!(labels[8], b, "the corner, reached by B's flood first");
    }

    #[test]
    fn the_ridge_starts_above_the_mean_of_the_chosen_component_from_the_top() {
        // Five means: level 5 is above all of them, level 4 above the second highest.
        assert_eq!(ridge_level(5, 1), 5);
        assert_eq!(ridge_level(5, 2), 4);
        assert_eq!(ridge_level(5, 5), 1);
        // Asking for more components than there are keeps the lowest mean's basins.
        assert_eq!(ridge_level(2, 3), 1);
        assert_eq!(ridge_level(3, 0), 3);
    }

    #[test]
    fn a_uniform_image_is_one_region() {
        let img = RgbImage::from_pixel(640, 480, image::Rgb([120, 110, 100]));
        let seg = segment(
            &img,
            &WeakSegParams {
                max_components: 5,
                scale: 4,
                min_marker_fraction: 0.01,
                blur_radius: 2,
                colour: true,
                ridge_components: 2,
            },
        );
        assert_eq!(seg.regions, 1);
        assert!((seg.dominant_fraction(0.0, 0.0, 200.0, 200.0) - 1.0).abs() < 1e-12);
    }
}
