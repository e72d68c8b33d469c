//! Cutting a patch box out of the camera frame as the network's n×n input. Larger boxes are
//! area-averaged (k×k samples per output pixel, k = size / n) so a 4n patch does not alias.

use super::sampling::{Grid, PatchBox};
use image::RgbImage;

/// The n×n box at the centre of `b`: a larger patch's input at the camera's own scale. The network
/// learns from n×n crops at native resolution; a 4n box averaged down to n shows its texture 4×
/// finer and blurred, which the network has never seen. Eq. 8 only says that one region fills more
/// than ξ of the box, so the centre can lie on a minority strip: measured on `bench`'s 120 frames, in
/// 24 of 10 322 2n / 4n boxes. Choosing the crop with the most of the dominant region instead was
/// tried and changed no fidelity figure (boundary error identical, MAE +0.0002), so the centre stays.
pub fn centre_crop(b: &PatchBox, n: u32) -> PatchBox {
    let inset = b.size.saturating_sub(n) / 2;
    PatchBox {
        x: b.x + inset,
        y: b.y + inset,
        size: n.min(b.size),
    }
}

/// Append the box's n×n RGB bytes (row-major) to `out`.
pub fn extract(image: &RgbImage, grid: &Grid, b: &PatchBox, n: usize, out: &mut Vec<u8>) {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let raw = image.as_raw();
    let k = (b.size as usize / n).max(1);
    let step = f64::from(b.size) / (n * k) as f64;
    // Column offsets of every sub-sample in original pixels (shared by all rows).
    let xs: Vec<usize> = (0..n * k)
        .map(|i| (((f64::from(b.x) + (i as f64 + 0.5) * step) * grid.sx) as usize).min(w - 1))
        .collect();
    let ys: Vec<usize> = (0..n * k)
        .map(|i| (((f64::from(b.y) + (i as f64 + 0.5) * step) * grid.sy) as usize).min(h - 1))
        .collect();
    let norm = (k * k) as u32;
    for oy in 0..n {
        for ox in 0..n {
            let mut acc = [0u32; 3];
            for sy in &ys[oy * k..(oy + 1) * k] {
                let row = sy * w * 3;
                for sx in &xs[ox * k..(ox + 1) * k] {
                    let i = row + sx * 3;
                    acc[0] += u32::from(raw[i]);
                    acc[1] += u32::from(raw[i + 1]);
                    acc[2] += u32::from(raw[i + 2]);
                }
            }
            out.extend(acc.map(|a| ((a + norm / 2) / norm) as u8));
        }
    }
}

/// Resize any RGB image to n×n by area sampling (for `predict --patch`).
pub fn resize_to_patch(image: &RgbImage, n: u32) -> Vec<u8> {
    let grid = Grid {
        n,
        cols: 1,
        rows: 1,
        width: image.width(),
        height: image.height(),
        sx: f64::from(image.width()) / f64::from(n),
        sy: f64::from(image.height()) / f64::from(n),
    };
    let k = (image.width().max(image.height()) / n).clamp(1, 8);
    let b = PatchBox {
        x: 0,
        y: 0,
        size: n * k,
    };
    let grid = Grid {
        sx: grid.sx / f64::from(k),
        sy: grid.sy / f64::from(k),
        ..grid
    };
    let mut out = Vec::with_capacity((n * n * 3) as usize);
    extract(image, &grid, &b, n as usize, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_box_is_averaged_down_to_n() {
        // Left half black, right half white: a 4n box straddling it averages to a clean split.
        let img = RgbImage::from_fn(400, 400, |x, _| {
            image::Rgb(if x < 200 { [0; 3] } else { [255; 3] })
        });
        let grid = Grid::new(400, 400, 50);
        let mut out = Vec::new();
        extract(
            &img,
            &grid,
            &PatchBox {
                x: 100,
                y: 0,
                size: 200,
            },
            50,
            &mut out,
        );
        assert_eq!(out.len(), 50 * 50 * 3);
        assert_eq!(out[0], 0);
        assert_eq!(out[49 * 3], 255);
        let resized = resize_to_patch(&img, 50);
        assert_eq!((resized[0], resized[49 * 3]), (0, 255));
    }
}
