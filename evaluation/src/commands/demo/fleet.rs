//! The main job's link, secure by default: at start it provisions a fresh one-robot fleet into
//! `<out>/fleet/` (`terrapn-trainer provision`: a CA, certificates, the trainer's signing key,
//! mutual TLS and the access-control policy), so no secret of the repository signs the weights the
//! robot drives on, and the secure configuration is what every main-job run tests. `--plain-link`
//! keeps the old plain-TCP link on the development key, as an explicit option.

use super::trainer::trainer_binary;
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::Command;
use terrapn_core::config::ConfigSet;
use terrapn_onboard::link::{start_link, Link, LinkPaths};

/// The robot's last good weights in a job's (or field run's) folder.
pub const ROBOT_WEIGHTS: &str = "robot-weights.tpn";

pub struct LinkSetup {
    /// `--config-dir` of the trainer process.
    pub trainer_dir: PathBuf,
    /// The config folder the robot's link starts from (its identity, trusted key, session).
    pub robot_dir: PathBuf,
    pub listen: String,
    pub connect: String,
    /// Mutual TLS with fresh credentials (`false`: plain TCP and the development key).
    pub secure: bool,
    /// The trainer's `--signing-key`: the development key on a plain link (`config/` names none); a
    /// provisioned trainer folder names its own.
    pub signing_key: Option<PathBuf>,
}

impl LinkSetup {
    /// The robot's side of the link, connecting to `connect`: its identity from the robot's config
    /// folder, its spool (`out/spool`) and last good weights (`out/robot-weights.tpn`, loaded at
    /// start when present) in `out`.
    pub fn start_robot_link(&self, out: &Path, connect: &str) -> anyhow::Result<(ConfigSet, Link)> {
        let robot = ConfigSet::load(&self.robot_dir)?;
        let link = start_link(
            &robot,
            &self.robot_dir,
            &LinkPaths {
                spool: out.join("spool"),
                weights_file: Some(out.join(ROBOT_WEIGHTS)),
                connect: Some(connect.to_string()),
                zenoh_config: None,
                allow_dev_key: !self.secure,
            },
            terrapn_protocol::PROTOCOL_VERSION,
        )?;
        Ok((robot, link))
    }

    /// Plain TCP, signed with the development key, which is a test fixture of the repository
    /// (`fixtures/dev-secrets/`, beside the config folder), never part of a config folder.
    pub fn plain(config_dir: &Path, port: u16) -> anyhow::Result<Self> {
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let dev_key = config_dir.join("../fixtures/dev-secrets/dev-trainer.key");
        if !dev_key.exists() {
            anyhow::bail!(
                "--plain-link signs with the development key, {}: not found (it is in the repository's \
                 fixtures/dev-secrets/); without --plain-link the job provisions its own fleet",
                dev_key.display()
            );
        }
        Ok(Self {
            trainer_dir: config_dir.to_path_buf(),
            robot_dir: config_dir.to_path_buf(),
            listen: endpoint.clone(),
            connect: endpoint,
            secure: false,
            signing_key: Some(dev_key),
        })
    }

    /// Provision `<out>/fleet/` afresh for `robot`, the trainer on 127.0.0.1:`port`.
    pub fn provision(config_dir: &Path, out: &Path, robot: &str, port: u16) -> anyhow::Result<Self> {
        let fleet = out.join("fleet");
        if fleet.exists() {
            std::fs::remove_dir_all(&fleet)
                .with_context(|| format!("removing the old {}", fleet.display()))?;
        }
        let (listen, connect) = (format!("tls/127.0.0.1:{port}"), format!("tls/127.0.0.1:{port}"));
        let output = Command::new(trainer_binary()?)
            .arg("--config-dir")
            .arg(config_dir)
            .args([
                "provision",
                "--fleet",
                "demo",
                "--robots",
                robot,
                "--listen",
                &listen,
                "--connect",
                &connect,
            ])
            .arg("--out")
            .arg(&fleet)
            .output()
            .context("running terrapn-trainer provision")?;
        if !output.status.success() {
            anyhow::bail!(
                "provisioning the demo's fleet: {}",
                String::from_utf8_lossy(&output.stderr).trim()
            );
        }
        eprintln!(
            "[demo] link: mutual TLS with fresh credentials and access control ({})",
            fleet.display()
        );
        Ok(Self {
            trainer_dir: fleet.join("trainer"),
            robot_dir: fleet.join(robot),
            listen,
            connect,
            secure: true,
            signing_key: None,
        })
    }
}
