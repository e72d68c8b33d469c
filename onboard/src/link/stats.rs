//! Counters the link keeps for logs, summaries and tests.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Default)]
pub struct LinkStats {
    sent: AtomicU64,
    acked: AtomicU64,
    /// Acks in a row that did not move `acked`: the trainer is receiving later batches while one is
    /// missing (lost on the way, e.g. in a router's forwarding). Reset by an ack that advances.
    repeated_acks: AtomicU64,
    /// Resends started by repeated acks rather than by the `resend_after` timeout.
    fast_resends: AtomicU64,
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
        let before = self.acked.swap(seq, Ordering::Relaxed);
        if seq > before {
            self.repeated_acks.store(0, Ordering::Relaxed);
        } else {
            self.repeated_acks.fetch_add(1, Ordering::Relaxed);
        }
    }
    pub fn repeated_acks(&self) -> u64 {
        self.repeated_acks.load(Ordering::Relaxed)
    }
    pub fn count_fast_resend(&self) {
        self.fast_resends.fetch_add(1, Ordering::Relaxed);
    }
    pub fn fast_resends(&self) -> u64 {
        self.fast_resends.load(Ordering::Relaxed)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acks_that_do_not_advance_are_counted_until_one_does() {
        let s = LinkStats::default();
        s.set_acked(64);
        assert_eq!(s.repeated_acks(), 0);
        // Batch 65..=128 lost: the batches after it are stored, each ack still says 64.
        for n in 1..=3 {
            s.set_acked(64);
            assert_eq!(s.repeated_acks(), n);
        }
        // The resend fills the hole.
        s.set_acked(320);
        assert_eq!(s.repeated_acks(), 0);
    }
}
