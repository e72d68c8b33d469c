//! How rmw_zenoh names a topic on Zenoh: `<domain>/<topic without its outer slashes>/<DDS type
//! name>/<type hash>`, e.g. `0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45…`. Jazzy puts
//! the type's RIHS01 hash in the last chunk, Humble the literal `TypeHashNotSupported`; the robot
//! subscribes with `*` there, so it hears either, and publishes with the configured distro's.

use crate::ros2msg::MessageType;
use terrapn_core::config::Ros2Distro;

/// What Humble's rmw_zenoh writes where Jazzy writes the type hash.
pub const HUMBLE_TYPE_HASH: &str = "TypeHashNotSupported";

/// `pkg/msg/Name` → `pkg::msg::dds_::Name_`, the DDS type name rmw_zenoh uses in keys and tokens.
pub fn dds_type_name(ros_type: &str) -> String {
    match ros_type.rsplit_once('/') {
        Some((namespace, name)) => format!("{}::dds_::{name}_", namespace.replace('/', "::")),
        None => format!("dds_::{ros_type}_"),
    }
}

/// The type hash chunk for `ty` on `distro`.
pub fn type_hash(ty: &MessageType, distro: Ros2Distro) -> &'static str {
    match distro {
        Ros2Distro::Jazzy => ty.rihs01,
        Ros2Distro::Humble => HUMBLE_TYPE_HASH,
    }
}

/// The topic as a key chunk: outer slashes stripped, inner ones kept.
fn topic_chunk(topic: &str) -> &str {
    topic.trim_matches('/')
}

/// The key a publisher of `ty` on `topic` puts its samples under.
pub fn data_key(domain: u32, topic: &str, ty: &MessageType, distro: Ros2Distro) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic_chunk(topic),
        dds_type_name(ty.name),
        type_hash(ty, distro)
    )
}

/// The key a subscriber of `ty` on `topic` listens on: any type hash, so Humble and Jazzy
/// publishers are both heard.
pub fn subscription_key(domain: u32, topic: &str, ty: &MessageType) -> String {
    format!("{domain}/{}/{}/*", topic_chunk(topic), dds_type_name(ty.name))
}

/// The key that hears every type published on `topic`.
pub fn any_type_key(domain: u32, topic: &str) -> String {
    format!("{domain}/{}/*/*", topic_chunk(topic))
}

/// The DDS type name and type hash a data key ends with.
pub fn type_of_key(key: &str) -> Option<(&str, &str)> {
    let mut chunks = key.rsplitn(3, '/');
    let hash = chunks.next()?;
    let ty = chunks.next()?;
    chunks.next()?;
    Some((ty, hash))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2msg::schema;

    #[test]
    fn keys_follow_rmw_zenoh_for_both_distros() {
        // The example, Jazzy; the hash is rosbags' (golden.json, checked in ros2msg's tests).
        assert_eq!(
            data_key(0, "/cmd_vel", &schema::TWIST, Ros2Distro::Jazzy),
            "0/cmd_vel/geometry_msgs::msg::dds_::Twist_/\
             RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        assert_eq!(
            data_key(3, "/odom/lidar", &schema::ODOMETRY, Ros2Distro::Humble),
            "3/odom/lidar/nav_msgs::msg::dds_::Odometry_/TypeHashNotSupported"
        );
        assert_eq!(
            subscription_key(0, "/imu/data", &schema::IMU),
            "0/imu/data/sensor_msgs::msg::dds_::Imu_/*"
        );
    }

    #[test]
    fn a_subscription_key_matches_both_distros_publications() {
        use zenoh::key_expr::KeyExpr;
        let sub = KeyExpr::try_from(subscription_key(0, "/scan", &schema::LASER_SCAN)).expect("key");
        for distro in [Ros2Distro::Jazzy, Ros2Distro::Humble] {
            let key = data_key(0, "/scan", &schema::LASER_SCAN, distro);
            let publ = KeyExpr::try_from(key.clone()).expect("key");
            assert!(sub.intersects(&publ), "{sub} must hear {key}");
        }
        let other =
            KeyExpr::try_from(data_key(1, "/scan", &schema::LASER_SCAN, Ros2Distro::Jazzy)).expect("key");
        assert!(!sub.intersects(&other), "another domain is another graph");
    }

    #[test]
    fn the_type_and_hash_come_back_from_a_key() {
        let key = data_key(0, "/odom/lidar", &schema::ODOMETRY, Ros2Distro::Humble);
        assert_eq!(
            type_of_key(&key),
            Some(("nav_msgs::msg::dds_::Odometry_", "TypeHashNotSupported"))
        );
        assert_eq!(any_type_key(3, "/odom/lidar"), "3/odom/lidar/*/*");
        assert_eq!(type_of_key("0/x"), None);
    }
}
