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
    let (w, h, left, bottom, top) = (900i64, 420i64, 70i64, 50i64, 30i64);
    let mut img = RgbImage::from_pixel(w as u32, h as u32, Rgb([255, 255, 255]));
    let finite = |v: f64| v.is_finite();
    let t_max = curve
        .iter()
        .map(|c| c.t_s)
        .chain(arrivals.iter().map(|a| a.1))
        .fold(1.0f64, f64::max);
    let l_max = curve
        .iter()
        .flat_map(|c| [c.train_loss, c.val_loss])
        .filter(|v| finite(*v))
        .fold(1e-6f64, f64::max)
        * 1.1;
    let px = |t: f64| left as f64 + (t / t_max) * (w - left - 20) as f64;
    let py = |l: f64| (h - bottom) as f64 - (l / l_max) * (h - bottom - top) as f64;
    axes(
        &mut img,
        left as f64,
        top as f64,
        (w - 20) as f64,
        (h - bottom) as f64,
    );
    for (t, _) in arrivals.iter().map(|(v, t)| (*t, *v)) {
        draw::line(
            &mut img,
            px(t),
            top as f64,
            px(t),
            (h - bottom) as f64,
            Rgb([200, 200, 200]),
            1,
        );
    }
    for (v, t) in arrivals {
        draw::text(
            &mut img,
            px(*t) as i64 + 2,
            top - 12,
            &format!("v{v}"),
            Rgb([120, 120, 120]),
            1,
        );
    }
    let series: [(Getter, Rgb<u8>); 2] = [
        (|c| c.train_loss, Rgb([40, 90, 255])),
        (|c| c.val_loss, Rgb([230, 60, 30])),
    ];
    for (get, colour) in series {
        for pair in curve.windows(2) {
            let (a, b) = (get(&pair[0]), get(&pair[1]));
            if finite(a) && finite(b) {
                draw::line(
                    &mut img,
                    px(pair[0].t_s),
                    py(a),
                    px(pair[1].t_s),
                    py(b),
                    colour,
                    2,
                );
            }
        }
    }
    draw::text(
        &mut img,
        left,
        8,
        "training curve: train loss (blue), validation loss (red); grey: a weights version reached the robot",
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(
        &mut img,
        w / 2 - 80,
        h - 20,
        &format!("seconds since the trainer started (0 .. {t_max:.0})"),
        Rgb([20, 20, 20]),
        1,
    );
    draw::text(&mut img, 4, top, &format!("{l_max:.2}"), Rgb([20, 20, 20]), 1);
    draw::text(&mut img, 4, h - bottom - 8, "0", Rgb([20, 20, 20]), 1);
    img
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
