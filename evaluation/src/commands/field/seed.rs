//! The field phase starts where a main job ended: its store and checkpoint are copied into the
//! field's folder (the job's folder is left as it was, so the same job can seed several field runs),
//! the job's shipped weights become the robot's last good weights, and the link uses the job's fleet
//! (or, for a `--plain-link` job, the development key).

use super::super::demo::fleet::LinkSetup;
pub use super::super::demo::fleet::ROBOT_WEIGHTS;
use super::super::demo::trainer;
use anyhow::Context;
use std::path::Path;
use terrapn_core::config::ConfigSet;

/// Copy the job's state into `out` and set up the link: the trainer resumes from the job's
/// checkpoint and store, the robot starts on `weights` (default: the job's `weights.tpn`).
pub fn from_job(
    config_dir: &Path,
    job: &Path,
    weights: Option<&Path>,
    out: &Path,
) -> anyhow::Result<LinkSetup> {
    let store = job.join("store.sqlite");
    if !store.is_file() {
        anyhow::bail!(
            "{}: no store.sqlite: --from takes a main job's folder (`terrapn-eval demo --out DIR`)",
            job.display()
        );
    }
    let weights = weights.map_or_else(|| job.join("weights.tpn"), Path::to_path_buf);
    if !weights.is_file() {
        anyhow::bail!("{}: no such weights file (--weights)", weights.display());
    }
    clear_stale(out);
    for suffix in ["", "-wal", "-shm"] {
        let from = job.join(format!("store.sqlite{suffix}"));
        if from.is_file() {
            std::fs::copy(&from, out.join(format!("store.sqlite{suffix}")))
                .with_context(|| format!("copying {}", from.display()))?;
        }
    }
    let checkpoint = job.join("checkpoint");
    if checkpoint.is_dir() {
        copy_dir(&checkpoint, &out.join("checkpoint"))?;
    } else {
        eprintln!(
            "[field] {} has no checkpoint: the trainer starts a new network on the job's store",
            job.display()
        );
    }
    // The robot's last good weights: loaded when its link starts, replaced as versions arrive.
    std::fs::copy(&weights, out.join(ROBOT_WEIGHTS))
        .with_context(|| format!("copying {}", weights.display()))?;
    link_setup(config_dir, job)
}

/// The job's fleet (mutual TLS, the key that signed its weights) on a free port; the development
/// key for a job run with `--plain-link` (it has no `fleet/`).
fn link_setup(config_dir: &Path, job: &Path) -> anyhow::Result<LinkSetup> {
    let port = trainer::free_port()?;
    let fleet = job.join("fleet");
    if !fleet.is_dir() {
        return LinkSetup::plain(config_dir, port);
    }
    let robot_id = ConfigSet::load(config_dir)?.link.robot_id;
    let robot_dir = fleet.join(&robot_id);
    if !robot_dir.is_dir() {
        anyhow::bail!(
            "{}: the job's fleet has no robot `{robot_id}` (link.toml: robot_id)",
            robot_dir.display()
        );
    }
    let endpoint = format!("tls/127.0.0.1:{port}");
    Ok(LinkSetup {
        trainer_dir: fleet.join("trainer"),
        robot_dir,
        listen: endpoint.clone(),
        connect: endpoint,
        secure: true,
        signing_key: None,
    })
}

/// A previous field run's files must not leak in (its higher weights mark would refuse the job's).
fn clear_stale(out: &Path) {
    for stale in [
        "store.sqlite",
        "store.sqlite-wal",
        "store.sqlite-shm",
        ROBOT_WEIGHTS,
        "robot-weights.tpn.version",
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    for stale in ["checkpoint", "spool", super::kept::KEPT_DIR] {
        let _ = std::fs::remove_dir_all(out.join(stale));
    }
}

/// A folder of plain files and folders, copied.
fn copy_dir(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target)
                .with_context(|| format!("copying {}", entry.path().display()))?;
        }
    }
    Ok(())
}
