use super::{Check, ConfigError, Validate};
use serde::Deserialize;

/// `link.toml`: the robot ↔ trainer link over Zenoh.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// This robot's id (a key-expression chunk: A–Z, a–z, 0–9, '-', '_').
    pub robot_id: String,
    /// The fleet: the trainer stamps it into the weights it signs, a robot refuses weights of any
    /// other (same characters as `robot_id`).
    pub fleet_id: String,
    /// Public keys (hex) whose weights the robot accepts.
    pub trusted_keys: Vec<String>,
    /// The trainer's signing key file, relative to the config folder. Only the trainer has one: a
    /// robot's config (`terrapn-trainer provision`) leaves it out.
    #[serde(default)]
    pub signing_key: Option<String>,
    /// Where the robot keeps its state by default (spool, last good weights, the weights high-water
    /// mark): relative to the config folder, or absolute. Never the working directory, so a robot
    /// started from another folder still finds its spool and its anti-rollback mark.
    pub state_dir: String,
    /// Spool bounds: when either is reached, the oldest unacked sample is dropped (and counted).
    pub spool_max_samples: u64,
    pub spool_max_bytes: u64,
    /// Samples per message.
    pub batch_max: u32,
    /// Resend everything unacked when no ack has advanced for this long (s).
    pub resend_after_s: f64,
    pub heartbeat_period_s: f64,
    pub telemetry_hz: f64,
    /// How often the robot asks for the latest weights, besides listening for live ones (s).
    pub weights_query_period_s: f64,
    /// In-flight window, in batches: at most this many sent-but-unacked batches on the wire.
    pub send_queue_batches: u32,
}

impl LinkConfig {
    /// The default spool folder of this robot (`<state_dir>/spool-<robot_id><suffix>`).
    pub fn default_spool(&self, config_dir: &std::path::Path, suffix: &str) -> std::path::PathBuf {
        let dir = config_dir
            .canonicalize()
            .unwrap_or_else(|_| config_dir.to_path_buf());
        dir.join(&self.state_dir)
            .join(format!("spool-{}{suffix}", self.robot_id))
    }

    /// The signing key file, for the trainer's commands.
    pub fn signing_key_path(&self, config_dir: &std::path::Path) -> Result<std::path::PathBuf, ConfigError> {
        match &self.signing_key {
            Some(key) => Ok(config_dir.join(key)),
            None => Err(Check::new(&config_dir.join("link.toml")).fail(
                "signing_key",
                "(absent)",
                "the trainer's signing key file (this folder looks like a robot's)",
            )),
        }
    }
}

impl Validate for LinkConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        let id_ok = |id: &str| {
            !id.is_empty()
                && id.len() <= 64
                && id
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
        };
        let rule = "1–64 characters of A–Z, a–z, 0–9, '-', '_'";
        c.rule("robot_id", &self.robot_id, id_ok(&self.robot_id), rule)?;
        c.rule("fleet_id", &self.fleet_id, id_ok(&self.fleet_id), rule)?;
        for (i, k) in self.trusted_keys.iter().enumerate() {
            let ok = k.len() == 64 && k.chars().all(|ch| ch.is_ascii_hexdigit());
            c.rule(
                &format!("trusted_keys[{i}]"),
                k,
                ok,
                "64 hex digits (an ed25519 public key)",
            )?;
        }
        c.rule(
            "state_dir",
            &self.state_dir,
            !self.state_dir.is_empty(),
            "a folder path",
        )?;
        if let Some(key) = &self.signing_key {
            c.rule("signing_key", key, !key.is_empty(), "a key file path")?;
        }
        c.int_range(
            "spool_max_samples",
            self.spool_max_samples as i64,
            16,
            100_000_000,
        )?;
        c.int_range("spool_max_bytes", self.spool_max_bytes as i64, 1 << 20, 1 << 40)?;
        c.int_range("batch_max", self.batch_max.into(), 1, 1024)?;
        c.range_open_low("resend_after_s", self.resend_after_s, 0.0, 600.0)?;
        c.range_open_low("heartbeat_period_s", self.heartbeat_period_s, 0.0, 60.0)?;
        c.range_open_low("telemetry_hz", self.telemetry_hz, 0.0, 100.0)?;
        c.range_open_low("weights_query_period_s", self.weights_query_period_s, 0.0, 3600.0)?;
        c.int_range("send_queue_batches", self.send_queue_batches.into(), 1, 10_000)
    }
}
