//! The trainer: link → store (SQLite) → trainer (burn) → weights → link.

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

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_config_is_valid_for_the_trainer() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        super::check_config(&dir).unwrap_or_else(|e| panic!("{e:#}"));
    }
}
