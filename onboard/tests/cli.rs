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
