//! The offline commands: `train` (store → signed weights) and `eval` (weights × store → figures).

use crate::cli::TrainArgs;
use anyhow::Context;
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use terrapn_core::config::ConfigSet;
use terrapn_offboard::store::Store;
use terrapn_offboard::training::eval::{evaluate, EvalOptions};
use terrapn_offboard::training::issuer::WeightsIssuer;
use terrapn_offboard::training::robot_facts::RobotFacts;
use terrapn_offboard::training::run::TrainingRun;
use terrapn_protocol::{encode, TrustedKeys, WeightsPolicy};

fn open_store(path: &Path) -> anyhow::Result<Store> {
    Ok(Store::open(super::existing(path)?)?)
}

/// `train`: `steps` optimiser steps on the store (resumed from `--checkpoint`), the best validated
/// network signed with the configured key (the command line's over link.toml's) and written.
pub fn train_command(ctx: &super::ConfigFolder, args: &TrainArgs) -> anyhow::Result<()> {
    let config = ctx.load()?;
    if let Some(robot) = &args.for_robot {
        terrapn_protocol::keys::validate_robot_id(robot).map_err(|e| anyhow::anyhow!("--for-robot: {e}"))?;
    }
    let issuer = WeightsIssuer::from_config(&ctx.dir, &config)?;
    let store = open_store(&args.store)?;
    let mut run = TrainingRun::open(
        config.trainer.clone(),
        RobotFacts::from_config(&config),
        args.checkpoint.as_deref(),
    )?;
    run.refresh(&store)?;
    check_ready(&run, &config)?;
    let started = Instant::now();
    let first_val = run.validation_loss();
    let step_ms = run_steps(&mut run, args.steps)?;
    let last_val = run.validation_loss();
    // End on the best validated network, not merely the last one.
    let restored = run.restore_best();
    let body = run.publish_body()?;
    run.checkpoint()?;
    let signed = issuer
        .sign(body.clone(), args.for_robot.as_deref())
        .map_err(anyhow::Error::msg)?;
    if let Some(parent) = args.out.parent() {
        std::fs::create_dir_all(parent).ok();
    }
    std::fs::write(&args.out, encode(&signed)?).with_context(|| format!("writing {}", args.out.display()))?;
    report_training(&TrainingReport {
        args,
        config: &config,
        run: &run,
        seconds: started.elapsed().as_secs_f64(),
        step_ms,
        losses: [first_val, run.validation_loss(), last_val],
        restored_best: restored.is_some(),
        version: body.version,
    });
    Ok(())
}

/// A store too thin to train on is an error that names trainer.toml's thresholds.
fn check_ready(run: &TrainingRun, config: &ConfigSet) -> anyhow::Result<()> {
    let ready = run.readiness();
    if !ready.ready && !run.started() {
        anyhow::bail!(
            "the store is not varied enough to train: {} samples over {} (v, ω) bins; trainer.toml asks for \
             min_samples = {} over min_velocity_bins = {} (and a non-empty validation split)",
            ready.samples,
            ready.occupied_bins,
            config.trainer.min_samples,
            config.trainer.min_velocity_bins
        );
    }
    Ok(())
}

/// The optimiser steps with a progress bar (losses, ETA), checkpointing when due; each step's ms.
fn run_steps(run: &mut TrainingRun, steps: u64) -> anyhow::Result<Vec<f64>> {
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} steps {msg} [{elapsed} < {eta}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut step_ms = Vec::with_capacity(steps as usize);
    for _ in 0..steps {
        let t = Instant::now();
        let report = run.step()?;
        step_ms.push(t.elapsed().as_secs_f64() * 1e3);
        if report.checkpoint_due {
            run.checkpoint()?;
        }
        bar.inc(1);
        bar.set_message(format!(
            "train {:.4} val {:.4}",
            run.train_loss(),
            run.last_val_loss()
        ));
    }
    bar.finish_and_clear();
    Ok(step_ms)
}

struct TrainingReport<'a> {
    args: &'a TrainArgs,
    config: &'a ConfigSet,
    run: &'a TrainingRun,
    seconds: f64,
    step_ms: Vec<f64>,
    /// Validation loss before, after (the restored best) and at the last step.
    losses: [f32; 3],
    restored_best: bool,
    version: u64,
}

/// The run's summary: JSON (`--json`) or one line.
fn report_training(r: &TrainingReport) {
    let mut step_ms = r.step_ms.clone();
    step_ms.sort_by(f64::total_cmp);
    let median = step_ms.get(step_ms.len() / 2).copied().unwrap_or(f64::NAN);
    let batch = f64::from(r.config.trainer.batch_size);
    let [first_val, final_val, last_val] = r.losses;
    let (steps, seconds, out) = (r.args.steps, r.seconds, &r.args.out);
    if r.args.json {
        let summary = serde_json::json!({
            "steps": steps,
            "total_steps": r.run.state.step,
            "seconds": seconds,
            "step_ms_median": median,
            "batch_size": r.config.trainer.batch_size,
            "samples_per_s": batch * 1e3 / median,
            "replay_samples": r.run.data.len(),
            "val_loss_before": first_val,
            "val_loss_after": final_val,
            "val_loss_last_step": last_val,
            "restored_best": r.restored_best,
            "train_loss": r.run.train_loss(),
            "version": r.version,
            "target_robot": r.args.for_robot,
            "weights": out.display().to_string(),
        });
        println!("{summary}");
    } else {
        println!(
            "{steps} steps in {seconds:.1} s (median {median:.1} ms/step at batch {batch}); validation loss \
             {first_val:.4} → {final_val:.4}; wrote {} (v{})",
            out.display(),
            r.version
        );
    }
}

pub fn eval(config_dir: &Path, store: &Path, weights: &Path, all: bool, json: bool) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let trusted = TrustedKeys::from_hex(&config.link.trusted_keys)?;
    let model = terrapn_costnet::weights_file::load(weights, &trusted, &WeightsPolicy::offline())?;
    let store = open_store(store)?;
    let roughness: HashMap<String, f64> = config
        .surfaces
        .surfaces
        .iter()
        .map(|s| (s.name.clone(), s.roughness_gd))
        .collect();
    let report = evaluate(
        &model,
        &store,
        &EvalOptions {
            split: terrapn_offboard::training::split::Split::from(&config.trainer),
            roughness: &roughness,
            v_max: config.robot.v_max,
            speed_bins: 3,
            all_samples: all,
            d_error_quantile: config.trainer.d_error_quantile,
        },
    )?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
