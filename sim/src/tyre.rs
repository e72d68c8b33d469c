//! The tyre's enveloping of short bumps: a rolling tyre touches the ground over a contact patch, not
//! at a point, so bumps shorter than the patch barely lift it (Zegelaar's "enveloping" behaviour).
//!
//! Modelled as a Hann-weighted mean of the ground height at points along the direction of travel,
//! spread over the contact length. The weights are symmetric, so a slope passes unchanged; the points
//! are at most a third of the profile's shortest wavelength apart, so the average does not alias the
//! finest bumps back in. Lateral averaging over the tyre's width is left out (the wheel's vertical
//! motion comes from the profile along its track).

/// Most points one contact averages (bounds the cost per physics tick).
const MAX_POINTS: usize = 31;

#[derive(Debug, Clone)]
pub struct TyreContact {
    /// (offset along the heading in m, weight); weights sum to one.
    points: Vec<(f64, f64)>,
}

impl TyreContact {
    /// A contact `length` m long over a profile whose shortest wavelength is 1 / `max_frequency` m.
    /// A zero length is a point contact.
    pub fn new(length: f64, max_frequency: f64) -> Self {
        let wanted = (3.0 * length * max_frequency).ceil() as usize;
        let n = (wanted | 1).clamp(1, MAX_POINTS);
        if n == 1 || length <= 0.0 {
            return Self {
                points: vec![(0.0, 1.0)],
            };
        }
        let raw: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let offset = (k as f64 / (n - 1) as f64 - 0.5) * length;
                let w = (std::f64::consts::PI * (k + 1) as f64 / (n + 1) as f64)
                    .sin()
                    .powi(2);
                (offset, w)
            })
            .collect();
        let total: f64 = raw.iter().map(|p| p.1).sum();
        Self {
            points: raw.into_iter().map(|(o, w)| (o, w / total)).collect(),
        }
    }

    pub fn points(&self) -> usize {
        self.points.len()
    }

    /// The height a wheel centred at (x, y), rolling along `heading`, rests at.
    #[inline]
    pub fn height(&self, x: f64, y: f64, heading: f64, height_at: impl Fn(f64, f64) -> f64) -> f64 {
        let (s, c) = heading.sin_cos();
        self.points
            .iter()
            .map(|&(o, w)| w * height_at(x + o * c, y + o * s))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Amplitude of the contact's response to a unit sinusoid of `wavelength` along x.
    fn gain(tyre: &TyreContact, wavelength: f64) -> f64 {
        (0..400)
            .map(|i| {
                let x = i as f64 * wavelength / 400.0;
                tyre.height(x, 0.3, 0.0, |px, _| (TAU * px / wavelength).sin())
                    .abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn long_waves_pass_and_bumps_shorter_than_the_patch_are_swallowed() {
        let tyre = TyreContact::new(0.1, 64.0);
        assert!(tyre.points() >= 19, "{} points", tyre.points());
        // A 2 m wave: the continuous Hann average over L passes sinc-like, 1 − (πL/λ)²/6·(…) ≈ 0.997.
        assert!((gain(&tyre, 2.0) - 1.0).abs() < 0.01, "{}", gain(&tyre, 2.0));
        // The Hann window's transfer is zero at λ = L/2 and stays below 3 % beyond 2/L cycles per
        // metre; the shortest profile wave (1.6 cm) must not come back by aliasing.
        for wavelength in [0.05, 0.03, 1.0 / 64.0] {
            let g = gain(&tyre, wavelength);
            assert!(g < 0.05, "λ {wavelength}: gain {g}");
        }
    }

    #[test]
    fn a_slope_passes_unchanged_in_any_heading() {
        let tyre = TyreContact::new(0.1, 64.0);
        for heading in [0.0, 0.7, 2.0, -2.5] {
            let h = tyre.height(1.0, 2.0, heading, |x, y| 0.1 * x - 0.05 * y + 1.0);
            assert!((h - (0.1 - 0.1 + 1.0)).abs() < 1e-12, "{heading}: {h}");
        }
    }

    #[test]
    fn zero_length_is_a_point_contact() {
        let tyre = TyreContact::new(0.0, 64.0);
        assert_eq!(tyre.points(), 1);
        assert_eq!(tyre.height(0.3, 0.0, 1.0, |x, _| x), 0.3);
    }
}
