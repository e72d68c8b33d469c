//! Minimal drawing on RGB images: the maps, overlays and plots that commands write for people to look
//! at. Text uses the public-domain 8×8 bitmap font of `font8x8`, so no font file is needed at run time.

use font8x8::{UnicodeFonts, BASIC_FONTS};
use image::{Rgb, RgbImage};

pub fn put(img: &mut RgbImage, x: i64, y: i64, color: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u64) < u64::from(img.width()) && (y as u64) < u64::from(img.height()) {
        img.put_pixel(x as u32, y as u32, color);
    }
}

/// Blend `color` over the pixel with opacity `alpha` in [0, 1].
pub fn blend(img: &mut RgbImage, x: i64, y: i64, color: Rgb<u8>, alpha: f32) {
    if x >= 0 && y >= 0 && (x as u64) < u64::from(img.width()) && (y as u64) < u64::from(img.height()) {
        let p = img.get_pixel_mut(x as u32, y as u32);
        for c in 0..3 {
            p.0[c] = (f32::from(p.0[c]) * (1.0 - alpha) + f32::from(color.0[c]) * alpha).round() as u8;
        }
    }
}

/// Bresenham line, `thickness` pixels wide.
pub fn line(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, color: Rgb<u8>, thickness: i64) {
    let (mut x, mut y) = (x0.round() as i64, y0.round() as i64);
    let (xe, ye) = (x1.round() as i64, y1.round() as i64);
    let dx = (xe - x).abs();
    let dy = -(ye - y).abs();
    let sx = if x < xe { 1 } else { -1 };
    let sy = if y < ye { 1 } else { -1 };
    let mut err = dx + dy;
    let r = thickness / 2;
    // Bounded: a line never needs more steps than its longer side (clamped to keep absurd input cheap).
    for _ in 0..=(dx.max(-dy).min(100_000)) {
        for oy in -r..=(thickness - 1 - r) {
            for ox in -r..=(thickness - 1 - r) {
                put(img, x + ox, y + oy, color);
            }
        }
        if x == xe && y == ye {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

pub fn filled_circle(img: &mut RgbImage, cx: f64, cy: f64, r: f64, color: Rgb<u8>) {
    let r2 = r * r;
    for y in (cy - r).floor() as i64..=(cy + r).ceil() as i64 {
        for x in (cx - r).floor() as i64..=(cx + r).ceil() as i64 {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            if dx * dx + dy * dy <= r2 {
                put(img, x, y, color);
            }
        }
    }
}

pub fn circle_outline(img: &mut RgbImage, cx: f64, cy: f64, r: f64, color: Rgb<u8>) {
    let steps = ((r * 8.0).ceil() as usize).clamp(16, 4096);
    for i in 0..steps {
        let a = i as f64 / steps as f64 * std::f64::consts::TAU;
        put(
            img,
            (cx + r * a.cos()).round() as i64,
            (cy + r * a.sin()).round() as i64,
            color,
        );
    }
}

pub fn filled_rect(img: &mut RgbImage, x0: i64, y0: i64, w: i64, h: i64, color: Rgb<u8>) {
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            put(img, x, y, color);
        }
    }
}

pub fn rect_outline(img: &mut RgbImage, x0: i64, y0: i64, w: i64, h: i64, color: Rgb<u8>) {
    for x in x0..x0 + w {
        put(img, x, y0, color);
        put(img, x, y0 + h - 1, color);
    }
    for y in y0..y0 + h {
        put(img, x0, y, color);
        put(img, x0 + w - 1, y, color);
    }
}

/// Scan-line fill of a polygon given in pixel coordinates.
pub fn filled_polygon(img: &mut RgbImage, pts: &[(f64, f64)], color: Rgb<u8>, alpha: f32) {
    if pts.len() < 3 {
        return;
    }
    let y_min = pts
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .floor()
        .max(0.0) as i64;
    let y_max = pts
        .iter()
        .map(|p| p.1)
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .min(f64::from(img.height())) as i64;
    let mut xs = Vec::with_capacity(pts.len());
    for y in y_min..y_max {
        let yc = y as f64 + 0.5;
        xs.clear();
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            if (a.1 > yc) != (b.1 > yc) {
                xs.push(a.0 + (yc - a.1) / (b.1 - a.1) * (b.0 - a.0));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            for x in pair[0].round() as i64..pair[1].round() as i64 {
                blend(img, x, y, color, alpha);
            }
        }
    }
}

/// Text in the 8×8 font, scaled by `scale`, top-left at (x, y). Unknown characters show as '?'.
pub fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, color: Rgb<u8>, scale: i64) {
    let mut cx = x;
    for ch in s.chars() {
        let glyph = BASIC_FONTS
            .get(ch)
            .or_else(|| BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    filled_rect(img, cx + col * scale, y + row as i64 * scale, scale, scale, color);
                }
            }
        }
        cx += 8 * scale;
    }
}

/// Text on a dark box, readable over any background.
pub fn label(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64) {
    let w = s.chars().count() as i64 * 8 * scale + 4;
    let h = 8 * scale + 4;
    for yy in y..y + h {
        for xx in x..x + w {
            blend(img, xx, yy, Rgb([0, 0, 0]), 0.6);
        }
    }
    text(img, x + 2, y + 2, s, Rgb([255, 255, 255]), scale);
}

/// A blue → green → yellow colour ramp (like viridis) for t in [0, 1].
pub fn ramp(t: f64) -> Rgb<u8> {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    for w in STOPS.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            return Rgb(std::array::from_fn(|i| {
                (c0[i] + f * (c1[i] - c0[i])).round() as u8
            }));
        }
    }
    Rgb([253, 231, 37])
}
