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

/// An error after the link has started (here the simulator's textures are missing) is printed and
/// the process exits. Before, the link's runtime waited on its session, still trying to reach a
/// trainer that was never started, and the robot hung without a word.
#[test]
fn a_collection_that_fails_after_the_link_started_exits_with_the_error() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let fleet = provision_fleet(tmp.path(), "husky9", free_port(), false);
    let surfaces = fleet.join("husky9").join("surfaces.toml");
    let text = std::fs::read_to_string(&surfaces).expect("surfaces.toml");
    let missing = tmp.path().join("no-such-textures");
    let (first, rest) = text.split_once("texture_dir").expect("a texture_dir key");
    let (_, after) = rest.split_once('\n').expect("a line after it");
    let broken = format!(
        "{first}texture_dir = {:?}\n{after}",
        missing.display().to_string()
    );
    std::fs::write(&surfaces, broken).expect("write surfaces.toml");
    let mut child = Command::new(bin("terrapn-onboard"))
        .arg("--config-dir")
        .arg(fleet.join("husky9"))
        .args(["collect", "--minutes", "0.5", "--drain-timeout", "0", "--spool"])
        .arg(tmp.path().join("spool"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run terrapn-onboard");
    // Read stderr as it comes: a child blocked on a full pipe would look hung.
    let mut pipe = child.stderr.take().expect("stderr piped");
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("collect still running 60 s after its textures were found missing");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let stderr = reader.join().unwrap_or_default();
    assert!(!status.success(), "collect without textures succeeded");
    assert!(
        stderr.contains("no-such-textures"),
        "the error does not name the missing folder:\n{stderr}"
    );
}
