//! Where the loop's by-products go: labelled samples and per-cycle telemetry. On a robot the link
//! implements both (`link::sinks`); a run without a trainer passes none. Neither may wait for the
//! network: the loop hands over and moves on.

use std::collections::VecDeque;
use terrapn_protocol::{Sample, Telemetry};

/// Takes labelled samples (the link's spool on a robot, which numbers them and keeps them until the
/// trainer acks them).
pub trait SampleSink {
    /// Move `queued` (oldest first) into the sink, calling `taken` with each sample as numbered by
    /// it. Without `wait` a busy sink takes nothing and returns `false`: the samples stay queued for
    /// the next cycle. With `wait` (the end of a run) it blocks until it can take them. A sink that
    /// cannot write for now (a full disk) leaves the rest queued; one that can never keep a sample
    /// (too large to store) logs it and drops it.
    fn append(&self, queued: &mut VecDeque<Sample>, wait: bool, taken: &mut dyn FnMut(&Sample)) -> bool;
    /// The epoch the sink numbers samples in: seqs are unique only within it (see the spool).
    fn epoch(&self) -> u64;
}

/// Takes the latest cycle's telemetry. A busy sink drops it: the next cycle's is newer anyway.
pub trait TelemetrySink {
    fn offer(&self, telemetry: Telemetry);
}
