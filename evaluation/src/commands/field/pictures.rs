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
    let f = Frame {
        w: 1000,
        h: 420,
        left: 70,
        bottom: 50,
        top: 40,
        n: trials.len().max(2) as f64,
    };
    let mut img = RgbImage::from_pixel(f.w as u32, f.h as u32, Rgb([255, 255, 255]));
    let right = f.px(trials.len().max(2) - 1);
    draw_axes(&mut img, &f, right, unknown_cost);
    label_trials(&mut img, &f, trials);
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
        let series = Series {
            k,
            name,
            trained: *trained,
            colour: draw::ramp(k as f64 / (surfaces.len().max(2) - 1) as f64),
        };
        draw_surface(&mut img, &f, trials, &series);
        draw_legend_entry(&mut img, &f, &series);
    }
    draw_captions(&mut img, &f);
    img
}

/// The legend column's width: a swatch and 21 characters of 8 px ("gravel (untrained)" and
/// longer names fit; at 160 px they were cut off).
const LEGEND_PX: i64 = 200;

/// The highest cost drawn (rad): the y axis runs from zero to it, higher costs sit on the top.
const MAX_COST: f64 = std::f64::consts::FRAC_PI_2;

/// The picture's size and margins, and the trial count that spaces the x axis: one place that
/// turns a trial index and a cost into pixels, for every step that draws.
struct Frame {
    w: i64,
    h: i64,
    left: i64,
    bottom: i64,
    top: i64,
    /// The trial count, at least 2 (so one trial still has an axis to sit on).
    n: f64,
}

impl Frame {
    /// The x of trial `i`; the right [`LEGEND_PX`] are kept for the legend.
    fn px(&self, i: usize) -> f64 {
        self.left as f64 + (i as f64 / (self.n - 1.0)) * (self.w - self.left - LEGEND_PX) as f64
    }

    /// The y of cost `c`, clamped into the plot.
    fn py(&self, c: f64) -> f64 {
        (self.h - self.bottom) as f64
            - (c / MAX_COST).clamp(0.0, 1.0) * (self.h - self.bottom - self.top) as f64
    }
}

/// The axes, the cost ticks and the grey `unknown_cost` line the unfamiliar views are priced at.
fn draw_axes(img: &mut RgbImage, f: &Frame, right: f64, unknown_cost: f64) {
    terrapn_evaluation::report::axes(img, f.left as f64, f.top as f64, right, (f.h - f.bottom) as f64);
    let grey = Rgb([170, 170, 170]);
    for tick in [0.0, 0.5, 1.0, 1.5] {
        draw::text(
            img,
            f.left - 34,
            f.py(tick) as i64 - 3,
            &format!("{tick:.1}"),
            Rgb([20, 20, 20]),
            1,
        );
    }
    draw::line(
        img,
        f.left as f64,
        f.py(unknown_cost),
        right,
        f.py(unknown_cost),
        grey,
        1,
    );
}

/// Each trial's weights version above the plot and its index below, so a cost change can be
/// read against the version that caused it.
fn label_trials(img: &mut RgbImage, f: &Frame, trials: &[FieldTrial]) {
    for (i, t) in trials.iter().enumerate() {
        draw::text(
            img,
            f.px(i) as i64 - 6,
            f.top - 14,
            &format!("v{}", t.version_at_start),
            Rgb([120, 120, 120]),
            1,
        );
        draw::text(
            img,
            f.px(i) as i64 - 3,
            f.h - f.bottom + 6,
            &format!("{}", t.index),
            Rgb([20, 20, 20]),
            1,
        );
    }
}

/// One surface's line: its place among the trials' surfaces, its name, whether the network was
/// trained on it, and its colour.
struct Series<'a> {
    k: usize,
    name: &'a str,
    trained: bool,
    colour: Rgb<u8>,
}

/// Surface `k`'s line over the trials (every other segment when untrained, so it reads dashed),
/// a dot per trial and a red ring where novelty flags most of its views.
fn draw_surface(img: &mut RgbImage, f: &Frame, trials: &[FieldTrial], series: &Series) {
    let Series {
        k, trained, colour, ..
    } = *series;
    let cost = |t: &FieldTrial| t.surfaces.get(k).map(|s| f64::from(s.median_cost));
    for (i, pair) in trials.windows(2).enumerate() {
        if let (Some(a), Some(b)) = (cost(&pair[0]), cost(&pair[1])) {
            if trained || i % 2 == 0 {
                draw::line(img, f.px(i), f.py(a), f.px(i + 1), f.py(b), colour, 2);
            }
        }
    }
    for (i, t) in trials.iter().enumerate() {
        if let Some(s) = t.surfaces.get(k) {
            let c = f64::from(s.median_cost);
            draw::filled_circle(img, f.px(i), f.py(c), 3.0, colour);
            if s.familiar_share < 0.5 {
                draw::circle_outline(img, f.px(i), f.py(c), 6.0, Rgb([200, 30, 30]));
            }
        }
    }
}

/// Surface `k`'s swatch and name in the legend column, marked when it was never trained on.
fn draw_legend_entry(img: &mut RgbImage, f: &Frame, series: &Series) {
    let Series {
        k,
        name,
        trained,
        colour,
    } = *series;
    let label = if trained {
        name.to_string()
    } else {
        format!("{name} (untrained)")
    };
    let y = f.top + 16 * k as i64;
    draw::filled_rect(img, f.w - LEGEND_PX + 10, y, 14, 8, colour);
    draw::text(img, f.w - LEGEND_PX + 30, y, &label, Rgb([20, 20, 20]), 1);
}

/// The title that says what is drawn, and the x axis's name.
fn draw_captions(img: &mut RgbImage, f: &Frame) {
    draw::text(
        img,
        f.left,
        8,
        "median cost (rad) of each scenario surface at each trial's start; red ring: novelty flags it; grey: unknown_cost",
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(
        img,
        f.w / 2 - 120,
        f.h - 20,
        "trial (weights version above)",
        Rgb([20, 20, 20]),
        1,
    );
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
                felt_share: 0.0,
            }],
            kept_weights: None,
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
    /// points' places by hand: x = 70 + i / (n − 1) · (1000 − 70 − 200), y = 370 − c / (π/2) · 330.
    #[test]
    fn a_ring_marks_only_the_trials_where_novelty_flags_the_surface() {
        let img = cost_by_version(&[trial(1, 0.1), trial(2, 0.9)], 1.2);
        let y = 370.0 - 1.0 / std::f64::consts::FRAC_PI_2 * 330.0;
        assert!(reddish(&img, 70.0, y, 7), "no ring at trial 1");
        assert!(!reddish(&img, 800.0, y, 7), "a ring at trial 2");
    }
}
