//! A provisioned config folder is self-contained: the robot collects with it from any working
//! directory. The world it drives in is the folder's own `worlds/training.toml`, not a path relative
//! to where the command was started (which, before, failed outside the repository with
//! "config/worlds/training.toml: cannot read").

use std::process::Command;
use terrapn_tests::harness::{bin, free_port, provision_fleet, serial};

#[test]
fn a_provisioned_robot_collects_from_any_working_directory() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let fleet = provision_fleet(tmp.path(), "husky9", free_port(), false);
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).expect("working directory");
    let samples = tmp.path().join("samples.cbor");
    let out = Command::new(bin("terrapn-onboard"))
        .current_dir(&elsewhere)
        .arg("--config-dir")
        .arg(fleet.join("husky9"))
        .args(["collect", "--minutes", "0.5", "--drain-timeout", "0", "--spool"])
        .arg(tmp.path().join("spool"))
        .arg("--samples-file")
        .arg(&samples)
        .output()
        .expect("run terrapn-onboard");
    assert!(
        out.status.success(),
        "collect from {} failed:\n{}",
        elsewhere.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let written = std::fs::metadata(&samples).map(|m| m.len()).unwrap_or(0);
    assert!(written > 0, "30 simulated seconds labelled no sample");
}
