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
/// trial index, the version above each trial; a red ring where most of its views are flagged
/// unfamiliar (so the move from the unfamiliar price to a felt one shows); `unknown_cost` grey.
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
    for tick in [0.0, 0.5, 1.0, 1.5] {
        draw::text(
            &mut img,
            left - 34,
            py(tick) as i64 - 3,
            &format!("{tick:.1}"),
            Rgb([20, 20, 20]),
            1,
        );
    }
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
            if let Some(s) = t.surfaces.get(k) {
                let c = f64::from(s.median_cost);
                draw::filled_circle(&mut img, px(i), py(c), 3.0, colour);
                if s.familiar_share < 0.5 {
                    draw::circle_outline(&mut img, px(i), py(c), 6.0, Rgb([200, 30, 30]));
                }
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
        "median cost (rad) of each scenario surface at each trial's start; red ring: novelty flags it; grey: unknown_cost",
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::field::surfaces::SurfaceAtStart;

    fn trial(index: usize, mud_familiar: f32) -> FieldTrial {
        FieldTrial {
            index,
            metrics: Default::default(),
            version_at_start: index as u64,
            version_at_end: index as u64 + 1,
            wall_start_s: 0.0,
            samples_written: 0,
            labels: Default::default(),
            surfaces: vec![SurfaceAtStart {
                surface: "mud".into(),
                trained: false,
                median_cost: 1.0,
                familiar_share: mud_familiar,
            }],
        }
    }

    fn reddish(img: &RgbImage, x: f64, y: f64, r: i64) -> bool {
        (-r..=r).any(|dy| {
            (-r..=r).any(|dx| {
                let (px, py) = (x as i64 + dx, y as i64 + dy);
                let p = img.get_pixel(px as u32, py as u32).0;
                p[0] > 150 && p[1] < 80 && p[2] < 80
            })
        })
    }

    /// The ring marks the trial whose mud was flagged and not the one whose mud was familiar. The
    /// points' places by hand: x = 70 + i / (n − 1) · (900 − 70 − 160), y = 370 − c / (π/2) · 330.
    #[test]
    fn a_ring_marks_only_the_trials_where_novelty_flags_the_surface() {
        let img = cost_by_version(&[trial(1, 0.1), trial(2, 0.9)], 1.2);
        let y = 370.0 - 1.0 / std::f64::consts::FRAC_PI_2 * 330.0;
        assert!(reddish(&img, 70.0, y, 7), "no ring at trial 1");
        assert!(!reddish(&img, 740.0, y, 7), "a ring at trial 2");
    }
}
