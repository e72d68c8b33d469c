//! `terrapn-trainer serve`: the trainer's side of the link.
//!
//! A Zenoh router that robots connect to. It stores every incoming sample batch and acks the highest
//! contiguous seq; keeps the latest good weights and answers queries for them, so a robot that starts
//! late or reconnects catches up; and publishes heartbeats. With training on, a thread trains online
//! ([`crate::training::online`]) and every weights version it signs goes out live to every robot.

use crate::store::{Store, StoreError};
use crate::training::online::{self, OnlineOptions, Progress};
use anyhow::Context;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_protocol::wire::{encode_with_version, Message};
use terrapn_protocol::{
    check_weights, decode_as, keys, DecodeError, Heartbeat, SampleAck, SampleBatch, Side, SignedWeights,
    TrustedKeys, WeightsPolicy,
};

pub struct ServeOptions {
    pub zenoh_config: PathBuf,
    pub listen: Option<String>,
    pub store: PathBuf,
    /// Weights this trainer will hand out as "latest" must verify against these keys.
    pub trusted: TrustedKeys,
    /// The fleet (`link.toml` `fleet_id`): only this fleet's weights are kept as latest.
    pub fleet_id: String,
    pub protocol_version: u16,
    pub heartbeat_period: Duration,
    /// Robot ids tracked at most (`trainer.toml` `max_robots`).
    pub max_robots: usize,
    /// Samples stored per robot at most (`trainer.toml` `max_samples_per_robot`).
    pub max_samples_per_robot: u64,
    /// Online training; `None` only stores and relays.
    pub training: Option<OnlineOptions>,
}

/// Latest good weights, as the exact bytes robots receive.
#[derive(Default)]
struct Latest {
    version: u64,
    bytes: Vec<u8>,
}

struct Shared {
    opts: ServeOptions,
    store: Mutex<Store>,
    latest: Mutex<Latest>,
    robots: Mutex<BTreeSet<String>>,
    errors: Mutex<BTreeMap<String, u64>>,
    last_version_report: Mutex<BTreeMap<String, Instant>>,
}

impl Shared {
    fn encode<T: Message>(&self, msg: &T) -> Option<Vec<u8>> {
        encode_with_version(msg, self.opts.protocol_version)
            .map_err(|e| tracing::error!("{e}"))
            .ok()
    }

    /// Track `robot` for heartbeats and weights, unless the set is full (logged once, counted).
    fn track_robot(&self, robot: &str) {
        let Ok(mut r) = self.robots.lock() else {
            return;
        };
        if r.contains(robot) {
            return;
        }
        if r.len() < self.opts.max_robots {
            r.insert(robot.to_string());
            return;
        }
        drop(r);
        if let Ok(mut m) = self.errors.lock() {
            let refused = m.entry("robot limit".to_string()).or_default();
            if *refused == 0 {
                tracing::error!(
                    max = self.opts.max_robots,
                    "refusing robot `{robot}`: the trainer already tracks max_robots ids (trainer.toml)"
                );
            }
            *refused += 1;
        }
    }

    fn count_error(&self, label: &str) {
        if let Ok(mut m) = self.errors.lock() {
            *m.entry(label.to_string()).or_default() += 1;
        }
    }

    /// A batch refused at its robot's quota: counted, logged the first time for each robot.
    fn count_quota_refusal(&self, robot: &str, e: &anyhow::Error) {
        if let Ok(mut m) = self.errors.lock() {
            let n = m.entry(format!("quota {robot}")).or_default();
            if *n == 0 {
                tracing::error!("refusing samples: {e:#}; they stay in the robot's spool");
            }
            *n += 1;
        }
    }

    fn report(&self, from: &str, what: &str, e: &DecodeError) {
        if let Ok(mut m) = self.errors.lock() {
            *m.entry(e.label().to_string()).or_default() += 1;
        }
        if let DecodeError::WrongVersion { .. } = e {
            let mut last = match self.last_version_report.lock() {
                Ok(l) => l,
                Err(_) => return,
            };
            if last.get(from).is_none_or(|t| t.elapsed().as_secs() >= 10) {
                last.insert(from.to_string(), Instant::now());
                tracing::error!("refusing {what} from robot `{from}`: {e}");
            }
        } else {
            tracing::warn!("dropping a bad {what} from `{from}`: {e}");
        }
    }
}

/// Sample batches received and not yet stored, at most (about 0.5 MB each at the default
/// `batch_max`). Zenoh hands a batch to the subscriber on its receive task: a handler that blocks
/// there (Zenoh's own FIFO blocks when full) stops the trainer reading its socket, and a router
/// forwarding to it closes the transport after 5 s of that. So a full queue drops the batch instead,
/// counted as `intake full`: it was not acked, and the robot resends it from its spool.
const INTAKE_BATCHES: usize = 64;

/// The trainer's Zenoh endpoints: what robots send, and the weights queryable.
struct Endpoints {
    _samples: zenoh::pubsub::Subscriber<()>,
    intake: tokio::sync::mpsc::Receiver<zenoh::sample::Sample>,
    weights_in: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    heartbeats_in: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    queryable: zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>,
}

impl Endpoints {
    async fn declare(session: &zenoh::Session, shared: &Arc<Shared>) -> anyhow::Result<Self> {
        let subscribe = |key: &'static str| async move {
            session
                .declare_subscriber(key)
                .await
                .map_err(|e| anyhow::anyhow!("subscribing to {key}: {e}"))
        };
        let (intake_tx, intake) = tokio::sync::mpsc::channel(INTAKE_BATCHES);
        let sh = shared.clone();
        let samples = session
            .declare_subscriber(keys::ALL_SAMPLES)
            .callback(move |sample| {
                if intake_tx.try_send(sample).is_err() {
                    sh.count_error("intake full");
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("subscribing to {}: {e}", keys::ALL_SAMPLES))?;
        Ok(Self {
            _samples: samples,
            intake,
            weights_in: subscribe(keys::ALL_WEIGHTS).await?,
            heartbeats_in: subscribe(keys::ALL_ROBOT_HEARTBEATS).await?,
            queryable: session
                .declare_queryable(keys::ALL_WEIGHTS)
                .await
                .map_err(|e| anyhow::anyhow!("declaring the weights queryable: {e}"))?,
        })
    }
}

/// The online-training thread and what it reports.
struct Training {
    thread: Option<std::thread::JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    progress: Arc<Mutex<Progress>>,
}

pub async fn run(mut opts: ServeOptions, stop: tokio::sync::watch::Receiver<bool>) -> anyhow::Result<()> {
    let store = Store::open(&opts.store)?.with_quota(opts.max_samples_per_robot);
    let (weights_tx, mut weights_rx) = tokio::sync::mpsc::channel::<(u64, Vec<u8>)>(4);
    let training = Training {
        thread: None,
        stop: Arc::new(AtomicBool::new(false)),
        progress: Arc::new(Mutex::new(Progress::default())),
    };
    let training = match opts.training.take() {
        Some(o) => Training {
            thread: Some(online::spawn(
                o,
                weights_tx,
                training.stop.clone(),
                training.progress.clone(),
            )?),
            ..training
        },
        None => training,
    };
    let config = crate::zenoh_config(&opts.zenoh_config, "listen/endpoints", opts.listen.as_deref())?;
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("opening the Zenoh router: {e}"))?;
    let locators = session.info().locators().await;
    tracing::info!(store = %opts.store.display(), "trainer listening on {:?}", locators.iter().map(|l| l.to_string()).collect::<Vec<_>>());
    let shared = Arc::new(Shared {
        opts,
        store: Mutex::new(store),
        latest: Mutex::new(Latest::default()),
        robots: Mutex::new(BTreeSet::new()),
        errors: Mutex::new(BTreeMap::new()),
        last_version_report: Mutex::new(BTreeMap::new()),
    });
    let mut ep = Endpoints::declare(&session, &shared).await?;
    let mut stop = stop;
    let mut heartbeat = tokio::time::interval(shared.opts.heartbeat_period);
    let mut progress = tokio::time::interval(Duration::from_secs(5));
    let started = Instant::now();
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            Some(sample) = ep.intake.recv() => on_samples(&shared, &session, &sample).await,
            Some((version, bytes)) = weights_rx.recv() => publish_weights(&shared, &session, version, bytes).await,
            Ok(sample) = ep.weights_in.recv_async() => offer_latest(&shared, sample.payload().to_bytes().into_owned()),
            Ok(sample) = ep.heartbeats_in.recv_async() => on_heartbeat(&shared, &sample),
            Ok(query) = ep.queryable.recv_async() => {
                let latest = shared.latest.lock().map(|l| (l.version, l.bytes.clone())).unwrap_or_default();
                if latest.0 > 0 {
                    let key = query.key_expr().clone();
                    let _ = query.reply(key, latest.1).await;
                }
            }
            _ = heartbeat.tick() => send_heartbeats(&shared, &session, started).await,
            _ = progress.tick() => {
                let line = progress_line(&shared, &training).await;
                tracing::info!("{line}");
            }
        }
    }
    tracing::info!("trainer stopping");
    training.stop.store(true, Ordering::Relaxed);
    if let Some(thread) = training.thread {
        let _ = tokio::task::spawn_blocking(move || thread.join()).await;
    }
    let _ = tokio::time::timeout(Duration::from_secs(3), session.close()).await;
    Ok(())
}

/// A sample batch: stored (off the async threads), then acked up to the robot's contiguous seq.
async fn on_samples(shared: &Arc<Shared>, session: &zenoh::Session, sample: &zenoh::sample::Sample) {
    let from = keys::robot_of(sample.key_expr().as_str())
        .unwrap_or("?")
        .to_string();
    let bytes = sample.payload().to_bytes().into_owned();
    match decode_as::<SampleBatch>(&bytes, shared.opts.protocol_version) {
        Ok((_, batch)) if batch.robot_id == from => {
            let epoch = batch.epoch;
            let sh = shared.clone();
            let stored = tokio::task::spawn_blocking(move || {
                sh.store
                    .lock()
                    .map_err(|_| anyhow::anyhow!("store lock"))
                    .and_then(|mut s| Ok(s.insert_batch(&batch)?))
            })
            .await;
            match stored {
                Ok(Ok(contiguous)) => {
                    shared.track_robot(&from);
                    let ack = SampleAck {
                        robot_id: from.clone(),
                        epoch,
                        contiguous_seq: contiguous,
                    };
                    if let Some(b) = shared.encode(&ack) {
                        let _ = session.put(keys::ack(&from), b).await;
                    }
                }
                Ok(Err(e)) if matches!(e.downcast_ref(), Some(StoreError::Quota { .. })) => {
                    shared.count_quota_refusal(&from, &e);
                }
                Ok(Err(e)) => tracing::error!("storing samples from `{from}`: {e:#}"),
                Err(e) => tracing::error!("store task: {e}"),
            }
        }
        Ok(_) => tracing::warn!("sample batch on `{from}`'s key claims another robot id: dropped"),
        Err(e) => shared.report(&from, "samples", &e),
    }
}

/// A version the training thread signed: kept as the latest and put to every robot seen.
async fn publish_weights(shared: &Shared, session: &zenoh::Session, version: u64, bytes: Vec<u8>) {
    offer_latest(shared, bytes.clone());
    let robots: Vec<String> = shared
        .robots
        .lock()
        .map(|r| r.iter().cloned().collect())
        .unwrap_or_default();
    for robot in &robots {
        if let Err(e) = session.put(keys::weights(robot), bytes.clone()).await {
            tracing::warn!("publishing weights v{version} to `{robot}`: {e}");
        }
    }
    tracing::info!(version, robots = robots.len(), "published trained weights");
}

fn on_heartbeat(shared: &Shared, sample: &zenoh::sample::Sample) {
    let from = keys::robot_of(sample.key_expr().as_str())
        .unwrap_or("?")
        .to_string();
    // A robot on another protocol version is still heartbeated, so it learns why it is refused.
    if from != "?" {
        shared.track_robot(&from);
    }
    if let Err(e) = decode_as::<Heartbeat>(&sample.payload().to_bytes(), shared.opts.protocol_version) {
        shared.report(&from, "heartbeat", &e);
    }
}

async fn send_heartbeats(shared: &Shared, session: &zenoh::Session, started: Instant) {
    let version = shared.latest.lock().map_or(0, |l| l.version);
    let robots: Vec<String> = shared
        .robots
        .lock()
        .map(|r| r.iter().cloned().collect())
        .unwrap_or_default();
    for robot in robots {
        let hb = Heartbeat {
            side: Side::Trainer,
            id: "trainer".into(),
            uptime_s: started.elapsed().as_secs_f64(),
            weights_version: version,
        };
        if let Some(b) = shared.encode(&hb) {
            let _ = session.put(keys::trainer_heartbeat(&robot), b).await;
        }
    }
}

/// One progress line: the store's counts per robot, the training's state, the latest version.
async fn progress_line(shared: &Arc<Shared>, training: &Training) -> String {
    let sh = shared.clone();
    let progress = training.progress.lock().map(|p| *p).unwrap_or_default();
    let training_on = training.thread.is_some();
    tokio::task::spawn_blocking(move || {
        let stats = sh
            .store
            .lock()
            .ok()
            .and_then(|s| s.stats().ok())
            .unwrap_or_default();
        let total: u64 = stats.iter().map(|(_, r)| r.count).sum();
        let per: Vec<String> = stats
            .iter()
            .map(|(id, r)| format!("{id}: {} (contiguous {})", r.count, r.contiguous))
            .collect();
        let version = sh.latest.lock().map_or(0, |l| l.version);
        let train = match (training_on, progress.started, progress.retry_in_s) {
            (true, _, Some(s)) => format!(
                "training FAILED ({} failures, see the log), retrying in {s:.0} s",
                progress.failures
            ),
            (false, _, _) => "training off".to_string(),
            (true, false, None) => format!(
                "training waits (replay {}, {} bins)",
                progress.replay, progress.occupied_bins
            ),
            (true, true, None) => format!(
                "step {} ({:.1}/s), train loss {:.4}, val loss {:.4}, replay {}, published v{} ({} held back)",
                progress.step,
                progress.steps_per_s,
                progress.train_loss,
                progress.val_loss,
                progress.replay,
                progress.version,
                progress.held_back
            ),
        };
        let refused = sh.errors.lock().map(|m| m.clone()).unwrap_or_default();
        let refused = if refused.is_empty() {
            String::new()
        } else {
            let parts: Vec<String> = refused.iter().map(|(k, n)| format!("{k}: {n}")).collect();
            format!("; refused or dropped [{}]", parts.join(", "))
        };
        format!(
            "stored {total} samples [{}]; {train}; latest weights v{version}{refused}",
            per.join(", ")
        )
    })
    .await
    .unwrap_or_default()
}

/// Keep `bytes` as the latest weights if they verify and are newer. Whatever was published still
/// reached the robots live: they check for themselves.
fn offer_latest(shared: &Shared, bytes: Vec<u8>) {
    let verdict = decode_as::<SignedWeights>(&bytes, shared.opts.protocol_version)
        .map_err(|e| e.to_string())
        .and_then(|(_, signed)| shared.opts.trusted.verify(&signed).map_err(|e| e.to_string()))
        .and_then(|body| {
            let policy = WeightsPolicy {
                fleet_id: Some(&shared.opts.fleet_id),
                robot_id: None,
                floor: 0,
                now_unix_ms: Some(terrapn_protocol::wire::now_unix_ms()),
            };
            check_weights(&body, &policy)
                .map_err(|e| e.to_string())
                .and_then(|_| match &body.target_robot {
                    // Served to every robot that asks: weights for one robot only reach it live.
                    Some(robot) => Err(format!("v{} is for robot `{robot}` only", body.version)),
                    None => Ok(body),
                })
        });
    match verdict {
        Ok(body) => {
            if let Ok(mut l) = shared.latest.lock() {
                if body.version > l.version {
                    tracing::info!(version = body.version, "latest weights");
                    *l = Latest {
                        version: body.version,
                        bytes,
                    };
                }
            }
        }
        Err(e) => tracing::warn!("published weights are not kept as latest: {e}"),
    }
}

/// Publish a weights file to a robot through a running trainer (a Zenoh client session).
pub async fn publish(
    zenoh_file: &std::path::Path,
    connect: Option<&str>,
    robot: &str,
    bytes: Vec<u8>,
) -> anyhow::Result<()> {
    keys::validate_robot_id(robot)?;
    let mut config = crate::zenoh_config(zenoh_file, "connect/endpoints", connect)?;
    config
        .insert_json5("mode", "\"client\"")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    config
        .insert_json5("listen/endpoints", "[]")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("connecting to the trainer: {e}"))?;
    let publisher = session
        .declare_publisher(keys::weights(robot))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    // A client session drops a put for which it knows no subscriber yet: wait until the router's
    // declarations have arrived (the trainer's own weights subscriber is always among them).
    let deadline = Instant::now() + Duration::from_secs(5);
    while !publisher
        .matching_status()
        .await
        .map(|m| m.matching())
        .unwrap_or(false)
    {
        if Instant::now() > deadline {
            tracing::warn!(
                "no subscriber to {} is known yet: publishing anyway",
                keys::weights(robot)
            );
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    publisher
        .put(bytes)
        .await
        .map_err(|e| anyhow::anyhow!("publishing: {e}"))
        .context("weights")?;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let _ = tokio::time::timeout(Duration::from_secs(3), session.close()).await;
    Ok(())
}
