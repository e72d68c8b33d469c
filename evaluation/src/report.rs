//! The main job's report: the paper's Table I as text and Markdown, and the training-curve picture.

use crate::metrics::Summary;
use image::{Rgb, RgbImage};
use std::collections::BTreeMap;
use terrapn_core::draw;

/// scenario ("1" … "5") → method → summary.
pub type Results = BTreeMap<String, BTreeMap<String, Summary>>;

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// Rows of Table I (metric, how to read it, value of a summary).
type Row = (&'static str, fn(&Summary) -> String);

const ROWS: [Row; 7] = [
    ("Success rate (%) ↑", |s| {
        format!("{:.0}", 100.0 * s.success_rate)
    }),
    ("Norm. traj. length ↓", |s| fmt(s.norm_traj_length, 2)),
    ("Vibration cost (m) ↓", |s| format!("{:.3}", s.vibration_cost)),
    ("Mean velocity (m/s)", |s| format!("{:.2}", s.mean_velocity)),
    ("Mean v on high-cost ground", |s| {
        fmt(s.mean_velocity_high_cost, 2)
    }),
    ("Time to goal (s)", |s| fmt(s.time_to_goal_s, 1)),
    ("Stuck / collisions", |s| {
        format!("{} / {}", s.stuck, s.collisions)
    }),
];

/// A Markdown table: one column per (scenario, method).
pub fn markdown_table(results: &Results, methods: &[&str]) -> String {
    let mut head = String::from("| Metric |");
    let mut rule = String::from("|---|");
    for (scenario, by_method) in results {
        for m in methods {
            if by_method.contains_key(*m) {
                head += &format!(" S{scenario} {m} |");
                rule += "---|";
            }
        }
    }
    let mut out = format!("{head}\n{rule}\n");
    for (name, value) in ROWS {
        out += &format!("| {name} |");
        for by_method in results.values() {
            for m in methods {
                if let Some(s) = by_method.get(*m) {
                    out += &format!(" {} |", value(s));
                }
            }
        }
        out += "\n";
    }
    out
}

/// A plain-text table for the terminal.
pub fn text_table(results: &Results, methods: &[&str]) -> String {
    let mut out = format!("{:<28}", "");
    for scenario in results.keys() {
        for m in methods {
            out += &format!(
                "{:>10}",
                format!("S{scenario}-{m}").chars().take(10).collect::<String>()
            );
        }
    }
    out += "\n";
    for (name, value) in ROWS {
        out += &format!("{name:<28}");
        for by_method in results.values() {
            for m in methods {
                out += &format!("{:>10}", by_method.get(*m).map_or("".into(), value));
            }
        }
        out += "\n";
    }
    out
}

/// One point of the trainer's curve: seconds since the trainer started, losses, published version.
#[derive(Debug, Clone, Copy)]
pub struct CurveSample {
    pub t_s: f64,
    pub train_loss: f64,
    pub val_loss: f64,
    pub published: u64,
}

/// Reads one loss out of a curve sample.
type Getter = fn(&CurveSample) -> f64;

/// A chart's two axes in black: the x axis along `bottom` from `left` to `right`, the y axis up
/// from it to `top` (pixels).
pub fn axes(img: &mut RgbImage, left: f64, top: f64, right: f64, bottom: f64) {
    draw::line(img, left, bottom, right, bottom, Rgb([0, 0, 0]), 1);
    draw::line(img, left, top, left, bottom, Rgb([0, 0, 0]), 1);
}

/// Train and validation loss over time, with a mark where each weights version reached the robot.
pub fn training_curve(curve: &[CurveSample], arrivals: &[(u64, f64)]) -> RgbImage {
    let f = CurveFrame::fitting(curve, arrivals);
    let mut img = RgbImage::from_pixel(f.w as u32, f.h as u32, Rgb([255, 255, 255]));
    axes(
        &mut img,
        f.left as f64,
        f.top as f64,
        (f.w - 20) as f64,
        (f.h - f.bottom) as f64,
    );
    draw_arrivals(&mut img, &f, arrivals);
    draw_losses(&mut img, &f, curve);
    draw_curve_captions(&mut img, &f);
    img
}

/// The training curve's size and margins and the ranges its axes span: one place that turns a
/// time and a loss into pixels, for every step that draws.
struct CurveFrame {
    w: i64,
    h: i64,
    left: i64,
    bottom: i64,
    top: i64,
    /// The x axis's end (s): the last sample or arrival, at least 1.
    t_max: f64,
    /// The y axis's top: a tenth above the largest finite loss.
    l_max: f64,
}

impl CurveFrame {
    /// The frame whose axes hold every sample and every arrival.
    fn fitting(curve: &[CurveSample], arrivals: &[(u64, f64)]) -> Self {
        let t_max = curve
            .iter()
            .map(|c| c.t_s)
            .chain(arrivals.iter().map(|a| a.1))
            .fold(1.0f64, f64::max);
        let l_max = curve
            .iter()
            .flat_map(|c| [c.train_loss, c.val_loss])
            .filter(|v| v.is_finite())
            .fold(1e-6f64, f64::max)
            * 1.1;
        Self {
            w: 900,
            h: 420,
            left: 70,
            bottom: 50,
            top: 30,
            t_max,
            l_max,
        }
    }

    /// The x of time `t` (s); the right 20 px stay free.
    fn px(&self, t: f64) -> f64 {
        self.left as f64 + (t / self.t_max) * (self.w - self.left - 20) as f64
    }

    /// The y of loss `l`.
    fn py(&self, l: f64) -> f64 {
        (self.h - self.bottom) as f64 - (l / self.l_max) * (self.h - self.bottom - self.top) as f64
    }
}

/// A grey line where each weights version reached the robot, its version above the plot: so a
/// drop in loss can be read against what the robot drove with.
fn draw_arrivals(img: &mut RgbImage, f: &CurveFrame, arrivals: &[(u64, f64)]) {
    for (t, _) in arrivals.iter().map(|(v, t)| (*t, *v)) {
        draw::line(
            img,
            f.px(t),
            f.top as f64,
            f.px(t),
            (f.h - f.bottom) as f64,
            Rgb([200, 200, 200]),
            1,
        );
    }
    for (v, t) in arrivals {
        draw::text(
            img,
            f.px(*t) as i64 + 2,
            f.top - 12,
            &format!("v{v}"),
            Rgb([120, 120, 120]),
            1,
        );
    }
}

/// The train loss in blue and the validation loss in red, a segment only between finite values
/// (a loss not yet measured is left out, not drawn at zero).
fn draw_losses(img: &mut RgbImage, f: &CurveFrame, curve: &[CurveSample]) {
    let series: [(Getter, Rgb<u8>); 2] = [
        (|c| c.train_loss, Rgb([40, 90, 255])),
        (|c| c.val_loss, Rgb([230, 60, 30])),
    ];
    for (get, colour) in series {
        for pair in curve.windows(2) {
            let (a, b) = (get(&pair[0]), get(&pair[1]));
            if a.is_finite() && b.is_finite() {
                draw::line(
                    img,
                    f.px(pair[0].t_s),
                    f.py(a),
                    f.px(pair[1].t_s),
                    f.py(b),
                    colour,
                    2,
                );
            }
        }
    }
}

/// The title that says what is drawn, the x axis's name and range, and the y axis's ends.
fn draw_curve_captions(img: &mut RgbImage, f: &CurveFrame) {
    let (t_max, l_max) = (f.t_max, f.l_max);
    draw::text(
        img,
        f.left,
        8,
        "training curve: train loss (blue), validation loss (red); grey: a weights version reached the robot",
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(
        img,
        f.w / 2 - 80,
        f.h - 20,
        &format!("seconds since the trainer started (0 .. {t_max:.0})"),
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(img, 4, f.top, &format!("{l_max:.2}"), Rgb([20, 20, 20]), 1);
    draw::text(img, 4, f.h - f.bottom - 8, "0", Rgb([20, 20, 20]), 1);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_a_column_per_scenario_and_method() {
        let mut results = Results::new();
        let s = Summary {
            trials: 2,
            success_rate: 0.5,
            ..Default::default()
        };
        for scenario in ["1", "2"] {
            let mut m = BTreeMap::new();
            m.insert("terrapn".to_string(), s.clone());
            m.insert("dwa".to_string(), s.clone());
            results.insert(scenario.to_string(), m);
        }
        let md = markdown_table(&results, &["terrapn", "dwa"]);
        let header = md.lines().next().expect("header");
        assert_eq!(header.matches('|').count(), 6);
        assert!(md.contains("| Success rate (%) ↑ | 50 | 50 | 50 | 50 |"), "{md}");
    }
}
