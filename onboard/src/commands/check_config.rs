use anyhow::Context;
use std::path::Path;
use terrapn_core::config::{ConfigSet, Ros2Config, WorldConfig};

/// Validate the whole config folder, so an operator finds a bad value before a field run.
pub fn run(config_dir: &Path) -> anyhow::Result<()> {
    let set = ConfigSet::load(config_dir)?;
    for world in terrapn_core::config::ConfigSet::shipped_worlds(config_dir) {
        WorldConfig::load(&world, &set.surfaces)?;
    }
    Ros2Config::load(config_dir)?;
    for name in ["robot.json5", "trainer.json5", "ros2.json5"] {
        let file = config_dir.join("zenoh").join(name);
        terrapn_protocol::session::zenoh_config(&file, "connect/endpoints", None).context("zenoh config")?;
    }
    println!("{}: all config files valid", config_dir.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_shipped_file_including_zenoh_sessions_is_valid() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        super::run(&dir).unwrap_or_else(|e| panic!("{e:#}"));
    }

    #[test]
    fn a_broken_zenoh_file_is_an_error_naming_it() {
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let tmp = tempfile::tempdir().expect("tmp");
        let copy = |rel: &str| {
            let to = tmp.path().join(rel);
            std::fs::create_dir_all(to.parent().expect("parent")).expect("mkdir");
            std::fs::copy(src.join(rel), to).expect("copy");
        };
        for f in [
            "robot.toml",
            "link.toml",
            "labels.toml",
            "camera.toml",
            "sensors.toml",
            "surfaces.toml",
            "navigation.toml",
            "perception.toml",
            "trainer.toml",
            "sim.toml",
            "ros2.toml",
            "worlds/training.toml",
            "zenoh/trainer.json5",
            "zenoh/ros2.json5",
        ] {
            copy(f);
        }
        for i in 1..=5 {
            copy(&format!("scenarios/scenario-{i}.toml"));
        }
        std::fs::write(tmp.path().join("zenoh/robot.json5"), "{ mode: \"clinet\" }").expect("write");
        // Textures are resolved relative to the config folder; this check does not render.
        let err = super::run(tmp.path()).expect_err("a misspelt mode must be refused");
        assert!(format!("{err:#}").contains("robot.json5"), "{err:#}");
    }
}
