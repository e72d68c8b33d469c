//! `reliability`: one main job proves nothing about learning. This runs `--jobs` main jobs at seeds
//! 1, 2, … (each its own collection drive and trainer seed), each scenario × method × `--trials`,
//! and reports per scenario the minimum, median and maximum TerraPN success over the jobs beside the
//! oracle's and DWA's, the goals job by job, and one picture: every job's weights pricing
//! the same training-world frame, side by side.

use crate::cli::{DemoArgs, ReliabilityArgs};
use anyhow::Context;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use terrapn_core::config::ConfigSet;
use terrapn_robot::{picture, CostMapper, Sampling};

/// min / median / max of one method's success (%) over the jobs.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
    /// Each job's figure, in seed order.
    pub jobs: Vec<f64>,
}

impl Spread {
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        Some(Self {
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            median: terrapn_core::stats::median(&mut sorted),
            jobs: values.to_vec(),
        })
    }
}

#[derive(Debug, Serialize)]
pub struct ScenarioSpread {
    /// Method name → its success (%) over the jobs.
    pub success: BTreeMap<String, Spread>,
    /// Jobs in which TerraPN came within the allowed gap of the oracle.
    pub jobs_within_oracle_gap: usize,
    /// Jobs in which, where DWA failed (< 100 %), TerraPN beat it by ≥ 20 points (or DWA did not fail).
    pub jobs_beating_dwa: usize,
}

#[derive(Debug, Serialize)]
pub struct ReliabilityReport {
    pub seeds: Vec<u64>,
    pub quick: bool,
    pub trials: usize,
    /// TerraPN may trail the oracle by at most this many points in every job (10; 20 with --quick).
    pub oracle_gap_points: f64,
    pub scenarios: BTreeMap<String, ScenarioSpread>,
    pub goals_met: bool,
    pub seconds: f64,
}

/// Success (%) of `method` in `scenario` of one job's `results.json`.
fn success(results: &serde_json::Value, scenario: &str, method: &str) -> Option<f64> {
    results[scenario][method]["success_rate"]
        .as_f64()
        .map(|r| 100.0 * r)
}

/// The spread over jobs of each scenario, and the goals job by job.
pub fn spreads(jobs: &[serde_json::Value], gap: f64) -> BTreeMap<String, ScenarioSpread> {
    let Some(first) = jobs.first().and_then(|j| j.as_object()) else {
        return BTreeMap::new();
    };
    first
        .keys()
        .map(|scenario| {
            let methods: Vec<String> = first[scenario]
                .as_object()
                .map(|m| m.keys().cloned().collect())
                .unwrap_or_default();
            let success_map = methods
                .iter()
                .filter_map(|m| {
                    let per_job: Vec<f64> = jobs.iter().filter_map(|j| success(j, scenario, m)).collect();
                    Spread::of(&per_job).map(|s| (m.clone(), s))
                })
                .collect();
            let per = |m: &str, j: &serde_json::Value| success(j, scenario, m);
            let within = jobs
                .iter()
                .filter(|j| match (per("terrapn", j), per("oracle", j)) {
                    (Some(t), Some(o)) => t >= o - gap,
                    _ => false,
                })
                .count();
            let beating = jobs
                .iter()
                .filter(|j| match (per("terrapn", j), per("dwa", j)) {
                    (Some(t), Some(d)) => d >= 100.0 || t >= d + 20.0,
                    _ => false,
                })
                .count();
            (
                scenario.clone(),
                ScenarioSpread {
                    success: success_map,
                    jobs_within_oracle_gap: within,
                    jobs_beating_dwa: beating,
                },
            )
        })
        .collect()
}

fn demo_args(args: &ReliabilityArgs, seed: u64, out: PathBuf) -> DemoArgs {
    DemoArgs {
        out,
        quick: args.quick,
        trials: Some(args.trials),
        scenarios: args.scenarios.clone(),
        collect_minutes: None,
        train_after_s: None,
        connect: None,
        plain_link: false,
        trainer_port: None,
        time_limit: 90.0,
        seed: Some(seed),
        record: None,
    }
}

/// Every job's weights on the same training-world frame, side by side (a job without weights shows
/// the frame unpriced).
fn side_by_side(config: &ConfigSet, job_dirs: &[PathBuf], seeds: &[u64]) -> anyhow::Result<image::RgbImage> {
    let reference = super::demo::reference_frame(config)?;
    let mapper = CostMapper::from_config(&config.perception);
    let (w, h) = reference.dimensions();
    let mut sheet = image::RgbImage::new(w * job_dirs.len().max(1) as u32, h);
    for (i, (dir, seed)) in job_dirs.iter().zip(seeds).enumerate() {
        // The job's provisioned robot folder holds the key its weights verify with.
        let robot = ConfigSet::load(&dir.join("fleet").join(&config.link.robot_id))
            .or_else(|_| ConfigSet::load(&config.dir))?;
        let model = terrapn_robot::load_verified(&robot, &dir.join("weights.tpn")).ok();
        let caption = format!(
            "seed {seed}: v{}",
            model
                .as_ref()
                .map_or("none".to_string(), |m| m.version.to_string())
        );
        let map = mapper.build(&reference, Sampling::NonUniform, model, &[[0.4, 0.0]; 25]);
        let pic = picture::overlay(&reference, &map, &caption);
        image::imageops::replace(&mut sheet, &pic, i64::from(i as u32 * w), 0);
    }
    Ok(sheet)
}

pub fn run(config_dir: &Path, args: ReliabilityArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let config = ConfigSet::load(config_dir)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let seeds: Vec<u64> = (1..=args.jobs as u64).collect();
    let mut results = Vec::new();
    let mut dirs = Vec::new();
    for (i, &seed) in seeds.iter().enumerate() {
        let dir = args.out.join(format!("job-seed-{seed}"));
        eprintln!(
            "[reliability] job {} of {} (seed {seed}) into {} ...",
            i + 1,
            seeds.len(),
            dir.display()
        );
        super::demo::run(config_dir, demo_args(&args, seed, dir.clone()))?;
        let text = std::fs::read_to_string(dir.join("results.json")).context("results.json")?;
        results.push(serde_json::from_str::<serde_json::Value>(&text)?);
        dirs.push(dir);
    }
    let gap = if args.quick { 20.0 } else { 10.0 };
    let scenarios = spreads(&results, gap);
    let jobs = results.len();
    let report = ReliabilityReport {
        goals_met: scenarios
            .values()
            .all(|s| s.jobs_within_oracle_gap == jobs && s.jobs_beating_dwa == jobs),
        seeds: seeds.clone(),
        quick: args.quick,
        trials: args.trials,
        oracle_gap_points: gap,
        scenarios,
        seconds: started.elapsed().as_secs_f64(),
    };
    side_by_side(&config, &dirs, &seeds)?.save(args.out.join("costmaps-side-by-side.png"))?;
    std::fs::write(
        args.out.join("reliability.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        for (n, s) in &report.scenarios {
            let row: Vec<String> = s
                .success
                .iter()
                .map(|(m, sp)| format!("{m} {:.0}/{:.0}/{:.0}", sp.min, sp.median, sp.max))
                .collect();
            println!(
                "scenario {n}: success min/median/max % {} · TerraPN within {gap:.0} of the oracle in {}/{jobs} jobs, ≥ DWA + 20 where DWA fails in {}/{jobs}",
                row.join(" · "),
                s.jobs_within_oracle_gap,
                s.jobs_beating_dwa
            );
        }
        println!("goals met in every job: {}", report.goals_met);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spread_and_the_goals_are_counted_job_by_job() {
        // Scenario 3 over three jobs: TerraPN 100, 40, 90 %; oracle 100 %; DWA 0 %.
        let job = |t: f64| {
            serde_json::json!({"3": {
                "terrapn": {"success_rate": t},
                "oracle": {"success_rate": 1.0},
                "dwa": {"success_rate": 0.0},
            }})
        };
        let s = spreads(&[job(1.0), job(0.4), job(0.9)], 10.0);
        let three = &s["3"];
        let t = &three.success["terrapn"];
        assert_eq!((t.min, t.median, t.max), (40.0, 90.0, 100.0));
        assert_eq!(t.jobs, vec![100.0, 40.0, 90.0]);
        // Within 10 points of the oracle: 100 and 90; ≥ DWA + 20: all three.
        assert_eq!(three.jobs_within_oracle_gap, 2);
        assert_eq!(three.jobs_beating_dwa, 3);
        assert_eq!(Spread::of(&[]), None);
    }
}
