//! Weights in: verify, check, persist, then swap in between two control cycles.
//!
//! Anti-rollback: the highest version ever applied is kept beside the weights file
//! (`<weights file>.version`), flushed to disk before the new model is used. Weights at or below it
//! are refused, across restarts, even when the weights file itself is gone. Older versions (a replay
//! or a rollback) are counted as `older`; a repeat of the current version is normal and not counted.

use super::{report_decode_error, LinkOptions, LinkStats};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;
use terrapn_costnet::CostModel;
use terrapn_protocol::wire::now_unix_ms;
use terrapn_protocol::{
    check_weights, decode_as, keys, SignedWeights, TrustedKeys, WeightsBody, WeightsPolicy,
};

/// Weights that passed every check, and the cost model built from them.
#[derive(Debug)]
pub struct ActiveWeights {
    pub body: WeightsBody,
    pub model: Arc<CostModel>,
}

/// The current weights. The control loop clones the `Arc` once per frame, so a frame never mixes two
/// models, and a swap takes effect at the next frame.
#[derive(Default)]
pub struct WeightsSlot {
    current: RwLock<Option<Arc<ActiveWeights>>>,
    /// The highest version ever applied (persisted): nothing at or below it is applied again.
    high_water: AtomicU64,
    /// Held from the version check to the swap. Weights arrive on two threads (the subscriber's
    /// callback and the periodic query); without it, v5 checked against the mark before v6 was
    /// applied could be persisted and swapped in after v6: the robot would drive the older model and
    /// its persisted mark would go back to 5.
    applying: Mutex<()>,
}

impl WeightsSlot {
    pub fn current(&self) -> Option<Arc<ActiveWeights>> {
        self.current.read().ok().and_then(|g| g.clone())
    }
    pub fn version(&self) -> u64 {
        self.current().map_or(0, |w| w.body.version)
    }
    /// The version new weights must exceed: the current one, or a higher one applied before.
    pub fn high_water(&self) -> u64 {
        self.version().max(self.high_water.load(Ordering::Relaxed))
    }
    fn set(&self, w: ActiveWeights) {
        if let Ok(mut g) = self.current.write() {
            *g = Some(Arc::new(w));
        }
    }
}

/// Who receives weights: what they must be signed by and stamped for.
#[derive(Clone, Copy)]
pub struct Receiver<'a> {
    pub protocol_version: u16,
    pub trusted: &'a TrustedKeys,
    pub fleet_id: &'a str,
    pub robot_id: &'a str,
}

impl<'a> Receiver<'a> {
    pub fn of(opts: &'a LinkOptions) -> Self {
        Self {
            protocol_version: opts.protocol_version,
            trusted: &opts.trusted,
            fleet_id: &opts.fleet_id,
            robot_id: &opts.robot_id,
        }
    }
}

/// Verify and apply raw weights bytes. On any failure the current model stays and the reason is
/// logged and counted (`older`, `wrong_fleet`, `wrong_target`, `expired`, ...).
pub fn accept(
    bytes: &[u8],
    receiver: &Receiver,
    slot: &WeightsSlot,
    stats: &LinkStats,
    persist: Option<&Path>,
) -> bool {
    let (header, signed) = match decode_as::<SignedWeights>(bytes, receiver.protocol_version) {
        Ok(x) => x,
        Err(e) => {
            report_decode_error(stats, "weights", &e);
            stats.count_rejected("undecodable");
            return false;
        }
    };
    // One offer at a time from here to the swap, so the mark read below is still the mark when the
    // weights are persisted and applied. A poisoned lock only means another offer panicked; the slot
    // itself is consistent (it is swapped whole), so go on.
    let _applying = slot
        .applying
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let current = slot.version();
    let floor = slot.high_water();
    let policy = WeightsPolicy::robot(receiver.fleet_id, receiver.robot_id, floor);
    let verdict = receiver
        .trusted
        .verify(&signed)
        .and_then(|body| check_weights(&body, &policy).map(|_| body));
    let verdict = verdict.map(|body| {
        let model = CostModel::from_body(&body);
        (body, model)
    });
    match verdict {
        Ok((body, Err(e))) => {
            stats.count_rejected("model");
            tracing::warn!("rejected weights v{}, keeping v{current}: {e}", body.version);
            false
        }
        Ok((body, Ok(model))) => {
            let version = body.version;
            if let Some(path) = persist {
                // Not applied unless durable: a robot that forgot the version after a crash
                // would accept an older one.
                if let Err(e) = persist_weights(path, bytes, version) {
                    stats.count_rejected("persist_failed");
                    tracing::error!(
                        "cannot persist weights v{version} to {}: {e}; keeping v{current}",
                        path.display()
                    );
                    return false;
                }
            }
            slot.high_water.fetch_max(version, Ordering::Relaxed);
            slot.set(ActiveWeights {
                body,
                model: Arc::new(model),
            });
            let latency = now_unix_ms().saturating_sub(header.sent_unix_ms) as f64;
            stats.add_applied(version, latency);
            tracing::info!(version, latency_ms = latency, "applied new weights");
            true
        }
        // A repeat of what we run (the periodic query): normal.
        Err(terrapn_protocol::WeightsRejection::NotNewer { got, .. }) if got == current => false,
        Err(terrapn_protocol::WeightsRejection::NotNewer { got, current: floor }) => {
            stats.count_rejected("older");
            tracing::warn!(
                "refused weights v{got}: not newer than v{floor}, the highest applied (a replay or rollback)"
            );
            false
        }
        Err(reason) => {
            stats.count_rejected(reason.label());
            tracing::warn!("rejected weights, keeping v{current}: {reason}");
            false
        }
    }
}

/// Where the high-water mark of a weights file lives.
fn high_water_file(weights_file: &Path) -> PathBuf {
    let mut name = weights_file.file_name().unwrap_or_default().to_os_string();
    name.push(".version");
    weights_file.with_file_name(name)
}

/// The weights and the high-water mark, each replaced whole and flushed; the mark first, so a crash
/// between the two leaves a mark at least as high as the file.
fn persist_weights(path: &Path, bytes: &[u8], version: u64) -> std::io::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    terrapn_core::durable::write_atomic(&high_water_file(path), format!("{version}\n").as_bytes())?;
    terrapn_core::durable::write_atomic(path, bytes)
}

/// The persisted high-water mark beside `weights_file` (0 when there is none or it is unreadable:
/// then the weights file's own version, loaded next, is the mark).
fn read_high_water(weights_file: &Path) -> u64 {
    match std::fs::read_to_string(high_water_file(weights_file)) {
        Ok(text) => text.trim().parse().unwrap_or_else(|_| {
            tracing::error!(
                "{}: not a version number",
                high_water_file(weights_file).display()
            );
            0
        }),
        Err(_) => 0,
    }
}

/// Load the last good weights at start, through the same checks as live ones.
pub fn load_persisted(path: &Path, receiver: &Receiver, slot: &WeightsSlot, stats: &LinkStats) {
    // The file may hold the mark's own version (the mark is written just before it) but nothing
    // older: a weights file swapped for an older one is refused, like an older message.
    let mark = read_high_water(path);
    slot.high_water
        .fetch_max(mark.saturating_sub(1), Ordering::Relaxed);
    match terrapn_protocol::wire::read_message_file(path, terrapn_protocol::wire::Kind::Weights) {
        Ok(bytes) => {
            if accept(&bytes, receiver, slot, stats, None) {
                tracing::info!(
                    "loaded last good weights v{} from {}",
                    slot.version(),
                    path.display()
                );
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => tracing::warn!("cannot read {}: {e}", path.display()),
    }
    slot.high_water.fetch_max(mark, Ordering::Relaxed);
}

/// The link is the robot's model source: each cycle takes whatever it applied last.
impl terrapn_robot::ModelSource for WeightsSlot {
    fn current(&self) -> Option<Arc<terrapn_costnet::CostModel>> {
        WeightsSlot::current(self).map(|w| w.model.clone())
    }
}

/// A pinned model (a weights file the operator chose) below the mark is a rollback.
#[derive(Debug, thiserror::Error)]
#[error("weights version {version} is older than version {mark}, which this robot has already applied (its high-water mark): a rollback is refused")]
pub struct RollbackRefused {
    pub version: u64,
    pub mark: u64,
}

/// Check a pinned model's version against the mark, counting a refusal as `older`. The mark's own
/// version is the model in use, and passes.
pub fn check_pinned(version: u64, slot: &WeightsSlot, stats: &LinkStats) -> Result<(), RollbackRefused> {
    let mark = slot.high_water();
    if version < mark {
        stats.count_rejected("older");
        return Err(RollbackRefused { version, mark });
    }
    Ok(())
}

/// Live weights (subscriber) and the latest on (re)connect (periodic query).
pub async fn spawn(
    session: &zenoh::Session,
    opts: &Arc<LinkOptions>,
    slot: Arc<WeightsSlot>,
    stats: Arc<LinkStats>,
) -> anyhow::Result<()> {
    let key = keys::weights(&opts.robot_id);
    let (o, s, st) = (opts.clone(), slot.clone(), stats.clone());
    let mut sub = session
        .declare_subscriber(&key)
        .callback(move |sample| {
            accept(
                &sample.payload().to_bytes(),
                &Receiver::of(&o),
                &s,
                &st,
                Some(&o.weights_file),
            );
        })
        .await
        .map_err(|e| anyhow::anyhow!("subscribing to weights: {e}"))?;
    sub.set_background(true);
    let session = session.clone();
    let opts = opts.clone();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(opts.weights_query_period);
        loop {
            tick.tick().await;
            let replies = match session.get(&key).timeout(Duration::from_secs(5)).await {
                Ok(r) => r,
                Err(_) => continue,
            };
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    accept(
                        &sample.payload().to_bytes(),
                        &Receiver::of(&opts),
                        &slot,
                        &stats,
                        Some(&opts.weights_file),
                    );
                }
            }
        }
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_protocol::{encode, WeightsSigner};

    fn signed(signer: &WeightsSigner, version: u64) -> Vec<u8> {
        let body = terrapn_costnet::examples::costnet_body(version, version);
        encode(&signer.sign(&body).expect("sign")).expect("encode")
    }

    fn receiver(trusted: &TrustedKeys) -> Receiver<'_> {
        Receiver {
            protocol_version: terrapn_protocol::PROTOCOL_VERSION,
            trusted,
            fleet_id: terrapn_protocol::examples::EXAMPLE_FLEET,
            robot_id: "r1",
        }
    }

    /// A scratch folder's weights file, a fresh signer and the keys that trust it.
    fn scratch() -> (tempfile::TempDir, std::path::PathBuf, WeightsSigner, TrustedKeys) {
        let dir = tempfile::tempdir().expect("tmp");
        let file = dir.path().join("weights.tpn");
        let signer = WeightsSigner::generate();
        let trusted = TrustedKeys::from_hex(&[signer.public_hex()]).expect("keys");
        (dir, file, signer, trusted)
    }

    #[test]
    fn an_older_version_is_refused_after_a_restart_even_without_the_weights_file() {
        let (_dir, file, signer, trusted) = scratch();
        let rx = receiver(&trusted);
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        assert!(accept(&signed(&signer, 5), &rx, &slot, &stats, Some(&file)));
        // A restart: the persisted weights come back at v5, and v3 (a replay) is refused.
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        load_persisted(&file, &rx, &slot, &stats);
        assert_eq!(slot.version(), 5);
        assert!(!accept(&signed(&signer, 3), &rx, &slot, &stats, Some(&file)));
        // The weights file lost (a wiped folder, a failed write): the mark alone still refuses v3.
        std::fs::remove_file(&file).expect("rm");
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        load_persisted(&file, &rx, &slot, &stats);
        assert_eq!(slot.version(), 0, "no model to run");
        assert!(!accept(&signed(&signer, 3), &rx, &slot, &stats, Some(&file)));
        assert!(
            stats.rejected().get("older").is_some_and(|n| *n >= 1),
            "{:?}",
            stats.rejected()
        );
        assert!(
            accept(&signed(&signer, 6), &rx, &slot, &stats, Some(&file)),
            "newer weights apply"
        );
    }

    /// v5 (a query reply) and v6 (live) offered at the same moment on two threads, many times: the
    /// robot ends on v6 every time, in memory, in the persisted mark and in the persisted file. The
    /// unlocked check-then-swap let v5, checked before v6 landed, be swapped in and persisted after.
    #[test]
    fn two_offers_at_once_never_leave_the_older_version_applied_or_persisted() {
        let (dir, _file, signer, trusted) = scratch();
        let (v5, v6) = (signed(&signer, 5), signed(&signer, 6));
        for round in 0..200 {
            let file = dir.path().join(format!("round-{round}.tpn"));
            let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
            let start = std::sync::Barrier::new(2);
            std::thread::scope(|scope| {
                for bytes in [&v5, &v6] {
                    let (slot, stats, start, file, trusted) = (&slot, &stats, &start, &file, &trusted);
                    scope.spawn(move || {
                        start.wait();
                        accept(bytes, &receiver(trusted), slot, stats, Some(file));
                    });
                }
            });
            assert_eq!(
                slot.version(),
                6,
                "round {round}: the slot runs v{}",
                slot.version()
            );
            assert_eq!(read_high_water(&file), 6, "round {round}: the persisted mark");
            let restarted = WeightsSlot::default();
            load_persisted(&file, &receiver(&trusted), &restarted, &LinkStats::default());
            assert_eq!(restarted.version(), 6, "round {round}: the persisted weights");
        }
    }

    #[test]
    fn a_weights_file_older_than_the_mark_is_refused_at_start() {
        let (_dir, file, signer, trusted) = scratch();
        let rx = receiver(&trusted);
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        assert!(accept(&signed(&signer, 5), &rx, &slot, &stats, Some(&file)));
        // Someone puts an older (validly signed) file in its place.
        std::fs::write(&file, signed(&signer, 3)).expect("swap");
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        load_persisted(&file, &rx, &slot, &stats);
        assert_eq!(slot.version(), 0, "the older file is not driven on");
        assert_eq!(stats.rejected().get("older"), Some(&1), "{:?}", stats.rejected());
        assert_eq!(slot.high_water(), 5);
    }

    #[test]
    fn a_pinned_model_below_the_mark_is_a_refused_rollback() {
        let (_dir, file, signer, trusted) = scratch();
        let (slot, stats) = (WeightsSlot::default(), LinkStats::default());
        assert!(accept(
            &signed(&signer, 5),
            &receiver(&trusted),
            &slot,
            &stats,
            Some(&file)
        ));
        let refused = check_pinned(4, &slot, &stats).expect_err("v4 < v5");
        assert_eq!((refused.version, refused.mark), (4, 5));
        assert_eq!(stats.rejected().get("older"), Some(&1));
        check_pinned(5, &slot, &stats).expect("the model in use");
        check_pinned(7, &slot, &stats).expect("a newer one");
        assert_eq!(
            stats.rejected().get("older"),
            Some(&1),
            "only the rollback counted"
        );
    }
}
