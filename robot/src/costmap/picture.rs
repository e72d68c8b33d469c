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
    patch_grid(&mut img, map);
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

/// The weak segmentation over its frame: each region in its own colour, the patch grid on top.
/// Why: eq. 8's patch sizes follow these regions, so a region that swallows two surfaces explains a
/// large patch priced by the wrong one; a person sees that here at once.
pub fn segmentation(frame: &RgbImage, map: &CostMap, caption: &str) -> RgbImage {
    let mut img = frame.clone();
    if let Some(seg) = &map.segmentation {
        for y in 0..img.height() {
            for x in 0..img.width() {
                let region = seg.label_at(x as usize, y as usize);
                draw::blend(&mut img, i64::from(x), i64::from(y), region_colour(region), 0.5);
            }
        }
    }
    patch_grid(&mut img, map);
    draw::label(&mut img, 10, 8, caption, 1);
    img
}

/// Each patch's outline in white, in original-image pixels.
fn patch_grid(img: &mut RgbImage, map: &CostMap) {
    for b in &map.boxes {
        let (x0, y0, x1, y1) = map.grid.to_original(b);
        draw::rect_outline(
            img,
            x0 as i64,
            y0 as i64,
            (x1 - x0) as i64,
            (y1 - y0) as i64,
            Rgb([255, 255, 255]),
        );
    }
}

/// A distinct colour per region label (golden-angle hues), the same label always the same colour.
fn region_colour(region: u16) -> Rgb<u8> {
    let hue = (f64::from(region) * 137.508) % 360.0;
    let sector = hue / 60.0;
    let x = 1.0 - (sector % 2.0 - 1.0).abs();
    let (r, g, b) = match sector as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Rgb([(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8])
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
