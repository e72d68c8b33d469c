//! Provisioning a fleet: fresh secrets, never the repository's. `provision` makes one CA, a
//! certificate and a weights signing key for the trainer, and a certificate per robot, and writes
//! one complete config folder per party (`<out>/trainer/`, `<out>/<robot>/`) to use as
//! `--config-dir`: secure Zenoh sessions (mutual TLS, the access-control policy at the trainer),
//! a `link.toml` that trusts only this trainer's key and names the robot. Private keys are 0600 and
//! never overwritten.
//!
//! - [`pki`]: the CA and the certificates (rcgen).
//! - [`acl`]: the Zenoh access-control policy.
//! - [`config_dirs`]: the config folder copies.
//! - [`record`]: `fleet.json`, what was made.
//! - [`amend`]: robots added to, or revoked from, a provisioned fleet.

pub mod acl;
pub mod amend;
pub mod config_dirs;
pub mod pki;
pub mod record;

use config_dirs::{copy_config, set_toml_line, CopyError};
use pki::{Credential, FleetCa, PkiError, TRAINER_CN};
use record::FleetRecord;
use serde_json::json;
use std::path::{Path, PathBuf};
use terrapn_protocol::keys::validate_robot_id;
use terrapn_protocol::WeightsSigner;

#[derive(Debug, thiserror::Error)]
pub enum ProvisionError {
    #[error("robot id `{0}`: {1}")]
    RobotId(String, String),
    #[error("--fleet `{0}`: {1}")]
    FleetId(String, String),
    #[error(
        "robot id `{0}` is given twice (or is `trainer`, `ca`, `router`): each robot needs its own folder"
    )]
    Duplicate(String),
    #[error("{0} exists and is not empty: provisioning never overwrites credentials")]
    NotEmpty(PathBuf),
    #[error(transparent)]
    Pki(#[from] PkiError),
    #[error(transparent)]
    Copy(#[from] CopyError),
    #[error("{path}: {reason}")]
    Record { path: PathBuf, reason: String },
    #[error("{0}: this fleet's CA key is not there (fleets provisioned before the key was kept cannot grow; provision a new one)")]
    NoCaKey(PathBuf),
    #[error("robot `{0}` is already in the fleet")]
    AlreadyAdmitted(String),
    #[error(
        "robot `{0}` was revoked: its old certificate carries that name, so the id is never issued again"
    )]
    Revoked(String),
    #[error("robot `{0}` is not in the fleet (admitted: {1})")]
    UnknownRobot(String, String),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The CA's certificate and key inside the fleet folder. The key stays on the operator's
/// workstation (0600, in no party's folder): it can mint any identity of the fleet.
pub const CA_CERT: &str = "ca/ca.pem";
pub const CA_KEY: &str = "ca/ca-key.pem";

/// Folder names of a fleet that are not robots.
const RESERVED: [&str; 3] = ["trainer", "ca", "router"];

pub struct FleetSpec {
    pub fleet: String,
    pub robots: Vec<String>,
    pub out: PathBuf,
    /// The config folder the copies start from.
    pub base_config: PathBuf,
    /// The trainer's host names and addresses, as robots will connect to it (its certificate's names).
    pub trainer_hosts: Vec<String>,
    /// The trainer's listen endpoint (a `tls/…` locator).
    pub listen: String,
    /// Where robots connect (a `tls/…` locator naming one of `trainer_hosts`).
    pub connect: String,
    /// A site router between robots and trainer: `<out>/router/` listens on `listen` (at
    /// `trainer_hosts`) and enforces the policy; the trainer is its client.
    pub router: bool,
}

/// What was written.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Provisioned {
    pub trainer_dir: PathBuf,
    pub robot_dirs: Vec<(String, PathBuf)>,
    pub trainer_public_key: String,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ProvisionError + '_ {
    move |source| ProvisionError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_public(path: &Path, text: &str) -> Result<(), ProvisionError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    terrapn_core::durable::write_atomic(path, text.as_bytes()).map_err(io(path))
}

fn write_private(path: &Path, text: &str) -> Result<(), ProvisionError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    terrapn_core::durable::write_secret(path, text.as_bytes()).map_err(io(path))
}

fn check_spec(spec: &FleetSpec) -> Result<(), ProvisionError> {
    // The fleet id is a key-expression-safe name, like a robot id (link.toml checks both alike).
    validate_robot_id(&spec.fleet).map_err(|e| ProvisionError::FleetId(spec.fleet.clone(), e.to_string()))?;
    let mut seen = std::collections::HashSet::from(RESERVED.map(String::from));
    for r in &spec.robots {
        validate_robot_id(r).map_err(|e| ProvisionError::RobotId(r.clone(), e.to_string()))?;
        if !seen.insert(r.clone()) {
            return Err(ProvisionError::Duplicate(r.clone()));
        }
    }
    let occupied = std::fs::read_dir(&spec.out).is_ok_and(|mut d| d.next().is_some());
    if occupied {
        return Err(ProvisionError::NotEmpty(spec.out.clone()));
    }
    std::fs::create_dir_all(&spec.out).map_err(io(&spec.out))
}

/// A party's TLS files in `<dir>/tls/`; returns (ca, cert, key) as absolute paths.
fn write_tls(dir: &Path, name: &str, ca_pem: &str, cred: &Credential) -> Result<[String; 3], ProvisionError> {
    let tls = dir.join("tls");
    let (ca, cert, key) = (
        tls.join("ca.pem"),
        tls.join(format!("{name}.pem")),
        tls.join(format!("{name}-key.pem")),
    );
    write_public(&ca, ca_pem)?;
    write_public(&cert, &cred.cert_pem)?;
    write_private(&key, &cred.key_pem)?;
    Ok([ca, cert, key].map(|p| p.display().to_string()))
}

/// A client session that authenticates with its certificate (mutual TLS) and keeps trying.
fn client_session(connect: &str, [ca, cert, key]: &[String; 3]) -> serde_json::Value {
    json!({
        "mode": "client",
        "connect": { "endpoints": [connect], "timeout_ms": -1, "exit_on_failure": false },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": { "tls": {
            "root_ca_certificate": ca,
            "connect_certificate": cert,
            "connect_private_key": key,
            "enable_mtls": true,
            "verify_name_on_connect": true,
        } } },
    })
}

fn write_session(
    dir: &Path,
    name: &str,
    session: &serde_json::Value,
    what: &str,
) -> Result<(), ProvisionError> {
    let text = format!(
        "// {what} Written by `terrapn-trainer provision`; paths are absolute.\n{}\n",
        serde_json::to_string_pretty(session).unwrap_or_default()
    );
    write_public(&dir.join("zenoh").join(name), &text)
}

/// The session that listens for the robots (mutual TLS, the policy): the trainer's own, or a site
/// router's with the trainer as its client; and the trainer's tools' client session.
fn write_listening_sessions(
    spec: &FleetSpec,
    out: &Path,
    ca: &FleetCa,
    trainer_dir: &Path,
    trainer_tls: &[String; 3],
) -> Result<(), ProvisionError> {
    let listener = |tls: &[String; 3]| {
        json!({
            "mode": "router",
            "listen": { "endpoints": [spec.listen] },
            "scouting": { "multicast": { "enabled": false } },
            "transport": { "link": { "tls": {
                "root_ca_certificate": tls[0],
                "listen_certificate": tls[1],
                "listen_private_key": tls[2],
                "enable_mtls": true,
            } } },
            "access_control": acl::access_control(&spec.robots),
        })
    };
    if spec.router {
        let router_dir = out.join("router");
        let tls = write_tls(
            &router_dir,
            "router",
            &ca.cert_pem,
            &ca.issue("router", &spec.trainer_hosts)?,
        )?;
        write_session(
            &router_dir,
            "router.json5",
            &listener(&tls),
            "The site router: mutual TLS, the fleet's access control.",
        )?;
        let trainer = client_session(&spec.connect, trainer_tls);
        write_session(
            trainer_dir,
            "trainer.json5",
            &trainer,
            "The trainer as a client of the site router, with its certificate.",
        )?;
    } else {
        let router = listener(trainer_tls);
        write_session(
            trainer_dir,
            "trainer.json5",
            &router,
            "The trainer's router: mutual TLS, the fleet's access control.",
        )?;
    }
    let tools = client_session(&spec.connect, trainer_tls);
    write_session(
        trainer_dir,
        "client.json5",
        &tools,
        "The trainer's tools (`publish`) as a client with the trainer's certificate.",
    )
}

/// Make the fleet's secrets and config folders.
pub fn provision(spec: &FleetSpec) -> Result<Provisioned, ProvisionError> {
    check_spec(spec)?;
    let out = spec.out.canonicalize().map_err(io(&spec.out))?;
    let ca = FleetCa::generate(&spec.fleet)?;
    write_public(&out.join(CA_CERT), &ca.cert_pem)?;
    write_private(&out.join(CA_KEY), &ca.key_pem())?;
    let signer = WeightsSigner::generate();
    let trusted = format!("[\"{}\"]", signer.public_hex());

    let trainer_dir = out.join("trainer");
    copy_config(&spec.base_config, &trainer_dir)?;
    let tls = write_tls(
        &trainer_dir,
        TRAINER_CN,
        &ca.cert_pem,
        &ca.issue(TRAINER_CN, &spec.trainer_hosts)?,
    )?;
    write_private(
        &trainer_dir.join("keys/trainer.key"),
        &format!(
            "# TerraPN weights signing key ({}). Keep it secret.\n{}\n",
            spec.fleet,
            signer.secret_hex()
        ),
    )?;
    let link = trainer_dir.join("link.toml");
    let fleet_id = format!("\"{}\"", spec.fleet);
    set_toml_line(&link, "fleet_id", Some(&fleet_id))?;
    set_toml_line(&link, "trusted_keys", Some(&trusted))?;
    set_toml_line(&link, "signing_key", Some("\"keys/trainer.key\""))?;
    write_listening_sessions(spec, &out, &ca, &trainer_dir, &tls)?;
    let mut robot_dirs = Vec::new();
    let fleet = RobotSetup {
        base_config: &spec.base_config,
        fleet_id: &spec.fleet,
        trainer_public_key: &signer.public_hex(),
        connect: &spec.connect,
    };
    for robot in &spec.robots {
        robot_dirs.push((robot.clone(), write_robot_dir(&out, robot, &ca, &fleet)?));
    }
    let record = FleetRecord {
        fleet: spec.fleet.clone(),
        listen: spec.listen.clone(),
        connect: spec.connect.clone(),
        trainer_hosts: spec.trainer_hosts.clone(),
        router: spec.router,
        trainer_public_key: signer.public_hex(),
        trainer_dir: trainer_dir.clone(),
        robots: robot_dirs.iter().cloned().collect(),
        revoked: Default::default(),
    };
    record.save(&out)?;
    Ok(Provisioned {
        trainer_dir,
        robot_dirs,
        trainer_public_key: signer.public_hex(),
    })
}

/// What every robot's folder takes from its fleet.
struct RobotSetup<'a> {
    base_config: &'a Path,
    fleet_id: &'a str,
    trainer_public_key: &'a str,
    connect: &'a str,
}

/// `<out>/<robot>/`: a copy of the base config naming the robot, trusting only the trainer's key,
/// with the robot's own certificate and its client session.
fn write_robot_dir(
    out: &Path,
    robot: &str,
    ca: &FleetCa,
    fleet: &RobotSetup,
) -> Result<PathBuf, ProvisionError> {
    let dir = out.join(robot);
    copy_config(fleet.base_config, &dir)?;
    let tls = write_tls(&dir, robot, &ca.cert_pem, &ca.issue(robot, &[])?)?;
    let link = dir.join("link.toml");
    set_toml_line(&link, "robot_id", Some(&format!("\"{robot}\"")))?;
    set_toml_line(&link, "fleet_id", Some(&format!("\"{}\"", fleet.fleet_id)))?;
    set_toml_line(&link, "state_dir", Some("\"state\""))?;
    set_toml_line(
        &link,
        "trusted_keys",
        Some(&format!("[\"{}\"]", fleet.trainer_public_key)),
    )?;
    set_toml_line(&link, "signing_key", None)?;
    write_session(
        &dir,
        "robot.json5",
        &client_session(fleet.connect, &tls),
        &format!("Robot `{robot}`'s link: mutual TLS with its own certificate."),
    )?;
    Ok(dir)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    pub(crate) fn spec(out: &Path, robots: &[&str]) -> FleetSpec {
        FleetSpec {
            fleet: "test".into(),
            robots: robots.iter().map(|r| r.to_string()).collect(),
            out: out.to_path_buf(),
            base_config: Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"),
            trainer_hosts: vec!["localhost".into(), "127.0.0.1".into()],
            listen: "tls/127.0.0.1:7448".into(),
            connect: "tls/localhost:7448".into(),
            router: false,
        }
    }

    #[test]
    fn each_party_gets_a_complete_config_with_owner_only_keys() {
        let tmp = tempfile::tempdir().expect("tmp");
        let out = tmp.path().join("fleet");
        let p = provision(&spec(&out, &["r1", "r2"])).expect("provision");
        let trainer = terrapn_core::config::ConfigSet::load(&p.trainer_dir).expect("trainer config");
        assert_eq!(trainer.link.trusted_keys, vec![p.trainer_public_key.clone()]);
        assert_eq!(trainer.link.fleet_id, "test");
        let key = trainer
            .link
            .signing_key_path(&p.trainer_dir)
            .expect("a signing key");
        let signer = WeightsSigner::from_file(&key).expect("the key loads");
        assert_eq!(signer.public_hex(), p.trainer_public_key);
        for (robot, dir) in &p.robot_dirs {
            let c = terrapn_core::config::ConfigSet::load(dir).expect("robot config");
            assert_eq!(&c.link.robot_id, robot);
            assert_eq!(
                c.link.fleet_id, "test",
                "the trainer's weights are for this fleet"
            );
            assert_eq!(c.link.trusted_keys, vec![p.trainer_public_key.clone()]);
            assert!(c.link.signing_key.is_none(), "robots hold no signing key");
            let session = dir.join("zenoh/robot.json5");
            crate::zenoh_config(&session, "connect/endpoints", None)
                .expect("zenoh takes the robot's session");
            let mode = |f: &Path| std::fs::metadata(f).expect("meta").permissions().mode() & 0o777;
            assert_eq!(mode(&dir.join(format!("tls/{robot}-key.pem"))), 0o600);
        }
        crate::zenoh_config(
            &p.trainer_dir.join("zenoh/trainer.json5"),
            "listen/endpoints",
            None,
        )
        .expect("zenoh takes the trainer's session");
        let mode = std::fs::metadata(&key).expect("meta").permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert!(
            !p.robot_dirs[0].1.join("keys").exists(),
            "no signing key on a robot"
        );
        let again = provision(&spec(&out, &["r3"])).expect_err("never over an existing fleet");
        assert!(matches!(again, ProvisionError::NotEmpty(_)), "{again}");
    }

    #[test]
    fn with_a_site_router_the_router_listens_and_the_trainer_is_its_client() {
        let tmp = tempfile::tempdir().expect("tmp");
        let mut sp = spec(&tmp.path().join("fleet"), &["r1"]);
        sp.router = true;
        let p = provision(&sp).expect("provision");
        let mode = |file: &Path| {
            let c = crate::zenoh_config(file, "connect/endpoints", None).expect("zenoh takes it");
            c.get_json("mode").expect("mode").trim_matches('"').to_string()
        };
        let router = tmp.path().join("fleet/router/zenoh/router.json5");
        assert_eq!(mode(&router), "router");
        let c = zenoh::Config::from_file(&router).expect("router file");
        assert!(c.get_json("access_control/enabled").expect("acl") == "true");
        assert_eq!(mode(&p.trainer_dir.join("zenoh/trainer.json5")), "client");
    }

    #[test]
    fn bad_or_repeated_robot_ids_are_refused() {
        let tmp = tempfile::tempdir().expect("tmp");
        assert!(matches!(
            provision(&spec(&tmp.path().join("a"), &["r1", "r1"])),
            Err(ProvisionError::Duplicate(_))
        ));
        assert!(matches!(
            provision(&spec(&tmp.path().join("b"), &["trainer"])),
            Err(ProvisionError::Duplicate(_))
        ));
        assert!(matches!(
            provision(&spec(&tmp.path().join("c"), &["r/1"])),
            Err(ProvisionError::RobotId(..))
        ));
    }
}
