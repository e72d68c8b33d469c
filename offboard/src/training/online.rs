//! Online training inside `terrapn-trainer serve`: a dedicated thread that waits for varied enough
//! data, then trains on a shuffled replay of the store and hands signed weights to the link.
//!
//! The thread has its own SQLite connection (WAL lets it read while the link writes). Weights go to
//! the async side through a bounded channel of 4: if the link falls behind, the thread skips that
//! publication (the next one supersedes it) rather than wait.

use super::dataset::Readiness;
use super::issuer::WeightsIssuer;
use super::robot_facts::RobotFacts;
use super::run::{RunError, TrainingRun};
use crate::store::Store;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::TrainerConfig;
use terrapn_protocol::wire::encode_with_version;

/// What the progress line shows.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    pub started: bool,
    pub step: u64,
    pub train_loss: f32,
    pub val_loss: f32,
    pub replay: usize,
    pub occupied_bins: usize,
    pub version: u64,
    /// Publications held back: the candidate validated worse than the published network.
    pub held_back: u64,
    pub steps_per_s: f64,
    /// Times the training failed (a store or checkpoint error) and was restarted.
    pub failures: u64,
    /// Set while waiting to retry after a failure: seconds until the retry.
    pub retry_in_s: Option<f64>,
}

/// Waits between retries of a failed training: doubling from the first to the last.
const RETRY_BACKOFF_S: (f64, f64) = (1.0, 60.0);

pub struct OnlineOptions {
    pub store: PathBuf,
    pub checkpoint_dir: PathBuf,
    pub config: TrainerConfig,
    /// The robots' facts the weights carry ([`RobotFacts`]).
    pub robot: RobotFacts,
    pub issuer: WeightsIssuer,
    pub protocol_version: u16,
}

/// Encoded weights messages, ready to put on the wire.
pub type WeightsSender = tokio::sync::mpsc::Sender<(u64, Vec<u8>)>;

pub fn spawn(
    opts: OnlineOptions,
    out: WeightsSender,
    stop: Arc<AtomicBool>,
    progress: Arc<Mutex<Progress>>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new().name("trainer".into()).spawn(move || {
        let mut wait_s = RETRY_BACKOFF_S.0;
        while let Err(e) = run(&opts, &out, &stop, &progress) {
            if stop.load(Ordering::Relaxed) {
                tracing::error!("online training failed while stopping: {e}");
                return;
            }
            // A failure never silently ends publication: it is reported, and training restarts
            // from the last checkpoint (versions continue: they are persisted before publishing).
            tracing::error!("online training failed: {e}; retrying in {wait_s:.0} s");
            if let Ok(mut p) = progress.lock() {
                p.failures += 1;
                p.retry_in_s = Some(wait_s);
            }
            sleep_unless_stopped(Duration::from_secs_f64(wait_s), &stop);
            if let Ok(mut p) = progress.lock() {
                p.retry_in_s = None;
            }
            wait_s = (wait_s * 2.0).min(RETRY_BACKOFF_S.1);
        }
    })
}

/// Sleep up to `d`, waking early when `stop` is set.
fn sleep_unless_stopped(d: Duration, stop: &AtomicBool) {
    let until = Instant::now() + d;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100).min(until - Instant::now()));
    }
}

fn run(
    opts: &OnlineOptions,
    out: &WeightsSender,
    stop: &AtomicBool,
    progress: &Mutex<Progress>,
) -> Result<(), RunError> {
    let store = Store::open(&opts.store)?;
    let mut run = open_run(opts)?;
    run.refresh(&store)?;
    let mut announced_wait = false;
    let rate_window = Instant::now();
    let first_step = run.state.step;
    while !stop.load(Ordering::Relaxed) {
        let ready = run.readiness();
        if !ready.ready && !run.started() {
            if !announced_wait {
                announce_wait(&opts.config, &ready);
                announced_wait = true;
            }
            update(progress, &run, ready.occupied_bins, 0.0);
            std::thread::sleep(Duration::from_millis(500));
            run.refresh(&store)?;
            continue;
        }
        if !run.started() {
            tracing::info!(
                samples = ready.samples,
                bins = ready.occupied_bins,
                "training starts"
            );
        }
        train_step(opts, out, &store, &mut run)?;
        let rate = (run.state.step - first_step) as f64 / rate_window.elapsed().as_secs_f64().max(1e-3);
        update(progress, &run, ready.occupied_bins, rate);
    }
    run.checkpoint()?;
    tracing::info!(step = run.state.step, "training checkpointed on stop");
    Ok(())
}

/// Opens the run on the checkpoint directory, saying so when it resumes (so a restart after a
/// failure shows where it took up again).
fn open_run(opts: &OnlineOptions) -> Result<TrainingRun, RunError> {
    let run = TrainingRun::open(opts.config.clone(), opts.robot, Some(&opts.checkpoint_dir))?;
    if run.resumed() {
        tracing::info!(
            step = run.state.step,
            version = run.state.version,
            "resumed training from checkpoint {}",
            opts.checkpoint_dir.display()
        );
    }
    Ok(run)
}

/// Says once what the training waits for, so a silent trainer reads as waiting, not stuck.
fn announce_wait(config: &TrainerConfig, ready: &Readiness) {
    tracing::info!(
        "training waits for {} samples over {} (v, ω) bins (has {} over {})",
        config.min_samples,
        config.min_velocity_bins,
        ready.samples,
        ready.occupied_bins
    );
}

/// One training step and what it asks for: a refresh of the replay from the store, a
/// publication, a checkpoint. Only a step or refresh error ends the run; a failed publication or
/// checkpoint is logged and the next one supersedes it.
fn train_step(
    opts: &OnlineOptions,
    out: &WeightsSender,
    store: &Store,
    run: &mut TrainingRun,
) -> Result<(), RunError> {
    let report = run.step()?;
    if report
        .step
        .is_multiple_of(u64::from(opts.config.refresh_every_steps))
    {
        run.refresh(store)?;
    }
    if let Some(h) = report.held_back {
        tracing::info!(
            step = report.step,
            candidate = h.candidate,
            published = h.published,
            standard_error = h.standard_error,
            "weights held back: the candidate validates worse than the published network, beyond the gate's standard errors"
        );
    }
    if report.publish_due {
        publish(opts, out, run);
    }
    if report.checkpoint_due {
        if let Err(e) = run.checkpoint() {
            tracing::error!("{e}");
        }
    }
    Ok(())
}

/// Signs and encodes the run's weights and offers them to the link without waiting: a busy link
/// skips this publication rather than stall the training.
fn publish(opts: &OnlineOptions, out: &WeightsSender, run: &mut TrainingRun) {
    match run.publish_body() {
        Ok(body) => {
            let version = body.version;
            let msg = opts.issuer.sign(body, None).and_then(|signed| {
                encode_with_version(&signed, opts.protocol_version).map_err(|e| e.to_string())
            });
            match msg {
                Ok(bytes) => {
                    if out.try_send((version, bytes)).is_err() {
                        tracing::warn!(version, "link busy: weights publication skipped");
                    }
                }
                Err(e) => tracing::error!("signing weights v{version}: {e}"),
            }
        }
        Err(e) => tracing::error!("{e}"),
    }
}

fn update(progress: &Mutex<Progress>, run: &TrainingRun, bins: usize, steps_per_s: f64) {
    if let Ok(mut p) = progress.lock() {
        *p = Progress {
            started: run.started(),
            step: run.state.step,
            train_loss: run.train_loss(),
            val_loss: run.last_val_loss(),
            replay: run.data.len(),
            occupied_bins: bins,
            version: run.state.version,
            held_back: run.state.held_back,
            steps_per_s,
            failures: p.failures,
            retry_in_s: None,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use terrapn_protocol::WeightsSigner;

    fn wait_for(progress: &Mutex<Progress>, what: impl Fn(&Progress) -> bool) -> bool {
        let until = Instant::now() + Duration::from_secs(20);
        while Instant::now() < until {
            if progress.lock().is_ok_and(|p| what(&p)) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    }

    #[test]
    fn a_failed_training_is_reported_and_retried_until_it_runs() {
        let dir = tempfile::tempdir().expect("tmp");
        let ckpt = dir.path().join("ckpt");
        std::fs::create_dir_all(&ckpt).expect("mkdir");
        // A checkpoint that cannot be read: opening the run fails.
        std::fs::write(ckpt.join("state.json"), "{ not json").expect("write");
        let config_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let opts = OnlineOptions {
            store: dir.path().join("store.sqlite"),
            checkpoint_dir: ckpt.clone(),
            config: terrapn_core::config::ConfigSet::load(&config_dir)
                .expect("config")
                .trainer,
            robot: RobotFacts::shipped(),
            issuer: WeightsIssuer::new(WeightsSigner::generate(), "test", Duration::from_secs(60)),
            protocol_version: terrapn_protocol::PROTOCOL_VERSION,
        };
        let (tx, _rx) = tokio::sync::mpsc::channel(4);
        let stop = Arc::new(AtomicBool::new(false));
        let progress = Arc::new(Mutex::new(Progress::default()));
        let handle = spawn(opts, tx, stop.clone(), progress.clone()).expect("spawn");
        assert!(
            wait_for(&progress, |p| p.failures >= 1 && p.retry_in_s.is_some()),
            "the failure is not in the status"
        );
        // The operator removes the broken file: the retry opens the run, which waits for samples.
        std::fs::remove_file(ckpt.join("state.json")).expect("rm");
        assert!(wait_for(&progress, |p| p.retry_in_s.is_none()), "no retry came");
        // A second failure would count at once; the retry instead runs (and waits for samples).
        std::thread::sleep(Duration::from_millis(1500));
        let p = *progress.lock().expect("progress");
        assert_eq!((p.failures, p.retry_in_s), (1, None), "the retry failed too");
        assert!(
            !handle.is_finished(),
            "the training thread ended instead of retrying"
        );
        stop.store(true, Ordering::Relaxed);
        handle.join().expect("join");
    }
}
