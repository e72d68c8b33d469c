//! The robot's on-disk sample spool: every sample stays here until the trainer acks it.
//!
//! Files in the spool folder:
//! - `samples.log`: append-only records `[0xA6][len u32][crc32 u32][seq u64][CBOR sample]`, the CRC
//!   over length, seq and payload (records of the older format, magic 0xA5, had it over the payload
//!   only; they are still read);
//! - `state`: `epoch`, `acked`, `floor` and `dropped`, replaced atomically (write + rename).
//!
//! The epoch is a random nonzero id drawn when a spool has no state (a new spool, or one whose state
//! file was lost or corrupted) and written at once. Every batch carries it and acks name it: seqs
//! are unique only within an epoch, so a spool that starts over at seq 1 is stored beside the old
//! one instead of being acked away as duplicates of it.
//!
//! A sample gets its seq when it is appended, so a robot killed with SIGKILL and restarted on the same
//! spool continues without a gap: recovery streams the log (memory bounded by one record), skips a
//! corrupt record and keeps the records after it, cuts a torn tail, and resumes after the highest seq
//! seen. Writes reach the page cache immediately (SIGKILL loses nothing); `sync` makes them survive
//! power loss too. A failed write (a full disk) is cut back off, so the index and the file agree and
//! later appends land where the index says; the caller keeps the sample and retries.
//!
//! Bounded: when `max_samples` or `max_bytes` would be exceeded, the oldest unacked sample is dropped,
//! counted in `dropped`. `floor` is always the oldest seq the spool can still deliver, so the trainer
//! stops waiting for what was dropped or lost to corruption. Dead bytes are compacted away once they
//! reach half the byte bound (or 8 MiB of acked head), so compaction's cost per append stays bounded.

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use terrapn_protocol::Sample;

const RECORD_MAGIC: u8 = 0xA6;
/// The first format's magic: its CRC covered the payload only.
const LEGACY_MAGIC: u8 = 0xA5;
const RECORD_HEADER: usize = 1 + 4 + 4 + 8;
/// Compact once this many acked bytes sit at the head of the log.
const COMPACT_AFTER_BYTES: u64 = 8 << 20;
/// The largest record payload recovery believes (a sample is ~8 KB): a corrupt length field must not
/// make it allocate gigabytes.
const MAX_RECORD_PAYLOAD: usize = 16 << 20;
/// Dead bytes never trigger a compaction below this, whatever the byte bound.
const MIN_COMPACT_SLACK: u64 = 64 << 10;

#[derive(Debug, thiserror::Error)]
pub enum SpoolError {
    #[error("spool {path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("spool: cannot encode sample: {0}")]
    Encode(String),
    #[error("spool: a single sample of {0} bytes exceeds the spool's byte bound")]
    TooLarge(u64),
}

impl SpoolError {
    /// Worth retrying later (a full disk, an I/O error), unlike a sample that can never fit.
    pub fn is_transient(&self) -> bool {
        matches!(self, SpoolError::Io { .. })
    }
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
    epoch: u64,
    next_seq: u64,
    acked: u64,
    floor: u64,
    dropped: u64,
    corrupt_skipped: u64,
    compactions: u64,
    /// The last append failed on I/O: logged once until one succeeds again.
    failing: bool,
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
        let state = read_state(&dir.join("state"));
        let (acked, floor, dropped) = match state {
            Some(s) => (s.acked, s.floor, s.dropped),
            None => (0, 0, 0),
        };
        let log_path = dir.join("samples.log");
        let log = OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(&log_path)
            .map_err(io(&log_path))?;
        let scan = scan_log(&log).map_err(io(&log_path))?;
        if scan.valid_end < scan.file_len {
            // A torn record from a crash mid-write (nothing valid after it): cut it off.
            tracing::warn!(
                bytes = scan.file_len - scan.valid_end,
                "spool: truncating a torn record at the end of the log"
            );
            log.set_len(scan.valid_end).map_err(io(&log_path))?;
        }
        if scan.corrupt_regions > 0 {
            tracing::error!(
                regions = scan.corrupt_regions,
                "spool: skipped corrupt records in the log; the records after them are kept"
            );
        }
        let scan_had_records = !scan.records.is_empty();
        let mut index = VecDeque::new();
        let mut max_seq = 0;
        let mut retained = 0;
        for e in scan.records {
            max_seq = max_seq.max(e.seq);
            if e.seq > acked && e.seq >= floor && index.back().is_none_or(|b: &Entry| e.seq > b.seq) {
                index.push_back(e);
                retained += u64::from(e.len);
            }
        }
        let offset = scan.valid_end;
        let next_seq = max_seq.max(acked).max(floor.saturating_sub(1)) + 1;
        let mut spool = Self {
            dir: dir.to_path_buf(),
            log,
            log_len: offset,
            index,
            retained_bytes: retained,
            epoch: state.map_or_else(new_epoch, |s| s.epoch),
            next_seq,
            acked,
            floor: floor.max(1),
            dropped,
            corrupt_skipped: 0,
            compactions: 0,
            failing: false,
            max_samples,
            max_bytes,
        };
        spool.corrupt_skipped = spool.lost_seqs();
        spool.advance_floor();
        if state.is_none() {
            if scan_had_records {
                tracing::warn!(
                    epoch = format_args!("{:016x}", spool.epoch),
                    "spool: no readable state beside a non-empty log: its samples are resent under a new epoch"
                );
            }
            spool.write_state()?;
        }
        Ok(spool)
    }

    /// Seqs at or above the floor, written and not acked, that the log no longer holds: records
    /// lost to corruption.
    fn lost_seqs(&self) -> u64 {
        let first = self.floor.max(self.acked + 1);
        let span = self.next_seq.saturating_sub(first);
        span.saturating_sub(self.index.iter().filter(|e| e.seq >= first).count() as u64)
    }

    /// The floor is the oldest seq still deliverable: everything below it is acked, dropped or lost.
    fn advance_floor(&mut self) {
        let oldest = self.index.front().map_or(self.next_seq, |e| e.seq);
        self.floor = self.floor.max(oldest).max(self.acked + 1);
    }

    fn io_err(&self, source: std::io::Error) -> SpoolError {
        SpoolError::Io {
            path: self.dir.clone(),
            error: source,
        }
    }

    /// Store a sample under the next seq (overwriting `sample.seq`); returns that seq. On an I/O
    /// error (a full disk) nothing is stored and the spool stays consistent: retry later.
    pub fn append(&mut self, mut sample: Sample) -> Result<u64, SpoolError> {
        sample.seq = self.next_seq;
        let mut payload = Vec::with_capacity(8 << 10);
        ciborium::into_writer(&sample, &mut payload).map_err(|e| SpoolError::Encode(e.to_string()))?;
        let total = (RECORD_HEADER + payload.len()) as u64;
        if total > self.max_bytes || payload.len() > MAX_RECORD_PAYLOAD {
            return Err(SpoolError::TooLarge(total));
        }
        let record = encode_record(sample.seq, &payload);
        if let Err(e) = self.log.write_all(&record) {
            self.cut_failed_write();
            let e = self.io_err(e);
            if !std::mem::replace(&mut self.failing, true) {
                tracing::error!("{e}; samples wait and are retried until the spool can be written");
            }
            return Err(e);
        }
        if std::mem::replace(&mut self.failing, false) {
            tracing::info!("spool: writable again");
        }
        self.index.push_back(Entry {
            seq: sample.seq,
            offset: self.log_len,
            len: total as u32,
        });
        self.log_len += total;
        self.retained_bytes += total;
        self.next_seq += 1;
        // The newest sample always stays: the bound drops the oldest.
        while self.index.len() > 1
            && (self.index.len() as u64 > self.max_samples || self.retained_bytes > self.max_bytes)
        {
            if let Some(old) = self.index.pop_front() {
                self.retained_bytes -= u64::from(old.len);
                self.dropped += 1;
            }
        }
        self.advance_floor();
        if self.log_len - self.retained_bytes > (self.max_bytes / 2).max(MIN_COMPACT_SLACK) {
            self.compact()?;
        }
        Ok(sample.seq)
    }

    /// After a failed or partial write, put the file's end back where the index expects it. If even
    /// that fails, take the file's true end: the partial record then sits mid-log, where recovery
    /// skips it by its CRC.
    fn cut_failed_write(&mut self) {
        if self.log.set_len(self.log_len).is_err() {
            if let Ok(meta) = self.log.metadata() {
                self.log_len = meta.len();
            }
        }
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
        self.advance_floor();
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
            match parse_header(&buf)
                .filter(|h| check_record(h, &buf[RECORD_HEADER.min(buf.len())..]))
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

    /// Records lost to disk corruption: skipped when the log was opened, or unreadable since.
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
        self.compactions += 1;
        Ok(())
    }

    fn write_state(&self) -> Result<(), SpoolError> {
        let tmp = self.dir.join("state.tmp");
        let text = format!(
            "epoch={:016x}\nacked={}\nfloor={}\ndropped={}\n",
            self.epoch, self.acked, self.floor, self.dropped
        );
        std::fs::write(&tmp, text).map_err(|e| self.io_err(e))?;
        std::fs::rename(&tmp, self.dir.join("state")).map_err(|e| self.io_err(e))
    }

    /// Make everything written so far durable against power loss.
    pub fn sync(&mut self) -> Result<(), SpoolError> {
        self.log.sync_data().map_err(|e| self.io_err(e))?;
        self.write_state()
    }

    /// This spool's epoch (see the module docs).
    pub fn epoch(&self) -> u64 {
        self.epoch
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
    /// Rewrites of the log since it was opened.
    pub fn compactions(&self) -> u64 {
        self.compactions
    }
}

/// A record's header fields.
struct Header {
    magic: u8,
    len: usize,
    crc: u32,
    seq: u64,
}

fn parse_header(bytes: &[u8]) -> Option<Header> {
    let magic = *bytes.first()?;
    if bytes.len() < RECORD_HEADER || (magic != RECORD_MAGIC && magic != LEGACY_MAGIC) {
        return None;
    }
    let len = u32::from_le_bytes(bytes[1..5].try_into().ok()?) as usize;
    (len <= MAX_RECORD_PAYLOAD).then_some(Header {
        magic,
        len,
        crc: u32::from_le_bytes(bytes[5..9].try_into().ok()?),
        seq: u64::from_le_bytes(bytes[9..17].try_into().ok()?),
    })
}

/// The CRC of a record: over length, seq and payload (legacy records: the payload only).
fn record_crc(magic: u8, len: usize, seq: u64, payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    if magic == RECORD_MAGIC {
        h.update(&(len as u32).to_le_bytes());
        h.update(&seq.to_le_bytes());
    }
    h.update(payload);
    h.finalize()
}

fn check_record(h: &Header, payload: &[u8]) -> bool {
    payload.len() == h.len && record_crc(h.magic, h.len, h.seq, payload) == h.crc
}

fn encode_record(seq: u64, payload: &[u8]) -> Vec<u8> {
    let mut record = Vec::with_capacity(RECORD_HEADER + payload.len());
    record.push(RECORD_MAGIC);
    record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    record.extend_from_slice(&record_crc(RECORD_MAGIC, payload.len(), seq, payload).to_le_bytes());
    record.extend_from_slice(&seq.to_le_bytes());
    record.extend_from_slice(payload);
    record
}

/// What recovery found in the log.
struct Scan {
    records: Vec<Entry>,
    /// The end of the last valid record: a tail after it holds nothing valid (a torn write).
    valid_end: u64,
    file_len: u64,
    /// Stretches of invalid bytes followed by valid records.
    corrupt_regions: u64,
}

/// Read the log record by record (positioned reads, one record in memory at a time). At an invalid
/// record, look for the next offset where a valid one starts.
fn scan_log(log: &File) -> std::io::Result<Scan> {
    let file_len = log.metadata()?.len();
    let mut scan = Scan {
        records: Vec::new(),
        valid_end: 0,
        file_len,
        corrupt_regions: 0,
    };
    let (mut pos, mut in_bad) = (0u64, false);
    let mut header = [0u8; RECORD_HEADER];
    let mut payload = Vec::new();
    while pos + RECORD_HEADER as u64 <= file_len {
        log.read_exact_at(&mut header, pos)?;
        let valid = match parse_header(&header) {
            Some(h) if pos + (RECORD_HEADER + h.len) as u64 <= file_len => {
                payload.resize(h.len, 0);
                log.read_exact_at(&mut payload, pos + RECORD_HEADER as u64)?;
                check_record(&h, &payload).then_some(h)
            }
            _ => None,
        };
        match valid {
            Some(h) => {
                let total = (RECORD_HEADER + h.len) as u64;
                scan.records.push(Entry {
                    seq: h.seq,
                    offset: pos,
                    len: total as u32,
                });
                if in_bad {
                    scan.corrupt_regions += 1;
                    in_bad = false;
                }
                pos += total;
                scan.valid_end = pos;
            }
            None => {
                in_bad = true;
                pos = next_magic(log, pos + 1, file_len)?;
            }
        }
    }
    Ok(scan)
}

/// The first offset at or after `from` holding a record magic byte (`file_len` if none).
fn next_magic(log: &File, from: u64, file_len: u64) -> std::io::Result<u64> {
    let mut chunk = vec![0u8; 64 << 10];
    let mut pos = from;
    while pos < file_len {
        let n = chunk.len().min((file_len - pos) as usize);
        log.read_exact_at(&mut chunk[..n], pos)?;
        if let Some(k) = chunk[..n]
            .iter()
            .position(|&b| b == RECORD_MAGIC || b == LEGACY_MAGIC)
        {
            return Ok(pos + k as u64);
        }
        pos += n as u64;
    }
    Ok(file_len)
}

/// What the `state` file holds.
#[derive(Debug, Clone, Copy)]
struct State {
    epoch: u64,
    acked: u64,
    floor: u64,
    dropped: u64,
}

/// The state file, if it is there and names a valid epoch. Without one the spool cannot know which
/// epoch its acks counted in: it starts a new epoch (and resends what the log holds).
fn read_state(path: &Path) -> Option<State> {
    let text = std::fs::read_to_string(path).ok()?;
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
            .map(str::trim)
    };
    let number = |key: &str| field(key).and_then(|v| v.parse().ok()).unwrap_or(0);
    let epoch = field("epoch")
        .and_then(|v| u64::from_str_radix(v, 16).ok())
        .filter(|&e| e != 0)?;
    Some(State {
        epoch,
        acked: number("acked"),
        floor: number("floor"),
        dropped: number("dropped"),
    })
}

/// A random nonzero epoch (64 bits: two spools colliding is a 1-in-2^64 event).
fn new_epoch() -> u64 {
    loop {
        let e: u64 = rand::random();
        if e != 0 {
            return e;
        }
    }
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

    /// Flip one byte of the log file at `at`.
    fn flip(dir: &Path, at: u64) {
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .open(dir.join("samples.log"))
            .expect("open");
        let mut b = [0u8; 1];
        f.read_exact_at(&mut b, at).expect("read");
        f.write_all_at(&[b[0] ^ 0x10], at).expect("write");
    }

    /// Ten samples in a fresh spool; returns the spool folder and each record's (offset, length).
    fn ten_records() -> (tempfile::TempDir, Vec<(u64, u64)>) {
        let dir = tempfile::tempdir().expect("tmp");
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("open");
        let mut spans = Vec::new();
        for i in 0..10 {
            let before = s.log_bytes();
            s.append(sample(i)).expect("append");
            spans.push((before, s.log_bytes() - before));
        }
        (dir, spans)
    }

    #[test]
    fn a_flipped_byte_mid_log_loses_that_record_only() {
        let (dir, spans) = ten_records();
        let (offset, len) = spans[4]; // seq 5
        flip(dir.path(), offset + len / 2);
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen");
        assert_eq!(s.pending(), 9, "the nine intact records are kept");
        assert_eq!(s.corrupt_skipped(), 1);
        let seqs: Vec<u64> = s
            .read_after(0, 100)
            .expect("read")
            .iter()
            .map(|x| x.seq)
            .collect();
        assert_eq!(seqs, vec![1, 2, 3, 4, 6, 7, 8, 9, 10]);
        assert_eq!(s.append(sample(0)).expect("append"), 11, "no seq is reused");
        s.ack(4).expect("ack");
        assert_eq!(s.floor(), 6, "seq 5 is lost: the trainer must not wait for it");
        drop(s);
        let s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen again");
        assert_eq!(s.pending(), 6, "seqs 6..=11 survive a second recovery");
    }

    #[test]
    fn a_flipped_bit_in_a_records_seq_is_caught_by_its_crc() {
        let (dir, spans) = ten_records();
        // The seq field sits at bytes 9..17 of the header: flip a bit in its top byte (seq 3 → 2^60 + 3).
        flip(dir.path(), spans[2].0 + 16);
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen");
        assert_eq!(s.pending(), 9);
        assert_eq!(
            s.append(sample(0)).expect("append"),
            11,
            "a forged seq would have made it 2^60 + 4"
        );
    }

    #[test]
    fn compaction_stays_rare_when_the_byte_bound_binds() {
        let dir = tempfile::tempdir().expect("tmp");
        let probe = {
            let mut s = Spool::open(&dir.path().join("probe"), 10, 1 << 30).expect("open");
            s.append(sample(0)).expect("append");
            s.log_bytes()
        };
        let max_bytes = 20 * probe;
        let mut s = Spool::open(&dir.path().join("bound"), 100_000, max_bytes).expect("open");
        let appends = 2000;
        for i in 0..appends {
            s.append(sample(i)).expect("append");
            assert!(s.retained_bytes <= max_bytes);
        }
        // Once the bound binds, every append drops one record (`probe` bytes become dead); a
        // compaction happens only once the dead bytes pass half the bound (or 64 KiB), so at most
        // appends × probe / slack + 1 of them. The earlier rule rewrote the spool every ~2 appends.
        let slack = (max_bytes / 2).max(MIN_COMPACT_SLACK);
        assert!(
            s.compactions() <= appends * probe / slack + 1,
            "{} compactions for {appends} appends (slack {slack} B, record {probe} B)",
            s.compactions()
        );
        assert!(
            s.log_bytes() <= max_bytes + slack + probe,
            "the file stays bounded too"
        );
        assert_eq!(s.dropped(), appends - s.pending());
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

    #[test]
    fn the_epoch_survives_a_reopen_and_a_lost_state_starts_a_new_one_keeping_the_samples() {
        let dir = tempfile::tempdir().expect("tmp");
        let first = {
            let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("open");
            assert_ne!(s.epoch(), 0);
            for i in 0..5 {
                s.append(sample(i)).expect("append");
            }
            s.ack(2).expect("ack");
            s.epoch()
        };
        let s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen");
        assert_eq!(s.epoch(), first, "an epoch lasts as long as its spool");
        drop(s);
        // The state is gone: which seqs were acked, and in which epoch, is unknown.
        std::fs::remove_file(dir.path().join("state")).expect("rm state");
        let mut s = Spool::open(dir.path(), 1000, 1 << 30).expect("reopen without state");
        assert_ne!(
            s.epoch(),
            first,
            "a spool that lost its state must not reuse the old epoch"
        );
        // Nothing is given up: every sample in the log is sendable again under the new epoch.
        let back: Vec<u64> = s
            .read_after(0, 100)
            .expect("read")
            .iter()
            .map(|x| x.seq)
            .collect();
        assert_eq!(back, (1..=5).collect::<Vec<_>>());
        let epoch = s.epoch();
        drop(s);
        assert_eq!(
            Spool::open(dir.path(), 1000, 1 << 30).expect("reopen").epoch(),
            epoch,
            "the new epoch was written at once"
        );
    }

    #[test]
    fn a_state_without_a_valid_epoch_is_a_lost_state() {
        let dir = tempfile::tempdir().expect("tmp");
        std::fs::write(dir.path().join("state"), "acked=7\nfloor=8\ndropped=0\n").expect("write");
        let s = Spool::open(dir.path(), 1000, 1 << 30).expect("open");
        assert_ne!(s.epoch(), 0);
        assert_eq!(s.acked(), 0, "acks of an unknown epoch are not trusted");
    }
}
