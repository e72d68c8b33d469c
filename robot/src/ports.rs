//! The ports: everything the robot's runtime exchanges with the world beyond its sensors and
//! commands (those go through `terrapn_core::robot_io`). The runtime defines them and adapters
//! implement them (the link in `terrapn-onboard` implements all three), so nothing here imports an
//! adapter, and a run without a trainer passes none.
//!
//! - [`SampleSink`]: where labelled samples go.
//! - [`TelemetrySink`]: where the per-cycle telemetry goes.
//! - [`ModelSource`]: where the cost model comes from (fixed weights, or the link's hot-swapped ones).
//!
//! None may wait for the network: the loop hands over, takes its snapshot and moves on.

use std::collections::VecDeque;
use std::sync::Arc;
use terrapn_costnet::CostModel;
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

/// Where the cost model comes from. The loop takes one snapshot per cycle, so a hot swap lands
/// between two frames, never inside one.
pub trait ModelSource {
    fn current(&self) -> Option<Arc<CostModel>>;
}

/// Weights loaded once (`--weights`), or none.
pub struct FixedModel(pub Option<Arc<CostModel>>);

impl ModelSource for FixedModel {
    fn current(&self) -> Option<Arc<CostModel>> {
        self.0.clone()
    }
}
