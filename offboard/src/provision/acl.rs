//! The fleet's Zenoh access-control policy, enforced where the robots connect (the trainer's
//! router). Subjects are certificate common names, so they are only as good as mutual TLS: the
//! policy goes with `enable_mtls`. Everything not allowed is denied.
//!
//! Robot X, on its own transport:
//! - may put only `terrapn/X/samples`, `terrapn/X/heartbeat/robot` and `terrapn/X/telemetry`;
//! - may subscribe only to `terrapn/X/ack`, `terrapn/X/weights`, `terrapn/X/heartbeat/trainer`, and
//!   query only `terrapn/X/weights`;
//! - receives only puts and replies on those keys, plus the trainer's declarations (which say only
//!   what the trainer listens to).
//!
//! So no robot can forge another's samples, any ack, or any weights; only the trainer's certificate
//! may put acks and weights (its tools, such as `publish`, connect with it).

use super::pki::TRAINER_CN;
use serde_json::{json, Value};
use terrapn_protocol::keys;

const ALL_MESSAGES: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

fn rule(id: &str, messages: &[&str], flow: &str, key_exprs: &[String]) -> Value {
    json!({
        "id": id,
        "messages": messages,
        "flows": [flow],
        "permission": "allow",
        "key_exprs": key_exprs,
    })
}

/// The rules one robot gets, by id.
fn robot_rules(robot: &str) -> Vec<Value> {
    let inbound = [
        keys::ack(robot),
        keys::weights(robot),
        keys::trainer_heartbeat(robot),
    ];
    vec![
        rule(
            &format!("{robot}-puts"),
            &["put"],
            "ingress",
            &[
                keys::samples(robot),
                keys::robot_heartbeat(robot),
                keys::telemetry(robot),
            ],
        ),
        rule(
            &format!("{robot}-subscribes"),
            &["declare_subscriber"],
            "ingress",
            &inbound,
        ),
        rule(
            &format!("{robot}-queries"),
            &["query"],
            "ingress",
            &[keys::weights(robot)],
        ),
        rule(
            &format!("{robot}-receives"),
            &["put", "reply"],
            "egress",
            &inbound,
        ),
    ]
}

/// The `access_control` block for a fleet of `robots`.
pub fn access_control(robots: &[String]) -> Value {
    let mut rules = vec![
        rule("trainer-all", &ALL_MESSAGES, "ingress", &["terrapn/**".into()]),
        rule("trainer-all-out", &ALL_MESSAGES, "egress", &["terrapn/**".into()]),
        rule(
            "robots-see-declarations",
            &["declare_subscriber", "declare_queryable"],
            "egress",
            &["terrapn/**".into()],
        ),
    ];
    let mut subjects = vec![json!({ "id": "trainer", "cert_common_names": [TRAINER_CN] })];
    let mut policies = vec![json!({ "rules": ["trainer-all", "trainer-all-out"], "subjects": ["trainer"] })];
    for robot in robots {
        let own = robot_rules(robot);
        let mut ids: Vec<Value> = own.iter().map(|r| r["id"].clone()).collect();
        ids.push("robots-see-declarations".into());
        rules.extend(own);
        let subject = format!("robot-{robot}");
        subjects.push(json!({ "id": subject, "cert_common_names": [robot] }));
        policies.push(json!({ "rules": ids, "subjects": [subject] }));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Zenoh itself accepts the block (its config parser validates rules, subjects and policies).
    #[test]
    fn zenoh_accepts_the_policy() {
        let mut config = zenoh::Config::default();
        let acl = access_control(&["r1".into(), "r2".into()]);
        config
            .insert_json5("access_control", &acl.to_string())
            .expect("zenoh takes the access_control block");
        let rules = acl["rules"].as_array().expect("rules");
        let puts = rules.iter().find(|r| r["id"] == "r1-puts").expect("r1-puts");
        assert_eq!(
            puts["key_exprs"],
            json!([
                "terrapn/r1/samples",
                "terrapn/r1/heartbeat/robot",
                "terrapn/r1/telemetry"
            ])
        );
        assert!(
            !rules
                .iter()
                .filter(|r| r["id"].as_str().is_some_and(|id| id.starts_with("r1-")))
                .any(|r| r.to_string().contains("r2")),
            "r1's rules name only r1's keys"
        );
    }
}
