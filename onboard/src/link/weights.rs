//! Weights in: verify, check, persist, then swap in between two control cycles.

use super::{report_decode_error, LinkOptions, LinkStats};
use std::path::Path;
use std::sync::{Arc, RwLock};
use std::time::Duration;
use terrapn_costnet::CostModel;
use terrapn_protocol::wire::now_unix_ms;
use terrapn_protocol::{check_weights, decode_as, keys, SignedWeights, TrustedKeys, WeightsBody};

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
}

impl WeightsSlot {
    pub fn current(&self) -> Option<Arc<ActiveWeights>> {
        self.current.read().ok().and_then(|g| g.clone())
    }
    pub fn version(&self) -> u64 {
        self.current().map_or(0, |w| w.body.version)
    }
    fn set(&self, w: ActiveWeights) {
        if let Ok(mut g) = self.current.write() {
            *g = Some(Arc::new(w));
        }
    }
}

/// Verify and apply raw weights bytes. On any failure the current model stays and the reason is logged.
pub fn accept(
    bytes: &[u8],
    version: u16,
    trusted: &TrustedKeys,
    slot: &WeightsSlot,
    stats: &LinkStats,
    persist: Option<&Path>,
) -> bool {
    let (header, signed) = match decode_as::<SignedWeights>(bytes, version) {
        Ok(x) => x,
        Err(e) => {
            report_decode_error(stats, "weights", &e);
            stats.count_rejected("undecodable");
            return false;
        }
    };
    let current = slot.version();
    let verdict = trusted
        .verify(&signed)
        .and_then(|body| check_weights(&body, current).map(|_| body));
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
                if let Err(e) = write_atomically(path, bytes) {
                    tracing::error!("cannot persist weights v{version} to {}: {e}", path.display());
                }
            }
            slot.set(ActiveWeights {
                body,
                model: Arc::new(model),
            });
            let latency = now_unix_ms().saturating_sub(header.sent_unix_ms) as f64;
            stats.add_applied(version, latency);
            tracing::info!(version, latency_ms = latency, "applied new weights");
            true
        }
        Err(terrapn_protocol::WeightsRejection::NotNewer { .. }) => false, // repeats of what we run: normal
        Err(reason) => {
            stats.count_rejected(reason.label());
            tracing::warn!("rejected weights, keeping v{current}: {reason}");
            false
        }
    }
}

fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(tmp, path)
}

/// Load the last good weights at start, through the same checks as live ones.
pub fn load_persisted(
    path: &Path,
    version: u16,
    trusted: &TrustedKeys,
    slot: &WeightsSlot,
    stats: &LinkStats,
) {
    match std::fs::read(path) {
        Ok(bytes) => {
            if accept(&bytes, version, trusted, slot, stats, None) {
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
                o.protocol_version,
                &o.trusted,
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
                        opts.protocol_version,
                        &opts.trusted,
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
