//! The robot's side of the link: samples out through the spool, weights in, telemetry and heartbeats.
//!
//! Everything here runs on its own tokio runtime. The control loop only ever touches the spool (a
//! short lock and a local disk write) and reads the current weights through [`WeightsSlot`]: it never
//! waits on the network.

mod open;
mod sinks;
pub mod spool;
mod stats;
pub mod weights;
pub mod window;

pub use stats::LinkStats;
pub use weights::{ActiveWeights, WeightsSlot};

use anyhow::Context;
pub use open::{start_link, LinkPaths, TrainerLink};

/// A run's cost model: fixed weights (`--weights`, checked by `load_verified`) win over the link's;
/// with neither, none. With both, a fixed file older than what the link has applied is refused as
/// the rollback it is.
pub struct RunModel {
    fixed: terrapn_robot::FixedModel,
    from_link: bool,
}

impl RunModel {
    pub fn choose(
        fixed: Option<(std::sync::Arc<terrapn_costnet::CostModel>, &std::path::Path)>,
        link: Option<&Link>,
    ) -> anyhow::Result<Self> {
        if let (Some((model, path)), Some(link)) = (&fixed, link) {
            refuse_rollback(model, path, link)?;
        }
        Ok(Self {
            from_link: fixed.is_none() && link.is_some(),
            fixed: terrapn_robot::FixedModel(fixed.map(|(model, _)| model)),
        })
    }

    /// The model source the loop reads each cycle.
    pub fn source<'a>(&'a self, link: Option<&'a Link>) -> &'a dyn terrapn_robot::ModelSource {
        match link {
            Some(l) if self.from_link => l.weights.as_ref(),
            _ => &self.fixed,
        }
    }
}

/// Fixed weights (`--weights`) beside a link: a file older than what this robot has already applied
/// (the link's persisted high-water mark) would be the rollback the link refuses from the network,
/// so it is refused too, and counted as `older`.
pub fn refuse_rollback(
    model: &terrapn_costnet::CostModel,
    path: &std::path::Path,
    link: &Link,
) -> anyhow::Result<()> {
    weights::check_pinned(model.version, &link.weights, &link.stats)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
use spool::Spool;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_protocol::wire::{encode_with_version, Message};
use terrapn_protocol::{
    decode_as, keys, DecodeError, Heartbeat, SampleAck, SampleBatch, Side, Telemetry, TrustedKeys,
};
use window::{Resend, SendWindow};

/// What the link needs to start.
pub struct LinkOptions {
    pub robot_id: String,
    /// The fleet whose weights this robot applies (`link.toml` `fleet_id`).
    pub fleet_id: String,
    /// The robot's Zenoh session file (`config/zenoh/robot.json5`).
    pub zenoh_config: PathBuf,
    /// Overrides the file's `connect/endpoints`.
    pub connect: Option<String>,
    pub trusted: TrustedKeys,
    /// Where the last good weights are kept across restarts.
    pub weights_file: PathBuf,
    pub batch_max: usize,
    /// At most this many samples sent but not yet acked: keeps the network queue short, so acks and
    /// weights queries are not stuck behind a backlog, and a stall means loss, not congestion.
    pub window: u64,
    pub resend_after: Duration,
    pub heartbeat_period: Duration,
    pub telemetry_period: Duration,
    pub weights_query_period: Duration,
    /// The protocol version this side claims (tests of version refusal change it).
    pub protocol_version: u16,
}

pub struct Link {
    /// Taken only by [`Drop`], which shuts it down with a bound: a plain runtime drop waits for
    /// every task, and one still opening a session to an unreachable trainer never ends (an error
    /// that returned early through a caller's `?` then hung the process instead of being printed).
    runtime: Option<tokio::runtime::Runtime>,
    /// Set once the Zenoh session is open. Opening happens in the background: a robot whose trainer
    /// is unreachable (or refuses it) still drives, spooling its samples.
    session: Arc<tokio::sync::OnceCell<zenoh::Session>>,
    pub spool: Arc<Mutex<Spool>>,
    /// The spool's epoch, fixed for its life: read without the spool's lock.
    epoch: u64,
    pub weights: Arc<WeightsSlot>,
    pub stats: Arc<LinkStats>,
    pub telemetry: Arc<Mutex<Option<Telemetry>>>,
}

pub use terrapn_protocol::session::zenoh_config;

impl Link {
    pub fn start(opts: LinkOptions, spool: Spool) -> anyhow::Result<Link> {
        keys::validate_robot_id(&opts.robot_id)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("terrapn-link")
            .enable_all()
            .build()
            .context("starting the link runtime")?;
        let config = zenoh_config(&opts.zenoh_config, "connect/endpoints", opts.connect.as_deref())?;
        let stats = Arc::new(LinkStats::default());
        let weights = Arc::new(WeightsSlot::default());
        let link = Link {
            epoch: spool.epoch(),
            spool: Arc::new(Mutex::new(spool)),
            weights: weights.clone(),
            stats: stats.clone(),
            telemetry: Arc::new(Mutex::new(None)),
            session: Arc::new(tokio::sync::OnceCell::new()),
            runtime: Some(runtime),
        };
        let opts = Arc::new(opts);
        weights::load_persisted(
            &opts.weights_file,
            &weights::Receiver::of(&opts),
            &weights,
            &stats,
        );
        let (cell, spool, telemetry) = (link.session.clone(), link.spool.clone(), link.telemetry.clone());
        link.runtime().spawn(async move {
            let session = match zenoh::open(config).await {
                Ok(s) => s,
                Err(e) => {
                    tracing::error!("cannot open the Zenoh session: {e}; samples stay in the spool");
                    return;
                }
            };
            let _ = cell.set(session.clone());
            if let Err(e) = wire_up(&session, &opts, &spool, &weights, &stats).await {
                tracing::error!("link setup: {e:#}");
                return;
            }
            tokio::spawn(sender(session.clone(), opts.clone(), spool, stats));
            tokio::spawn(heartbeats(session.clone(), opts.clone(), weights));
            tokio::spawn(telemetry_task(session, opts, telemetry));
        });
        Ok(link)
    }

    /// Set `flag` on SIGINT or SIGTERM, so the run can stop, drain and report.
    pub fn stop_on_signal(&self, flag: Arc<std::sync::atomic::AtomicBool>) {
        if let Err(e) = crate::shutdown::stop_on_signal(flag) {
            tracing::warn!("cannot watch for SIGINT/SIGTERM ({e}); stop the run with SIGKILL");
        }
    }

    /// Whether a trainer (router) is connected right now.
    pub fn connected(&self) -> bool {
        match self.session.get() {
            Some(s) => self
                .runtime()
                .block_on(async { s.info().routers_zid().await.next().is_some() }),
            None => false,
        }
    }

    /// Wait until every sample is acked, for at most `timeout`. Returns how many remain unacked.
    pub fn drain(&self, timeout: Duration) -> u64 {
        let deadline = Instant::now() + timeout;
        loop {
            let pending = self.spool.lock().map_or(0, |s| s.pending());
            if pending == 0 || Instant::now() >= deadline {
                return pending;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn runtime(&self) -> &tokio::runtime::Runtime {
        self.runtime
            .as_ref()
            .expect("the runtime is taken only when the link is dropped")
    }

    /// Sync the spool, close the session and stop the runtime; dropping the link does the same.
    pub fn shutdown(self) {
        drop(self);
    }
}

impl Drop for Link {
    /// Bounded throughout: a lossy link can make a close hang, and a session still opening holds a
    /// runtime worker until it connects.
    fn drop(&mut self) {
        if let Ok(mut s) = self.spool.lock() {
            if let Err(e) = s.sync() {
                tracing::error!("spool: {e}");
            }
        }
        let Some(runtime) = self.runtime.take() else {
            return;
        };
        if let Some(session) = self.session.get().cloned() {
            let _ = runtime
                .block_on(async { tokio::time::timeout(Duration::from_secs(3), session.close()).await });
        }
        runtime.shutdown_timeout(Duration::from_secs(2));
    }
}

/// Acks into the spool, trainer heartbeats into the stats, weights into the slot.
async fn wire_up(
    session: &zenoh::Session,
    opts: &Arc<LinkOptions>,
    spool: &Arc<Mutex<Spool>>,
    weights: &Arc<WeightsSlot>,
    stats: &Arc<LinkStats>,
) -> anyhow::Result<()> {
    let (sp, st) = (spool.clone(), stats.clone());
    let robot = opts.robot_id.clone();
    let version = opts.protocol_version;
    let mut sub = session
        .declare_subscriber(keys::ack(&opts.robot_id))
        .callback(
            move |sample| match decode_as::<SampleAck>(&sample.payload().to_bytes(), version) {
                Ok((_, ack)) if ack.robot_id == robot => {
                    if let Ok(mut s) = sp.lock() {
                        // Another spool's acks (an earlier epoch of this robot, or a second robot
                        // with the same id) count nothing here.
                        if ack.epoch != s.epoch() {
                            st.count_decode_error("ack_for_other_epoch");
                            return;
                        }
                        if let Err(e) = s.ack(ack.contiguous_seq) {
                            tracing::error!("spool: {e}");
                        }
                        st.set_acked(s.acked());
                    }
                }
                Ok(_) => st.count_decode_error("ack_for_other_robot"),
                Err(e) => report_decode_error(&st, "ack", &e),
            },
        )
        .await
        .map_err(|e| anyhow::anyhow!("subscribing to acks: {e}"))?;
    sub.set_background(true);
    let st = stats.clone();
    let mut sub = session
        .declare_subscriber(keys::trainer_heartbeat(&opts.robot_id))
        .callback(
            move |sample| match decode_as::<Heartbeat>(&sample.payload().to_bytes(), version) {
                Ok(_) => st.trainer_seen(),
                Err(e) => report_decode_error(&st, "trainer heartbeat", &e),
            },
        )
        .await
        .map_err(|e| anyhow::anyhow!("subscribing to trainer heartbeats: {e}"))?;
    sub.set_background(true);
    weights::spawn(session, opts, weights.clone(), stats.clone()).await
}

/// Log a decode failure; a peer on another protocol version gets one clear error per 10 s.
pub(crate) fn report_decode_error(stats: &LinkStats, what: &str, e: &DecodeError) {
    stats.count_decode_error(e.label());
    match e {
        DecodeError::WrongVersion { .. } => {
            if stats.should_report_version_mismatch() {
                tracing::error!("refusing {what} from the trainer: {e}");
            }
        }
        _ => tracing::warn!("dropping a bad {what}: {e}"),
    }
}

fn encode_for<T: Message>(opts: &LinkOptions, msg: &T) -> Option<Vec<u8>> {
    encode_with_version(msg, opts.protocol_version)
        .map_err(|e| tracing::error!("{e}"))
        .ok()
}

/// Sends unacked samples in order; goes back to the last ack when acks repeat past a hole or stall
/// (reconnects, losses, trainer restarts; see [`window`]). Pauses while no trainer is connected.
async fn sender(
    session: zenoh::Session,
    opts: Arc<LinkOptions>,
    spool: Arc<Mutex<Spool>>,
    stats: Arc<LinkStats>,
) {
    let publisher = match session
        .declare_publisher(keys::samples(&opts.robot_id))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
    {
        Ok(p) => p,
        Err(e) => {
            tracing::error!("declaring the samples publisher: {e}");
            return;
        }
    };
    let mut window = SendWindow::new(opts.resend_after, Instant::now());
    loop {
        if session.info().routers_zid().await.next().is_none() {
            window.disconnected(Instant::now());
            tokio::time::sleep(Duration::from_millis(100)).await;
            continue;
        }
        let batch = {
            let Ok(mut s) = spool.lock() else { return };
            window.acked(s.acked(), Instant::now());
            match window.check_resend(stats.repeated_acks(), Instant::now()) {
                Some(Resend::Fast) => {
                    stats.count_fast_resend();
                    tracing::debug!(from = s.acked() + 1, "acks repeat past a hole: resending");
                }
                Some(Resend::Timeout) => tracing::info!(from = s.acked() + 1, "no ack progress: resending"),
                None => {}
            }
            let room = (s.acked() + opts.window)
                .saturating_sub(window.last_sent())
                .min(opts.batch_max as u64) as usize;
            let samples = s.read_after(window.last_sent(), room).unwrap_or_else(|e| {
                tracing::error!("{e}");
                Vec::new()
            });
            SampleBatch {
                robot_id: opts.robot_id.clone(),
                epoch: s.epoch(),
                floor_seq: s.floor(),
                samples,
            }
        };
        let Some(last) = batch.samples.last().map(|s| s.seq) else {
            tokio::time::sleep(Duration::from_millis(10)).await;
            continue;
        };
        if let Some(bytes) = encode_for(&opts, &batch) {
            match publisher.put(bytes).await {
                Ok(()) => {
                    stats.add_sent(batch.samples.len() as u64);
                    window.sent(last);
                }
                Err(e) => {
                    tracing::warn!("sending samples: {e}");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
    }
}

async fn heartbeats(session: zenoh::Session, opts: Arc<LinkOptions>, weights: Arc<WeightsSlot>) {
    let start = Instant::now();
    let key = keys::robot_heartbeat(&opts.robot_id);
    let mut tick = tokio::time::interval(opts.heartbeat_period);
    loop {
        tick.tick().await;
        let hb = Heartbeat {
            side: Side::Robot,
            id: opts.robot_id.clone(),
            uptime_s: start.elapsed().as_secs_f64(),
            weights_version: weights.version(),
        };
        if let Some(bytes) = encode_for(&opts, &hb) {
            let _ = session.put(&key, bytes).await;
        }
    }
}

async fn telemetry_task(
    session: zenoh::Session,
    opts: Arc<LinkOptions>,
    slot: Arc<Mutex<Option<Telemetry>>>,
) {
    let key = keys::telemetry(&opts.robot_id);
    let mut tick = tokio::time::interval(opts.telemetry_period);
    loop {
        tick.tick().await;
        let latest = slot.lock().ok().and_then(|mut t| t.take());
        if let Some(bytes) = latest.and_then(|t| encode_for(&opts, &t)) {
            let _ = session.put(&key, bytes).await;
        }
    }
}
