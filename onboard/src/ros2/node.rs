//! One Zenoh session on a ROS 2 graph, speaking as rmw_zenoh does: the node's liveliness token,
//! publishers that attach rmw_zenoh's attachment to every sample (and keep the last ones for late
//! subscribers when TRANSIENT_LOCAL), and subscriptions on any type hash. Zenoh's synchronous API
//! is used throughout: nothing here needs an async runtime of the robot's.

use super::attachment::{gid_of, Attachment};
use super::graph::{endpoint_token, node_token, Endpoint, EntityKind, NodeInfo, Qos};
use super::names::{any_type_key, data_key, subscription_key};
use crate::ros2msg::MessageType;
use std::sync::atomic::{AtomicI64, AtomicU32, Ordering};
use std::sync::Mutex;
use std::time::Duration;
use terrapn_core::config::{Ros2Config, Ros2Distro};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::qos::{CongestionControl, Reliability};
use zenoh::Wait;
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriber, AdvancedSubscriberBuilderExt,
    CacheConfig, HistoryConfig, MissDetectionConfig,
};

#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("opening the Zenoh session for ROS 2: {0}")]
    Open(String),
    #[error("declaring {what} on `{key}`: {reason}")]
    Declare {
        what: &'static str,
        key: String,
        reason: String,
    },
    #[error("publishing on `{key}`: {reason}")]
    Put { key: String, reason: String },
}

/// rmw_zenoh's heartbeat period for a reliable transient-local publisher's miss detection.
const MISS_DETECTION_HEARTBEAT: Duration = Duration::from_secs(1);

pub struct Ros2Node {
    session: zenoh::Session,
    info: NodeInfo,
    distro: Ros2Distro,
    next_entity: AtomicU32,
    /// Kept alive for as long as the node: dropping one takes the entity off the graph.
    tokens: Mutex<Vec<LivelinessToken>>,
    subscribers: Mutex<Vec<Subscriber<()>>>,
    latched: Mutex<Vec<AdvancedSubscriber<()>>>,
}

/// A topic as the caller names it.
#[derive(Debug, Clone, Copy)]
pub struct Topic<'a> {
    pub name: &'a str,
    pub ty: &'a MessageType,
    pub qos: Qos,
}

impl Ros2Node {
    /// Open the session (it keeps trying to reach the router in the background when the config
    /// says so) and announce the node.
    pub fn open(session_config: zenoh::Config, cfg: &Ros2Config) -> Result<Self, Ros2Error> {
        let session = zenoh::open(session_config)
            .wait()
            .map_err(|e| Ros2Error::Open(e.to_string()))?;
        let info = NodeInfo {
            domain: cfg.domain_id,
            zid: session.zid().to_string(),
            namespace: cfg.namespace.clone(),
            name: cfg.node_name.clone(),
        };
        let node = Self {
            session,
            info,
            distro: cfg.distro,
            // 0 is the node's own id.
            next_entity: AtomicU32::new(1),
            tokens: Mutex::new(Vec::new()),
            subscribers: Mutex::new(Vec::new()),
            latched: Mutex::new(Vec::new()),
        };
        node.declare_token(node_token(&node.info))?;
        Ok(node)
    }

    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    pub fn info(&self) -> &NodeInfo {
        &self.info
    }

    fn declare_token(&self, key: String) -> Result<(), Ros2Error> {
        let token = self
            .session
            .liveliness()
            .declare_token(key.clone())
            .wait()
            .map_err(|e| Ros2Error::Declare {
                what: "a liveliness token",
                key,
                reason: e.to_string(),
            })?;
        if let Ok(mut t) = self.tokens.lock() {
            t.push(token);
        }
        Ok(())
    }

    fn endpoint<'a>(&self, topic: &Topic<'a>) -> Endpoint<'a> {
        Endpoint {
            topic: topic.name,
            ty: topic.ty,
            distro: self.distro,
            qos: topic.qos,
        }
    }

    /// A publisher with its token. Congestion never blocks the caller (rmw_zenoh's choice for
    /// keep-last): a sample the network cannot take now is dropped, the next one is newer.
    pub fn publisher(&self, topic: &Topic) -> Result<Ros2Publisher, Ros2Error> {
        let key = data_key(self.info.domain, topic.name, topic.ty, self.distro);
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let token = endpoint_token(&self.info, id, EntityKind::Publisher, &self.endpoint(topic));
        let reliability = if topic.qos.reliable {
            Reliability::Reliable
        } else {
            Reliability::BestEffort
        };
        let mut builder = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .reliability(reliability)
            .advanced();
        if topic.qos.transient_local {
            builder = builder
                .cache(CacheConfig::default().max_samples(topic.qos.depth.max(1) as usize))
                .publisher_detection();
            if topic.qos.reliable {
                builder = builder.sample_miss_detection(
                    MissDetectionConfig::default().sporadic_heartbeat(MISS_DETECTION_HEARTBEAT),
                );
            }
        }
        let inner = builder.wait().map_err(|e| Ros2Error::Declare {
            what: "a publisher",
            key: key.clone(),
            reason: e.to_string(),
        })?;
        let gid = gid_of(&token);
        self.declare_token(token)?;
        Ok(Ros2Publisher {
            inner,
            key,
            gid,
            sequence: AtomicI64::new(1),
        })
    }

    /// Subscribe on any type hash; `on_sample` gets each payload (CDR) from Zenoh's thread, so it
    /// must be quick and must not block.
    pub fn subscribe(
        &self,
        topic: &Topic,
        on_sample: impl Fn(&[u8]) + Send + Sync + 'static,
    ) -> Result<(), Ros2Error> {
        let key = subscription_key(self.info.domain, topic.name, topic.ty);
        self.declare_subscription(topic, key, move |sample| on_sample(&sample.payload().to_bytes()))
    }

    /// Subscribe as rmw_zenoh does to a TRANSIENT_LOCAL topic (`/tf_static`, a map): besides what
    /// is published from now on, ask every publisher's cache for what it published before, and
    /// the cache of any publisher that appears later. `on_sample` gets each payload (CDR) from
    /// Zenoh's thread.
    pub fn subscribe_latched(
        &self,
        topic: &Topic,
        on_sample: impl Fn(&[u8]) + Send + Sync + 'static,
    ) -> Result<(), Ros2Error> {
        let key = subscription_key(self.info.domain, topic.name, topic.ty);
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample| on_sample(&sample.payload().to_bytes()))
            .history(HistoryConfig::default().detect_late_publishers())
            .wait()
            .map_err(|e| Ros2Error::Declare {
                what: "a transient-local subscriber",
                key,
                reason: e.to_string(),
            })?;
        if let Ok(mut s) = self.latched.lock() {
            s.push(subscriber);
        }
        self.announce_subscription(id, topic)
    }

    /// Subscribe to `topic` whatever type is published on it (the token still says the type the
    /// robot reads): `on_sample` gets each sample's key (its last two chunks name the publisher's
    /// type and type hash) and payload, from Zenoh's thread. A bring-up check uses it to name a
    /// publisher of the wrong type instead of hearing nothing.
    pub fn subscribe_any_type(
        &self,
        topic: &Topic,
        on_sample: impl Fn(&str, &[u8]) + Send + Sync + 'static,
    ) -> Result<(), Ros2Error> {
        let key = any_type_key(self.info.domain, topic.name);
        self.declare_subscription(topic, key, move |sample| {
            on_sample(sample.key_expr().as_str(), &sample.payload().to_bytes())
        })
    }

    /// A subscriber on `key`, kept for the node's life, and its graph token for `topic`.
    fn declare_subscription(
        &self,
        topic: &Topic,
        key: String,
        callback: impl Fn(zenoh::sample::Sample) + Send + Sync + 'static,
    ) -> Result<(), Ros2Error> {
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(callback)
            .wait()
            .map_err(|e| Ros2Error::Declare {
                what: "a subscriber",
                key,
                reason: e.to_string(),
            })?;
        if let Ok(mut s) = self.subscribers.lock() {
            s.push(subscriber);
        }
        self.announce_subscription(id, topic)
    }

    /// The graph's token for subscription `id` on `topic`, kept for the node's life.
    fn announce_subscription(&self, id: u32, topic: &Topic) -> Result<(), Ros2Error> {
        self.declare_token(endpoint_token(
            &self.info,
            id,
            EntityKind::Subscription,
            &self.endpoint(topic),
        ))
    }

    /// Take the node off the graph and close the session, bounded (a lossy link can make a close
    /// hang).
    pub fn close(self) {
        if let Ok(mut t) = self.tokens.lock() {
            t.clear();
        }
        let session = self.session.clone();
        let closer = std::thread::spawn(move || session.close().wait());
        let deadline = std::time::Instant::now() + Duration::from_secs(3);
        while !closer.is_finished() && std::time::Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// A ROS 2 publisher: each put carries the next sequence number, the wall-clock time and this
/// publisher's GID.
pub struct Ros2Publisher {
    inner: AdvancedPublisher<'static>,
    key: String,
    gid: [u8; 16],
    sequence: AtomicI64,
}

impl Ros2Publisher {
    pub fn key(&self) -> &str {
        &self.key
    }

    pub fn put(&self, payload: Vec<u8>) -> Result<(), Ros2Error> {
        let attachment = Attachment {
            sequence_number: self.sequence.fetch_add(1, Ordering::Relaxed),
            source_timestamp_ns: unix_time_ns(),
            gid: self.gid,
        };
        self.inner
            .put(payload)
            .attachment(attachment.encode().to_vec())
            .wait()
            .map_err(|e| Ros2Error::Put {
                key: self.key.clone(),
                reason: e.to_string(),
            })
    }
}

/// Nanoseconds since the Unix epoch (0 for a clock set before it).
pub fn unix_time_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}
