//! Zenoh key expressions. Nothing else in the project spells a key.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
#[error("robot id `{0}` is not valid: use 1–64 characters of A–Z, a–z, 0–9, '-' and '_'")]
pub struct InvalidRobotId(pub String);

/// Robot ids become key-expression chunks, so wildcards and separators are refused.
pub fn validate_robot_id(id: &str) -> Result<(), InvalidRobotId> {
    let ok = !id.is_empty()
        && id.len() <= 64
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(InvalidRobotId(id.to_string()))
    }
}

/// Robot → trainer: labelled sample batches.
pub fn samples(robot: &str) -> String {
    format!("terrapn/{robot}/samples")
}
/// Trainer → robot: the highest contiguous seq stored.
pub fn ack(robot: &str) -> String {
    format!("terrapn/{robot}/ack")
}
/// Trainer → robot: signed weights (published live, and a queryable for the latest).
pub fn weights(robot: &str) -> String {
    format!("terrapn/{robot}/weights")
}
/// Robot → operator: pose, speed, cost, model version, cycle timings.
pub fn telemetry(robot: &str) -> String {
    format!("terrapn/{robot}/telemetry")
}
/// Robot liveliness.
pub fn robot_heartbeat(robot: &str) -> String {
    format!("terrapn/{robot}/heartbeat/robot")
}
/// Trainer liveliness, as seen by one robot.
pub fn trainer_heartbeat(robot: &str) -> String {
    format!("terrapn/{robot}/heartbeat/trainer")
}

/// Wildcards the trainer subscribes to.
pub const ALL_SAMPLES: &str = "terrapn/*/samples";
pub const ALL_WEIGHTS: &str = "terrapn/*/weights";
pub const ALL_ROBOT_HEARTBEATS: &str = "terrapn/*/heartbeat/robot";

/// The robot id inside a concrete key `terrapn/<robot>/...`.
pub fn robot_of(key: &str) -> Option<&str> {
    let mut parts = key.split('/');
    (parts.next() == Some("terrapn"))
        .then(|| parts.next())
        .flatten()
        .filter(|id| validate_robot_id(id).is_ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_ids_with_wildcards_are_refused() {
        assert!(validate_robot_id("husky-1_a").is_ok());
        for bad in ["", "a/b", "*", "a*", "x$y", &"a".repeat(65)] {
            assert!(validate_robot_id(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn robot_is_recovered_from_its_keys() {
        assert_eq!(robot_of(&samples("h1")), Some("h1"));
        assert_eq!(robot_of(&robot_heartbeat("h1")), Some("h1"));
        assert_eq!(robot_of("other/h1/samples"), None);
    }
}
