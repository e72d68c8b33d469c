//! The trainer's sample store: SQLite in WAL mode, one row per (robot_id, seq).
//!
//! Inserts are `INSERT OR IGNORE` against `UNIQUE(robot_id, seq)`, so a resend after a reconnect or a
//! robot restart never creates a duplicate. Each robot's "contiguous" seq (everything up to it stored,
//! or below the robot's floor and so never coming) is kept in `robots` and is what gets acked.

use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use terrapn_protocol::{Sample, SampleBatch};

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("store {path}: {error}")]
    Sqlite { path: String, error: rusqlite::Error },
    /// The robot has reached its quota: the batch is refused whole and not acked, so its samples
    /// stay in the robot's spool.
    #[error("robot `{robot}` has {stored} samples stored, and {max} is its quota (trainer.toml max_samples_per_robot)")]
    Quota { robot: String, stored: u64, max: u64 },
}

pub struct Store {
    conn: Connection,
    path: String,
    /// Samples one robot may have stored (`None`: no limit).
    quota: Option<u64>,
    /// Samples stored per robot, counted once per robot and kept up to date (quota only).
    counts: std::collections::HashMap<String, u64>,
}

/// Per-robot figures of `terrapn-trainer stats`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobotStats {
    pub count: u64,
    pub min_seq: u64,
    pub max_seq: u64,
    /// Seqs between min and max that are not stored (dropped by a full spool, or still in flight).
    pub missing: u64,
    /// Rows sharing a (robot_id, seq): 0 unless the uniqueness rule was broken.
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
        conn.execute_batch(
            "CREATE TABLE IF NOT EXISTS samples (
                robot_id TEXT NOT NULL,
                seq INTEGER NOT NULL,
                t REAL NOT NULL,
                patch_size INTEGER NOT NULL,
                patch BLOB NOT NULL,
                velocities BLOB NOT NULL,
                label BLOB NOT NULL,
                surface TEXT,
                received_unix_ms INTEGER NOT NULL,
                UNIQUE (robot_id, seq)
            );
            CREATE TABLE IF NOT EXISTS robots (
                robot_id TEXT PRIMARY KEY,
                contiguous INTEGER NOT NULL,
                floor INTEGER NOT NULL
            );",
        )
        .map_err(err)?;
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

    /// Store a batch (ignoring seqs already stored) and return the robot's new contiguous seq.
    pub fn insert_batch(&mut self, batch: &SampleBatch) -> Result<u64, StoreError> {
        self.check_quota(batch)?;
        let now = terrapn_protocol::wire::now_unix_ms() as i64;
        let mut inserted = 0u64;
        let tx = self.conn.transaction().map_err(|e| StoreError::Sqlite {
            path: self.path.clone(),
            error: e,
        })?;
        {
            let mut insert = tx
                .prepare_cached(
                    "INSERT OR IGNORE INTO samples (robot_id, seq, t, patch_size, patch, velocities, label, surface, received_unix_ms)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                )
                .map_err(|e| StoreError::Sqlite { path: self.path.clone(), error: e })?;
            for s in &batch.samples {
                let velocities: Vec<u8> = s
                    .velocities
                    .iter()
                    .flatten()
                    .flat_map(|v| v.to_le_bytes())
                    .collect();
                let label: Vec<u8> = s.label.iter().flat_map(|v| v.to_le_bytes()).collect();
                inserted += insert
                    .execute(params![
                        batch.robot_id,
                        s.seq as i64,
                        s.t,
                        s.patch_size,
                        s.patch_rgb,
                        velocities,
                        label,
                        s.surface,
                        now
                    ])
                    .map_err(|e| StoreError::Sqlite {
                        path: self.path.clone(),
                        error: e,
                    })? as u64;
            }
        }
        let (mut contiguous, floor): (u64, u64) = tx
            .query_row(
                "SELECT contiguous, floor FROM robots WHERE robot_id = ?1",
                [&batch.robot_id],
                |r| Ok((r.get::<_, i64>(0)? as u64, r.get::<_, i64>(1)? as u64)),
            )
            .optional()
            .map_err(|e| StoreError::Sqlite {
                path: self.path.clone(),
                error: e,
            })?
            .unwrap_or((0, 1));
        let floor = floor.max(batch.floor_seq);
        // Everything below the robot's floor is settled (acked earlier, or dropped by its spool).
        contiguous = contiguous.max(floor.saturating_sub(1));
        {
            let mut next = tx
                .prepare_cached(
                    "SELECT seq FROM samples WHERE robot_id = ?1 AND seq > ?2 ORDER BY seq LIMIT 4096",
                )
                .map_err(|e| StoreError::Sqlite {
                    path: self.path.clone(),
                    error: e,
                })?;
            loop {
                let seqs: Vec<u64> = next
                    .query_map(params![batch.robot_id, contiguous as i64], |r| {
                        r.get::<_, i64>(0).map(|v| v as u64)
                    })
                    .and_then(|rows| rows.collect())
                    .map_err(|e| StoreError::Sqlite {
                        path: self.path.clone(),
                        error: e,
                    })?;
                let before = contiguous;
                for seq in &seqs {
                    if *seq == contiguous + 1 {
                        contiguous = *seq;
                    } else {
                        break;
                    }
                }
                if contiguous == before || seqs.len() < 4096 {
                    break;
                }
            }
        }
        tx.execute(
            "INSERT INTO robots (robot_id, contiguous, floor) VALUES (?1, ?2, ?3)
             ON CONFLICT(robot_id) DO UPDATE SET contiguous = excluded.contiguous, floor = excluded.floor",
            params![batch.robot_id, contiguous as i64, floor as i64],
        )
        .map_err(|e| StoreError::Sqlite {
            path: self.path.clone(),
            error: e,
        })?;
        tx.commit().map_err(|e| StoreError::Sqlite {
            path: self.path.clone(),
            error: e,
        })?;
        if let Some(n) = self.counts.get_mut(&batch.robot_id) {
            *n += inserted;
        }
        Ok(contiguous)
    }

    /// The robot's contiguous seq (0: nothing yet).
    pub fn contiguous(&self, robot_id: &str) -> Result<u64, StoreError> {
        self.conn
            .query_row(
                "SELECT contiguous FROM robots WHERE robot_id = ?1",
                [robot_id],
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
                "SELECT robot_id, COUNT(*), MIN(seq), MAX(seq), COUNT(*) - COUNT(DISTINCT seq)
                 FROM samples GROUP BY robot_id ORDER BY robot_id",
            )
            .map_err(|e| self.err(e))?;
        let rows: Vec<(String, u64, u64, u64, u64)> = stmt
            .query_map([], |r| {
                Ok((
                    r.get(0)?,
                    r.get::<_, i64>(1)? as u64,
                    r.get::<_, i64>(2)? as u64,
                    r.get::<_, i64>(3)? as u64,
                    r.get::<_, i64>(4)? as u64,
                ))
            })
            .and_then(|rows| rows.collect())
            .map_err(|e| self.err(e))?;
        rows.into_iter()
            .map(|(id, count, min_seq, max_seq, duplicates)| {
                let distinct = count - duplicates;
                let contiguous = self.contiguous(&id)?;
                Ok((
                    id,
                    RobotStats {
                        count,
                        min_seq,
                        max_seq,
                        missing: (max_seq - min_seq + 1).saturating_sub(distinct),
                        duplicates,
                        contiguous,
                    },
                ))
            })
            .collect()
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
}
