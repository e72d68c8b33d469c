//! The offline commands: `train` (store → signed weights) and `eval` (weights × store → figures).

use crate::store::Store;
use crate::training::eval::{evaluate, EvalOptions};
use crate::training::issuer::WeightsIssuer;
use crate::training::run::TrainingRun;
use anyhow::Context;
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use terrapn_core::config::ConfigSet;
use terrapn_protocol::{encode, TrustedKeys, WeightsPolicy};

/// The velocity input's scale: the robot's limits.
pub fn velocity_scale(config: &ConfigSet) -> [f32; 2] {
    [config.robot.v_max as f32, config.robot.omega_max as f32]
}

fn open_store(path: &Path) -> anyhow::Result<Store> {
    if !path.exists() {
        anyhow::bail!("{}: no such store", path.display());
    }
    Ok(Store::open(path)?)
}

/// What `terrapn-trainer train` was asked for.
pub struct TrainRequest<'a> {
    pub store: &'a Path,
    pub out: &'a Path,
    pub steps: u64,
    pub checkpoint: Option<&'a Path>,
    /// Sign the weights for this robot only (default: the whole fleet).
    pub target_robot: Option<&'a str>,
    pub json: bool,
}

pub fn train(config_dir: &Path, request: &TrainRequest) -> anyhow::Result<()> {
    let TrainRequest {
        store,
        out,
        steps,
        checkpoint,
        target_robot,
        json,
    } = *request;
    if let Some(robot) = target_robot {
        terrapn_protocol::keys::validate_robot_id(robot).map_err(|e| anyhow::anyhow!("--for-robot: {e}"))?;
    }
    let config = ConfigSet::load(config_dir)?;
    let issuer = WeightsIssuer::from_config(config_dir, &config)?;
    let store = open_store(store)?;
    let mut run = TrainingRun::open(config.trainer.clone(), velocity_scale(&config), checkpoint)?;
    run.refresh(&store)?;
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
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} steps {msg} [{elapsed} < {eta}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let first_val = run.validation_loss();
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
    let last_val = run.validation_loss();
    // End on the best validated network, not merely the last one.
    let restored = run.restore_best();
    let final_val = run.validation_loss();
    let body = run.publish_body()?;
    run.checkpoint()?;
    let signed = issuer
        .sign(body.clone(), target_robot)
        .map_err(anyhow::Error::msg)?;
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).ok();
    }
    std::fs::write(out, encode(&signed)?).with_context(|| format!("writing {}", out.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    step_ms.sort_by(f64::total_cmp);
    let median = step_ms.get(step_ms.len() / 2).copied().unwrap_or(f64::NAN);
    let batch = f64::from(config.trainer.batch_size);
    let summary = serde_json::json!({
        "steps": steps,
        "total_steps": run.state.step,
        "seconds": seconds,
        "step_ms_median": median,
        "batch_size": config.trainer.batch_size,
        "samples_per_s": batch * 1e3 / median,
        "replay_samples": run.data.len(),
        "val_loss_before": first_val,
        "val_loss_after": final_val,
        "val_loss_last_step": last_val,
        "restored_best": restored.is_some(),
        "train_loss": run.train_loss(),
        "version": body.version,
        "target_robot": target_robot,
        "weights": out.display().to_string(),
    });
    if json {
        println!("{summary}");
    } else {
        println!(
            "{steps} steps in {seconds:.1} s (median {median:.1} ms/step at batch {batch}); validation loss \
             {first_val:.4} → {final_val:.4}; wrote {} (v{})",
            out.display(),
            body.version
        );
    }
    Ok(())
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
            split: crate::training::split::Split::from(&config.trainer),
            roughness: &roughness,
            v_max: config.robot.v_max,
            speed_bins: 3,
            all_samples: all,
        },
    )?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
