//! The robot on the ROS 2 graph: the liveliness tokens rmw_zenoh declares for a node and for each of
//! its publishers and subscriptions, so `ros2 node list`, `ros2 topic list` and `echo` on a ROS 2
//! machine see it, and drivers that publish only when matched start publishing.
//!
//! Format (rmw_zenoh `rmw_zenoh_cpp/src/detail/liveliness_utils.cpp`, `Entity::Entity` and
//! `qos_to_keyexpr`, read at commit 3411fdec, December 2026):
//! `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/<node>` and, for
//! a publisher or subscription, `/<topic>/<DDS type>/<type hash>/<qos>`. Inside a chunk each `/` is
//! written `%` (so the root namespace and the default enclave are `%`). The QoS chunk is
//! `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<s>,<ns>`
//! with every value equal to rmw_zenoh's default (reliable, volatile, keep-last, depth 42, infinite
//! durations, automatic) left empty; the numbers are rmw's enum values.

use super::names::{dds_type_name, type_hash};
use crate::ros2msg::MessageType;
use terrapn_core::config::Ros2Distro;

/// The admin space of rmw_zenoh's graph.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// rmw_zenoh's defaults, which its QoS chunk leaves out.
const DEFAULT_DEPTH: u32 = 42;

/// The QoS policies rmw_zenoh encodes in a token. Deadline, lifespan and liveliness are always the
/// defaults here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliable: bool,
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl Qos {
    /// ROS 2's default profile (`rmw_qos_profile_default`): reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos {
        reliable: true,
        transient_local: false,
        depth: 10,
    };
    /// `rmw_qos_profile_sensor_data`: best effort, keep last 5. A best-effort subscription matches
    /// both reliable and best-effort publishers, so the robot hears every sensor driver.
    pub const SENSOR_DATA: Qos = Qos {
        reliable: false,
        transient_local: false,
        depth: 5,
    };
    /// A map a late subscriber still gets (nav2's costmap publishers): reliable, transient local,
    /// keep last 1.
    pub const LATCHED: Qos = Qos {
        reliable: true,
        transient_local: true,
        depth: 1,
    };

    /// The QoS chunk of a token.
    pub fn chunk(&self) -> String {
        // rmw enums: reliability RELIABLE = 1, BEST_EFFORT = 2; durability TRANSIENT_LOCAL = 1,
        // VOLATILE = 2; history KEEP_LAST = 1. Defaults (reliable, volatile, keep-last) are empty.
        let reliability = if self.reliable { "" } else { "2" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == DEFAULT_DEPTH {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// The node every entity of the robot belongs to.
#[derive(Debug, Clone)]
pub struct NodeInfo {
    pub domain: u32,
    /// The Zenoh session's id, as zenoh prints it (lowercase hex).
    pub zid: String,
    pub namespace: String,
    pub name: String,
}

/// What a token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    Node,
    Publisher,
    Subscription,
}

impl EntityKind {
    fn chunk(self) -> &'static str {
        match self {
            Self::Node => "NN",
            Self::Publisher => "MP",
            Self::Subscription => "MS",
        }
    }
}

/// A topic endpoint: the topic, its type, the distro whose hash it carries and its QoS.
#[derive(Debug, Clone, Copy)]
pub struct Endpoint<'a> {
    pub topic: &'a str,
    pub ty: &'a MessageType,
    pub distro: Ros2Distro,
    pub qos: Qos,
}

/// `/` → `%`; an empty name is `%` too, as rmw_zenoh never leaves a chunk empty.
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// The node's own token; the node's id and entity id are both 0 (the first entity of the session).
pub fn node_token(node: &NodeInfo) -> String {
    entity_prefix(node, 0, EntityKind::Node)
}

/// The token of a publisher or subscription with session-unique `entity_id`.
pub fn endpoint_token(node: &NodeInfo, entity_id: u32, kind: EntityKind, e: &Endpoint) -> String {
    format!(
        "{}/{}/{}/{}/{}",
        entity_prefix(node, entity_id, kind),
        mangle(e.topic),
        dds_type_name(e.ty.name),
        type_hash(e.ty, e.distro),
        e.qos.chunk()
    )
}

fn entity_prefix(node: &NodeInfo, entity_id: u32, kind: EntityKind) -> String {
    // The enclave is ROS 2's default, `/`.
    format!(
        "{ADMIN_SPACE}/{}/{}/0/{entity_id}/{}/%/{}/{}",
        node.domain,
        node.zid,
        kind.chunk(),
        mangle(&node.namespace),
        mangle(&node.name)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::schema;

    fn node() -> NodeInfo {
        NodeInfo {
            domain: 0,
            zid: "1a2b3c".into(),
            namespace: "/".into(),
            name: "terrapn_onboard".into(),
        }
    }

    /// Derived by hand from rmw_zenoh's `Entity::Entity` and `qos_to_keyexpr` (see the module doc).
    #[test]
    fn tokens_are_spelt_as_rmw_zenoh_spells_them() {
        assert_eq!(
            node_token(&node()),
            "@ros2_lv/0/1a2b3c/0/0/NN/%/%/terrapn_onboard"
        );
        let cmd = Endpoint {
            topic: "/cmd_vel",
            ty: &schema::TWIST,
            distro: Ros2Distro::Jazzy,
            qos: Qos::DEFAULT,
        };
        assert_eq!(
            endpoint_token(&node(), 1, EntityKind::Publisher, &cmd),
            "@ros2_lv/0/1a2b3c/0/1/MP/%/%/terrapn_onboard/%cmd_vel/geometry_msgs::msg::dds_::Twist_/\
             RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a/::,10:,:,:,,"
        );
        let mut ns = node();
        ns.namespace = "/robots/husky1".into();
        let scan = Endpoint {
            topic: "/scan",
            ty: &schema::LASER_SCAN,
            distro: Ros2Distro::Humble,
            qos: Qos::SENSOR_DATA,
        };
        assert_eq!(
            endpoint_token(&ns, 7, EntityKind::Subscription, &scan),
            "@ros2_lv/0/1a2b3c/0/7/MS/%/%robots%husky1/terrapn_onboard/%scan/\
             sensor_msgs::msg::dds_::LaserScan_/TypeHashNotSupported/2::,5:,:,:,,"
        );
    }

    #[test]
    fn qos_chunks_leave_rmw_zenoh_defaults_empty() {
        assert_eq!(Qos::LATCHED.chunk(), ":1:,1:,:,:,,");
        let default_depth = Qos {
            depth: DEFAULT_DEPTH,
            ..Qos::DEFAULT
        };
        assert_eq!(default_depth.chunk(), "::,:,:,:,,");
    }

    #[test]
    fn every_token_is_a_valid_zenoh_key() {
        let e = Endpoint {
            topic: "/terrain_costmap/image",
            ty: &schema::IMAGE,
            distro: Ros2Distro::Jazzy,
            qos: Qos::LATCHED,
        };
        for key in [
            node_token(&node()),
            endpoint_token(&node(), 3, EntityKind::Publisher, &e),
        ] {
            zenoh::key_expr::KeyExpr::try_from(key.clone()).unwrap_or_else(|err| panic!("{key}: {err}"));
        }
    }
}
