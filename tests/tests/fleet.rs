//! A fleet through a site router, the way rmw_zenoh deploys: `terrapn-trainer router` enforces the
//! provisioned policy, the trainer and three simulated robots are its clients (mutual TLS, each with
//! its own certificate). One robot is SIGKILLed and the router restarted mid-run: the others go on,
//! every robot's samples are stored under its own id with none missing, and weights reach all.

use std::path::Path;
use std::time::Duration;
use terrapn_tests::harness::{
    free_port, provision_fleet, publish_as_fleet_trainer, serial, store_stats, weights, Proc,
};

const ROBOTS: [&str; 3] = ["r1", "r2", "r3"];

fn sleep(s: f64) {
    std::thread::sleep(Duration::from_secs_f64(s));
}

fn start_router(fleet: &Path, logs: &Path, tag: &str) -> Proc {
    let dir = fleet.join("router").display().to_string();
    let p = Proc::spawn("terrapn-trainer", &["--config-dir", &dir, "router"], logs, tag);
    assert!(
        p.wait_for_log("router listening", Duration::from_secs(20)),
        "router did not start:\n{}",
        p.log_tail()
    );
    p
}

fn robot(fleet: &Path, tmp: &Path, id: &str) -> Proc {
    let dir = fleet.join(id).display().to_string();
    let spool = tmp.join(format!("spool-{id}")).display().to_string();
    let args = [
        "--config-dir",
        &dir,
        "collect",
        "--minutes",
        "10",
        "--spool",
        &spool,
        "--drain-timeout",
        "60",
    ];
    Proc::spawn("terrapn-onboard", &args, tmp, id)
}

fn stored(store: &Path, robot: &str) -> u64 {
    store_stats(store, robot)["count"].as_u64().unwrap_or(0)
}

#[test]
fn three_robots_through_a_router_lose_nothing_when_one_dies_and_the_router_restarts() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let port = free_port();
    let fleet = provision_fleet(tmp.path(), &ROBOTS.join(","), port, true);
    let mut router = start_router(&fleet, tmp.path(), "router1");
    let store = tmp.path().join("store.sqlite");
    let trainer_dir = fleet.join("trainer").display().to_string();
    let store_arg = store.display().to_string();
    let trainer = Proc::spawn(
        "terrapn-trainer",
        &[
            "--config-dir",
            &trainer_dir,
            "serve",
            "--store",
            &store_arg,
            "--no-train",
        ],
        tmp.path(),
        "trainer",
    );
    assert!(
        trainer.wait_for_log("trainer listening", Duration::from_secs(20)),
        "{}",
        trainer.log_tail()
    );
    let mut robots: Vec<Proc> = ROBOTS.iter().map(|id| robot(&fleet, tmp.path(), id)).collect();
    // Weights signed with the fleet's key (the robots trust only it), published by the trainer's
    // tools through the router.
    let key = fleet.join("trainer/keys/trainer.key");
    let signer = terrapn_protocol::WeightsSigner::from_file(&key).expect("fleet key");
    let fleet_id = terrapn_core::config::ConfigSet::load(&fleet.join("trainer"))
        .expect("trainer config")
        .link
        .fleet_id;
    let body = terrapn_protocol::WeightsBody {
        fleet_id,
        ..weights::body(1)
    };
    let signed = signer.sign(&body).expect("sign");
    let file = tmp.path().join("fleet-v1.tpn");
    std::fs::write(&file, terrapn_protocol::encode(&signed).expect("encode")).expect("write");
    sleep(5.0);
    for id in ROBOTS {
        publish_as_fleet_trainer(&fleet, &file, id);
    }
    for (id, r) in ROBOTS.iter().zip(&robots) {
        assert!(
            r.wait_for_log("applied new weights version=1", Duration::from_secs(20)),
            "weights did not reach {id}:\n{}",
            r.log_tail()
        );
    }
    // r3 dies; then the router goes down and comes back on the same port.
    robots[2].kill();
    let r3_stored = stored(&store, "r3");
    let before_restart = [stored(&store, "r1"), stored(&store, "r2")];
    router.kill();
    sleep(2.0);
    let _router = start_router(&fleet, tmp.path(), "router2");
    sleep(8.0);
    for r in &mut robots[..2] {
        r.terminate();
    }
    for (id, r) in ROBOTS.iter().zip(robots.iter_mut()).take(2) {
        r.wait(Duration::from_secs(120));
        let summary = r.summary();
        assert_eq!(summary["unacked"], 0, "{id}: {summary}");
        let last = summary["last_seq"].as_u64().expect("last_seq");
        let s = store_stats(&store, id);
        assert_eq!(s["count"], last, "{id}: every seq stored once: {s}");
        assert_eq!(s["missing"], 0, "{id}: {s}");
        assert_eq!(s["duplicates"], 0, "{id}: {s}");
        // Under the robot's own spool epoch, and only that one.
        let epochs: Vec<&str> = s["epochs"]
            .as_array()
            .map(|a| a.iter().filter_map(|e| e["epoch"].as_str()).collect())
            .unwrap_or_default();
        assert_eq!(
            epochs,
            [summary["spool_epoch"].as_str().unwrap_or("?")],
            "{id}: {s}"
        );
    }
    let after = [stored(&store, "r1"), stored(&store, "r2")];
    assert!(
        after[0] > before_restart[0] && after[1] > before_restart[1],
        "the others stalled: {before_restart:?} → {after:?}"
    );
    // What r3 had stored (so acked) is still there, contiguous from 1.
    let s3 = store_stats(&store, "r3");
    assert!(r3_stored > 0, "r3 stored nothing before it died");
    assert!(s3["count"].as_u64().unwrap_or(0) >= r3_stored, "{s3}");
    assert_eq!(s3["missing"], 0, "{s3}");
    eprintln!("stored: r1 {} r2 {} r3 {}", after[0], after[1], s3["count"]);
}
