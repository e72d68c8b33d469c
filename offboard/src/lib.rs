//! The trainer: link → store (SQLite) → trainer (burn) → weights → link; and the fleet's
//! provisioning (certificates, keys, config folders, access control).

pub mod provision;
pub mod router;
pub mod serve;
pub mod store;
pub mod training;

use std::path::Path;
use terrapn_core::config::ConfigSet;

/// Validate the config folder and the trainer's Zenoh session file.
pub fn check_config(config_dir: &Path) -> anyhow::Result<()> {
    ConfigSet::load(config_dir)?;
    zenoh_config(&config_dir.join("zenoh/trainer.json5"), "listen/endpoints", None)?;
    println!("{}: trainer config valid", config_dir.display());
    Ok(())
}

pub use terrapn_protocol::session::zenoh_config;

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_config_is_valid_for_the_trainer() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        super::check_config(&dir).unwrap_or_else(|e| panic!("{e:#}"));
    }
}
