//! The main job end to end, with the robot reaching the trainer through the fault proxy (latency and
//! a short cut while it collects).
//!
//! It checks the loop's contract, only what holds on every run: every labelled sample arrives
//! through the faulty link, weights versions reach the robot, the report has every file and field,
//! and the final weights fit the held-out samples better than the first version did. How often
//! TerraPN reaches a goal depends on how a few minutes of online training went: that is the main
//! job's table (a benchmark figure), never an assertion here.

use std::path::Path;
use std::time::Duration;
use terrapn_tests::harness::{self, addr, bin, free_port, json_command, serial, store_stats, Proc};
use terrapn_tests::proxy::Proxy;

/// Every figure `results.json` carries per scenario and method (`terrapn-eval eval`'s fields).
const RESULT_FIELDS: [&str; 10] = [
    "trials",
    "success_rate",
    "norm_traj_length",
    "vibration_cost",
    "mean_velocity",
    "mean_velocity_high_cost",
    "time_to_goal_s",
    "reached_goal_area_rate",
    "stuck",
    "collisions",
];

/// The final weights' held-out loss is at most this share of the first version's. The first
/// version is published at the first validation (25 optimiser steps), the last after several
/// hundred; weights that did not learn give a ratio near 1. The ratios measured over repeated runs
/// (0.37 with the quick job's 45 s of training after the collection) are in docs/main-job.md.
const MAX_LOSS_RATIO: f64 = 0.8;

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `terrapn-trainer eval --json` of one weights file on the demo's store.
/// The weights are signed with the demo's freshly provisioned key, which the trainer's provisioned
/// folder trusts (the repository's `config/` does not).
fn held_out_loss(out: &Path, weights: &Path) -> serde_json::Value {
    let store = out.join("store.sqlite").display().to_string();
    let (c, w) = (
        out.join("fleet/trainer").display().to_string(),
        weights.display().to_string(),
    );
    json_command(
        "terrapn-trainer",
        &[
            "--config-dir",
            &c,
            "eval",
            "--json",
            "--store",
            &store,
            "--weights",
            &w,
        ],
    )
}

fn run_demo(out: &Path) -> String {
    let port = free_port();
    let proxy = Proxy::start(addr(port)).expect("proxy");
    proxy.set_latency(30);
    let (stdout, stderr) = (out.join("demo.out"), out.join("demo.log"));
    let child = std::process::Command::new(bin("terrapn-eval"))
        // The quick job's collection and its 45 s of training after it, so the final weights are
        // several hundred steps past the first version; one trial of scenario 1 per method.
        .args(["demo", "--quick", "--scenarios", "1", "--trials", "1"])
        .args([
            "--trainer-port",
            &port.to_string(),
            "--connect",
            &proxy.tls_endpoint(),
        ])
        .arg("--out")
        .arg(out)
        .current_dir(harness::repo_root())
        .env("RUST_LOG", "warn")
        // Under `cargo test`, CARGO is set and the demo would run `cargo build` for its trainer
        // first; the test uses the trainer this test run built, so the cut lands during collection.
        .env_remove("CARGO")
        .stdout(std::fs::File::create(&stdout).expect("stdout"))
        .stderr(std::fs::File::create(&stderr).expect("log"))
        .spawn()
        .expect("demo");
    let mut demo = Proc {
        child,
        stdout,
        stderr,
    };
    // A 2 s cut while the robot collects: the spool holds the samples, the link resends.
    assert!(
        demo.wait_for_log("[demo] collecting", Duration::from_secs(300)),
        "the demo never started collecting:\n{}",
        demo.log_tail()
    );
    std::thread::sleep(Duration::from_secs(3));
    proxy.cut();
    std::thread::sleep(Duration::from_secs(2));
    proxy.restore();
    // The whole test took 102–107 s in two runs (2-core AMD EPYC); the bound only keeps a hung demo
    // from hanging the suite.
    let status = demo.wait(Duration::from_secs(1200));
    let log = demo.log();
    assert!(status.success(), "demo failed:\n{log}");
    log
}

#[test]
fn the_main_job_learns_over_a_faulty_link_and_writes_its_report() {
    let _guard = serial();
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path();
    let log = run_demo(out);

    // Every labelled sample arrived, once, through the cut.
    let run = read_json(&out.join("run.json"));
    let labelled = run["samples_labelled"].as_u64().expect("samples_labelled");
    assert!(labelled > 0, "nothing labelled: {run}");
    assert_eq!(run["unacked"], 0, "{run}\n{log}");
    let stats = store_stats(&out.join("store.sqlite"), "husky1");
    assert_eq!(stats["count"], labelled, "{stats}\n{run}");
    assert_eq!(stats["missing"], 0, "{stats}");
    assert_eq!(stats["duplicates"], 0, "{stats}");

    // Versions reached the robot, and it ran the last of them.
    let versions: Vec<u64> = run["weights_versions"]
        .as_array()
        .map(|v| v.iter().filter_map(|x| x.as_u64()).collect())
        .unwrap_or_default();
    assert!(
        !versions.is_empty(),
        "no weights version reached the robot: {run}\n{log}"
    );
    assert!(versions.windows(2).all(|w| w[0] < w[1]), "{versions:?}");
    let (first, last) = (
        run["first_weights_version"].as_u64().expect("first version"),
        run["final_weights_version"].as_u64().expect("final version"),
    );
    let robot_last = run["last_weights_version"].as_u64().expect("last version");
    assert_eq!(Some(&robot_last), versions.last(), "{run}");
    assert!(
        versions.contains(&last),
        "the shipped v{last} never reached the robot: {run}"
    );
    assert!(
        first < robot_last,
        "only one version reached the robot: {run}\n{log}"
    );
    // The job ships the kept version of lowest held-out loss: no kept version scores lower, by this
    // test's own eval of each kept file.
    let shipped_loss = held_out_loss(out, &out.join("weights.tpn"))["held_out_loss"]
        .as_f64()
        .expect("loss");
    let kept: Vec<_> = std::fs::read_dir(out.join("versions"))
        .expect("versions/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    assert!(!kept.is_empty(), "no version kept");
    for file in &kept {
        let figures = held_out_loss(out, file);
        let loss = figures["held_out_loss"].as_f64().expect("loss");
        assert!(
            shipped_loss <= loss + 1e-9,
            "v{} scores {loss} below the shipped v{last}'s {shipped_loss}",
            figures["weights_version"]
        );
    }

    // The learning helped: the final weights fit the held-out samples better than the first version.
    let before = held_out_loss(out, &out.join("weights-first.tpn"));
    let after = held_out_loss(out, &out.join("weights.tpn"));
    assert_eq!(before["weights_version"], first);
    assert_eq!(after["weights_version"], last);
    let (lb, la) = (
        before["held_out_loss"].as_f64().expect("loss"),
        after["held_out_loss"].as_f64().expect("loss"),
    );
    eprintln!(
        "held-out loss v{first} {lb:.4} → v{last} {la:.4} (ratio {:.3})",
        la / lb
    );
    assert!(
        la <= MAX_LOSS_RATIO * lb,
        "held-out loss v{first} {lb} → v{last} {la}: the final weights did not learn"
    );
    // The report's learned-cost figures are those of the final weights, as this test's own eval reads them.
    let learned = &run["learned_cost"];
    assert_eq!(learned["weights_version"], last, "{run}");
    let reported = learned["held_out_loss"]
        .as_f64()
        .expect("run.json learned_cost.held_out_loss");
    assert!((reported - la).abs() < 1e-9, "report {reported} vs eval {la}");
    // The unseen drive: the final weights, on every sample of a store of its own that the trainer
    // never stored (counted here by the store's own stats, not by the report).
    let unseen = &run["learned_cost_unseen_drive"];
    assert_eq!(unseen["weights_version"], last, "{run}\n{log}");
    let unseen_stats = store_stats(&out.join("unseen-drive/store.sqlite"), "husky1");
    assert!(unseen_stats["count"].as_u64().unwrap_or(0) > 0, "{unseen_stats}");
    assert_eq!(unseen["held_out_samples"], unseen_stats["count"], "{unseen}");
    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(report.contains("never trained on"), "{report}");

    // The report: every file, every method with every figure.
    let results = read_json(&out.join("results.json"));
    for method in ["terrapn", "dwa", "oracle"] {
        let r = &results["1"][method];
        for field in RESULT_FIELDS {
            assert!(
                r.get(field).is_some(),
                "results.json 1/{method} has no `{field}`: {results}"
            );
        }
        assert_eq!(r["trials"], 1, "{results}");
    }
    for file in [
        "report.md",
        "weights.tpn",
        "weights-first.tpn",
        "training-curve.png",
        "trajectories-scenario-1.png",
        "costmap-scenario-1.png",
    ] {
        assert!(out.join(file).exists(), "{file} missing");
    }
}
