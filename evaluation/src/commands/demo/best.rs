//! Which version the job ships: every version that reached the robot is kept as it arrived
//! (`versions/`), and after training each is scored on the final store's held-out split
//! (`terrapn-trainer eval`); the lowest held-out loss ships as `weights.tpn`.
//!
//! Why not the last version: the trainer holds back a candidate only against the version it
//! published, on the validation blocks it had at that moment, and those grow while the robot
//! collects. The last version before SIGTERM can be a noisy one (the main job's history:
//! docs/main-job.md). One split, fixed after the collection, ranks them all alike.

use super::trainer;
use anyhow::Context;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// At most this many arrivals are kept: a job sees 10–25; beyond, later arrivals are not kept (and
/// cannot ship), so a long job's folder stays bounded.
pub const MAX_KEPT_VERSIONS: usize = 64;

/// The folder (in the report folder) the arrived versions are kept in.
pub const VERSIONS_DIR: &str = "versions";

/// The file an arrival is kept as.
pub fn kept_file(out: &Path, arrival: usize) -> PathBuf {
    out.join(VERSIONS_DIR).join(format!("arrival-{arrival:03}.tpn"))
}

/// One kept version, scored.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct VersionScore {
    pub version: u64,
    pub held_out_loss: f64,
    pub file: PathBuf,
}

/// The index of the version to ship: the lowest finite held-out loss, the later version on a tie;
/// `None` when none has a finite loss.
pub fn best_of(scores: &[VersionScore]) -> Option<usize> {
    scores
        .iter()
        .enumerate()
        .filter(|(_, s)| s.held_out_loss.is_finite())
        .min_by(|(_, a), (_, b)| {
            a.held_out_loss
                .total_cmp(&b.held_out_loss)
                .then(b.version.cmp(&a.version))
        })
        .map(|(i, _)| i)
}

/// Score every kept version on `store`'s held-out split (one per version number), verified with the
/// keys of `robot_dir`. A version whose eval fails is reported and skipped.
pub fn score_versions(robot_dir: &Path, store: &Path, out: &Path) -> anyhow::Result<Vec<VersionScore>> {
    let dir = out.join(VERSIONS_DIR);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "tpn"))
        .collect();
    files.sort();
    let mut scores: Vec<VersionScore> = Vec::new();
    for (i, file) in files.iter().enumerate() {
        eprintln!(
            "[demo] scoring kept version {} of {} on the held-out split ...",
            i + 1,
            files.len()
        );
        let figures = match trainer::eval_figures(robot_dir, store, file, false) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("[demo] {}: {e:#}", file.display());
                continue;
            }
        };
        let (Some(version), Some(loss)) = (
            figures["weights_version"].as_u64(),
            figures["held_out_loss"].as_f64(),
        ) else {
            continue;
        };
        if scores.iter().all(|s| s.version != version) {
            scores.push(VersionScore {
                version,
                held_out_loss: loss,
                file: file.clone(),
            });
        }
    }
    scores.sort_by_key(|s| s.version);
    Ok(scores)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(version: u64, loss: f64) -> VersionScore {
        VersionScore {
            version,
            held_out_loss: loss,
            file: PathBuf::from(format!("v{version}")),
        }
    }

    #[test]
    fn the_lowest_held_out_loss_ships_not_the_last_version() {
        // v3 is best; v5 (the last) is worse; a NaN never wins.
        let scores = [score(1, 0.9), score(3, 0.41), score(4, f64::NAN), score(5, 0.47)];
        assert_eq!(best_of(&scores), Some(1));
        // A tie goes to the later version.
        assert_eq!(best_of(&[score(1, 0.4), score(2, 0.4)]), Some(1));
        assert_eq!(best_of(&[score(1, f64::NAN)]), None);
        assert_eq!(best_of(&[]), None);
    }
}
