//! The layouts benchmark's journal, `runs.jsonl`: every run appended as it ends, so a thousand
//! layouts killed after an hour keep what they drove, and `terrapn-eval layouts --resume` drives only
//! what is missing.
//!
//! The first line is a [`JournalKey`]: the settings the runs belong to. A resume with another seed,
//! time limit, weights file, config, surface textures or crate version refuses, naming the setting,
//! rather than mix runs of two experiments in one table. Each further line is one run; a failed run keeps its path, for the
//! failure's picture, and a successful one does not (a thousand paths would be tens of megabytes).
//! A line cut short by a kill is dropped on reading and counted, never a panic.

use super::runs::LayoutRun;
use crate::metrics::PathPoint;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use terrapn_core::config::ConfigSet;

/// What a journal's runs depend on besides the layout and the method. Not covered: a rebuilt binary
/// whose planner changed, since the build carries no commit; resume with the binary that began.
/// The weights are part of the key even for oracle and DWA runs, which ignore them: adding terrapn
/// to a journal begun without `--weights` starts over.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JournalKey {
    /// Layouts are drawn from this seed, and each trial runs with it.
    pub seed: u64,
    /// `--time-limit`; `None`: each layout's own limit from its straight line.
    pub time_limit_s: Option<f64>,
    /// SHA-256 of TerraPN's weights file, when one is given.
    pub weights_sha256: Option<String>,
    /// SHA-256 of the loaded config (every file `ConfigSet` reads, as parsed; the folder's path left out).
    pub config_sha256: String,
    /// SHA-256 of every surface's texture files (names and bytes): what TerraPN's camera sees.
    pub textures_sha256: String,
    /// The evaluation crate's version, the nearest thing to the build the binary carries.
    pub evaluation_version: String,
}

impl JournalKey {
    /// The key of a benchmark of `config` at `seed`, reading the weights file and the textures.
    pub fn new(
        config: &ConfigSet,
        seed: u64,
        time_limit_s: Option<f64>,
        weights: Option<&Path>,
    ) -> Result<Self, JournalError> {
        let weights_sha256 = weights
            .map(|p| {
                std::fs::read(p)
                    .map(|bytes| hex(&Sha256::digest(bytes)))
                    .map_err(|e| JournalError::Io(p.to_path_buf(), e))
            })
            .transpose()?;
        let parsed = format!(
            "{:?}",
            ConfigSet {
                dir: PathBuf::new(),
                ..config.clone()
            }
        );
        Ok(Self {
            seed,
            time_limit_s,
            weights_sha256,
            config_sha256: hex(&Sha256::digest(parsed.as_bytes())),
            textures_sha256: textures_sha256(config)?,
            evaluation_version: env!("CARGO_PKG_VERSION").to_string(),
        })
    }

    /// The first setting in which `other` differs from this key, with both values.
    fn difference(&self, other: &JournalKey) -> Option<String> {
        let pairs = [
            ("seed", self.seed.to_string(), other.seed.to_string()),
            (
                "time limit",
                format!("{:?}", self.time_limit_s),
                format!("{:?}", other.time_limit_s),
            ),
            (
                "weights (SHA-256)",
                format!("{:?}", self.weights_sha256),
                format!("{:?}", other.weights_sha256),
            ),
            (
                "config (SHA-256)",
                self.config_sha256.clone(),
                other.config_sha256.clone(),
            ),
            (
                "surface textures (SHA-256)",
                self.textures_sha256.clone(),
                other.textures_sha256.clone(),
            ),
            (
                "terrapn-evaluation version",
                self.evaluation_version.clone(),
                other.evaluation_version.clone(),
            ),
        ];
        pairs
            .into_iter()
            .find(|(_, a, b)| a != b)
            .map(|(name, a, b)| format!("{name}: the journal has {a}, this run {b}"))
    }
}

/// Each surface's texture folder, its files in name order, each name and its bytes.
fn textures_sha256(config: &ConfigSet) -> Result<String, JournalError> {
    let mut hasher = Sha256::new();
    for surface in &config.surfaces.surfaces {
        let dir = config.dir.join(&surface.texture_dir);
        let io = |e| JournalError::Io(dir.clone(), e);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        hasher.update(surface.name.as_bytes());
        for file in files {
            let bytes = std::fs::read(&file).map_err(|e| JournalError::Io(file.clone(), e))?;
            hasher.update(file.file_name().map_or(&[][..], |n| n.as_encoded_bytes()));
            hasher.update((bytes.len() as u64).to_le_bytes());
            hasher.update(&bytes);
        }
    }
    Ok(hex(&hasher.finalize()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// Reading or writing the journal, the weights or a texture failed.
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    /// The file is not a journal (or its key line was damaged): nothing in it can be trusted.
    #[error("{0}: the first line is not a layouts journal's key ({1})")]
    NoKey(PathBuf, String),
    /// The journal's runs were driven with other settings.
    #[error("{file}: written for other settings ({difference}); use another --out, or drop --resume to start over")]
    OtherSettings { file: PathBuf, difference: String },
}

/// One line after the key.
#[derive(Serialize, Deserialize)]
struct JournalLine {
    #[serde(flatten)]
    run: LayoutRun,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    failure_path: Vec<PathPoint>,
}

/// What a journal held.
#[derive(Debug, Default)]
pub struct Journaled {
    /// In file order, the first of each (layout, method) kept.
    pub runs: Vec<LayoutRun>,
    /// Lines that did not parse (a line cut short by a kill), dropped.
    pub damaged_lines: usize,
}

/// The runs of the journal at `path` written with `key`; none when the file does not exist. A line
/// that is not valid UTF-8, does not parse, or holds a figure no trial gives (not finite, or a path
/// point beyond [`MAX_COORDINATE_M`]) is dropped and counted.
pub fn read_journal(path: &Path, key: &JournalKey) -> Result<Journaled, JournalError> {
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Journaled::default()),
        Err(e) => return Err(JournalError::Io(path.to_path_buf(), e)),
    };
    let mut lines = bytes.split(|&b| b == b'\n');
    let first = lines.next().unwrap_or_default();
    let written: JournalKey =
        serde_json::from_slice(first).map_err(|e| JournalError::NoKey(path.to_path_buf(), e.to_string()))?;
    if let Some(difference) = written.difference(key) {
        return Err(JournalError::OtherSettings {
            file: path.to_path_buf(),
            difference,
        });
    }
    let mut journaled = Journaled::default();
    let mut seen = HashSet::new();
    for line in lines.filter(|l| !l.trim_ascii().is_empty()) {
        match serde_json::from_slice::<JournalLine>(line) {
            Ok(JournalLine {
                mut run,
                failure_path,
            }) if plausible(&run, &failure_path) => {
                if seen.insert((run.layout, run.method)) {
                    run.path = failure_path;
                    journaled.runs.push(run);
                }
            }
            _ => journaled.damaged_lines += 1,
        }
    }
    Ok(journaled)
}

/// No generated layout reaches this far from its origin (m): a coordinate beyond it is damage, and
/// would overflow the failure picture's pixel arithmetic.
pub const MAX_COORDINATE_M: f64 = 1.0e4;

fn plausible(run: &LayoutRun, path: &[PathPoint]) -> bool {
    let figures = [run.time_s, run.closest_to_goal_m, run.time_limit_s];
    figures.iter().all(|f| f.is_finite())
        && path.iter().all(|p| {
            [p.t, p.v, p.true_cost].iter().all(|f| f.is_finite())
                && p.x.abs() <= MAX_COORDINATE_M
                && p.y.abs() <= MAX_COORDINATE_M
        })
}

/// Appends each run as it ends. Writes are unbuffered, one line each, so a kill loses at most the
/// line being written (a power cut may lose what the OS had not yet put on disk).
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Journal {
    /// A journal at `path` holding `key` and then `runs` (those kept from a resumed one), replacing
    /// the file through a temporary one, so a damaged last line never sits before new ones.
    pub fn start(path: &Path, key: &JournalKey, runs: &[LayoutRun]) -> Result<Self, JournalError> {
        let io = |e: std::io::Error| JournalError::Io(path.to_path_buf(), e);
        let mut text = serde_json::to_string(key).map_err(|e| io(e.into()))?;
        text.push('\n');
        for run in runs {
            text.push_str(&line(run).map_err(io)?);
        }
        let partial = path.with_extension("jsonl.partial");
        let mut file = std::fs::File::create(&partial).map_err(io)?;
        file.write_all(text.as_bytes()).map_err(io)?;
        // On disk before the rename, so a power cut leaves the old journal or the whole new one.
        file.sync_all().map_err(io)?;
        std::fs::rename(&partial, path).map_err(io)?;
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            file: Mutex::new(file),
        })
    }

    /// Append one run; an error leaves the journal as it was up to this run's line at most.
    pub fn record(&self, run: &LayoutRun) -> Result<(), JournalError> {
        let text = line(run).map_err(|e| JournalError::Io(self.path.clone(), e))?;
        let mut file = self.file.lock().unwrap_or_else(|p| p.into_inner());
        file.write_all(text.as_bytes())
            .map_err(|e| JournalError::Io(self.path.clone(), e))
    }
}

fn line(run: &LayoutRun) -> std::io::Result<String> {
    let failed = !run.success || run.collisions > 0;
    let entry = JournalLine {
        run: LayoutRun {
            path: Vec::new(),
            ..run.clone()
        },
        failure_path: if failed { run.path.clone() } else { Vec::new() },
    };
    let mut text = serde_json::to_string(&entry)?;
    text.push('\n');
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trial::EvalMethod;

    fn config() -> ConfigSet {
        ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")).expect("config")
    }

    fn run(layout: usize, success: bool) -> LayoutRun {
        let point = |t: f64| PathPoint {
            t,
            x: t,
            y: -t,
            v: 0.5,
            true_cost: 0.25,
        };
        LayoutRun {
            layout,
            method: EvalMethod::Oracle,
            success,
            collisions: 0,
            stuck: !success,
            time_s: 12.5,
            closest_to_goal_m: if success { 0.4 } else { 3.0 },
            time_limit_s: 60.0,
            path: vec![point(0.0), point(0.1)],
        }
    }

    #[test]
    fn a_journal_cut_mid_line_gives_back_every_whole_run_and_the_failures_paths() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("runs.jsonl");
        let key = JournalKey::new(&config(), 7, None, None).expect("key");
        let journal = Journal::start(&path, &key, &[]).expect("start");
        journal.record(&run(0, true)).expect("record");
        journal.record(&run(1, false)).expect("record");
        journal.record(&run(0, false)).expect("record a repeat");
        drop(journal);
        // A damaged line (a point no trial reaches), bytes that are not UTF-8, and a kill in the
        // middle of the last line.
        let mut far = run(3, false);
        far.path[0].x = 1e300;
        let mut text = std::fs::read(&path).expect("read");
        text.extend_from_slice(line(&far).expect("line").as_bytes());
        text.extend_from_slice(b"\xff\xfe\n");
        text.extend_from_slice(br#"{"layout":2,"method":"oracle","succ"#);
        std::fs::write(&path, text).expect("write");

        let back = read_journal(&path, &key).expect("read back");
        assert_eq!(back.damaged_lines, 3);
        let got: Vec<(usize, bool, usize)> = back
            .runs
            .iter()
            .map(|r| (r.layout, r.success, r.path.len()))
            .collect();
        // The first record of layout 0 is kept; only the failure keeps its path.
        assert_eq!(got, vec![(0, true, 0), (1, false, 2)]);
        let failed = &back.runs[1];
        assert_eq!((failed.path[1].x, failed.path[1].y), (0.1, -0.1));
        assert_eq!(failed.closest_to_goal_m, 3.0);

        // Restarted from what was read, the damaged line is gone and new lines parse.
        let again = Journal::start(&path, &key, &back.runs).expect("restart");
        again.record(&run(2, true)).expect("record");
        let after = read_journal(&path, &key).expect("read after restart");
        assert_eq!(after.damaged_lines, 0);
        assert_eq!(after.runs.len(), 3);
    }

    #[test]
    fn a_journal_of_another_seed_or_other_weights_is_refused_by_name() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("runs.jsonl");
        let config = config();
        let key = JournalKey::new(&config, 7, None, None).expect("key");
        Journal::start(&path, &key, &[run(0, true)]).expect("start");
        let other_seed = JournalKey::new(&config, 8, None, None).expect("key");
        let err = read_journal(&path, &other_seed)
            .expect_err("another seed")
            .to_string();
        assert!(err.contains("seed: the journal has 7, this run 8"), "{err}");
        let weights = dir.path().join("w.tpn");
        std::fs::write(&weights, b"weights").expect("write");
        let with_weights = JournalKey::new(&config, 7, None, Some(&weights)).expect("key");
        let err = read_journal(&path, &with_weights)
            .expect_err("other weights")
            .to_string();
        assert!(err.contains("weights"), "{err}");
        let mut navigation = config.clone();
        navigation.navigation.delta += 1.0;
        let other_config = JournalKey::new(&navigation, 7, None, None).expect("key");
        let err = read_journal(&path, &other_config)
            .expect_err("other config")
            .to_string();
        assert!(err.contains("config"), "{err}");
        assert!(read_journal(&dir.path().join("none.jsonl"), &key)
            .expect("no journal")
            .runs
            .is_empty());
    }
}
