//! The field phase's pictures: the trials on the map coloured by index (the library's
//! [`terrapn_evaluation::pictures::trajectories_by_index`]), and each scenario surface's learned
//! cost against the weights version each trial started on.

use super::FieldTrial;
use image::{Rgb, RgbImage};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::draw;
use terrapn_evaluation::metrics::PathPoint;

pub fn trials_by_index(
    config: &ConfigSet,
    world: &WorldConfig,
    paths: &[Vec<PathPoint>],
) -> anyhow::Result<RgbImage> {
    terrapn_evaluation::pictures::trajectories_by_index(config, world, paths)
}

/// A line per surface (untrained ones dashed) of its median cost at each trial's start, over the
/// trial index, the version above each trial; the unfamiliar-ground price (`unknown_cost`) grey.
pub fn cost_by_version(trials: &[FieldTrial], unknown_cost: f64) -> RgbImage {
    let (w, h, left, bottom, top) = (900i64, 420i64, 70i64, 50i64, 40i64);
    let mut img = RgbImage::from_pixel(w as u32, h as u32, Rgb([255, 255, 255]));
    let max_cost = std::f64::consts::FRAC_PI_2;
    let n = trials.len().max(2) as f64;
    let px = |i: usize| left as f64 + (i as f64 / (n - 1.0)) * (w - left - 160) as f64;
    let py = |c: f64| (h - bottom) as f64 - (c / max_cost).clamp(0.0, 1.0) * (h - bottom - top) as f64;
    let right = px(trials.len().max(2) - 1);
    terrapn_evaluation::report::axes(&mut img, left as f64, top as f64, right, (h - bottom) as f64);
    let grey = Rgb([170, 170, 170]);
    draw::line(
        &mut img,
        left as f64,
        py(unknown_cost),
        right,
        py(unknown_cost),
        grey,
        1,
    );
    for (i, t) in trials.iter().enumerate() {
        draw::text(
            &mut img,
            px(i) as i64 - 6,
            top - 14,
            &format!("v{}", t.version_at_start),
            Rgb([120, 120, 120]),
            1,
        );
        draw::text(
            &mut img,
            px(i) as i64 - 3,
            h - bottom + 6,
            &format!("{}", t.index),
            Rgb([20, 20, 20]),
            1,
        );
    }
    let surfaces: Vec<(String, bool)> = trials
        .first()
        .map(|t| {
            t.surfaces
                .iter()
                .map(|s| (s.surface.clone(), s.trained))
                .collect()
        })
        .unwrap_or_default();
    for (k, (name, trained)) in surfaces.iter().enumerate() {
        let colour = draw::ramp(k as f64 / (surfaces.len().max(2) - 1) as f64);
        let cost = |t: &FieldTrial| t.surfaces.get(k).map(|s| f64::from(s.median_cost));
        for (i, pair) in trials.windows(2).enumerate() {
            if let (Some(a), Some(b)) = (cost(&pair[0]), cost(&pair[1])) {
                if *trained || i % 2 == 0 {
                    draw::line(&mut img, px(i), py(a), px(i + 1), py(b), colour, 2);
                }
            }
        }
        for (i, t) in trials.iter().enumerate() {
            if let Some(c) = cost(t) {
                draw::filled_circle(&mut img, px(i), py(c), 3.0, colour);
            }
        }
        let label = if *trained {
            name.clone()
        } else {
            format!("{name} (untrained)")
        };
        let y = top + 16 * k as i64;
        draw::filled_rect(&mut img, w - 150, y, 14, 8, colour);
        draw::text(&mut img, w - 130, y, &label, Rgb([20, 20, 20]), 1);
    }
    draw::text(
        &mut img,
        left,
        8,
        "median cost (rad, 0 .. pi/2) of each scenario surface at each trial's start; grey: unknown_cost",
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(
        &mut img,
        w / 2 - 120,
        h - 20,
        "trial (weights version above)",
        Rgb([20, 20, 20]),
        1,
    );
    img
}
