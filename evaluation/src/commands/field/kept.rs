//! The weights each field trial started on, kept as files (`trial-weights/trial-NNN.tpn`), so that
//! a trial's version can be driven again offline (`terrapn-eval eval --weights FILE`).
//!
//! Why: the price the network gives untrained-looking ground can swing by 0.8 rad within two
//! publishes, and a field run's late failures came from versions in between that nothing kept
//! (`docs/training.md`, "A memory of felt slip"). The robot's own weights file is what is copied:
//! the link writes it before it swaps a version in, so the copy holds the version the trial starts
//! on, or one that arrived in the same instant; the copy's own version is inside it, signed.

use std::path::{Path, PathBuf};

/// The folder (in the field run's folder) the trials' weights are kept in.
pub const KEPT_DIR: &str = "trial-weights";
/// At most this many trials' weights are kept (about 0.4 MB each); later trials' are not, so a
/// long run's folder stays bounded.
pub const MAX_KEPT: usize = 100;

/// The file trial `index` (from 1) is kept as.
pub fn kept_file(out: &Path, index: usize) -> PathBuf {
    out.join(KEPT_DIR).join(format!("trial-{index:03}.tpn"))
}

/// Copy `weights` as trial `index`'s: the kept file, or `None` beyond [`MAX_KEPT`] or when the copy
/// fails (reported on stderr: keeping is a record, and never stops the run).
pub fn keep(weights: &Path, out: &Path, index: usize) -> Option<PathBuf> {
    if index == 0 || index > MAX_KEPT {
        return None;
    }
    let kept = kept_file(out, index);
    let copied = std::fs::create_dir_all(out.join(KEPT_DIR)).and_then(|()| std::fs::copy(weights, &kept));
    match copied {
        Ok(_) => Some(kept),
        Err(e) => {
            eprintln!(
                "[field] cannot keep trial {index}'s weights as {}: {e}",
                kept.display()
            );
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_trial_keeps_the_bytes_it_started_on_up_to_the_bound() {
        let dir = tempfile::tempdir().expect("tmp");
        let weights = dir.path().join("robot-weights.tpn");
        std::fs::write(&weights, b"version 7").expect("write");
        let first = keep(&weights, dir.path(), 1).expect("kept");
        assert_eq!(first, dir.path().join("trial-weights/trial-001.tpn"));
        // A later version replaces the robot's file; trial 1's copy keeps what it started on.
        std::fs::write(&weights, b"version 8").expect("write");
        let second = keep(&weights, dir.path(), 2).expect("kept");
        assert_eq!(std::fs::read(&first).expect("read"), b"version 7");
        assert_eq!(std::fs::read(&second).expect("read"), b"version 8");
        assert_eq!(keep(&weights, dir.path(), MAX_KEPT + 1), None);
        assert_eq!(keep(&weights, dir.path(), 0), None);
        assert_eq!(keep(&dir.path().join("missing.tpn"), dir.path(), 3), None);
    }
}
