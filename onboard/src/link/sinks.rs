//! The link as the runtime's sample and telemetry sink: samples into the spool (which the sender
//! drains), telemetry into the slot the publisher reads at its own rate. `try_lock` unless asked to
//! wait, so a compaction's fsync holding the spool never stalls a control cycle.

use super::Link;
use std::collections::VecDeque;
use terrapn_protocol::{Sample, Telemetry};
use terrapn_robot::{SampleSink, TelemetrySink};

impl SampleSink for Link {
    fn append(&self, queued: &mut VecDeque<Sample>, wait: bool, taken: &mut dyn FnMut(&Sample)) -> bool {
        let guard = if wait {
            self.spool.lock().ok()
        } else {
            self.spool.try_lock().ok()
        };
        let Some(mut spool) = guard else {
            return false;
        };
        while let Some(sample) = queued.pop_front() {
            match spool.append(sample.clone()) {
                Ok(seq) => taken(&Sample { seq, ..sample }),
                // A full disk: the sample waits at the head of the queue for the next cycle (the
                // spool logs the failure once).
                Err(e) if e.is_transient() => {
                    queued.push_front(sample);
                    break;
                }
                Err(e) => tracing::error!("{e}"),
            }
        }
        true
    }

    fn epoch(&self) -> u64 {
        // Never the spool's lock here: the control loop asks, and a compaction may hold it.
        self.epoch
    }
}

impl TelemetrySink for Link {
    fn offer(&self, mut telemetry: Telemetry) {
        let Ok(mut slot) = self.telemetry.try_lock() else {
            return;
        };
        if let Ok(spool) = self.spool.try_lock() {
            telemetry.spool_pending = spool.pending();
            telemetry.spool_dropped = spool.dropped();
        }
        *slot = Some(telemetry);
    }
}
