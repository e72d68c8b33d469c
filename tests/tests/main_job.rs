//! The main job end to end (quick trials, the full collection and training), with the robot reaching the trainer through the fault
//! proxy (latency and a short cut while it collects).

use std::time::Duration;
use terrapn_tests::harness::{self, addr, bin, free_port, serial, store_stats};
use terrapn_tests::proxy::Proxy;

#[test]
fn the_main_job_learns_over_a_faulty_link_and_reaches_scenario_1s_goal() {
    let _guard = serial();
    let out = tempfile::tempdir().expect("tmp");
    let port = free_port();
    let proxy = Proxy::start(addr(port)).expect("proxy");
    proxy.set_latency(30);
    let mut child = std::process::Command::new(bin("terrapn-onboard"))
        .args([
            "demo",
            "--quick",
            "--scenarios",
            "1",
            "--trials",
            "4",
            // The full job's collection and training (quick mode's 45 s of training is too little
            // for a reliable scenario-1 drive); the trials stay quick.
            "--collect-minutes",
            "6",
            "--train-after-s",
            "150",
        ])
        .args([
            "--trainer-port",
            &port.to_string(),
            "--connect",
            &proxy.endpoint(),
        ])
        .arg("--out")
        .arg(out.path())
        .current_dir(harness::repo_root())
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(out.path().join("demo.log")).expect("log"))
        .spawn()
        .expect("demo");
    // A 2 s cut while the robot collects: the spool holds the samples, the link resends.
    std::thread::sleep(Duration::from_secs(25));
    proxy.cut();
    std::thread::sleep(Duration::from_secs(2));
    proxy.restore();
    let status = child.wait().expect("demo exit");
    let log = std::fs::read_to_string(out.path().join("demo.log")).unwrap_or_default();
    assert!(status.success(), "demo failed:\n{log}");

    let stats = store_stats(&out.path().join("store.sqlite"), "husky1");
    assert!(
        stats["count"].as_u64() > Some(300),
        "samples did not arrive: {stats}\n{log}"
    );
    assert_eq!(stats["missing"], 0, "{stats}");
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("run.json")).expect("run.json"))
            .expect("json");
    assert!(
        run["weights_versions"].as_array().is_some_and(|v| !v.is_empty()),
        "no weights version reached the robot: {run}\n{log}"
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("results.json")).expect("results"))
            .expect("json");
    let terrapn = &results["1"]["terrapn"];
    assert!(
        terrapn["success_rate"].as_f64() > Some(0.0),
        "TerraPN never reached scenario 1's goal: {results}"
    );
    for file in [
        "report.md",
        "weights.tpn",
        "training-curve.png",
        "trajectories-scenario-1.png",
        "costmap-scenario-1.png",
    ] {
        assert!(out.path().join(file).exists(), "{file} missing");
    }
}
