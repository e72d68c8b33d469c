//! A provisioned fleet under attack from outside peers that speak the wire format: the trainer's
//! router (mutual TLS, the fleet's access control) must keep out a peer without credentials, and
//! must stop a robot's credentials from writing anything but that robot's own samples, and must
//! follow the fleet's changes: a revoked robot shut out, a robot added later let in.
//!
//! The tests run beside one another (`light`): each keeps 0.02–0.03 cores busy on average (run
//! alone, `/proc/stat`, 2-core AMD EPYC), and each provisions its own fleet on its own ports.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use terrapn_protocol::examples::sample_batch;
use terrapn_protocol::{encode, keys, SampleAck};
use terrapn_tests::harness::{
    free_port, json_command, light, provision_fleet, publish_as_fleet_trainer, store_stats, weights, Proc,
};
use zenoh::Wait;

struct Fleet {
    dir: PathBuf,
    port: u16,
}

impl Fleet {
    fn provision(tmp: &Path, robots: &str) -> Fleet {
        let port = free_port();
        let dir = provision_fleet(tmp, robots, port, false);
        Fleet { dir, port }
    }

    fn party(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// An outside peer holding `party`'s credentials (its provisioned session file).
    fn peer_as(&self, party: &str) -> zenoh::Session {
        let file = match party {
            "trainer" => self.party("trainer").join("zenoh/client.json5"),
            robot => self.party(robot).join("zenoh/robot.json5"),
        };
        let mut c = zenoh::Config::from_file(&file).expect("session file");
        // Fail fast instead of retrying in the background, so a refused peer shows as an error.
        c.insert_json5("connect/timeout_ms", "5000").expect("timeout");
        c.insert_json5("connect/exit_on_failure", "true").expect("exit");
        zenoh::open(c).wait().expect("a credentialed peer connects")
    }
}

fn start_trainer(fleet: &Fleet, store: &Path, logs: &Path) -> Proc {
    let dir = fleet.party("trainer").display().to_string();
    let store = store.display().to_string();
    let p = Proc::spawn(
        "terrapn-trainer",
        &["--config-dir", &dir, "serve", "--store", &store, "--no-train"],
        logs,
        "trainer",
    );
    assert!(
        p.wait_for_log("trainer listening", Duration::from_secs(20)),
        "trainer did not start:\n{}",
        p.log_tail()
    );
    p
}

/// Count what arrives on `key`.
fn counter(session: &zenoh::Session, key: String) -> (Arc<AtomicU64>, zenoh::pubsub::Subscriber<()>) {
    let n = Arc::new(AtomicU64::new(0));
    let m = n.clone();
    let sub = session
        .declare_subscriber(key)
        .callback(move |_| {
            m.fetch_add(1, Ordering::Relaxed);
        })
        .wait()
        .expect("subscriber");
    (n, sub)
}

fn eventually(what: &str, timeout: Duration, mut ok: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !ok() {
        assert!(Instant::now() < deadline, "{what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_peer_without_the_fleets_credentials_cannot_connect() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let fleet = Fleet::provision(tmp.path(), "r1");
    let _trainer = start_trainer(&fleet, &tmp.path().join("store.sqlite"), tmp.path());
    // It trusts the fleet's CA (so it could check the trainer), but has no certificate of its own.
    let ca = fleet.dir.join("ca/ca.pem").display().to_string();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", r#""client""#).expect("mode");
    c.insert_json5(
        "connect/endpoints",
        &format!(r#"["tls/127.0.0.1:{}"]"#, fleet.port),
    )
    .expect("endpoint");
    c.insert_json5("connect/timeout_ms", "3000").expect("timeout");
    c.insert_json5("scouting/multicast/enabled", "false")
        .expect("scouting");
    c.insert_json5("transport/link/tls/root_ca_certificate", &format!("{ca:?}"))
        .expect("ca");
    assert!(
        zenoh::open(c).wait().is_err(),
        "a peer without a client certificate got in"
    );
    // A certificate from another fleet's CA is refused too.
    let other = Fleet::provision(&tmp.path().join("other"), "r1");
    let mut c = zenoh::Config::from_file(other.party("r1").join("zenoh/robot.json5")).expect("file");
    c.insert_json5(
        "connect/endpoints",
        &format!(r#"["tls/127.0.0.1:{}"]"#, fleet.port),
    )
    .expect("endpoint");
    c.insert_json5("connect/timeout_ms", "3000").expect("timeout");
    c.insert_json5("connect/exit_on_failure", "true").expect("exit");
    assert!(zenoh::open(c).wait().is_err(), "another fleet's robot got in");
}

#[test]
fn a_robots_credentials_write_only_its_own_samples() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let fleet = Fleet::provision(tmp.path(), "r1,r2");
    let store = tmp.path().join("store.sqlite");
    let _trainer = start_trainer(&fleet, &store, tmp.path());
    let r1 = fleet.peer_as("r1");
    let r2 = fleet.peer_as("r2");
    // r2 listens where forged acks and weights for it would arrive; r1 tries to listen there too.
    let (r2_acks, _a) = counter(&r2, keys::ack("r2"));
    let (r2_weights, _w) = counter(&r2, keys::weights("r2"));
    // A second session of r1's (the first one's own puts would reach its own subscribers locally).
    let r1_ear = fleet.peer_as("r1");
    let (r1_spying, _s) = counter(&r1_ear, keys::weights("r2"));
    let (r1_acks, _b) = counter(&r1, keys::ack("r1"));
    std::thread::sleep(Duration::from_secs(1));

    // Allowed: r1's own samples are stored and acked (the channel works, so the refusals below mean
    // something).
    r1.put(
        keys::samples("r1"),
        encode(&sample_batch("r1", 1, 5, 50)).expect("encode"),
    )
    .wait()
    .expect("put");
    eventually(
        "r1's own samples were not stored",
        Duration::from_secs(10),
        || store_stats(&store, "r1")["count"] == 5,
    );
    eventually(
        "r1 got no ack for its own samples",
        Duration::from_secs(10),
        || r1_acks.load(Ordering::Relaxed) > 0,
    );

    // Forged with r1's credentials: r2's samples, an ack for r2 (which would make r2 drop its
    // spool), weights for r2.
    r1.put(
        keys::samples("r2"),
        encode(&sample_batch("r2", 1, 5, 50)).expect("encode"),
    )
    .wait()
    .expect("put");
    let ack = SampleAck {
        robot_id: "r2".into(),
        epoch: terrapn_protocol::examples::EXAMPLE_EPOCH,
        contiguous_seq: 1_000_000,
    };
    r1.put(keys::ack("r2"), encode(&ack).expect("encode"))
        .wait()
        .expect("put");
    let forged = std::fs::read(weights::good(tmp.path(), 9)).expect("weights");
    r1.put(keys::weights("r2"), forged).wait().expect("put");
    std::thread::sleep(Duration::from_secs(2));
    let r2_stored = store_stats(&store, "r2")["count"].as_u64().unwrap_or(0);
    assert_eq!(r2_stored, 0, "r1 stored samples as r2");
    assert_eq!(r2_acks.load(Ordering::Relaxed), 0, "a forged ack reached r2");
    assert_eq!(r2_weights.load(Ordering::Relaxed), 0, "forged weights reached r2");

    // The trainer's own credentials may publish weights: r2 gets them, r1 cannot listen in.
    publish_as_fleet_trainer(&fleet.dir, &weights::good(tmp.path(), 3), "r2");
    eventually(
        "the trainer's weights did not reach r2",
        Duration::from_secs(10),
        || r2_weights.load(Ordering::Relaxed) == 1,
    );
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(
        r1_spying.load(Ordering::Relaxed),
        0,
        "r1 listened in on r2's weights"
    );
}

#[test]
fn a_revoked_robot_is_shut_out_and_a_robot_added_later_gets_in() {
    let _light = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let fleet = Fleet::provision(tmp.path(), "r1,r2");
    let out = fleet.dir.display().to_string();
    // Added first, so that the revocation's own rewrite of the policy is what shuts r2 out.
    let added = json_command(
        "terrapn-trainer",
        &["add-robots", "--robots", "r3", "--out", &out],
    );
    assert_eq!(added["added"][0][0], "r3");
    let revoked = json_command("terrapn-trainer", &["revoke", "--robots", "r2", "--out", &out]);
    assert_eq!(revoked["revoked"][0], "r2");
    let store = tmp.path().join("store.sqlite");
    let _trainer = start_trainer(&fleet, &store, tmp.path());
    // r2's certificate still chains to the fleet's CA, so it connects; the policy gives it nothing.
    let peers: Vec<(&str, zenoh::Session)> = ["r1", "r2", "r3"]
        .into_iter()
        .map(|r| (r, fleet.peer_as(r)))
        .collect();
    let (r2_acks, _a) = counter(&peers[1].1, keys::ack("r2"));
    std::thread::sleep(Duration::from_secs(1));
    for (robot, peer) in &peers {
        peer.put(
            keys::samples(robot),
            encode(&sample_batch(robot, 1, 5, 50)).expect("encode"),
        )
        .wait()
        .expect("put");
    }
    for robot in ["r1", "r3"] {
        eventually(
            &format!("{robot}'s samples were not stored"),
            Duration::from_secs(10),
            || store_stats(&store, robot)["count"] == 5,
        );
    }
    std::thread::sleep(Duration::from_secs(2));
    let r2_stored = store_stats(&store, "r2")["count"].as_u64().unwrap_or(0);
    assert_eq!(r2_stored, 0, "the revoked robot's samples were stored");
    assert_eq!(r2_acks.load(Ordering::Relaxed), 0, "the revoked robot got an ack");
}
