//! The robot's on-disk sample spool: every sample stays here until the trainer acks it.
//!
//! Files in the spool folder:
//! - `samples.log`: append-only records `[0xA5][len u32][crc32 u32][seq u64][CBOR sample]`;
//! - `state`: `acked`, `floor` and `dropped`, replaced atomically (write + rename).
//!
//! A sample gets its seq when it is appended, so a robot killed with SIGKILL and restarted on the same
//! spool continues without a gap: recovery rescans the log, cuts a torn last record, and resumes after
//! the highest seq seen. Writes reach the page cache immediately (SIGKILL loses nothing); `sync` makes
//! them survive power loss too.
//!
//! Bounded: when `max_samples` or `max_bytes` would be exceeded, the oldest unacked sample is dropped,
//! counted in `dropped`, and `floor` moves past it so the trainer stops waiting for it.

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use terrapn_protocol::Sample;

const RECORD_MAGIC: u8 = 0xA5;
const RECORD_HEADER: usize = 1 + 4 + 4 + 8;
/// Compact once this many acked bytes sit at the head of the log.
const COMPACT_AFTER_BYTES: u64 = 8 << 20;

#[derive(Debug, thiserror::Error)]
pub enum SpoolError {
    #[error("spool {path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("spool: cannot encode sample: {0}")]
    Encode(String),
    #[error("spool: a single sample of {0} bytes exceeds the spool's byte bound")]
    TooLarge(u64),
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    seq: u64,
    offset: u64,
    len: u32,
}

pub struct Spool {
    dir: PathBuf,
    log: File,
    log_len: u64,
    index: VecDeque<Entry>,
    retained_bytes: u64,
    next_seq: u64,
    acked: u64,
    floor: u64,
    dropped: u64,
    corrupt_skipped: u64,
    max_samples: u64,
    max_bytes: u64,
}

impl Spool {
    pub fn open(dir: &Path, max_samples: u64, max_bytes: u64) -> Result<Self, SpoolError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |error| SpoolError::Io {
                path: path.clone(),
                error,
            }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let (acked, floor, dropped) = read_state(&dir.join("state"));
        let log_path = dir.join("samples.log");
        let mut log = OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(&log_path)
            .map_err(io(&log_path))?;
        let mut bytes = Vec::new();
        log.seek(SeekFrom::Start(0)).map_err(io(&log_path))?;
        log.read_to_end(&mut bytes).map_err(io(&log_path))?;
        let mut index = VecDeque::new();
        let mut offset = 0usize;
        let mut max_seq = 0;
        let mut retained = 0;
        while let Some((seq, total)) = parse_record(&bytes[offset..]) {
            max_seq = max_seq.max(seq);
            if seq > acked && seq >= floor {
                index.push_back(Entry {
                    seq,
                    offset: offset as u64,
                    len: total as u32,
                });
                retained += total as u64;
            }
            offset += total;
        }
        if offset < bytes.len() {
            // A torn record from a crash mid-write: cut it off.
            tracing::warn!(
                bytes = bytes.len() - offset,
                "spool: truncating a torn record at the end of the log"
            );
            log.set_len(offset as u64).map_err(io(&log_path))?;
        }
        let next_seq = max_seq.max(acked).max(floor.saturating_sub(1)) + 1;
        Ok(Self {
            dir: dir.to_path_buf(),
            log,
            log_len: offset as u64,
            index,
            retained_bytes: retained,
            next_seq,
            acked,
            floor: floor.max(1),
            dropped,
            corrupt_skipped: 0,
            max_samples,
            max_bytes,
        })
    }

    fn io_err(&self, source: std::io::Error) -> SpoolError {
        SpoolError::Io {
            path: self.dir.clone(),
            error: source,
        }
    }

    /// Store a sample under the next seq (overwriting `sample.seq`); returns that seq.
    pub fn append(&mut self, mut sample: Sample) -> Result<u64, SpoolError> {
        sample.seq = self.next_seq;
        let mut payload = Vec::with_capacity(8 << 10);
        ciborium::into_writer(&sample, &mut payload).map_err(|e| SpoolError::Encode(e.to_string()))?;
        let total = (RECORD_HEADER + payload.len()) as u64;
        if total > self.max_bytes {
            return Err(SpoolError::TooLarge(total));
        }
        while !self.index.is_empty()
            && (self.index.len() as u64 >= self.max_samples || self.retained_bytes + total > self.max_bytes)
        {
            if let Some(old) = self.index.pop_front() {
                self.retained_bytes -= u64::from(old.len);
                self.dropped += 1;
                self.floor = self.floor.max(old.seq + 1);
            }
        }
        let mut record = Vec::with_capacity(total as usize);
        record.push(RECORD_MAGIC);
        record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        record.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        record.extend_from_slice(&sample.seq.to_le_bytes());
        record.extend_from_slice(&payload);
        self.log.write_all(&record).map_err(|e| self.io_err(e))?;
        self.index.push_back(Entry {
            seq: sample.seq,
            offset: self.log_len,
            len: total as u32,
        });
        self.log_len += total;
        self.retained_bytes += total;
        self.next_seq += 1;
        if self.log_len > self.max_bytes.saturating_add(total) {
            self.compact()?;
        }
        Ok(sample.seq)
    }

    /// The trainer stored every seq up to `contiguous`.
    pub fn ack(&mut self, contiguous: u64) -> Result<(), SpoolError> {
        if contiguous <= self.acked {
            return Ok(());
        }
        // Never trust an ack beyond what was written (a confused or hostile peer).
        self.acked = contiguous.min(self.next_seq - 1);
        while self.index.front().is_some_and(|e| e.seq <= self.acked) {
            if let Some(e) = self.index.pop_front() {
                self.retained_bytes -= u64::from(e.len);
            }
        }
        self.floor = self.floor.max(self.acked + 1);
        self.write_state()?;
        let head = self.index.front().map_or(self.log_len, |e| e.offset);
        if head > COMPACT_AFTER_BYTES && head > self.retained_bytes {
            self.compact()?;
        }
        Ok(())
    }

    /// Up to `max` retained samples with seq > `after`, in order.
    pub fn read_after(&mut self, after: u64, max: usize) -> Result<Vec<Sample>, SpoolError> {
        let start = self.index.partition_point(|e| e.seq <= after);
        let mut out = Vec::new();
        let entries: Vec<Entry> = self.index.iter().skip(start).take(max).copied().collect();
        for e in entries {
            let buf = self.read_record(&e)?;
            match parse_record(&buf)
                .and_then(|_| ciborium::from_reader::<Sample, _>(&buf[RECORD_HEADER..]).ok())
            {
                Some(s) => out.push(s),
                None => {
                    // Only disk corruption gets here: the record passed its CRC when it was indexed.
                    self.corrupt_skipped += 1;
                    tracing::error!(seq = e.seq, "spool: record no longer readable; it cannot be sent");
                }
            }
        }
        Ok(out)
    }

    fn read_record(&self, e: &Entry) -> Result<Vec<u8>, SpoolError> {
        let mut buf = vec![0u8; e.len as usize];
        self.log
            .read_exact_at(&mut buf, e.offset)
            .map_err(|err| self.io_err(err))?;
        Ok(buf)
    }

    /// Records that could not be read back (disk corruption).
    pub fn corrupt_skipped(&self) -> u64 {
        self.corrupt_skipped
    }

    /// Rewrite the log with only the retained records.
    fn compact(&mut self) -> Result<(), SpoolError> {
        let tmp_path = self.dir.join("samples.log.tmp");
        let mut tmp = File::create(&tmp_path).map_err(|e| self.io_err(e))?;
        let mut new_index = VecDeque::with_capacity(self.index.len());
        let mut offset = 0u64;
        for e in &self.index {
            let buf = self.read_record(e)?;
            tmp.write_all(&buf).map_err(|err| SpoolError::Io {
                path: tmp_path.clone(),
                error: err,
            })?;
            new_index.push_back(Entry { offset, ..*e });
            offset += u64::from(e.len);
        }
        tmp.sync_all().map_err(|e| self.io_err(e))?;
        self.write_state()?;
        let log_path = self.dir.join("samples.log");
        std::fs::rename(&tmp_path, &log_path).map_err(|e| self.io_err(e))?;
        self.log = OpenOptions::new()
            .read(true)
            .append(true)
            .open(&log_path)
            .map_err(|e| self.io_err(e))?;
        self.index = new_index;
        self.log_len = offset;
        Ok(())
    }

    fn write_state(&self) -> Result<(), SpoolError> {
        let tmp = self.dir.join("state.tmp");
        let text = format!(
            "acked={}\nfloor={}\ndropped={}\n",
            self.acked, self.floor, self.dropped
        );
        std::fs::write(&tmp, text).map_err(|e| self.io_err(e))?;
        std::fs::rename(&tmp, self.dir.join("state")).map_err(|e| self.io_err(e))
    }

    /// Make everything written so far durable against power loss.
    pub fn sync(&mut self) -> Result<(), SpoolError> {
        self.log.sync_data().map_err(|e| self.io_err(e))?;
        self.write_state()
    }

    pub fn pending(&self) -> u64 {
        self.index.len() as u64
    }
    pub fn acked(&self) -> u64 {
        self.acked
    }
    pub fn floor(&self) -> u64 {
        self.floor
    }
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
    pub fn written(&self) -> u64 {
        self.next_seq - 1
    }
    pub fn log_bytes(&self) -> u64 {
        self.log_len
    }
}

/// (seq, total record length) of a valid record at the start of `bytes`.
fn parse_record(bytes: &[u8]) -> Option<(u64, usize)> {
    if bytes.len() < RECORD_HEADER || bytes[0] != RECORD_MAGIC {
        return None;
    }
    let len = u32::from_le_bytes(bytes[1..5].try_into().ok()?) as usize;
    let crc = u32::from_le_bytes(bytes[5..9].try_into().ok()?);
    let seq = u64::from_le_bytes(bytes[9..17].try_into().ok()?);
    let payload = bytes.get(RECORD_HEADER..RECORD_HEADER.checked_add(len)?)?;
    (crc32fast::hash(payload) == crc).then_some((seq, RECORD_HEADER + len))
}

fn read_state(path: &Path) -> (u64, u64, u64) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let get = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(0)
    };
    (get("acked"), get("floor"), get("dropped"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_protocol::examples::sample_batch;

    fn sample(i: u64) -> Sample {
        sample_batch("husky1", i, 1, 50).samples.remove(0)
    }

    #[test]
    fn seqs_continue_after_reopen_and_unacked_samples_survive() {
        let dir = tempfile::tempdir().expect("tmp");
        {
            let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("open");
            for i in 0..10 {
                assert_eq!(s.append(sample(i)).expect("append"), i + 1);
            }
            s.ack(4).expect("ack");
        } // dropped without sync: like a SIGKILL, the page cache keeps the data
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen");
        assert_eq!(s.pending(), 6);
        assert_eq!(s.append(sample(0)).expect("append"), 11);
        let back = s.read_after(0, 100).expect("read");
        assert_eq!(
            back.iter().map(|s| s.seq).collect::<Vec<_>>(),
            (5..=11).collect::<Vec<_>>()
        );
    }

    #[test]
    fn torn_last_record_is_cut_and_seq_resumes() {
        let dir = tempfile::tempdir().expect("tmp");
        {
            let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("open");
            for i in 0..3 {
                s.append(sample(i)).expect("append");
            }
        }
        let log = dir.path().join("samples.log");
        let len = std::fs::metadata(&log).expect("meta").len();
        OpenOptions::new()
            .write(true)
            .open(&log)
            .expect("open")
            .set_len(len - 100)
            .expect("truncate");
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen");
        assert_eq!(s.pending(), 2);
        assert_eq!(
            s.append(sample(9)).expect("append"),
            3,
            "the torn seq 3 was never delivered: reuse is safe"
        );
    }

    #[test]
    fn full_spool_drops_the_oldest_and_counts_it() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut s = Spool::open(dir.path(), 16, 1 << 30).expect("open");
        for i in 0..20 {
            s.append(sample(i)).expect("append");
        }
        assert_eq!(s.pending(), 16);
        assert_eq!(s.dropped(), 4);
        assert_eq!(
            s.floor(),
            5,
            "seqs 1..=4 are gone: the trainer must not wait for them"
        );
        assert_eq!(s.read_after(0, 1).expect("read")[0].seq, 5);
        drop(s);
        let s = Spool::open(dir.path(), 16, 1 << 30).expect("reopen");
        assert!(s.pending() <= 20 && s.written() == 20);
    }

    #[test]
    fn acked_head_is_compacted_away() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut s = Spool::open(dir.path(), 100_000, 1 << 30).expect("open");
        for i in 0..1500 {
            s.append(sample(i)).expect("append");
        }
        let before = s.log_bytes();
        s.ack(1490).expect("ack");
        assert!(
            s.log_bytes() < before / 10,
            "log {} bytes after acking almost everything (was {before})",
            s.log_bytes()
        );
        assert_eq!(s.read_after(0, 100).expect("read").len(), 10);
        drop(s);
        let mut s = Spool::open(dir.path(), 100_000, 1 << 30).expect("reopen");
        assert_eq!(s.pending(), 10);
        assert_eq!(s.append(sample(0)).expect("append"), 1501);
    }

    #[test]
    fn an_ack_beyond_what_was_written_is_clamped() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut s = Spool::open(dir.path(), 100, 1 << 30).expect("open");
        s.append(sample(0)).expect("append");
        s.ack(1_000_000).expect("ack");
        assert_eq!(s.acked(), 1);
        assert_eq!(s.append(sample(0)).expect("append"), 2);
    }
}
