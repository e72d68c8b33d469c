//! Lookups in time-ordered sensor buffers, shared by the aligner and the stuck detector.

use std::collections::VecDeque;

/// The reading nearest to `t` in a time-ordered buffer (binary search: this runs every cycle).
pub(super) fn nearest<T>(buf: &VecDeque<T>, t: f64, time: impl Fn(&T) -> f64) -> Option<&T> {
    let i = buf.partition_point(|x| time(x) < t);
    let after = buf.get(i);
    let before = i.checked_sub(1).and_then(|j| buf.get(j));
    match (before, after) {
        (Some(b), Some(a)) => Some(if t - time(b) <= time(a) - t { b } else { a }),
        (b, a) => b.or(a),
    }
}
