//! Road profiles: a height field per surface whose displacement spectrum follows ISO 8608,
//! G_d(n) = G_d(n0)·(n/n0)⁻² with n0 = 0.1 cycles/m.
//!
//! The field is a sum of octaves of smooth (C2) value noise. Octave k covers the band
//! [f_k/√2, f_k·√2] and is scaled so its variance equals the PSD's integral over that band,
//! G_d(n0)·n0²·(√2 − 1/√2)/f_k. Vibration then follows from physics: a wheel rolling at speed v over
//! the profile feels z̈ = v²·z''(s), so vertical acceleration grows with both roughness and speed.

use crate::hash;

const N0: f64 = 0.1;

/// Height fields of all surfaces of a world.
pub struct RoadProfiles {
    /// Per surface: (frequency, amplitude) of each octave.
    octaves: Vec<Vec<(f64, f64)>>,
    seed: u64,
}

impl RoadProfiles {
    pub fn new(roughness_gd: &[f64], min_freq: f64, max_freq: f64, seed: u64) -> Self {
        let norm = value_noise_std();
        let octaves = roughness_gd
            .iter()
            .map(|&gd| {
                let mut v = Vec::new();
                let mut f = min_freq;
                while f <= max_freq * 1.0001 {
                    let band_variance =
                        gd * N0 * N0 * (std::f64::consts::SQRT_2 - std::f64::consts::FRAC_1_SQRT_2) / f;
                    v.push((f, band_variance.sqrt() / norm));
                    f *= 2.0;
                }
                v
            })
            .collect();
        Self { octaves, seed }
    }

    /// Ground height (m) of `surface` at world point (x, y).
    #[inline]
    pub fn height(&self, surface: u8, x: f64, y: f64) -> f64 {
        let Some(octaves) = self.octaves.get(usize::from(surface)) else {
            return 0.0;
        };
        let base = self.seed ^ (u64::from(surface) << 48);
        octaves
            .iter()
            .enumerate()
            .map(|(k, &(f, a))| a * value_noise(base.wrapping_add(k as u64 * 0x9E37), x * f, y * f))
            .sum()
    }

    /// Standard deviation of the height of a surface (m), from its octaves.
    pub fn height_std(&self, surface: u8) -> f64 {
        let norm = value_noise_std();
        self.octaves.get(usize::from(surface)).map_or(0.0, |o| {
            o.iter().map(|&(_, a)| (a * norm).powi(2)).sum::<f64>().sqrt()
        })
    }
}

#[inline]
fn quintic(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lattice(seed: u64, ix: i64, iy: i64) -> f64 {
    2.0 * hash::unit(hash::cell(seed, ix, iy)) - 1.0
}

/// 2D value noise with quintic interpolation: continuous up to the second derivative, so the
/// accelerations it produces are finite.
#[inline]
pub fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    let (ix, iy) = (hash::floor_i64(x), hash::floor_i64(y));
    let (fx, fy) = (ix as f64, iy as f64);
    let (tx, ty) = (quintic(x - fx), quintic(y - fy));
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    let top = a + (b - a) * tx;
    let bottom = c + (d - c) * tx;
    top + (bottom - top) * ty
}

/// Standard deviation of [`value_noise`], measured once on a fixed grid (deterministic).
fn value_noise_std() -> f64 {
    static STD: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *STD.get_or_init(|| {
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        let n = 200;
        for i in 0..n {
            for j in 0..n {
                let v = value_noise(12345, i as f64 * 0.377, j as f64 * 0.419);
                sum += v;
                sum2 += v * v;
            }
        }
        let count = (n * n) as f64;
        (sum2 / count - (sum / count).powi(2)).sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rougher_surfaces_have_larger_heights() {
        let p = RoadProfiles::new(&[16e-6, 256e-6], 0.5, 20.0, 3);
        let std = |s: u8| {
            let h: Vec<f64> = (0..5000).map(|i| p.height(s, i as f64 * 0.013, 0.37)).collect();
            let m = h.iter().sum::<f64>() / h.len() as f64;
            (h.iter().map(|x| (x - m).powi(2)).sum::<f64>() / h.len() as f64).sqrt()
        };
        let (a, c) = (std(0), std(1));
        assert!(c > 2.5 * a, "class C {c} vs class A {a}");
        // The measured spread is close to what the PSD predicts (within a factor of two).
        assert!(
            a > 0.5 * p.height_std(0) && a < 2.0 * p.height_std(0),
            "{a} vs {}",
            p.height_std(0)
        );
    }

    #[test]
    fn noise_is_continuous() {
        let a = value_noise(1, 3.999_999, 2.5);
        let b = value_noise(1, 4.000_001, 2.5);
        assert!((a - b).abs() < 1e-4);
    }
}
