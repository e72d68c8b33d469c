//! Equal speed bins over [0, v_max], the last one closed (faster speeds count in it): how every figure
//! per speed is binned (the collection's coverage table, `terrapn-trainer eval`, `terrapn-eval
//! label-bound`), so that their bins are the same bins.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedBins {
    pub v_max: f64,
    pub bins: usize,
}

impl SpeedBins {
    /// At least one bin.
    pub fn new(v_max: f64, bins: usize) -> Self {
        Self {
            v_max,
            bins: bins.max(1),
        }
    }

    /// The bin of `speed` (m/s); a speed that is not a number counts in the first.
    pub fn bin_of(&self, speed: f64) -> usize {
        let b = (speed / self.v_max * self.bins as f64).floor();
        if b.is_finite() {
            (b.max(0.0) as usize).min(self.bins - 1)
        } else if b > 0.0 {
            self.bins - 1
        } else {
            0
        }
    }

    /// Bin `b`'s edges (m/s).
    pub fn edges(&self, b: usize) -> (f64, f64) {
        let n = self.bins as f64;
        (self.v_max * b as f64 / n, self.v_max * (b + 1) as f64 / n)
    }
}

#[cfg(test)]
mod tests {
    use super::SpeedBins;

    #[test]
    fn speeds_land_in_their_bins_and_edges_tile_the_range() {
        let bins = SpeedBins::new(0.6, 3);
        let got = [0.0, 0.19, 0.2, 0.59, 0.6, 2.0, f64::INFINITY, f64::NAN, -1.0].map(|v| bins.bin_of(v));
        assert_eq!(got, [0, 0, 1, 2, 2, 2, 2, 0, 0]);
        let close = |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() < 1e-12 && (b - d).abs() < 1e-12;
        assert!(close(bins.edges(0), (0.0, 0.2)), "{:?}", bins.edges(0));
        assert!(close(bins.edges(2), (0.4, 0.6)), "{:?}", bins.edges(2));
        assert_eq!(SpeedBins::new(0.6, 0).bins, 1);
    }
}
