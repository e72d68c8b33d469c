//! The main job's step 4: trajectory pictures, the training curve, results.json, report.md and
//! run.json in the report folder.

use super::scenarios::{MethodPath, METHODS};
use super::watch::first_weights_version;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_evaluation::report::{self, CurveSample, Results};
use terrapn_robot::CollectSummary;

/// Everything the report is written from.
pub struct ReportInputs<'a> {
    pub config: &'a ConfigSet,
    pub config_dir: &'a Path,
    /// The robot's provisioned config folder: its trusted key verifies the kept weights.
    pub robot_dir: &'a Path,
    /// Whether the link was mutual TLS with fresh credentials (else plain TCP, development key).
    pub secure_link: bool,
    pub out: &'a Path,
    pub trials: usize,
    pub minutes: f64,
    /// The collection drive's seed.
    pub seed: u64,
    pub collected: &'a CollectSummary,
    pub unacked: u64,
    /// (version, unix ms) of each weights version as it reached the robot.
    pub arrivals: &'a [(u64, u64)],
    /// The version shipped and evaluated: the best scored one ([`super::best`]).
    pub final_version: Option<u64>,
    /// The last version that reached the robot.
    pub last_version: Option<u64>,
    pub version_scores: &'a [super::best::VersionScore],
    pub results: &'a Results,
    pub paths_by_scenario: &'a [(u32, Vec<MethodPath>)],
    pub seconds: f64,
    /// `terrapn-trainer eval --json` of the final weights on the held-out samples, or why not.
    pub learned: &'a Result<serde_json::Value, String>,
    /// The same on every sample of a drive they never trained on (`unseen.rs`), or why not.
    pub unseen: &'a Result<serde_json::Value, String>,
}

/// One speed bin's `spearman` as "0.63 (0.41–0.78)", its 95 % interval in brackets where known
/// ("–" where undefined): at 40–200 samples a bin's figure alone overstates what it can tell.
fn bin_text(bin: &serde_json::Value) -> String {
    let Some(rho) = bin["spearman"].as_f64() else {
        return "–".to_string();
    };
    let end = |i: usize| bin["spearman_ci95"].get(i).and_then(|v| v.as_f64());
    match (end(0), end(1)) {
        (Some(lo), Some(hi)) => format!("{rho:.2} ({lo:.2}–{hi:.2})"),
        _ => format!("{rho:.2}"),
    }
}

/// A list of speed bins' figures as "a / b / c" ([`bin_text`]).
fn bins_text(bins: &serde_json::Value) -> String {
    bins.as_array()
        .map(|b| b.iter().map(bin_text).collect::<Vec<_>>().join(" / "))
        .unwrap_or_else(|| "–".to_string())
}

/// The bins' edges as "0.00–0.20 / 0.20–0.40 / … m/s".
fn bin_edges_text(bins: &serde_json::Value) -> String {
    let edges: Vec<String> = bins
        .as_array()
        .map(|b| {
            b.iter()
                .map(|x| {
                    let (lo, hi) = (
                        x["v_min"].as_f64().unwrap_or(f64::NAN),
                        x["v_max"].as_f64().unwrap_or(f64::NAN),
                    );
                    format!("{lo:.2}–{hi:.2}")
                })
                .collect()
        })
        .unwrap_or_default();
    format!("{} m/s", edges.join(" / "))
}

/// The report's section on how the final weights rank the ground of `which` (`docs/training.md`
/// explains each figure): "the 329 held-out samples", for one.
fn learned_cost_section(which: &str, learned: &Result<serde_json::Value, String>) -> String {
    let e = match learned {
        Ok(e) => e,
        Err(why) => return format!("Learned cost figures on {which}: not available ({why}).\n"),
    };
    let num = |k: &str| e[k].as_f64().map_or("–".to_string(), |x| format!("{x:.3}"));
    format!(
        "Learned cost on {} {} (`terrapn-trainer eval`, weights v{}):\n\n\
         | figure | value |\n|---|---|\n\
         | Spearman(cost, roughness) | {} |\n\
         | … per speed bin {}, at each sample's own velocity | {} |\n\
         | … per speed bin, every patch at the bin's middle speed (as the planner costs a frame) | {} |\n\
         | labels' own Spearman per speed bin | {} |\n\
         | held-out loss | {} |\n\
         | Spearman of the per-surface mean costs | {} |\n",
        e["held_out_samples"],
        which,
        e["weights_version"],
        num("spearman_roughness"),
        bin_edges_text(&e["spearman_by_speed"]),
        bins_text(&e["spearman_by_speed"]),
        bins_text(&e["spearman_by_speed_at_bin_speed"]),
        bins_text(&e["label_spearman_roughness_per_bin"]),
        num("held_out_loss"),
        num("spearman_surface_means"),
    )
}

pub fn write(r: &ReportInputs) -> anyhow::Result<()> {
    for (n, paths) in r.paths_by_scenario {
        let file = r.config_dir.join(format!("scenarios/scenario-{n}.toml"));
        let world = WorldConfig::load(&file, &r.config.surfaces)?;
        terrapn_evaluation::pictures::trajectories(r.config, &world, paths)?
            .save(r.out.join(format!("trajectories-scenario-{n}.png")))?;
    }
    training_curve_picture(r)?;
    let names: Vec<&str> = METHODS.iter().map(|m| m.name()).collect();
    std::fs::write(
        r.out.join("results.json"),
        serde_json::to_string_pretty(r.results)?,
    )?;
    // On stderr with the job's progress: stdout stays machine-readable for `reliability --json`,
    // which runs the job in-process (report.md keeps the table).
    eprintln!("{}", report::text_table(r.results, &names));
    let md = format!(
        "# TerraPN-rs main job\n\n{} trials per scenario and method; {} simulated minutes of collection (seed {}); \
         {} weights versions reached the robot (shipped v{}, the lowest held-out loss; last v{}); {:.0} s in all.\n\n{}\n\n\
         ![training curve](training-curve.png)\n\n{}\n{}\n\
         Labelled samples per surface and speed at the crossing:\n\n{}\n{}\n",
        r.trials,
        r.minutes,
        r.seed,
        r.arrivals.len(),
        r.final_version.unwrap_or(0),
        r.last_version.unwrap_or(0),
        r.seconds,
        report::markdown_table(r.results, &names),
        learned_cost_section("held-out samples of the collection", r.learned),
        learned_cost_section(
            &format!(
                "samples of a drive the weights never trained on (seed {}, the training world renamed: \
                 every photo tile and bump new; all samples)",
                super::unseen::unseen_seed(r.seed)
            ),
            r.unseen
        ),
        r.collected.label_coverage.as_ref().map_or_else(String::new, |c| c.table()),
        r.paths_by_scenario
            .iter()
            .map(|(n, _)| format!(
                "## Scenario {n}\n\n![trajectories](trajectories-scenario-{n}.png)\n\n![cost map](costmap-scenario-{n}.png)\n"
            ))
            .collect::<Vec<_>>()
            .join("\n")
    );
    std::fs::write(r.out.join("report.md"), md)?;
    let summary = serde_json::json!({
        "samples_labelled": r.collected.samples_written,
        "label_coverage": r.collected.label_coverage,
        "unacked": r.unacked,
        "weights_versions": r.arrivals.iter().map(|(v, _)| v).collect::<Vec<_>>(),
        "first_weights_version": ConfigSet::load(r.robot_dir)
            .ok()
            .and_then(|robot| first_weights_version(&robot, &r.out.join("weights-first.tpn"))),
        "link": if r.secure_link { "mutual TLS, access control, fresh credentials" } else { "plain TCP, development key" },
        "robot_config": r.robot_dir.display().to_string(),
        "final_weights_version": r.final_version,
        "last_weights_version": r.last_version,
        "version_scores": r.version_scores,
        "learned_cost": r.learned.as_ref().ok(),
        "learned_cost_unseen_drive": r.unseen.as_ref().ok(),
        "seconds": r.seconds,
        "out": r.out.display().to_string(),
    });
    std::fs::write(r.out.join("run.json"), serde_json::to_string_pretty(&summary)?)?;
    Ok(())
}

/// The trainer's losses over time, with the moments versions reached the robot.
fn training_curve_picture(r: &ReportInputs) -> anyhow::Result<()> {
    let curve =
        read_curve(&terrapn_core::durable::current_generation(&r.out.join("checkpoint")).join("state.json"));
    let t0 = curve.first().map_or(0, |c| c.0);
    let samples: Vec<CurveSample> = curve
        .iter()
        .map(|(ms, train, val, published)| CurveSample {
            t_s: ms.saturating_sub(t0) as f64 / 1e3,
            train_loss: *train,
            val_loss: *val,
            published: *published,
        })
        .collect();
    let marks: Vec<(u64, f64)> = r
        .arrivals
        .iter()
        .map(|(v, ms)| (*v, ms.saturating_sub(t0) as f64 / 1e3))
        .collect();
    report::training_curve(&samples, &marks).save(r.out.join("training-curve.png"))?;
    Ok(())
}

/// (unix ms, train loss, val loss, published version) from the trainer's checkpoint state.
fn read_curve(path: &Path) -> Vec<(u64, f64, f64, u64)> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v["curve"]
        .as_array()
        .map(|c| {
            c.iter()
                .map(|p| {
                    (
                        p["unix_ms"].as_u64().unwrap_or(0),
                        p["train_loss"].as_f64().unwrap_or(f64::NAN),
                        p["val_loss"].as_f64().unwrap_or(f64::NAN),
                        p["published"].as_u64().unwrap_or(0),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::bins_text;

    #[test]
    fn bins_read_with_their_intervals_and_undefined_ones_as_a_dash() {
        let bins = serde_json::json!([
            {"spearman": 0.634, "spearman_ci95": [0.412, 0.781]},
            {"spearman": 0.5},
            {"spearman": null, "spearman_ci95": null},
        ]);
        assert_eq!(bins_text(&bins), "0.63 (0.41–0.78) / 0.50 / –");
        assert_eq!(bins_text(&serde_json::Value::Null), "–");
    }
}
