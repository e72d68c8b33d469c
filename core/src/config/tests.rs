//! Every shipped config file loads; a broken one is reported with file, key, value and range.

use super::*;
use std::path::{Path, PathBuf};

fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")
}

/// A scratch copy of the shipped config folder, with `file` rewritten by `edit`.
fn broken_copy(file: &str, edit: impl Fn(String) -> String) -> tempfile::TempDir {
    let tmp = tempfile::tempdir().expect("temp dir");
    for entry in std::fs::read_dir(config_dir()).expect("config dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let name = path.file_name().expect("file name");
            std::fs::copy(&path, tmp.path().join(name)).expect("copy");
        }
    }
    let target = tmp.path().join(file);
    let text = std::fs::read_to_string(&target).expect("read");
    std::fs::write(&target, edit(text)).expect("write");
    tmp
}

/// The error of loading the shipped folder with `from` replaced by `to` in `file` (which must hold
/// `from`, or the test would check nothing).
fn refusal(file: &str, from: &str, to: &str) -> String {
    let tmp = broken_copy(file, |t| {
        assert!(t.contains(from), "{file} has no `{from}`");
        t.replace(from, to)
    });
    ConfigSet::load(tmp.path()).expect_err(to).to_string()
}

/// The shipped folder loaded with the lines of `file` that set `keys` removed: an older folder.
fn without_keys(file: &str, keys: &[&str]) -> ConfigSet {
    let tmp = broken_copy(file, |t| {
        t.lines()
            .filter(|l| !keys.iter().any(|k| l.starts_with(k)))
            .collect::<Vec<_>>()
            .join("\n")
    });
    ConfigSet::load(tmp.path()).unwrap_or_else(|e| panic!("without {keys:?}: {e}"))
}

#[test]
fn every_shipped_config_file_loads() {
    let set = ConfigSet::load(&config_dir()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(set.perception.patch_size, 50);
    assert_eq!((set.camera.width, set.camera.height), (640, 480));
    assert_eq!(set.navigation.s_num, 15);
    assert!((set.robot.v_max - 0.6).abs() < 1e-12);
    let mut worlds = vec![config_dir().join("worlds/training.toml")];
    for i in 1..=5 {
        worlds.push(config_dir().join(format!("scenarios/scenario-{i}.toml")));
    }
    for w in worlds {
        let world = WorldConfig::load(&w, &set.surfaces).unwrap_or_else(|e| panic!("{e}"));
        if w.to_string_lossy().contains("scenario") {
            assert!(world.goal.is_some(), "{} has no goal", w.display());
        }
    }
}

#[test]
fn the_papers_parameters_are_configured() {
    let set = ConfigSet::load(&config_dir()).unwrap_or_else(|e| panic!("{e}"));
    let n = &set.navigation;
    assert_eq!((n.alpha, n.beta, n.gamma, n.s_num), (2.4, 3.2, 0.1, 15));
    // δ departs from the paper's 50 (docs/navigation.md: with the path critic routing, δ = 50 let the
    // local term pin the oracle to a cheap strip it could not leave); it must still count.
    assert!(n.delta > 0.0);
    assert_eq!(set.perception.xi, 0.8);
}

/// Where we depart from the paper's Δt = 0.1 s: a trajectory at full speed must reach the ground
/// the camera sees, or `sur` would only ever see the out-of-image cost.
#[test]
fn trajectories_reach_the_ground_the_camera_sees() {
    let set = ConfigSet::load(&config_dir()).unwrap_or_else(|e| panic!("{e}"));
    let camera = crate::geometry::CameraModel::from_config(&set.camera);
    let (nearest, _) = camera
        .pixel_to_ground(
            f64::from(set.camera.width) / 2.0,
            f64::from(set.camera.height) - 1.0,
        )
        .expect("the bottom row sees ground");
    let horizon = set.robot.v_max * set.navigation.dt * f64::from(set.navigation.s_num);
    assert!(
        horizon > 2.0 * nearest,
        "a {horizon:.2} m horizon barely reaches the camera's view from {nearest:.2} m"
    );
}

#[test]
fn out_of_range_value_names_file_key_value_and_range() {
    let tmp = broken_copy("robot.toml", |t| t.replace("v_max = 0.6", "v_max = -1.5"));
    let err = ConfigSet::load(tmp.path()).expect_err("a negative speed limit must be refused");
    let msg = err.to_string();
    assert!(msg.contains("robot.toml"), "{msg}");
    assert!(msg.contains("`v_max`"), "{msg}");
    assert!(msg.contains("-1.5"), "{msg}");
    assert!(msg.contains("(0, 5]"), "{msg}");
}

#[test]
fn nan_is_refused() {
    let tmp = broken_copy("navigation.toml", |t| t.replace("alpha = 2.4", "alpha = nan"));
    let msg = ConfigSet::load(tmp.path()).expect_err("NaN").to_string();
    assert!(
        msg.contains("navigation.toml") && msg.contains("`alpha`") && msg.contains("NaN"),
        "{msg}"
    );
}

#[test]
fn misspelt_key_is_refused_with_its_name() {
    let tmp = broken_copy("camera.toml", |t| t.replace("fx = 460.0", "fxx = 460.0"));
    let msg = ConfigSet::load(tmp.path()).expect_err("unknown key").to_string();
    assert!(msg.contains("camera.toml") && msg.contains("fxx"), "{msg}");
}

#[test]
fn wrong_type_is_a_parse_error_not_a_panic() {
    let tmp = broken_copy("perception.toml", |t| {
        t.replace("patch_size = 50", "patch_size = \"fifty\"")
    });
    let msg = ConfigSet::load(tmp.path())
        .expect_err("string for an integer")
        .to_string();
    assert!(
        msg.contains("perception.toml") && msg.contains("patch_size"),
        "{msg}"
    );
}

#[test]
fn nested_key_is_named_with_its_path() {
    let tmp = broken_copy("surfaces.toml", |t| {
        t.replacen("traction = 1.0", "traction = 3.0", 1)
    });
    let msg = ConfigSet::load(tmp.path())
        .expect_err("traction above 1")
        .to_string();
    assert!(
        msg.contains("`surface[0].traction`") && msg.contains("(0, 1]"),
        "{msg}"
    );
}

#[test]
fn world_with_unknown_surface_is_refused() {
    let set = ConfigSet::load(&config_dir()).unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(config_dir().join("scenarios/scenario-2.toml")).expect("read");
    let tmp = tempfile::tempdir().expect("tmp");
    let file = tmp.path().join("scenario-2.toml");
    std::fs::write(&file, text.replace("surface = \"rocks\"", "surface = \"lava\"")).expect("write");
    let msg = WorldConfig::load(&file, &set.surfaces)
        .expect_err("unknown surface")
        .to_string();
    assert!(
        msg.contains("scenario-2.toml") && msg.contains("region[1].surface") && msg.contains("lava"),
        "{msg}"
    );
}

#[test]
fn missing_file_names_the_file() {
    let tmp = tempfile::tempdir().expect("tmp");
    let msg = ConfigSet::load(tmp.path()).expect_err("empty folder").to_string();
    assert!(msg.contains("robot.toml") && msg.contains("cannot read"), "{msg}");
}

#[test]
fn the_default_spool_lives_under_the_config_folder_not_the_working_directory() {
    let set = ConfigSet::load(&config_dir()).unwrap_or_else(|e| panic!("{e}"));
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .expect("repo");
    // The shipped state_dir is "../out", next to the config folder.
    assert_eq!(
        set.link.default_spool(&config_dir(), "-replay"),
        repo.join("config/../out/spool-husky1-replay")
    );
    let mut absolute = set.link.clone();
    absolute.state_dir = "/var/lib/terrapn".into();
    assert_eq!(
        absolute.default_spool(&config_dir(), ""),
        Path::new("/var/lib/terrapn/spool-husky1")
    );
}

#[test]
fn a_recovery_that_never_moves_is_refused_and_an_old_folder_without_one_loads() {
    let msg = refusal("navigation.toml", "backup_speed = 0.1 ", "backup_speed = 0.0 ");
    assert!(
        msg.contains("navigation.toml") && msg.contains("`recovery.backup_speed`") && msg.contains("(0, 2]"),
        "{msg}"
    );
    // A folder written before the table existed: the defaults, which back up after 6 s.
    let tmp = broken_copy("navigation.toml", |t| {
        let start = t.find("[recovery]").expect("the shipped file has the table");
        let end = t[start..].find("\n\n").map_or(t.len(), |e| start + e + 2);
        format!("{}{}", &t[..start], &t[end..])
    });
    let text = std::fs::read_to_string(tmp.path().join("navigation.toml")).expect("read");
    assert!(!text.contains("backup"), "{text}");
    let config = ConfigSet::load(tmp.path()).expect("loads without [recovery]");
    assert_eq!(config.navigation.recovery.no_progress_s, 6.0);
}

#[test]
fn a_weight_average_that_never_moves_or_a_balance_beyond_one_is_refused() {
    let msg = refusal(
        "trainer.toml",
        "weight_average_decay = 0.99 ",
        "weight_average_decay = 1.0 ",
    );
    assert!(
        msg.contains("trainer.toml") && msg.contains("`weight_average_decay`") && msg.contains("[0, 0.9999]"),
        "{msg}"
    );
    let msg = refusal(
        "trainer.toml",
        "velocity_balance = 1.0 ",
        "velocity_balance = 1.5 ",
    );
    assert!(
        msg.contains("trainer.toml") && msg.contains("`velocity_balance`") && msg.contains("[0, 1]"),
        "{msg}"
    );
}

#[test]
fn a_guard_wider_than_half_a_block_is_refused() {
    // A guard over half the block would leave the blocks between two held-out ones nothing to train.
    let msg = refusal(
        "trainer.toml",
        "validation_guard_s = 1.5 ",
        "validation_guard_s = 2.6 ",
    );
    assert!(
        msg.contains("trainer.toml") && msg.contains("`validation_guard_s`") && msg.contains("[0, 2.5]"),
        "{msg}"
    );
}

/// Keys added to trainer.toml after folders were provisioned: a folder without them loads with the
/// shipped values.
#[test]
fn an_old_trainer_folder_without_the_newer_keys_loads_with_the_shipped_values() {
    let config = without_keys(
        "trainer.toml",
        &[
            "weight_average_decay",
            "velocity_balance",
            "validation_block_s",
            "validation_guard_s",
            "novelty_radius_floor",
        ],
    );
    assert_eq!(config.trainer.weight_average_decay, 0.99);
    assert_eq!(config.trainer.velocity_balance, 1.0);
    assert_eq!(config.trainer.validation_block_s, 5.0);
    assert_eq!(config.trainer.validation_guard_s, 1.5);
    assert_eq!(config.trainer.novelty_radius_floor, 1.0);
}
