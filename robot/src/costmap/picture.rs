//! The cost map drawn over its camera frame: colour by cost (ramp from 0 to π/2) per pixel, as the
//! planner reads it (with segment painting a patch's colour stops at its region's edge), the patch
//! grid on top, and a legend.

use super::CostMap;
use image::{Rgb, RgbImage};
use std::f64::consts::FRAC_PI_2;
use terrapn_core::draw;

pub fn overlay(frame: &RgbImage, map: &CostMap, caption: &str) -> RgbImage {
    let mut img = frame.clone();
    for y in 0..img.height() {
        for x in 0..img.width() {
            if let Some(cost) = map.cost_at(f64::from(x) + 0.5, f64::from(y) + 0.5) {
                let color = draw::ramp(f64::from(cost) / FRAC_PI_2);
                draw::blend(&mut img, i64::from(x), i64::from(y), color, 0.45);
            }
        }
    }
    for b in &map.boxes {
        let (x0, y0, x1, y1) = map.grid.to_original(b);
        draw::rect_outline(
            &mut img,
            x0 as i64,
            y0 as i64,
            (x1 - x0) as i64,
            (y1 - y0) as i64,
            Rgb([255, 255, 255]),
        );
    }
    // Legend: the ramp from 0 to π/2.
    let (lx, ly) = (10i64, i64::from(img.height()) - 28);
    for i in 0..150 {
        let c = draw::ramp(i as f64 / 149.0);
        draw::filled_rect(&mut img, lx + i, ly, 1, 10, c);
    }
    draw::label(&mut img, lx, ly - 12, "0", 1);
    draw::label(&mut img, lx + 130, ly - 12, "pi/2", 1);
    draw::label(&mut img, 10, 8, caption, 1);
    img
}

/// Two pictures side by side (frame | cost map), as in the paper's Fig. 5.
pub fn side_by_side(left: &RgbImage, right: &RgbImage) -> RgbImage {
    let mut out = RgbImage::new(
        left.width() + right.width() + 8,
        left.height().max(right.height()),
    );
    image::imageops::replace(&mut out, left, 0, 0);
    image::imageops::replace(&mut out, right, i64::from(left.width()) + 8, 0);
    out
}
