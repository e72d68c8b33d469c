//! The trainer's sample store: SQLite in WAL mode, one row per (robot_id, epoch, seq).
//!
//! Inserts are `INSERT OR IGNORE` against `UNIQUE(robot_id, epoch, seq)`, so a resend after a
//! reconnect or a robot restart never creates a duplicate, while a spool that started over (a new
//! epoch, seqs from 1 again) is stored beside the old one instead of being ignored as its duplicates.
//! Each (robot, epoch)'s "contiguous" seq (everything up to it stored, or below the spool's floor and
//! so never coming) is kept in `robots` and is what gets acked.
//!
//! Stores written before epochs existed (schema 1) are migrated on open: their rows keep every
//! field and get epoch 0, which no robot uses.

use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use terrapn_protocol::{Sample, SampleBatch};

/// `PRAGMA user_version` of the current schema.
const SCHEMA_VERSION: i64 = 2;

const CREATE_TABLES: &str = "CREATE TABLE IF NOT EXISTS samples (
        robot_id TEXT NOT NULL,
        epoch INTEGER NOT NULL,
        seq INTEGER NOT NULL,
        t REAL NOT NULL,
        patch_size INTEGER NOT NULL,
        patch BLOB NOT NULL,
        velocities BLOB NOT NULL,
        label BLOB NOT NULL,
        surface TEXT,
        received_unix_ms INTEGER NOT NULL,
        UNIQUE (robot_id, epoch, seq)
    );
    CREATE TABLE IF NOT EXISTS robots (
        robot_id TEXT NOT NULL,
        epoch INTEGER NOT NULL,
        contiguous INTEGER NOT NULL,
        floor INTEGER NOT NULL,
        PRIMARY KEY (robot_id, epoch)
    );";

/// Schema 1 → 2: the same rows under epoch 0, in one transaction (a crash leaves schema 1 intact).
fn migrate_from_1() -> String {
    format!(
        "BEGIN;
        ALTER TABLE samples RENAME TO samples_v1;
        ALTER TABLE robots RENAME TO robots_v1;
        {CREATE_TABLES}
        INSERT INTO samples SELECT robot_id, 0, seq, t, patch_size, patch, velocities, label, surface, received_unix_ms
            FROM samples_v1 ORDER BY rowid;
        INSERT INTO robots SELECT robot_id, 0, contiguous, floor FROM robots_v1;
        DROP TABLE samples_v1;
        DROP TABLE robots_v1;
        PRAGMA user_version = {SCHEMA_VERSION};
        COMMIT;"
    )
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("store {path}: {error}")]
    Sqlite { path: String, error: rusqlite::Error },
    /// The robot has reached its quota: the batch is refused whole and not acked, so its samples
    /// stay in the robot's spool.
    #[error("robot `{robot}` has {stored} samples stored, and {max} is its quota (trainer.toml max_samples_per_robot)")]
    Quota { robot: String, stored: u64, max: u64 },
    #[error("store {path}: schema version {found} is newer than this trainer's ({SCHEMA_VERSION}); use a newer terrapn-trainer")]
    NewerSchema { path: String, found: i64 },
}

pub struct Store {
    conn: Connection,
    path: String,
    /// Samples one robot may have stored (`None`: no limit).
    quota: Option<u64>,
    /// Samples stored per robot, counted once per robot and kept up to date (quota only).
    counts: std::collections::HashMap<String, u64>,
}

/// Per-robot figures of `terrapn-trainer stats`: totals over the robot's epochs, and each epoch.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobotStats {
    pub count: u64,
    /// `min_seq`, `max_seq` and `contiguous` are those of the robot's newest epoch (the one whose
    /// first sample was stored last); `missing` and `duplicates` are sums over its epochs.
    pub min_seq: u64,
    pub max_seq: u64,
    /// Seqs between min and max of an epoch that are not stored (dropped by a full spool, or still
    /// in flight), summed over the epochs.
    pub missing: u64,
    /// Rows sharing a (robot_id, epoch, seq): 0 unless the uniqueness rule was broken.
    pub duplicates: u64,
    pub contiguous: u64,
    /// Oldest first (by the first row stored).
    pub epochs: Vec<EpochStats>,
}

/// One spool epoch of a robot.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EpochStats {
    /// As the spool's `state` file writes it: 16 hex digits.
    pub epoch: String,
    pub count: u64,
    pub min_seq: u64,
    pub max_seq: u64,
    pub missing: u64,
    pub duplicates: u64,
    pub contiguous: u64,
}

/// A stored sample as the trainer reads it back.
#[derive(Debug, Clone)]
pub struct StoredSample {
    pub robot_id: String,
    pub sample: Sample,
}

/// What [`Store::read_since`] returns.
#[derive(Debug, Default)]
pub struct SamplesRead {
    pub samples: Vec<(i64, StoredSample)>,
    /// The last row looked at (pass it as the next `after_row`).
    pub last_row: i64,
    /// Rows that failed validation (skipped).
    pub invalid: u64,
}

impl Store {
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let p = path.display().to_string();
        let err = |error| StoreError::Sqlite {
            path: p.clone(),
            error,
        };
        if let Some(parent) = path.parent() {
            let _ = std::fs::create_dir_all(parent);
        }
        let conn = Connection::open(path).map_err(err)?;
        conn.pragma_update(None, "journal_mode", "WAL").map_err(err)?;
        // FULL: a commit is on disk before the ack that follows it, so a power loss cannot lose a
        // sample the robot has already deleted from its spool.
        conn.pragma_update(None, "synchronous", "FULL").map_err(err)?;
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .map_err(err)?;
        let version: i64 = conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(err)?;
        let has_samples: bool = conn
            .query_row(
                "SELECT COUNT(*) > 0 FROM sqlite_master WHERE type = 'table' AND name = 'samples'",
                [],
                |r| r.get(0),
            )
            .map_err(err)?;
        match (version, has_samples) {
            (v, _) if v > SCHEMA_VERSION => {
                return Err(StoreError::NewerSchema {
                    path: p.clone(),
                    found: v,
                })
            }
            (0, true) => {
                tracing::info!(store = %p, "migrating the store to schema 2 (spool epochs): old rows get epoch 0");
                conn.execute_batch(&migrate_from_1()).map_err(err)?;
            }
            _ => {
                conn.execute_batch(CREATE_TABLES).map_err(err)?;
                conn.pragma_update(None, "user_version", SCHEMA_VERSION)
                    .map_err(err)?;
            }
        }
        Ok(Self {
            conn,
            path: p,
            quota: None,
            counts: std::collections::HashMap::new(),
        })
    }

    /// Refuse batches from a robot that has `max` samples stored. The check is before a batch, so a
    /// robot can end up to one batch (`batch_max`) past `max`: counting only a resend's new seqs
    /// would cost a query per batch.
    pub fn with_quota(mut self, max: u64) -> Self {
        self.quota = Some(max);
        self
    }

    /// Refuse the batch when its robot has reached the quota.
    fn check_quota(&mut self, batch: &SampleBatch) -> Result<(), StoreError> {
        let Some(max) = self.quota else {
            return Ok(());
        };
        let stored = match self.counts.get(&batch.robot_id) {
            Some(n) => *n,
            None => {
                let n: i64 = self
                    .conn
                    .query_row(
                        "SELECT COUNT(*) FROM samples WHERE robot_id = ?1",
                        [&batch.robot_id],
                        |r| r.get(0),
                    )
                    .map_err(|e| self.err(e))?;
                self.counts.insert(batch.robot_id.clone(), n as u64);
                n as u64
            }
        };
        if stored >= max {
            return Err(StoreError::Quota {
                robot: batch.robot_id.clone(),
                stored,
                max,
            });
        }
        Ok(())
    }

    fn err(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Sqlite {
            path: self.path.clone(),
            error: source,
        }
    }

    /// Store a batch (ignoring seqs already stored) and return its (robot, epoch)'s new contiguous
    /// seq: what the ack says.
    pub fn insert_batch(&mut self, batch: &SampleBatch) -> Result<u64, StoreError> {
        self.check_quota(batch)?;
        let path = self.path.clone();
        let err = |error| StoreError::Sqlite {
            path: path.clone(),
            error,
        };
        let now = terrapn_protocol::wire::now_unix_ms() as i64;
        let (robot, epoch) = (batch.robot_id.as_str(), batch.epoch as i64);
        let tx = self.conn.transaction().map_err(err)?;
        let inserted = insert_samples(&tx, robot, epoch, &batch.samples, now).map_err(err)?;
        let (contiguous, floor): (u64, u64) = tx
            .query_row(
                "SELECT contiguous, floor FROM robots WHERE robot_id = ?1 AND epoch = ?2",
                params![robot, epoch],
                |r| Ok((r.get::<_, i64>(0)? as u64, r.get::<_, i64>(1)? as u64)),
            )
            .optional()
            .map_err(err)?
            .unwrap_or((0, 1));
        let floor = floor.max(batch.floor_seq);
        // Everything below the spool's floor is settled (acked earlier, or dropped by its spool).
        let contiguous =
            advance_contiguous(&tx, robot, epoch, contiguous.max(floor.saturating_sub(1))).map_err(err)?;
        tx.execute(
            "INSERT INTO robots (robot_id, epoch, contiguous, floor) VALUES (?1, ?2, ?3, ?4)
             ON CONFLICT(robot_id, epoch) DO UPDATE SET contiguous = excluded.contiguous, floor = excluded.floor",
            params![robot, epoch, contiguous as i64, floor as i64],
        )
        .map_err(err)?;
        tx.commit().map_err(err)?;
        if let Some(n) = self.counts.get_mut(robot) {
            *n += inserted;
        }
        Ok(contiguous)
    }

    /// The contiguous seq of a robot's epoch (0: nothing yet).
    pub fn contiguous(&self, robot_id: &str, epoch: u64) -> Result<u64, StoreError> {
        self.conn
            .query_row(
                "SELECT contiguous FROM robots WHERE robot_id = ?1 AND epoch = ?2",
                params![robot_id, epoch as i64],
                |r| r.get::<_, i64>(0),
            )
            .optional()
            .map(|v| v.unwrap_or(0) as u64)
            .map_err(|e| self.err(e))
    }

    pub fn stats(&self) -> Result<Vec<(String, RobotStats)>, StoreError> {
        let mut stmt = self
            .conn
            .prepare(
                "SELECT robot_id, epoch, COUNT(*), MIN(seq), MAX(seq), COUNT(*) - COUNT(DISTINCT seq), MIN(rowid)
                 FROM samples GROUP BY robot_id, epoch ORDER BY robot_id, MIN(rowid)",
            )
            .map_err(|e| self.err(e))?;
        type Row = (String, i64, i64, i64, i64, i64);
        let rows: Vec<Row> = stmt
            .query_map([], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?))
            })
            .and_then(|rows| rows.collect())
            .map_err(|e| self.err(e))?;
        let mut out: Vec<(String, RobotStats)> = Vec::new();
        for (id, epoch, count, min_seq, max_seq, duplicates) in rows {
            let epoch = epoch as u64;
            let (count, min_seq, max_seq, duplicates) =
                (count as u64, min_seq as u64, max_seq as u64, duplicates as u64);
            let e = EpochStats {
                epoch: format!("{epoch:016x}"),
                count,
                min_seq,
                max_seq,
                missing: (max_seq - min_seq + 1).saturating_sub(count - duplicates),
                duplicates,
                contiguous: self.contiguous(&id, epoch)?,
            };
            if out.last().is_none_or(|(last, _)| *last != id) {
                out.push((
                    id,
                    RobotStats {
                        count: 0,
                        min_seq: 0,
                        max_seq: 0,
                        missing: 0,
                        duplicates: 0,
                        contiguous: 0,
                        epochs: Vec::new(),
                    },
                ));
            }
            if let Some((_, r)) = out.last_mut() {
                r.count += e.count;
                r.missing += e.missing;
                r.duplicates += e.duplicates;
                (r.min_seq, r.max_seq, r.contiguous) = (e.min_seq, e.max_seq, e.contiguous);
                r.epochs.push(e);
            }
        }
        Ok(out)
    }

    /// Up to `limit` samples stored after row `after_row`, oldest first, with their row ids. Rows
    /// whose bytes do not decode to a valid sample are skipped and counted, never a panic.
    pub fn read_since(&self, after_row: i64, limit: usize) -> Result<SamplesRead, StoreError> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT rowid, robot_id, seq, t, patch_size, patch, velocities, label, surface
                 FROM samples WHERE rowid > ?1 ORDER BY rowid LIMIT ?2",
            )
            .map_err(|e| self.err(e))?;
        type Row = (
            i64,
            String,
            i64,
            f64,
            i64,
            Vec<u8>,
            Vec<u8>,
            Vec<u8>,
            Option<String>,
        );
        let rows: Vec<Row> = stmt
            .query_map(params![after_row, limit as i64], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                    r.get(6)?,
                    r.get(7)?,
                    r.get(8)?,
                ))
            })
            .and_then(|rows| rows.collect())
            .map_err(|e| self.err(e))?;
        let mut out = SamplesRead::default();
        for (row, robot_id, seq, t, n, patch, velocities, label, surface) in rows {
            out.last_row = row;
            let floats = |b: &[u8]| -> Vec<f32> {
                b.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect()
            };
            let v = floats(&velocities);
            let l = floats(&label);
            let sample = Sample {
                seq: seq.max(0) as u64,
                t,
                patch_size: u16::try_from(n).unwrap_or(0),
                patch_rgb: patch,
                velocities: v.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
                label: match l[..] {
                    [a, b, c, d] => [a, b, c, d],
                    _ => [f32::NAN; 4],
                },
                surface,
            };
            match sample.validate() {
                Ok(()) => out.samples.push((row, StoredSample { robot_id, sample })),
                Err(_) => out.invalid += 1,
            }
        }
        Ok(out)
    }

    pub fn count(&self) -> Result<u64, StoreError> {
        self.conn
            .query_row("SELECT COUNT(*) FROM samples", [], |r| r.get::<_, i64>(0))
            .map(|v| v as u64)
            .map_err(|e| self.err(e))
    }
}

/// Insert the samples of one (robot, epoch), ignoring seqs already stored; returns how many were new.
fn insert_samples(
    tx: &rusqlite::Transaction,
    robot: &str,
    epoch: i64,
    samples: &[Sample],
    now: i64,
) -> rusqlite::Result<u64> {
    let mut insert = tx.prepare_cached(
        "INSERT OR IGNORE INTO samples (robot_id, epoch, seq, t, patch_size, patch, velocities, label, surface, received_unix_ms)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
    )?;
    let mut inserted = 0u64;
    for s in samples {
        let velocities: Vec<u8> = s
            .velocities
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let label: Vec<u8> = s.label.iter().flat_map(|v| v.to_le_bytes()).collect();
        inserted += insert.execute(params![
            robot,
            epoch,
            s.seq as i64,
            s.t,
            s.patch_size,
            s.patch_rgb,
            velocities,
            label,
            s.surface,
            now
        ])? as u64;
    }
    Ok(inserted)
}

/// Walk the stored seqs of a (robot, epoch) up from `contiguous` while they follow without a gap.
fn advance_contiguous(
    tx: &rusqlite::Transaction,
    robot: &str,
    epoch: i64,
    mut contiguous: u64,
) -> rusqlite::Result<u64> {
    const PAGE: usize = 4096;
    let mut next = tx.prepare_cached(
        "SELECT seq FROM samples WHERE robot_id = ?1 AND epoch = ?2 AND seq > ?3 ORDER BY seq LIMIT 4096",
    )?;
    loop {
        let seqs: Vec<u64> = next
            .query_map(params![robot, epoch, contiguous as i64], |r| {
                r.get::<_, i64>(0).map(|v| v as u64)
            })?
            .collect::<rusqlite::Result<_>>()?;
        let before = contiguous;
        for seq in &seqs {
            if *seq == contiguous + 1 {
                contiguous = *seq;
            } else {
                break;
            }
        }
        if contiguous == before || seqs.len() < PAGE {
            return Ok(contiguous);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_protocol::examples::sample_batch;

    /// A batch from a robot whose spool never dropped anything.
    fn batch(first: u64, count: usize) -> SampleBatch {
        SampleBatch {
            floor_seq: 1,
            ..sample_batch("r1", first, count, 50)
        }
    }

    #[test]
    fn resends_never_duplicate_and_contiguity_follows_gaps() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("open");
        assert_eq!(store.insert_batch(&batch(1, 5)).expect("insert"), 5);
        assert_eq!(store.insert_batch(&batch(1, 5)).expect("resend"), 5);
        // 6..=7 lost in flight: 8..=9 arrive, contiguity waits at 5.
        assert_eq!(store.insert_batch(&batch(8, 2)).expect("insert"), 5);
        assert_eq!(store.insert_batch(&batch(6, 2)).expect("late"), 9);
        let stats = store.stats().expect("stats");
        let (_, r1) = &stats[0];
        assert_eq!(
            (r1.count, r1.min_seq, r1.max_seq, r1.missing, r1.duplicates),
            (9, 1, 9, 0, 0)
        );
    }

    #[test]
    fn samples_read_back_as_stored_in_row_order() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("open");
        let sent = batch(1, 5);
        store.insert_batch(&sent).expect("insert");
        let first = store.read_since(0, 3).expect("read");
        assert_eq!(first.samples.len(), 3);
        let rest = store.read_since(first.last_row, 100).expect("read");
        let got: Vec<Sample> = first
            .samples
            .into_iter()
            .chain(rest.samples)
            .map(|(_, s)| s.sample)
            .collect();
        assert_eq!(got, sent.samples);
        assert_eq!(rest.invalid, 0);
    }

    #[test]
    fn a_robot_past_its_quota_is_refused_and_not_acked_while_others_are_stored() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("s.sqlite");
        let mut store = Store::open(&path).expect("open").with_quota(100);
        assert_eq!(
            store
                .insert_batch(&sample_batch("r1", 1, 64, 50))
                .expect("insert"),
            64
        );
        // Below the quota a batch is taken whole (128 stored: at most one batch past it).
        assert_eq!(
            store
                .insert_batch(&sample_batch("r1", 65, 64, 50))
                .expect("insert"),
            128
        );
        let err = store
            .insert_batch(&sample_batch("r1", 129, 10, 50))
            .expect_err("at the quota");
        assert!(
            matches!(
                err,
                StoreError::Quota {
                    stored: 128,
                    max: 100,
                    ..
                }
            ),
            "{err}"
        );
        assert_eq!(
            store
                .insert_batch(&sample_batch("r2", 1, 64, 50))
                .expect("another robot"),
            64
        );
        drop(store);
        // The count survives a restart (it is read back from the store).
        let mut store = Store::open(&path).expect("reopen").with_quota(100);
        assert!(store.insert_batch(&sample_batch("r1", 129, 10, 50)).is_err());
        let stats = store.stats().expect("stats");
        assert_eq!(
            stats.iter().find(|(id, _)| id == "r1").map(|(_, r)| r.count),
            Some(128)
        );
        assert_eq!(
            stats.iter().find(|(id, _)| id == "r2").map(|(_, r)| r.count),
            Some(64)
        );
    }

    #[test]
    fn a_robot_floor_skips_what_its_spool_dropped() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("open");
        store.insert_batch(&sample_batch("r1", 1, 3, 50)).expect("insert");
        let mut batch = sample_batch("r1", 10, 2, 50);
        batch.floor_seq = 10; // seqs 4..=9 were dropped on the robot
        assert_eq!(store.insert_batch(&batch).expect("insert"), 11);
        let (_, r1) = &store.stats().expect("stats")[0];
        assert_eq!(r1.missing, 6);
    }

    #[test]
    fn a_spool_that_starts_over_is_stored_beside_the_old_one_and_acked_in_its_own_epoch() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut store = Store::open(&dir.path().join("s.sqlite")).expect("open");
        let old = batch(1, 5);
        assert_eq!(store.insert_batch(&old).expect("old epoch"), 5);
        // The same robot id, seqs 1..=3 again, other samples: a new spool.
        let mut new = batch(1, 3);
        new.epoch = old.epoch + 1;
        for s in &mut new.samples {
            s.label[0] = 9.0;
        }
        assert_eq!(
            store.insert_batch(&new).expect("new epoch"),
            3,
            "acked in its own epoch"
        );
        assert_eq!(store.count().expect("count"), 8, "nothing ignored as a duplicate");
        let stats = store.stats().expect("stats");
        let (_, r1) = &stats[0];
        assert_eq!((r1.count, r1.missing, r1.duplicates), (8, 0, 0));
        assert_eq!(r1.epochs.len(), 2);
        assert_eq!(
            (r1.epochs[1].epoch.as_str(), r1.epochs[1].count, r1.contiguous),
            (format!("{:016x}", new.epoch).as_str(), 3, 3),
            "the robot-level figures are the newest epoch's"
        );
        let labels: Vec<f32> = store
            .read_since(0, 100)
            .expect("read")
            .samples
            .iter()
            .map(|(_, s)| s.sample.label[0])
            .collect();
        assert_eq!(labels.iter().filter(|&&l| l == 9.0).count(), 3);
    }

    #[test]
    fn a_store_from_before_epochs_is_migrated_with_every_row() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("old.sqlite");
        {
            // Schema 1, as the trainer wrote it before epochs.
            let conn = Connection::open(&path).expect("open");
            conn.execute_batch(
                "CREATE TABLE samples (robot_id TEXT NOT NULL, seq INTEGER NOT NULL, t REAL NOT NULL,
                    patch_size INTEGER NOT NULL, patch BLOB NOT NULL, velocities BLOB NOT NULL,
                    label BLOB NOT NULL, surface TEXT, received_unix_ms INTEGER NOT NULL,
                    UNIQUE (robot_id, seq));
                 CREATE TABLE robots (robot_id TEXT PRIMARY KEY, contiguous INTEGER NOT NULL, floor INTEGER NOT NULL);
                 INSERT INTO robots VALUES ('r1', 2, 1);",
            )
            .expect("schema 1");
            let s = &sample_batch("r1", 1, 2, 50).samples;
            for x in s {
                let v: Vec<u8> = x
                    .velocities
                    .iter()
                    .flatten()
                    .flat_map(|f| f.to_le_bytes())
                    .collect();
                let l: Vec<u8> = x.label.iter().flat_map(|f| f.to_le_bytes()).collect();
                conn.execute(
                    "INSERT INTO samples VALUES ('r1', ?1, ?2, 50, ?3, ?4, ?5, 'grass', 0)",
                    params![x.seq as i64, x.t, x.patch_rgb, v, l],
                )
                .expect("row");
            }
        }
        let mut store = Store::open(&path).expect("migrate");
        let back: Vec<Sample> = store
            .read_since(0, 10)
            .expect("read")
            .samples
            .into_iter()
            .map(|(_, s)| s.sample)
            .collect();
        assert_eq!(back, sample_batch("r1", 1, 2, 50).samples);
        assert_eq!(store.contiguous("r1", 0).expect("contiguous"), 2);
        // Reopening does not migrate twice, and new epochs go beside the old rows.
        assert_eq!(store.insert_batch(&batch(1, 2)).expect("insert"), 2);
        drop(store);
        let store = Store::open(&path).expect("reopen");
        assert_eq!(store.count().expect("count"), 4);
    }
}
