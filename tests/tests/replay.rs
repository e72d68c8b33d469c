//! The robot's own binary on a recorded log, connected to a trainer: the runtime's first source
//! that is not the simulator streams what it labels and takes weights live, like a robot would.

use std::time::Duration;
use terrapn_tests::harness::{free_port, json_command, publish, serial, start_trainer, store_stats, weights};

const ROBOT: &str = "husky1";

#[test]
fn a_replayed_log_streams_its_samples_to_the_trainer_and_takes_live_weights() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let recorded_with = weights::good(dir, 1);
    let log = dir.join("run.mcap");
    // A simulated drive, recorded with its camera: 8 s is long enough for patches seen in the first
    // seconds to be driven over (about 1.1 m ahead) and labelled.
    json_command(
        "terrapn-eval",
        &[
            "run",
            "--scenario",
            "config/scenarios/scenario-1.toml",
            "--method",
            "terrapn",
            "--weights",
            &recorded_with.display().to_string(),
            "--time-limit",
            "8",
            "--record",
            &log.display().to_string(),
            "--json",
        ],
    );
    let port = free_port();
    let store = dir.join("store.sqlite");
    let _trainer = start_trainer(port, &store, dir, "trainer", &[]);
    // The trainer serves the latest weights it published to a robot that connects later.
    publish(port, &weights::good(dir, 2), ROBOT);
    let out = json_command(
        "terrapn-onboard",
        &[
            "replay",
            "--log",
            &log.display().to_string(),
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--spool",
            &dir.join("spool").display().to_string(),
            "--realtime",
            "--json",
        ],
    );
    let versions = &out["stats"]["model_versions"];
    assert!(
        versions.as_array().is_some_and(|v| v.iter().any(|x| x == 2)),
        "the trainer's weights (v2) were not taken live: {out}"
    );
    let written = out["samples_written"].as_u64().expect("samples_written");
    assert!(written > 0, "the replay labelled no sample: {out}");
    assert_eq!(out["samples_unacked"], 0, "{out}");
    // Acked means stored: every labelled sample is in the store once.
    std::thread::sleep(Duration::from_millis(200));
    let s = store_stats(&store, ROBOT);
    assert_eq!(s["count"], written, "every labelled sample stored once: {s}");
    assert_eq!(s["missing"], 0, "{s}");
    assert_eq!(s["duplicates"], 0, "{s}");
}
