//! The link under an emulated network: both real binaries on localhost, through the fault proxy.
//!
//! Most of these tests wait (sleeps, timeouts, a robot at its real-time pace) and run beside one
//! another (`light`: 0.09–0.68 cores busy on average, each run alone, `/proc/stat`, 2-core AMD EPYC).
//! Two run alone (`serial`): the control loop's rate, which another robot could disturb, and the two
//! spools, whose two robots keep 1.3 cores busy.

use std::time::Duration;
use terrapn_tests::harness::{
    self, addr, free_port, light, publish, serial, start_trainer, store_stats, weights, Proc,
};
use terrapn_tests::proxy::Proxy;

const ROBOT: &str = "husky1";

/// Late cycles tolerated in the 240-cycle rate test (see there).
const MAX_LATE_CYCLES: u64 = 24;

fn sleep(s: f64) {
    std::thread::sleep(Duration::from_secs_f64(s));
}

fn collect(args: &[&str], logs: &std::path::Path, tag: &str) -> Proc {
    let mut all = vec!["collect"];
    all.extend_from_slice(args);
    Proc::spawn("terrapn-onboard", &all, logs, tag)
}

fn assert_exactly_once(store: &std::path::Path, last_seq: u64) {
    assert!(last_seq > 0, "the robot labelled no sample");
    let s = store_stats(store, ROBOT);
    assert_eq!(s["count"], last_seq, "every seq stored once: {s}");
    assert_eq!(s["min_seq"], 1, "{s}");
    assert_eq!(s["max_seq"], last_seq, "{s}");
    assert_eq!(s["missing"], 0, "{s}");
    assert_eq!(s["duplicates"], 0, "{s}");
}

#[test]
fn every_sample_arrives_exactly_once_through_an_outage_and_restarts_of_both_sides() {
    let _g = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let logs = tmp.path();
    let store = tmp.path().join("store.sqlite");
    let spool = tmp.path().join("spool").display().to_string();
    let port = free_port();
    let mut trainer = start_trainer(port, &store, logs, "trainer1", &[]);
    let proxy = Proxy::start(addr(port)).expect("proxy");
    proxy.set_latency(100);
    proxy.set_bandwidth(2_000_000);
    let ep = proxy.endpoint();
    let mut robot = collect(
        &[
            "--minutes",
            "10",
            "--connect",
            &ep,
            "--spool",
            &spool,
            "--drain-timeout",
            "60",
        ],
        logs,
        "robot1",
    );
    sleep(3.0);
    proxy.cut();
    sleep(1.0);
    // Published while the robot is cut off: it must arrive after the reconnect.
    publish(port, &weights::good(tmp.path(), 1), ROBOT);
    sleep(9.0);
    assert!(
        !robot.log().contains("applied new weights"),
        "weights cannot arrive during the outage"
    );
    proxy.restore();
    assert!(
        robot.wait_for_log("applied new weights version=1", Duration::from_secs(20)),
        "weights did not arrive after the reconnect:\n{}",
        robot.log_tail()
    );
    sleep(1.0);
    robot.kill(); // SIGKILL mid-run
    trainer.kill();
    sleep(1.0);
    let _trainer = start_trainer(port, &store, logs, "trainer2", &[]);
    let mut robot = collect(
        &[
            "--minutes",
            "0.3",
            "--connect",
            &ep,
            "--spool",
            &spool,
            "--drain-timeout",
            "60",
        ],
        logs,
        "robot2",
    );
    robot.wait(Duration::from_secs(120));
    let summary = robot.summary();
    assert_eq!(summary["unacked"], 0, "{summary}");
    assert!(
        robot.log().contains("loaded last good weights v1"),
        "last good weights persist across a restart"
    );
    let last = summary["last_seq"].as_u64().expect("last_seq");
    // The seqs continue across the SIGKILL: the first run's samples are part of the count. (How many
    // the first run labelled depends on how fast this machine simulates; that it labelled some does not.)
    let second = summary["samples_written"].as_u64().expect("samples_written");
    assert!(
        last > second,
        "the first run's samples are missing: last seq {last}, second run wrote {second}"
    );
    assert_exactly_once(&store, last);
}

#[test]
fn the_control_loop_keeps_its_rate_while_the_link_is_down() {
    let _g = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let store = tmp.path().join("store.sqlite");
    let port = free_port();
    let _trainer = start_trainer(port, &store, tmp.path(), "trainer", &[]);
    let proxy = Proxy::start(addr(port)).expect("proxy");
    proxy.set_latency(100);
    let spool = tmp.path().join("spool").display().to_string();
    let mut robot = collect(
        &[
            "--realtime",
            "--minutes",
            "0.4",
            "--connect",
            &proxy.endpoint(),
            "--spool",
            &spool,
            "--drain-timeout",
            "30",
        ],
        tmp.path(),
        "robot",
    );
    sleep(4.0);
    proxy.cut();
    sleep(10.0);
    proxy.restore();
    robot.wait(Duration::from_secs(90));
    let s = robot.summary();
    assert_eq!(s["cycles"], 240, "{s}");
    // A loop that waited on the link during the 10 s cut would start ~100 cycles late. Scheduling
    // noise on a busy 2-core machine makes a few late (a 300 ms stall: 2–3), so the bound sits far
    // from both: at most 10 % of the run. The worst cycle is reported in the summary, not asserted.
    assert!(
        s["late_cycles"].as_u64().expect("late") <= MAX_LATE_CYCLES,
        "cycles ran late during the outage: {s}"
    );
    assert_eq!(s["unacked"], 0, "{s}");
    assert_exactly_once(&store, s["last_seq"].as_u64().expect("last_seq"));
}

#[test]
fn bad_weights_are_rejected_and_the_robot_keeps_driving_on_its_model() {
    let _g = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let port = free_port();
    let _trainer = start_trainer(port, &dir.join("store.sqlite"), dir, "trainer", &[]);
    let ep = format!("tcp/127.0.0.1:{port}");
    let spool = dir.join("spool").display().to_string();
    // Long enough for every publication on a slow machine; stopped (SIGTERM) once the last one landed.
    let mut robot = collect(
        &[
            "--realtime",
            "--minutes",
            "3",
            "--connect",
            &ep,
            "--spool",
            &spool,
            "--drain-timeout",
            "10",
        ],
        dir,
        "robot",
    );
    sleep(2.0);
    publish(port, &weights::good(dir, 1), ROBOT);
    assert!(
        robot.wait_for_log("applied new weights version=1", Duration::from_secs(30)),
        "{}",
        robot.log_tail()
    );
    publish(port, &weights::unknown_key(dir, 2), ROBOT);
    publish(port, &weights::wrong_hash(dir, 3), ROBOT);
    publish(port, &weights::nan(dir, 4), ROBOT);
    publish(port, &weights::other_architecture(dir, 5), ROBOT);
    // Authentic, newer, but not for this robot or no longer valid.
    publish(port, &weights::other_fleet(dir, 2), ROBOT);
    publish(port, &weights::expired(dir, 3), ROBOT);
    publish(port, &weights::for_robot(dir, 4, "another-robot"), ROBOT);
    sleep(1.0);
    publish(port, &weights::good(dir, 6), ROBOT);
    assert!(
        robot.wait_for_log("applied new weights version=6", Duration::from_secs(30)),
        "{}",
        robot.log_tail()
    );
    sleep(2.0); // ~20 cycles on v6
    robot.terminate();
    let status = robot.wait(Duration::from_secs(60));
    assert!(status.success(), "{}", robot.log_tail());
    let s = robot.summary();
    assert_eq!(s["interrupted"], true, "{s}");
    assert_eq!(s["weights_applied"], serde_json::json!([1, 6]), "{s}");
    let rejected = &s["weights_rejected"];
    for reason in [
        "untrusted_key",
        "hash_mismatch",
        "non_finite",
        "architecture_mismatch",
        "wrong_fleet",
        "expired",
        "wrong_target",
    ] {
        assert_eq!(rejected[reason], 1, "{reason} in {rejected}");
    }
    // The loop ran on through the seven rejections: it drove on v1 and then on v6.
    assert_eq!(s["model_versions_seen"], serde_json::json!([1, 6]), "{s}");
    // A robot that starts late gets the latest good weights by asking.
    let late_spool = dir.join("late-spool").display().to_string();
    let mut late = collect(
        &[
            "--minutes",
            "0.2",
            "--realtime",
            "--connect",
            &ep,
            "--spool",
            &late_spool,
            "--drain-timeout",
            "5",
        ],
        dir,
        "late",
    );
    late.wait(Duration::from_secs(60));
    assert_eq!(
        late.summary()["weights_applied"],
        serde_json::json!([6]),
        "{}",
        late.log_tail()
    );
    // The first robot restarts on its spool: an older version, validly signed (a replay), is
    // refused, and it drives on the v6 it persisted.
    let mut again = collect(
        &[
            "--minutes",
            "0.3",
            "--realtime",
            "--connect",
            &ep,
            "--spool",
            &spool,
            "--drain-timeout",
            "5",
        ],
        dir,
        "restarted",
    );
    assert!(
        again.wait_for_log("loaded last good weights v6", Duration::from_secs(20)),
        "{}",
        again.log_tail()
    );
    sleep(3.0); // connected and subscribed (localhost)
    publish(port, &weights::good(dir, 5), ROBOT);
    again.wait(Duration::from_secs(60));
    let s = again.summary();
    assert!(
        s["weights_rejected"]["older"].as_u64().unwrap_or(0) >= 1,
        "the replayed v5 was not refused as older: {s}"
    );
    // v6 from its own disk at start, never v5.
    assert_eq!(s["weights_applied"], serde_json::json!([6]), "{s}");
    assert_eq!(s["model_versions_seen"], serde_json::json!([6]), "{s}");
}

#[test]
fn peers_on_different_protocol_versions_refuse_each_other_clearly() {
    let _g = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let store = tmp.path().join("store.sqlite");
    let port = free_port();
    let trainer = start_trainer(port, &store, tmp.path(), "trainer", &[]);
    let ep = format!("tcp/127.0.0.1:{port}");
    let spool = tmp.path().join("spool").display().to_string();
    let other_version = (terrapn_protocol::PROTOCOL_VERSION + 1).to_string();
    let mut robot = collect(
        &[
            "--minutes",
            "0.2",
            "--realtime",
            "--connect",
            &ep,
            "--spool",
            &spool,
            "--drain-timeout",
            "2",
            "--protocol-version",
            &other_version,
        ],
        tmp.path(),
        "robot",
    );
    robot.wait(Duration::from_secs(40));
    let s = robot.summary();
    assert_eq!(s["acked_seq"], 0, "nothing may be accepted across versions: {s}");
    assert!(s["unacked"].as_u64().expect("unacked") > 0);
    let ours = terrapn_protocol::PROTOCOL_VERSION;
    assert!(
        trainer.log().contains(&format!(
            "from robot `husky1`: peer speaks protocol version {other_version}, this side speaks {ours}"
        )),
        "{}",
        trainer.log_tail()
    );
    assert!(
        robot.log().contains(&format!(
            "peer speaks protocol version {ours}, this side speaks {other_version}"
        )),
        "{}",
        robot.log_tail()
    );
    assert_eq!(store_stats(&store, ROBOT), serde_json::Value::Null);
}

#[test]
fn tls_with_user_password_authentication_carries_samples_and_refuses_a_wrong_password() {
    let _g = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let store = tmp.path().join("store.sqlite");
    let port = free_port();
    let listen = format!("tls/localhost:{port}");
    let trainer = Proc::spawn(
        "terrapn-trainer",
        &[
            "serve",
            "--zenoh-config",
            "fixtures/dev-secrets/trainer-secure.json5",
            "--listen",
            &listen,
            "--store",
            &store.display().to_string(),
        ],
        tmp.path(),
        "trainer",
    );
    assert!(
        trainer.wait_for_log("trainer listening", Duration::from_secs(20)),
        "{}",
        trainer.log_tail()
    );
    let spool = tmp.path().join("spool").display().to_string();
    let mut robot = collect(
        &[
            "--zenoh-config",
            "fixtures/dev-secrets/robot-secure.json5",
            "--connect",
            &listen,
            "--minutes",
            "0.5",
            "--spool",
            &spool,
            "--drain-timeout",
            "20",
        ],
        tmp.path(),
        "robot",
    );
    robot.wait(Duration::from_secs(60));
    let s = robot.summary();
    assert_eq!(s["unacked"], 0, "{s}\n{}", robot.log_tail());
    assert_exactly_once(&store, s["last_seq"].as_u64().expect("last_seq"));

    let wrong = tmp.path().join("robot-wrong-password.json5");
    let text = std::fs::read_to_string(harness::repo_root().join("fixtures/dev-secrets/robot-secure.json5"))
        .expect("read");
    std::fs::write(&wrong, text.replace("dev-password", "not-the-password")).expect("write");
    let spool2 = tmp.path().join("spool2").display().to_string();
    let mut intruder = collect(
        &[
            "--zenoh-config",
            &wrong.display().to_string(),
            "--connect",
            &listen,
            "--minutes",
            "0.5",
            "--spool",
            &spool2,
            "--drain-timeout",
            "3",
            "--robot-id",
            "intruder",
        ],
        tmp.path(),
        "intruder",
    );
    intruder.wait(Duration::from_secs(40));
    assert_eq!(
        intruder.summary()["acked_seq"],
        0,
        "a wrong password must not get samples in"
    );
    assert_eq!(store_stats(&store, "intruder"), serde_json::Value::Null);
}

#[test]
fn sigterm_stops_the_run_drains_the_spool_and_reports() {
    let _g = light();
    let tmp = tempfile::tempdir().expect("tmp");
    let store = tmp.path().join("store.sqlite");
    let port = free_port();
    let _trainer = start_trainer(port, &store, tmp.path(), "trainer", &[]);
    let ep = format!("tcp/127.0.0.1:{port}");
    let spool = tmp.path().join("spool").display().to_string();
    let mut robot = collect(
        &[
            "--realtime",
            "--minutes",
            "5",
            "--connect",
            &ep,
            "--spool",
            &spool,
        ],
        tmp.path(),
        "robot",
    );
    sleep(15.0);
    robot.terminate();
    let status = robot.wait(Duration::from_secs(40));
    assert!(status.success(), "{}", robot.log_tail());
    let s = robot.summary();
    assert_eq!(s["interrupted"], true, "{s}");
    assert!(s["cycles"].as_u64().expect("cycles") < 250, "stopped early: {s}");
    assert_eq!(s["unacked"], 0, "{s}");
    assert!(
        robot.log().contains("0 samples remain unacked"),
        "{}",
        robot.log_tail()
    );
    assert_exactly_once(&store, s["last_seq"].as_u64().expect("last_seq"));
}

#[test]
fn two_spools_with_one_robot_id_lose_nothing() {
    let _g = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let logs = tmp.path();
    let store = tmp.path().join("store.sqlite");
    let port = free_port();
    let _trainer = start_trainer(port, &store, logs, "trainer", &[]);
    let ep = format!("tcp/127.0.0.1:{port}");
    // Two robots configured with one id (a copied config), or one robot whose spool was replaced:
    // both number their samples from seq 1, at the same time, and each hears the other's acks.
    let spools = ["spool-a", "spool-b"].map(|s| tmp.path().join(s).display().to_string());
    let mut robots: Vec<Proc> = spools
        .iter()
        .enumerate()
        .map(|(i, spool)| {
            collect(
                &[
                    "--minutes",
                    "0.3",
                    "--connect",
                    &ep,
                    "--spool",
                    spool,
                    "--drain-timeout",
                    "60",
                ],
                logs,
                &format!("robot{i}"),
            )
        })
        .collect();
    let summaries: Vec<serde_json::Value> = robots
        .iter_mut()
        .map(|r| {
            r.wait(Duration::from_secs(180));
            r.summary()
        })
        .collect();
    let mut written: Vec<(String, u64)> = Vec::new();
    for s in &summaries {
        assert_eq!(s["unacked"], 0, "{s}");
        let n = s["samples_written"].as_u64().expect("samples_written");
        assert!(n > 0, "a robot labelled nothing: {s}");
        assert_eq!(s["last_seq"], n, "each spool numbers from 1: {s}");
        written.push((s["spool_epoch"].as_str().expect("epoch").to_string(), n));
    }
    assert_ne!(written[0].0, written[1].0, "two spools drew one epoch");
    let stats = store_stats(&store, ROBOT);
    let total: u64 = written.iter().map(|(_, n)| n).sum();
    assert_eq!(
        stats["count"], total,
        "every sample of both spools stored: {stats}"
    );
    assert_eq!(stats["missing"], 0, "{stats}");
    assert_eq!(stats["duplicates"], 0, "{stats}");
    let mut stored: Vec<(String, u64)> = stats["epochs"]
        .as_array()
        .expect("epochs")
        .iter()
        .map(|e| {
            (
                e["epoch"].as_str().unwrap_or("").to_string(),
                e["count"].as_u64().unwrap_or(0),
            )
        })
        .collect();
    stored.sort();
    written.sort();
    assert_eq!(
        stored, written,
        "each spool's samples under its own epoch: {stats}"
    );
}
