//! Which surfaces got labels at which speeds: a label's vibration grows with speed as much as with
//! roughness, so a collection that drives one surface only fast and another only slow teaches the
//! network that the first is rougher. The table makes such a confound visible.

use std::collections::BTreeMap;
use terrapn_core::speed_bins::SpeedBins;

/// Labelled samples per surface and per speed bin (equal bins over [0, v_max], the last one closed).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SurfaceSpeedCoverage {
    pub v_max: f64,
    pub bins: usize,
    pub counts: BTreeMap<String, Vec<u64>>,
}

impl SurfaceSpeedCoverage {
    pub fn new(v_max: f64, bins: usize) -> Self {
        Self {
            v_max,
            bins: bins.max(1),
            counts: BTreeMap::new(),
        }
    }

    pub fn bin_of(&self, speed: f64) -> usize {
        SpeedBins::new(self.v_max, self.bins).bin_of(speed)
    }

    pub fn add(&mut self, surface: &str, speed: f64) {
        let bin = self.bin_of(speed);
        let row = self
            .counts
            .entry(surface.to_string())
            .or_insert_with(|| vec![0; self.bins]);
        row[bin] += 1;
    }

    /// Surfaces with an empty speed bin.
    pub fn gaps(&self) -> Vec<String> {
        self.counts
            .iter()
            .filter(|(_, row)| row.contains(&0))
            .map(|(s, _)| s.clone())
            .collect()
    }

    /// A markdown table: one row per surface, one column per speed bin.
    pub fn table(&self) -> String {
        let bins = SpeedBins::new(self.v_max, self.bins);
        let mut s = String::from("| surface |");
        for b in 0..self.bins {
            let (lo, hi) = bins.edges(b);
            s += &format!(" {lo:.2}–{hi:.2} m/s |");
        }
        s += "\n|---|";
        s += &"---:|".repeat(self.bins);
        s += "\n";
        for (surface, row) in &self.counts {
            s += &format!("| {surface} |");
            for c in row {
                s += &format!(" {c} |");
            }
            s += "\n";
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_land_in_their_bins_and_gaps_are_named() {
        let mut c = SurfaceSpeedCoverage::new(0.6, 3);
        assert_eq!(
            (
                c.bin_of(0.0),
                c.bin_of(0.19),
                c.bin_of(0.2),
                c.bin_of(0.6),
                c.bin_of(2.0)
            ),
            (0, 0, 1, 2, 2)
        );
        assert_eq!(c.bin_of(f64::NAN), 0);
        for v in [0.1, 0.3, 0.5] {
            c.add("grass", v);
        }
        c.add("tiles", 0.5);
        assert_eq!(c.counts["grass"], vec![1, 1, 1]);
        assert_eq!(c.gaps(), vec!["tiles".to_string()]);
        assert!(c.table().contains("| tiles | 0 | 0 | 1 |"), "{}", c.table());
    }

    #[test]
    fn a_samples_speed_is_its_mean_absolute_speed() {
        let sample = |velocities: Vec<[f32; 2]>| terrapn_protocol::Sample {
            seq: 1,
            t: 0.0,
            patch_size: 8,
            patch_rgb: vec![0; 192],
            velocities,
            label: [0.0; 4],
            surface: None,
        };
        assert!((sample(vec![[0.2, 0.0], [-0.4, 1.0]]).speed() - 0.3).abs() < 1e-6);
        assert_eq!(sample(Vec::new()).speed(), 0.0);
    }
}
