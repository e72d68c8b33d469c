//! The global layer's Dijkstra frontier: cells waiting to be settled, handed out in the order of
//! (cost-to-go, cell index), the order std's `BinaryHeap` with lazy deletion gave them.
//!
//! Why buckets instead of a heap: sifting through a heap of hundreds of cells took half the layer's
//! time (a heap's comparisons are unpredictable branches). Costs here are cut into buckets narrower
//! than the cheapest move of the grid. A cell settled from bucket b can only offer its neighbours
//! costs in later buckets, so when the search reaches a bucket, the bucket is complete: it is sorted
//! once and handed out in order. Buckets are a dense array from the cheapest cost offered; a cost
//! too far ahead for it waits in an overflow list until the array is used up. The width only sets
//! the speed: an offer that lands in the bucket being handed out is put in its place, so the order
//! holds for any width and any costs.
//!
//! Like the heap it replaces, a cell offered again at a lower cost leaves its old entry behind;
//! the search skips entries it has already settled (see [`super::global_layer`]). So the entries
//! are bounded by the offers, at most 8 per cell of the window, and the bucket headers by
//! [`MAX_BUCKETS`].

/// At most this many buckets are held at once (24 MiB of empty bucket headers at most).
const MAX_BUCKETS: usize = 1 << 20;

/// An entry: the cost's bit pattern, which for non-negative costs orders like the value, and the
/// cell.
type Entry = (u64, u32);

/// Cells waiting to be settled, cheapest first.
pub struct Frontier {
    /// The width of a bucket (cost units).
    width: f64,
    /// The cost where bucket 0 starts.
    origin: f64,
    /// Bucket k holds the entries with costs in [origin + k·width, origin + (k + 1)·width).
    buckets: Vec<Vec<Entry>>,
    /// The bucket being handed out; the ones before it are empty.
    current: usize,
    /// The current bucket's entries, sorted with the cheapest last (popped from the end).
    ready: Vec<Entry>,
    /// Entries beyond the buckets (or offered before the first pop), unsorted.
    overflow: Vec<Entry>,
}

impl Frontier {
    /// An empty frontier whose buckets are `width` wide: any positive width is correct, one just
    /// below the cheapest move is fastest (no bucket then receives offers while it is handed out).
    pub fn new(width: f64) -> Self {
        Self {
            width: if width.is_finite() && width > 0.0 {
                width
            } else {
                f64::MAX
            },
            origin: 0.0,
            buckets: Vec::new(),
            current: 0,
            ready: Vec::new(),
            overflow: Vec::new(),
        }
    }

    /// Offer `cell` at cost `cost` (non-negative and finite, as the layer's costs are).
    pub fn offer(&mut self, cell: usize, cost: f64) {
        let entry = (cost.to_bits(), cell as u32);
        if self.buckets.is_empty() {
            self.overflow.push(entry);
            return;
        }
        // The bucket, as a float: a cost before the next bucket (or NaN) goes in its place in
        // `ready`. No `floor`: past that test the value is positive, where truncation is the floor
        // (and baseline x86-64 has no instruction for `floor`, only a call).
        let k = (cost - self.origin) / self.width;
        let later_bucket = k >= (self.current + 1) as f64;
        if !later_bucket {
            let at = self.ready.partition_point(|e| *e > entry);
            self.ready.insert(at, entry);
        } else if k < MAX_BUCKETS as f64 {
            let k = k as usize;
            if k >= self.buckets.len() {
                self.buckets.resize_with(k + 1, Vec::new);
            }
            self.buckets[k].push(entry);
        } else {
            self.overflow.push(entry);
        }
    }

    /// The cheapest entry, taken out: a cell and the cost it was offered at; `None` when empty.
    pub fn pop(&mut self) -> Option<(usize, f64)> {
        loop {
            if let Some((bits, cell)) = self.ready.pop() {
                return Some((cell as usize, f64::from_bits(bits)));
            }
            if !self.next_bucket() && !self.refill() {
                return None;
            }
        }
    }

    /// Move to the next non-empty bucket and sort it into `ready`; `false` when none is left.
    fn next_bucket(&mut self) -> bool {
        while self.current + 1 < self.buckets.len() {
            self.current += 1;
            if !self.buckets[self.current].is_empty() {
                std::mem::swap(&mut self.ready, &mut self.buckets[self.current]);
                self.ready.sort_unstable_by(|a, b| b.cmp(a));
                return true;
            }
        }
        false
    }

    /// Start the buckets again at the cheapest overflow entry, spread the overflow into them and
    /// sort the first into `ready`; `false` when the overflow is empty too.
    fn refill(&mut self) -> bool {
        let Some(&(cheapest, _)) = self.overflow.iter().min() else {
            return false;
        };
        self.origin = f64::from_bits(cheapest);
        self.buckets.clear();
        self.buckets.push(Vec::new());
        self.current = 0;
        for entry in std::mem::take(&mut self.overflow) {
            // Not below 0: the origin is the cheapest entry (and `as` truncates, the floor there).
            let k = (f64::from_bits(entry.0) - self.origin) / self.width;
            if k < MAX_BUCKETS as f64 {
                let k = k.max(0.0) as usize;
                if k >= self.buckets.len() {
                    self.buckets.resize_with(k + 1, Vec::new);
                }
                self.buckets[k].push(entry);
            } else {
                self.overflow.push(entry);
            }
        }
        std::mem::swap(&mut self.ready, &mut self.buckets[0]);
        self.ready.sort_unstable_by(|a, b| b.cmp(a));
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    /// A small deterministic generator, so the test needs no dependency.
    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *state >> 33
    }

    /// Random offers (ties, costs out of order, repeats of a cell) interleaved with pops, against
    /// std's heap given the same entries; returns how many entries came out.
    fn pops_like_a_binary_heap(width: f64, cost_scale: f64, seed: u64) -> usize {
        let mut state = seed;
        let mut frontier = Frontier::new(width);
        let mut heap = BinaryHeap::new();
        let mut popped = 0;
        for round in 0..8000 {
            if round % 3 == 2 || round >= 5000 {
                let theirs = heap
                    .pop()
                    .map(|Reverse((bits, i)): Reverse<(u64, usize)>| (i, f64::from_bits(bits)));
                assert_eq!(frontier.pop(), theirs, "width {width}, round {round}");
                popped += usize::from(theirs.is_some());
                continue;
            }
            let cell = lcg(&mut state) as usize % 300;
            let cost = (lcg(&mut state) % 40) as f64 * cost_scale;
            frontier.offer(cell, cost);
            heap.push(Reverse((cost.to_bits(), cell)));
        }
        assert!(heap.is_empty(), "the test did not drain the heap");
        assert_eq!(frontier.pop(), None);
        popped
    }

    #[test]
    fn entries_leave_in_the_order_std_binary_heap_gives_them() {
        // The layer's width (buckets narrower than the costs' spacing), one cost per bucket, many
        // per bucket, one bucket for everything, widths that are not widths, and costs spread over
        // more buckets than are held at once (the overflow).
        for (width, scale) in [
            (0.2, 0.25),
            (0.25, 0.25),
            (3.0, 0.25),
            (1e9, 0.25),
            (0.0, 0.25),
            (f64::NAN, 0.25),
            (1e-3, 1e3),
        ] {
            let popped = pops_like_a_binary_heap(width, scale, 7);
            assert!(popped > 3000, "width {width}: only {popped} pops");
        }
    }
}
