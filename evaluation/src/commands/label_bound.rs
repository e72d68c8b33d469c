//! `terrapn-eval label-bound`: how well *perfect* labels could rank the ground within each speed bin,
//! given the speeds and turns a collection actually drove.
//!
//! Each labelled sample of a samples file is given, in place of its own σ_PC1, the median σ_PC1 the
//! simulator produces on that sample's surface when driven steadily at the sample's own mean speed and
//! mean |yaw rate| (a grid of steady drives, interpolated in log σ). Those labels carry no maneuver,
//! no timing error and no noise between windows: what is left of the per-bin shortfall is the spread
//! of speed and turn inside a bin, which moves the vibration as a steep power of speed. If these ideal
//! labels miss a target, no label processing can meet it with that collection.

use super::sim_vibration::{imu_at, vibration_pc1, SteadyDrive, MAX_TURN_RADIUS};
use crate::cli::LabelBoundArgs;
use std::collections::BTreeMap;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_core::speed_bins::SpeedBins;
use terrapn_core::stats::{median, spearman};
use terrapn_protocol::samples_file::read_samples_file;
use terrapn_protocol::Sample;

/// The steady drives of one surface: median σ_PC1 (log) over a (turn rate, speed) grid.
struct SteadyTable {
    speeds: Vec<f64>,
    turn_rates: Vec<f64>,
    /// `log_pc1[j][i]`: turn rate j, speed i.
    log_pc1: Vec<Vec<f64>>,
}

/// Linear interpolation of `ys` over increasing `xs` at `x`, held at the ends.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match xs.iter().position(|&a| a >= x) {
        None => ys[ys.len() - 1],
        Some(0) => ys[0],
        Some(i) => {
            let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
            ys[i - 1] + t * (ys[i] - ys[i - 1])
        }
    }
}

impl SteadyTable {
    /// σ_PC1 of a steady drive at `speed` and |`turn_rate`|.
    fn at(&self, speed: f64, turn_rate: f64) -> f64 {
        let by_turn: Vec<f64> = self
            .log_pc1
            .iter()
            .map(|row| interpolate(&self.speeds, row, speed))
            .collect();
        interpolate(&self.turn_rates, &by_turn, turn_rate.abs()).exp()
    }
}

/// Drive every (turn rate, speed) of the grid on `surface`; a circle too wide for the world is driven
/// at the tightest turn rate that fits instead.
fn steady_table(config: &ConfigSet, surface: &str, args: &LabelBoundArgs) -> anyhow::Result<SteadyTable> {
    let v_max = config.robot.v_max;
    let speeds: Vec<f64> = (1..=args.speed_steps)
        .map(|i| v_max * f64::from(i) / f64::from(args.speed_steps))
        .collect();
    let turn_rates: Vec<f64> = (0..=args.turn_steps)
        .map(|j| config.robot.omega_max * f64::from(j) / f64::from(args.turn_steps))
        .collect();
    let mut log_pc1 = Vec::new();
    for &w in &turn_rates {
        let mut row = Vec::new();
        for &v in &speeds {
            let turn_rate = if w > 0.0 { w.max(v / MAX_TURN_RADIUS) } else { 0.0 };
            let drive = SteadyDrive {
                surface,
                speed: v,
                turn_rate,
                seconds: args.seconds,
                seed: args.seed,
            };
            let mut pc1 = vibration_pc1(config, &imu_at(config, &drive)?);
            let m = median(&mut pc1);
            if !(m.is_finite() && m > 0.0) {
                anyhow::bail!("{surface} at {v:.2} m/s, {turn_rate:.2} rad/s: no vibration windows (--seconds {} too short?)", args.seconds);
            }
            row.push(m.ln());
        }
        log_pc1.push(row);
    }
    Ok(SteadyTable {
        speeds,
        turn_rates,
        log_pc1,
    })
}

#[derive(Debug, serde::Serialize)]
struct BinBound {
    v_min: f64,
    v_max: f64,
    samples: usize,
    /// The samples' own labels against roughness.
    labels: Option<f64>,
    /// Ideal labels at each sample's own mean speed and |yaw rate|.
    ideal: Option<f64>,
    /// Ideal labels at each sample's own speed, driven straight (the turn held out too).
    ideal_straight: Option<f64>,
}

/// A sample of a surface whose roughness is known.
struct KnownSample<'a> {
    roughness: f64,
    /// Its own σ_PC1.
    label: f64,
    speed: f64,
    yaw_rate: f64,
    surface: &'a str,
}

/// The samples of surfaces in surfaces.toml.
fn known_samples<'a>(samples: &'a [Sample], config: &ConfigSet) -> Vec<KnownSample<'a>> {
    samples
        .iter()
        .filter_map(|s| {
            let name = s.surface.as_deref()?;
            let (_, surface) = config.surfaces.find(name)?;
            Some(KnownSample {
                roughness: surface.roughness_gd,
                label: f64::from(s.label[0]),
                speed: s.speed(),
                yaw_rate: s.mean_yaw_rate(),
                surface: name,
            })
        })
        .collect()
}

pub fn run(config_dir: &Path, args: LabelBoundArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let bytes =
        std::fs::read(&args.samples).map_err(|e| anyhow::anyhow!("{}: {e}", args.samples.display()))?;
    let read = read_samples_file(&bytes);
    if !read.bad.is_empty() || read.truncated_at.is_some() {
        eprintln!(
            "{}: {} records did not decode, truncated at {:?}: using the rest",
            args.samples.display(),
            read.bad.len(),
            read.truncated_at
        );
    }
    let samples: Vec<Sample> = read.batches.into_iter().flat_map(|b| b.samples).collect();
    let known = known_samples(&samples, &config);
    anyhow::ensure!(
        !known.is_empty(),
        "{}: no sample of a surface in surfaces.toml",
        args.samples.display()
    );
    let mut tables = BTreeMap::new();
    for name in known.iter().map(|k| k.surface) {
        if !tables.contains_key(name) {
            eprintln!("[label-bound] steady drives on {name} ...");
            tables.insert(name, steady_table(&config, name, &args)?);
        }
    }
    let bins = SpeedBins::new(config.robot.v_max, args.speed_bins);
    let mut out = Vec::new();
    for b in 0..bins.bins {
        let (lo, hi) = bins.edges(b);
        let inside: Vec<_> = known.iter().filter(|k| bins.bin_of(k.speed) == b).collect();
        let rough: Vec<f64> = inside.iter().map(|k| k.roughness).collect();
        let rho = |f: &dyn Fn(&KnownSample) -> f64| {
            spearman(&inside.iter().map(|k| f(k)).collect::<Vec<_>>(), &rough)
        };
        out.push(BinBound {
            v_min: lo,
            v_max: hi,
            samples: inside.len(),
            labels: rho(&|k| k.label),
            ideal: rho(&|k| tables[k.surface].at(k.speed, k.yaw_rate)),
            ideal_straight: rho(&|k| tables[k.surface].at(k.speed, 0.0)),
        });
    }
    if args.json {
        println!("{}", serde_json::to_string(&serde_json::json!({ "bins": out }))?);
        return Ok(());
    }
    println!("Spearman(σ_PC1, roughness) per speed bin: the samples' labels, and ideal labels (steady drives at each sample's speed and turn, then straight):");
    let show = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
    for b in &out {
        println!(
            "  {:.2}–{:.2} m/s: {} samples, labels {}, ideal {}, ideal straight {}",
            b.v_min,
            b.v_max,
            b.samples,
            show(b.labels),
            show(b.ideal),
            show(b.ideal_straight)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_inside_and_held_outside() {
        let (xs, ys) = ([0.1, 0.2, 0.4], [1.0, 3.0, 4.0]);
        assert_eq!(interpolate(&xs, &ys, 0.05), 1.0);
        assert!((interpolate(&xs, &ys, 0.15) - 2.0).abs() < 1e-12);
        assert!((interpolate(&xs, &ys, 0.3) - 3.5).abs() < 1e-12);
        assert_eq!(interpolate(&xs, &ys, 0.9), 4.0);
    }

    /// A table of σ = v² · (1 + ω) read back between its grid points: log-linear in speed between
    /// 0.2 and 0.4 gives the geometric mean at 0.3, and linear in ω at half a step.
    #[test]
    fn a_steady_table_interpolates_in_log_sigma() {
        let sigma = |v: f64, w: f64| v * v * (1.0 + w);
        let (speeds, turn_rates) = (vec![0.2, 0.4], vec![0.0, 1.0]);
        let log_pc1 = turn_rates
            .iter()
            .map(|&w| speeds.iter().map(|&v| sigma(v, w).ln()).collect())
            .collect();
        let t = SteadyTable {
            speeds,
            turn_rates,
            log_pc1,
        };
        assert!((t.at(0.4, 1.0) - sigma(0.4, 1.0)).abs() < 1e-12);
        let geometric = (sigma(0.2, 0.0) * sigma(0.4, 0.0)).sqrt();
        assert!((t.at(0.3, 0.0) - geometric).abs() < 1e-12);
        let half_turn = (sigma(0.4, 0.0) * sigma(0.4, 1.0)).sqrt();
        assert!((t.at(0.4, -0.5) - half_turn).abs() < 1e-12, "|ω| is what counts");
    }
}
