//! Counters the link keeps for logs, summaries and tests.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Default)]
pub struct LinkStats {
    sent: AtomicU64,
    acked: AtomicU64,
    trainer_heartbeats: AtomicU64,
    decode_errors: Mutex<BTreeMap<String, u64>>,
    rejected: Mutex<BTreeMap<String, u64>>,
    applied: Mutex<Vec<u64>>,
    /// Publish → applied latencies (ms), from the sender's header clock.
    latencies_ms: Mutex<Vec<f64>>,
    last_version_report: Mutex<Option<Instant>>,
}

impl LinkStats {
    pub fn add_sent(&self, n: u64) {
        self.sent.fetch_add(n, Ordering::Relaxed);
    }
    pub fn set_acked(&self, seq: u64) {
        self.acked.store(seq, Ordering::Relaxed);
    }
    pub fn trainer_seen(&self) {
        self.trainer_heartbeats.fetch_add(1, Ordering::Relaxed);
    }
    pub fn count_decode_error(&self, label: &str) {
        if let Ok(mut m) = self.decode_errors.lock() {
            *m.entry(label.to_string()).or_default() += 1;
        }
    }
    pub fn count_rejected(&self, label: &str) {
        if let Ok(mut m) = self.rejected.lock() {
            *m.entry(label.to_string()).or_default() += 1;
        }
    }
    pub fn add_applied(&self, version: u64, latency_ms: f64) {
        if let Ok(mut v) = self.applied.lock() {
            v.push(version);
        }
        if let Ok(mut v) = self.latencies_ms.lock() {
            v.push(latency_ms);
        }
    }
    /// True at most once per 10 s, so a peer on another version does not flood the log.
    pub fn should_report_version_mismatch(&self) -> bool {
        let Ok(mut last) = self.last_version_report.lock() else {
            return false;
        };
        if last.is_some_and(|t| t.elapsed().as_secs() < 10) {
            return false;
        }
        *last = Some(Instant::now());
        true
    }

    pub fn sent(&self) -> u64 {
        self.sent.load(Ordering::Relaxed)
    }
    pub fn trainer_heartbeats(&self) -> u64 {
        self.trainer_heartbeats.load(Ordering::Relaxed)
    }
    pub fn applied(&self) -> Vec<u64> {
        self.applied.lock().map(|v| v.clone()).unwrap_or_default()
    }
    pub fn latencies_ms(&self) -> Vec<f64> {
        self.latencies_ms.lock().map(|v| v.clone()).unwrap_or_default()
    }
    pub fn rejected(&self) -> BTreeMap<String, u64> {
        self.rejected.lock().map(|m| m.clone()).unwrap_or_default()
    }
    pub fn decode_errors(&self) -> BTreeMap<String, u64> {
        self.decode_errors.lock().map(|m| m.clone()).unwrap_or_default()
    }
}
