use anyhow::Context;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};

/// Validate the whole config folder, so an operator finds a bad value before a field run.
pub fn run(config_dir: &Path) -> anyhow::Result<()> {
    let set = ConfigSet::load(config_dir)?;
    for world in super::shipped_worlds(config_dir) {
        WorldConfig::load(&world, &set.surfaces)?;
    }
    for name in ["robot.json5", "trainer.json5"] {
        let file = config_dir.join("zenoh").join(name);
        zenoh::Config::from_file(&file)
            .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))
            .context("zenoh config")?;
    }
    println!("{}: all config files valid", config_dir.display());
    Ok(())
}
