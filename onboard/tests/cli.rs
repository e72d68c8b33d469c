//! The real binary reports bad configuration clearly and exits non-zero.

use std::process::Command;

#[test]
fn a_missing_config_folder_is_named_in_the_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_terrapn-onboard"))
        .args(["--config-dir", "/nonexistent/terrapn", "check-config"])
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/terrapn/robot.toml") && err.contains("cannot read"),
        "{err}"
    );
}

/// The shipped config trusts the development key, whose secret is in the repository: a robot's
/// link refuses to start on it unless told, and says how to fix it.
#[test]
fn a_link_on_the_development_key_needs_allow_dev_key() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tmp = tempfile::tempdir().expect("tmp");
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_terrapn-onboard"))
            .current_dir(&root)
            .env_remove("TERRAPN_ALLOW_DEV_KEY")
            .args(["replay", "--log", "fixtures/ros2/dwa-scenario-3.mcap", "--json"])
            .args(["--connect", "tcp/127.0.0.1:1", "--spool"])
            .arg(tmp.path().join("spool"))
            .args(extra)
            .output()
            .expect("run")
    };
    let refused = run(&[]);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("DEVELOPMENT") && err.contains("--allow-dev-key"),
        "{err}"
    );
    let allowed = run(&["--allow-dev-key"]);
    assert!(
        allowed.status.success(),
        "{}",
        String::from_utf8_lossy(&allowed.stderr)
    );
}
