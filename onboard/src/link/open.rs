//! Starting a robot's link from its config: the spool (resuming its seq numbering), the trusted
//! keys, the Zenoh session file and the link's timing, all from `link.toml`.

use super::spool::Spool;
use super::{Link, LinkOptions};
use std::path::{Path, PathBuf};
use std::time::Duration;
use terrapn_core::config::ConfigSet;
use terrapn_protocol::TrustedKeys;

/// Where a robot's link keeps things and whom it talks to.
pub struct LinkPaths {
    pub spool: PathBuf,
    /// Default `<spool>/weights.tpn`.
    pub weights_file: Option<PathBuf>,
    pub connect: Option<String>,
    /// Default `<config-dir>/zenoh/robot.json5`.
    pub zenoh_config: Option<PathBuf>,
    /// Accept a trusted key that is the repository's development key (tests, demos). Without it the
    /// link refuses to start: anyone can sign weights with that key, since its secret is public.
    pub allow_dev_key: bool,
}

/// A command's link to a trainer (`--connect`/`--trainer`): its spool (default `link.toml`'s state
/// folder, `spool-<robot><suffix>`), the endpoint, the session file. The weights it applies are
/// persisted in the spool; the robot's identity and keys come from the config.
pub struct TrainerLink<'a> {
    pub connect: &'a str,
    pub spool: Option<PathBuf>,
    /// Keeps two commands on one robot id from sharing a spool (e.g. `-replay`).
    pub spool_suffix: &'a str,
    pub zenoh_config: Option<PathBuf>,
    pub allow_dev_key: bool,
}

impl TrainerLink<'_> {
    pub fn start(&self, config: &ConfigSet, config_dir: &Path) -> anyhow::Result<Link> {
        let spool = self
            .spool
            .clone()
            .unwrap_or_else(|| config.link.default_spool(&config.dir, self.spool_suffix));
        let paths = LinkPaths {
            spool,
            weights_file: None,
            connect: Some(self.connect.to_string()),
            zenoh_config: self.zenoh_config.clone(),
            allow_dev_key: self.allow_dev_key,
        };
        start_link(config, config_dir, &paths, terrapn_protocol::PROTOCOL_VERSION)
    }
}

/// Open the spool (resuming its seq numbering) and start the link in the background.
pub fn start_link(
    config: &ConfigSet,
    config_dir: &Path,
    paths: &LinkPaths,
    protocol_version: u16,
) -> anyhow::Result<Link> {
    let l = &config.link;
    // Refused before anything is touched: a robot on the development key must not even open its spool.
    let trusted = TrustedKeys::from_hex(&l.trusted_keys)?;
    if trusted.trusts_dev_key() && !paths.allow_dev_key {
        anyhow::bail!(
            "{}: trusted_keys lists the DEVELOPMENT signing key, whose secret is in the repository, so \
             anyone could sign weights this robot would drive on. Provision the fleet \
             (`terrapn-trainer provision`) and use the robot's folder as --config-dir, or pass \
             --allow-dev-key (env TERRAPN_ALLOW_DEV_KEY=1) for a test or a demo",
            config_dir.join("link.toml").display()
        );
    }
    let spool_dir = &paths.spool;
    let spool = Spool::open(
        spool_dir,
        config.link.spool_max_samples,
        config.link.spool_max_bytes,
    )?;
    let (resumed, pending) = (spool.written(), spool.pending());
    let epoch = format!("{:016x}", spool.epoch());
    if resumed > 0 {
        tracing::info!(
            last_seq = resumed,
            pending,
            epoch,
            "resuming spool {}",
            spool_dir.display()
        );
    } else {
        tracing::info!(epoch, "spool {}", spool_dir.display());
    }
    if trusted.trusts_dev_key() {
        tracing::warn!(
            "link.toml trusts the DEVELOPMENT signing key, whose secret is in the repository: anyone \
             can sign weights this robot applies. For a real robot, make a key with \
             `terrapn-trainer keygen` and trust only its public key"
        );
    }
    Link::start(
        LinkOptions {
            robot_id: l.robot_id.clone(),
            fleet_id: l.fleet_id.clone(),
            zenoh_config: paths
                .zenoh_config
                .clone()
                .unwrap_or_else(|| config_dir.join("zenoh/robot.json5")),
            connect: paths.connect.clone(),
            trusted,
            weights_file: paths
                .weights_file
                .clone()
                .unwrap_or_else(|| spool_dir.join("weights.tpn")),
            batch_max: l.batch_max as usize,
            window: u64::from(l.batch_max) * u64::from(l.send_queue_batches),
            resend_after: Duration::from_secs_f64(l.resend_after_s),
            heartbeat_period: Duration::from_secs_f64(l.heartbeat_period_s),
            telemetry_period: Duration::from_secs_f64(1.0 / l.telemetry_hz),
            weights_query_period: Duration::from_secs_f64(l.weights_query_period_s),
            protocol_version,
        },
        spool,
    )
}
