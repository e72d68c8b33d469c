//! Where the sender stands in the spool's seq stream: the last seq sent, the last acked, and when
//! to go back to the last ack and send again. Kept apart from the Zenoh I/O so that the resend
//! rules can be tested on their own.

use std::time::{Duration, Instant};

/// Repeated acks that start a resend before the timeout (TCP's fast retransmit uses 3 duplicate
/// acks).
pub const FAST_RESEND_AFTER_REPEATED_ACKS: u64 = 3;

/// Why the sender went back to the last ack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resend {
    /// Acks keep arriving without moving: the trainer is storing batches past a missing one.
    Fast,
    /// No ack has moved for `resend_after` (a loss at the end of a burst, a restarted trainer).
    Timeout,
}

pub struct SendWindow {
    last_sent: u64,
    last_acked: u64,
    last_progress: Instant,
    resend_after: Duration,
    /// The ack value a fast resend last started from: once per hole, not once per repeated ack.
    fast_resent_from: Option<u64>,
}

impl SendWindow {
    pub fn new(resend_after: Duration, now: Instant) -> Self {
        Self {
            last_sent: 0,
            last_acked: 0,
            last_progress: now,
            resend_after,
            fast_resent_from: None,
        }
    }

    /// The link is down: everything unacked goes again once it is back.
    pub fn disconnected(&mut self, now: Instant) {
        self.last_progress = now;
        self.last_sent = self.last_acked;
    }

    /// The spool's acked seq; an ack that moves restarts the timeout.
    pub fn acked(&mut self, acked: u64, now: Instant) {
        self.last_sent = self.last_sent.max(acked);
        if acked > self.last_acked {
            self.last_acked = acked;
            self.last_progress = now;
        }
    }

    /// The next batch starts after this seq.
    pub fn last_sent(&self) -> u64 {
        self.last_sent
    }

    pub fn sent(&mut self, last_seq: u64) {
        self.last_sent = self.last_sent.max(last_seq);
    }

    /// Go back to the last ack if acks repeat past a hole or have stalled; says which.
    pub fn check_resend(&mut self, repeated_acks: u64, now: Instant) -> Option<Resend> {
        if self.last_sent <= self.last_acked {
            return None;
        }
        let reason = if repeated_acks >= FAST_RESEND_AFTER_REPEATED_ACKS
            && self.fast_resent_from != Some(self.last_acked)
        {
            self.fast_resent_from = Some(self.last_acked);
            Resend::Fast
        } else if now.duration_since(self.last_progress) > self.resend_after {
            Resend::Timeout
        } else {
            return None;
        };
        self.last_sent = self.last_acked;
        self.last_progress = now;
        Some(reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_acks_resend_from_the_hole_once_and_a_stall_resends_after_the_timeout() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut w = SendWindow::new(Duration::from_secs(2), t0);
        w.sent(64);
        w.acked(64, ms(10));
        w.sent(512); // 65..=128 is lost on the way; the batches after it arrive
        assert_eq!(w.check_resend(2, ms(20)), None, "two repeats are not yet a hole");
        assert_eq!(w.check_resend(3, ms(30)), Some(Resend::Fast));
        assert_eq!(w.last_sent(), 64, "the next batch starts at the hole");
        w.sent(512);
        // More repeats of the same ack (the resent batches are still on their way): no second resend.
        assert_eq!(w.check_resend(7, ms(40)), None);
        // Nothing moves for longer than resend_after: the timeout resends.
        assert_eq!(w.check_resend(7, ms(2_100)), Some(Resend::Timeout));
        // The hole is filled; a new hole at a new ack value gets its own fast resend.
        w.acked(512, ms(2_200));
        w.sent(1024);
        assert_eq!(w.check_resend(3, ms(2_300)), Some(Resend::Fast));
    }

    #[test]
    fn nothing_is_resent_when_everything_sent_is_acked() {
        let t0 = Instant::now();
        let mut w = SendWindow::new(Duration::from_millis(10), t0);
        w.sent(64);
        w.acked(64, t0);
        assert_eq!(w.check_resend(9, t0 + Duration::from_secs(5)), None);
    }
}
