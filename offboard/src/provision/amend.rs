//! Changing a provisioned fleet without re-provisioning it: robots added (certificates from the
//! fleet's kept CA, folders like the first ones) and robots revoked.
//!
//! Zenoh's TLS checks no revocation list, so a revoked robot's certificate still completes the
//! handshake; what shuts it out is the access-control policy, which then has no rule for its name
//! (default deny: it can neither put nor subscribe anything). Its id is never issued again, since
//! its old certificate carries that name. Both changes rewrite the policy in the session that
//! enforces it; the trainer (or the site router) applies it when restarted.

use super::pki::FleetCa;
use super::record::FleetRecord;
use super::{acl, io, write_robot_dir, ProvisionError, RobotSetup, CA_CERT, CA_KEY, RESERVED};
use std::path::{Path, PathBuf};
use terrapn_protocol::keys::validate_robot_id;

/// Issue credentials and config folders for `robots` in the fleet at `out`, and let them in.
pub fn add_robots(
    out: &Path,
    base_config: &Path,
    robots: &[String],
) -> Result<Vec<(String, PathBuf)>, ProvisionError> {
    let mut record = FleetRecord::load(out)?;
    let mut seen = std::collections::HashSet::new();
    for robot in robots {
        if !seen.insert(robot) {
            return Err(ProvisionError::Duplicate(robot.clone()));
        }
        validate_robot_id(robot).map_err(|e| ProvisionError::RobotId(robot.clone(), e.to_string()))?;
        if record.revoked.contains(robot) {
            return Err(ProvisionError::Revoked(robot.clone()));
        }
        if record.robots.contains_key(robot) || RESERVED.contains(&robot.as_str()) {
            return Err(ProvisionError::AlreadyAdmitted(robot.clone()));
        }
        let dir = out.join(robot);
        if dir.exists() {
            return Err(ProvisionError::NotEmpty(dir));
        }
    }
    let ca = load_ca(out, &record.fleet)?;
    let setup = RobotSetup {
        base_config,
        fleet_id: &record.fleet,
        trainer_public_key: &record.trainer_public_key,
        connect: &record.connect,
    };
    let mut added = Vec::new();
    for robot in robots {
        let dir = write_robot_dir(out, robot, &ca, &setup)?;
        record.robots.insert(robot.clone(), dir.clone());
        added.push((robot.clone(), dir));
    }
    write_policy(out, &record)?;
    record.save(out)?;
    Ok(added)
}

/// Shut `robots` out of the fleet at `out` for good.
pub fn revoke(out: &Path, robots: &[String]) -> Result<(), ProvisionError> {
    let mut record = FleetRecord::load(out)?;
    for robot in robots {
        if record.robots.remove(robot).is_none() && !record.revoked.contains(robot) {
            return Err(ProvisionError::UnknownRobot(
                robot.clone(),
                record.admitted().join(", "),
            ));
        }
        record.revoked.insert(robot.clone());
    }
    write_policy(out, &record)?;
    record.save(out)
}

fn load_ca(out: &Path, fleet: &str) -> Result<FleetCa, ProvisionError> {
    let key_path = out.join(CA_KEY);
    if !key_path.exists() {
        return Err(ProvisionError::NoCaKey(key_path));
    }
    let key = std::fs::read_to_string(&key_path).map_err(io(&key_path))?;
    let cert_path = out.join(CA_CERT);
    let cert = std::fs::read_to_string(&cert_path).map_err(io(&cert_path))?;
    Ok(FleetCa::load(fleet, cert, &key)?)
}

/// Replace the `access_control` block of the enforcing session with one for the admitted robots.
/// The file is the JSON `provision` wrote (its `//` comment lines are kept).
fn write_policy(out: &Path, record: &FleetRecord) -> Result<(), ProvisionError> {
    let path = record.policy_session(out);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    let (comments, body): (Vec<&str>, Vec<&str>) =
        text.lines().partition(|l| l.trim_start().starts_with("//"));
    let mut session: serde_json::Value =
        serde_json::from_str(&body.join("\n")).map_err(|e| ProvisionError::Record {
            path: path.clone(),
            reason: format!("{e}: not the session `provision` wrote; set its access_control by hand"),
        })?;
    session["access_control"] = acl::access_control(&record.admitted());
    let pretty = serde_json::to_string_pretty(&session).unwrap_or_default();
    let text = format!("{}\n{pretty}\n", comments.join("\n"));
    terrapn_core::durable::write_atomic(&path, text.as_bytes()).map_err(io(&path))
}

#[cfg(test)]
mod tests {
    use super::super::tests::spec;
    use super::super::{provision, CA_KEY};
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    /// The robots named by the subjects of the policy in the enforcing session, read back through
    /// Zenoh's own config parser.
    fn policy_robots(out: &Path, record: &FleetRecord) -> Vec<String> {
        let c = zenoh::Config::from_file(record.policy_session(out)).expect("zenoh takes the session");
        let subjects: serde_json::Value =
            serde_json::from_str(&c.get_json("access_control/subjects").expect("subjects")).expect("json");
        let mut names: Vec<String> = subjects
            .as_array()
            .expect("array")
            .iter()
            .filter_map(|s| s["cert_common_names"][0].as_str())
            .filter(|n| *n != "trainer")
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_robot_added_later_gets_a_folder_like_the_first_ones_and_a_revoked_one_is_shut_out() {
        let tmp = tempfile::tempdir().expect("tmp");
        let out = tmp.path().join("fleet");
        let sp = spec(&out, &["r1", "r2"]);
        provision(&sp).expect("provision");
        let out = out.canonicalize().expect("abs");
        let ca_key = out.join(CA_KEY);
        let mode = std::fs::metadata(&ca_key).expect("ca key").permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "the CA key is owner-only");

        let added = add_robots(&out, &sp.base_config, &["r3".into()]).expect("add r3");
        assert_eq!(added.len(), 1);
        let r3 = terrapn_core::config::ConfigSet::load(&added[0].1).expect("r3's config");
        let r1 = terrapn_core::config::ConfigSet::load(&out.join("r1")).expect("r1's config");
        assert_eq!(r3.link.robot_id, "r3");
        assert_eq!(r3.link.fleet_id, r1.link.fleet_id);
        assert_eq!(
            r3.link.trusted_keys, r1.link.trusted_keys,
            "r3 trusts the same trainer"
        );
        let record = FleetRecord::load(&out).expect("record");
        assert_eq!(policy_robots(&out, &record), ["r1", "r2", "r3"]);

        revoke(&out, &["r2".into()]).expect("revoke r2");
        let record = FleetRecord::load(&out).expect("record");
        assert_eq!(policy_robots(&out, &record), ["r1", "r3"]);
        let again = add_robots(&out, &sp.base_config, &["r2".into()]).expect_err("r2 is revoked");
        assert!(matches!(again, ProvisionError::Revoked(_)), "{again}");
        let twice = add_robots(&out, &sp.base_config, &["r1".into()]).expect_err("r1 is in");
        assert!(matches!(twice, ProvisionError::AlreadyAdmitted(_)), "{twice}");
        let repeated = add_robots(&out, &sp.base_config, &["r5".into(), "r5".into()]).expect_err("r5 twice");
        assert!(matches!(repeated, ProvisionError::Duplicate(_)), "{repeated}");
        assert!(!out.join("r5").exists(), "nothing written for a refused request");
        let unknown = revoke(&out, &["r9".into()]).expect_err("no r9");
        assert!(matches!(unknown, ProvisionError::UnknownRobot(..)), "{unknown}");

        std::fs::remove_file(&ca_key).expect("rm");
        let keyless = add_robots(&out, &sp.base_config, &["r4".into()]).expect_err("no CA key");
        assert!(matches!(keyless, ProvisionError::NoCaKey(_)), "{keyless}");
    }
}
