//! `DIR/fleet.json`: what `provision` made, so that later changes to the fleet (a robot added, a
//! robot revoked) can rewrite the policy and issue credentials that match the first ones.

use super::ProvisionError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The file's name inside the fleet folder.
pub const FILE: &str = "fleet.json";

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FleetRecord {
    pub fleet: String,
    pub listen: String,
    pub connect: String,
    pub trainer_hosts: Vec<String>,
    pub router: bool,
    pub trainer_public_key: String,
    pub trainer_dir: PathBuf,
    /// The robots the policy lets in, with their config folders.
    pub robots: BTreeMap<String, PathBuf>,
    /// Robots shut out for good: their certificates still chain to the CA (Zenoh checks no
    /// revocation list), so the policy is what keeps them out, and their ids are never reissued.
    #[serde(default)]
    pub revoked: BTreeSet<String>,
}

impl FleetRecord {
    pub fn load(out: &Path) -> Result<Self, ProvisionError> {
        let path = out.join(FILE);
        let text = std::fs::read_to_string(&path).map_err(|source| ProvisionError::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| ProvisionError::Record {
            path,
            reason: format!("{e} (a fleet folder written by `terrapn-trainer provision` of this version)"),
        })
    }

    pub fn save(&self, out: &Path) -> Result<(), ProvisionError> {
        let path = out.join(FILE);
        let text = serde_json::to_string_pretty(self).map_err(|e| ProvisionError::Record {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        terrapn_core::durable::write_atomic(&path, format!("{text}\n").as_bytes())
            .map_err(|source| ProvisionError::Io { path, source })
    }

    /// The session file that enforces the policy: the site router's, or the trainer's own.
    pub fn policy_session(&self, out: &Path) -> PathBuf {
        if self.router {
            out.join("router/zenoh/router.json5")
        } else {
            self.trainer_dir.join("zenoh/trainer.json5")
        }
    }

    /// The robots the policy lets in, in a stable order.
    pub fn admitted(&self) -> Vec<String> {
        self.robots.keys().cloned().collect()
    }
}
