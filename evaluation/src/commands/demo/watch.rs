//! The weights as they reach the robot during the main job: when each version arrived, a cost-map
//! picture of a reference frame per version, and a copy of the first version's weights file.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_onboard::link::weights::ActiveWeights;
use terrapn_robot::{picture, CostMapper, Sampling};
use terrapn_sim::{SimOptions, Simulator};

/// Weights versions as they reach the robot: time, and a cost-map picture of a reference frame.
pub struct VersionWatch {
    pub arrivals: Vec<(u64, u64)>,
}

/// Where the version watch writes: one cost-map picture per version, and a copy of the first
/// version's weights file (the learning's starting point, which the report and the end-to-end test
/// compare the final weights against).
pub struct WatchOutputs<'a> {
    pub costmaps: &'a Path,
    /// The robot's persisted weights file (the link writes it before it swaps a model in).
    pub robot_weights: &'a Path,
    pub first_weights: &'a Path,
    /// The report folder: each arrival is kept in its `versions/` ([`super::best`]).
    pub report: &'a Path,
}

/// What a version's arrival leaves behind: a cost-map picture of the reference frame, the first
/// version's weights file, and its (version, time) in the arrivals.
pub struct VersionRecorder<'a> {
    pub reference: image::RgbImage,
    pub mapper: CostMapper,
    pub out: WatchOutputs<'a>,
}

impl VersionRecorder<'_> {
    /// Record `w` unless it is the version last recorded. Called by the watcher while the link
    /// runs, and once more after the link is shut down: a version that arrived between the
    /// watcher's last look and the shutdown is the final one, and must be in the arrivals too.
    pub fn note(&self, w: &ActiveWeights, state: &mut VersionWatch) {
        let last = state.arrivals.last().map(|&(v, _)| v);
        if last == Some(w.body.version) {
            return;
        }
        if last.is_none() {
            // The file holds this version or a newer one (written before the swap); the copy's own
            // version is what `run.json` reports.
            if let Err(e) = std::fs::copy(self.out.robot_weights, self.out.first_weights) {
                eprintln!("[demo] cannot keep the first weights: {e}");
            }
        }
        let arrival = state.arrivals.len();
        if arrival < super::best::MAX_KEPT_VERSIONS {
            // The file holds this version or a newer one; the kept file's own version is what the
            // scoring reads.
            let kept = super::best::kept_file(self.out.report, arrival);
            let copied = kept
                .parent()
                .map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|()| std::fs::copy(self.out.robot_weights, &kept));
            if let Err(e) = copied {
                eprintln!("[demo] cannot keep {}: {e}", kept.display());
            }
        }
        let version = w.body.version;
        let now = terrapn_protocol::wire::now_unix_ms();
        eprintln!(
            "[demo] weights v{version} reached the robot (step {}, validation loss {:.4})",
            w.body.metrics.step, w.body.metrics.val_loss
        );
        let map = self.mapper.build(
            &self.reference,
            Sampling::NonUniform,
            Some(w.model.clone()),
            &[[0.4, 0.0]; 25],
        );
        let pic = picture::overlay(
            &self.reference,
            &map,
            &format!("weights v{version}, step {}", w.body.metrics.step),
        );
        let _ = pic.save(self.out.costmaps.join(format!("costmap-v{version:03}.png")));
        state.arrivals.push((version, now));
    }
}

/// Record each weights version as it reaches the robot, until `stop`.
pub fn watch_versions(
    link: &terrapn_onboard::link::Link,
    recorder: &VersionRecorder,
    state: &Mutex<VersionWatch>,
    stop: &AtomicBool,
) {
    while !stop.load(Ordering::Relaxed) {
        if let Some(w) = link.weights.current() {
            if let Ok(mut s) = state.lock() {
                recorder.note(&w, &mut s);
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A camera frame with several surfaces in view: the training world seen from its start, turned
/// toward the asphalt/grass corner.
pub fn reference_frame(config: &ConfigSet) -> anyhow::Result<image::RgbImage> {
    let world = WorldConfig::load(&ConfigSet::training_world(&config.dir), &config.surfaces)?;
    let sim = Simulator::new(
        config,
        &world,
        SimOptions {
            start: Some(terrapn_core::geometry::Pose2::new(10.5, 10.5, 0.6)),
            ..Default::default()
        },
    )?;
    Ok(sim.render_camera())
}

/// How long the main job keeps training past `--train-after-s` when no weights have reached the
/// robot yet (a slow machine): evaluating TerraPN without a model would measure nothing.
pub const FIRST_WEIGHTS_GRACE: Duration = Duration::from_secs(600);

/// Wait until a weights version has reached the robot, at most `grace`; progress every 30 s.
pub fn wait_for_first_weights(link: &terrapn_onboard::link::Link, grace: Duration) {
    let start = Instant::now();
    let mut said = Duration::ZERO;
    while link.weights.current().is_none() && start.elapsed() < grace {
        if start.elapsed() >= said {
            eprintln!(
                "[demo] no weights have reached the robot yet: training on ({:.0} s of at most {:.0} s) ...",
                start.elapsed().as_secs_f64(),
                grace.as_secs_f64()
            );
            said += Duration::from_secs(30);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// The version of the kept first weights file (verified like any weights file), if there is one.
pub fn first_weights_version(config: &ConfigSet, path: &Path) -> Option<u64> {
    if !path.exists() {
        return None;
    }
    let trusted = terrapn_protocol::TrustedKeys::from_hex(&config.link.trusted_keys).ok()?;
    match terrapn_costnet::weights_file::load(path, &trusted, &terrapn_protocol::WeightsPolicy::offline()) {
        Ok(model) => Some(model.version),
        Err(e) => {
            eprintln!("[demo] {e}");
            None
        }
    }
}
