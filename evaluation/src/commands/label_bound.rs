//! `terrapn-eval label-bound`: how well *perfect* labels could rank the ground within each speed bin,
//! given the speeds and turns a collection actually drove.
//!
//! Each labelled sample of a samples file is given, in place of its own σ_PC1, the median σ_PC1 the
//! simulator produces on that sample's surface when driven steadily at the sample's own mean speed and
//! mean |yaw rate| (a grid of steady drives, interpolated in log σ). Those labels carry no maneuver,
//! no timing error and no noise between windows: what is left of the per-bin shortfall is the spread
//! of speed and turn inside a bin, which moves the vibration as a steep power of speed. If these ideal
//! labels miss a target, no label processing can meet it with that collection.
//!
//! The same ranks over all speeds together (`pooled`) bound `spearman_roughness`: a network that
//! predicted each sample's expected label exactly would rank the ground no better. And because the
//! simulator's vibration grows far more steeply with speed than the real Husky's (v^3.6 against v^1.4,
//! `docs/simulator.md`), `ideal_speed_law` asks what the same collection would allow if vibration
//! followed the real robot's law: each surface's steady straight σ_PC1 at `--reference-speed`, scaled
//! by (v / v_ref)^k with k = `--speed-exponent`.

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

    /// σ_PC1 at `speed` straight if vibration grew as `law.exponent` from its value at
    /// `law.reference_speed`: the surface sets the level, the law alone the change with speed.
    fn at_speed_law(&self, speed: f64, law: SpeedLaw) -> f64 {
        self.at(law.reference_speed, 0.0) * (speed / law.reference_speed).powf(law.exponent)
    }
}

/// A power law of vibration against speed, σ ∝ v^exponent, anchored at `reference_speed`.
#[derive(Debug, Clone, Copy)]
struct SpeedLaw {
    reference_speed: f64,
    exponent: f64,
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
    /// Ideal straight labels if vibration grew with speed as `--speed-exponent` (the real Husky's law).
    ideal_speed_law: Option<f64>,
}

/// The ranks of one group of samples (a speed bin, or all of them) against their roughness.
fn bound_of(
    inside: &[&KnownSample],
    (v_min, v_max): (f64, f64),
    tables: &BTreeMap<&str, SteadyTable>,
    law: SpeedLaw,
) -> BinBound {
    let rough: Vec<f64> = inside.iter().map(|k| k.roughness).collect();
    let rho =
        |f: &dyn Fn(&KnownSample) -> f64| spearman(&inside.iter().map(|k| f(k)).collect::<Vec<_>>(), &rough);
    BinBound {
        v_min,
        v_max,
        samples: inside.len(),
        labels: rho(&|k| k.label),
        ideal: rho(&|k| tables[k.surface].at(k.speed, k.yaw_rate)),
        ideal_straight: rho(&|k| tables[k.surface].at(k.speed, 0.0)),
        ideal_speed_law: rho(&|k| tables[k.surface].at_speed_law(k.speed, law)),
    }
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
    let law = SpeedLaw {
        reference_speed: args.reference_speed,
        exponent: args.speed_exponent,
    };
    let bins = SpeedBins::new(config.robot.v_max, args.speed_bins);
    let mut out = Vec::new();
    for b in 0..bins.bins {
        let inside: Vec<_> = known.iter().filter(|k| bins.bin_of(k.speed) == b).collect();
        out.push(bound_of(&inside, bins.edges(b), &tables, law));
    }
    let all: Vec<_> = known.iter().collect();
    let pooled = bound_of(&all, (0.0, config.robot.v_max), &tables, law);
    if args.json {
        let json = serde_json::json!({ "bins": out, "pooled": pooled, "speed_exponent": law.exponent });
        println!("{}", serde_json::to_string(&json)?);
        return Ok(());
    }
    println!(
        "Spearman(σ_PC1, roughness) per speed bin and pooled: the samples' labels; ideal labels \
         (steady drives at each sample's speed and turn, then straight); ideal straight labels if \
         vibration grew as v^{} from {} m/s:",
        law.exponent, law.reference_speed
    );
    let show = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
    for b in out.iter().chain(std::iter::once(&pooled)) {
        println!(
            "  {:.2}–{:.2} m/s: {} samples, labels {}, ideal {}, ideal straight {}, ideal at v^{} {}",
            b.v_min,
            b.v_max,
            b.samples,
            show(b.labels),
            show(b.ideal),
            show(b.ideal_straight),
            law.exponent,
            show(b.ideal_speed_law)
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

    /// Pooled over speeds, steep vibration ranks the speed, not the ground: smooth ground (level 1)
    /// driven at 0.5 m/s against rough ground (level 4) at 0.2 m/s, σ = level · v⁴, gives the smooth
    /// samples the larger ideal labels (0.0625 against 0.0064), so ρ = −1 by hand; under a speed law
    /// of v^0.5 from 0.4 m/s they read 0.4⁴ · 1 · 1.12 against 0.4⁴ · 4 · 0.71 and rank as the
    /// ground, ρ = +1. The samples' own labels are kept apart from the ideal ones.
    #[test]
    fn pooled_over_speeds_a_steep_law_ranks_the_speed_and_a_shallow_one_the_ground() {
        let speeds = vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        let table = |level: f64| SteadyTable {
            speeds: speeds.clone(),
            turn_rates: vec![0.0, 1.0],
            log_pc1: vec![speeds.iter().map(|&v: &f64| (level * v.powi(4)).ln()).collect(); 2],
        };
        let tables = BTreeMap::from([("smooth", table(1.0)), ("rough", table(4.0))]);
        let sample = |surface, roughness, speed, label| KnownSample {
            roughness,
            label,
            speed,
            yaw_rate: 0.0,
            surface,
        };
        let known = [
            sample("smooth", 1.0, 0.5, 3.0),
            sample("smooth", 1.0, 0.5, 3.0),
            sample("rough", 2.0, 0.2, 5.0),
            sample("rough", 2.0, 0.2, 5.0),
        ];
        let all: Vec<_> = known.iter().collect();
        let law = SpeedLaw {
            reference_speed: 0.4,
            exponent: 0.5,
        };
        let b = bound_of(&all, (0.0, 0.6), &tables, law);
        assert_eq!(b.samples, 4);
        assert_eq!(b.labels, Some(1.0), "the samples' own labels rank the ground");
        assert_eq!(b.ideal, Some(-1.0));
        assert_eq!(b.ideal_straight, Some(-1.0));
        assert_eq!(b.ideal_speed_law, Some(1.0));
    }

    /// Under a speed law the level is the table's at the reference speed straight, the change with
    /// speed the law's alone: a table of σ = 3 v⁴ (and 10× when turning) read at v² from 0.4 m/s
    /// gives 3 · 0.4⁴ · (v / 0.4)², whatever the turn.
    #[test]
    fn a_speed_law_keeps_the_level_at_the_reference_and_replaces_the_slope() {
        let speeds = vec![0.1, 0.2, 0.4, 0.6];
        let row = |turn_gain: f64| {
            speeds
                .iter()
                .map(|&v: &f64| (turn_gain * 3.0 * v.powi(4)).ln())
                .collect()
        };
        let t = SteadyTable {
            speeds: speeds.clone(),
            turn_rates: vec![0.0, 1.0],
            log_pc1: vec![row(1.0), row(10.0)],
        };
        let law = SpeedLaw {
            reference_speed: 0.4,
            exponent: 2.0,
        };
        for v in [0.1, 0.25, 0.4, 0.6] {
            let by_hand = 3.0 * 0.4_f64.powi(4) * (v / 0.4_f64).powi(2);
            assert!((t.at_speed_law(v, law) - by_hand).abs() < 1e-9 * by_hand, "{v}");
        }
    }
}
