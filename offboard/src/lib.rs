//! The trainer: link → store (SQLite) → trainer (burn) → weights → link.

pub mod serve;
pub mod store;

use std::path::Path;
use terrapn_core::config::ConfigSet;

/// Validate the config folder and the trainer's Zenoh session file.
pub fn check_config(config_dir: &Path) -> anyhow::Result<()> {
    ConfigSet::load(config_dir)?;
    let file = config_dir.join("zenoh/trainer.json5");
    zenoh::Config::from_file(&file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    println!("{}: trainer config valid", config_dir.display());
    Ok(())
}

/// A Zenoh config from a json5 file with an optional endpoint override at `key`.
pub fn zenoh_config(file: &Path, key: &str, endpoint: Option<&str>) -> anyhow::Result<zenoh::Config> {
    let mut config =
        zenoh::Config::from_file(file).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    if let Some(ep) = endpoint {
        config
            .insert_json5(key, &format!("[\"{ep}\"]"))
            .map_err(|e| anyhow::anyhow!("{key} = {ep}: {e}"))?;
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_config_is_valid_for_the_trainer() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        super::check_config(&dir).unwrap_or_else(|e| panic!("{e:#}"));
    }
}
