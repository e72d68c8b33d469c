//! The tyre's enveloping of short bumps: a rolling tyre touches the ground over a contact patch, not
//! at a point, so bumps shorter than the patch barely lift it (Zegelaar's "enveloping" behaviour).
//!
//! Modelled as a Hann-weighted mean of the ground height at points along the direction of travel,
//! spread over the contact length. The weights are symmetric, so a slope passes unchanged; the points
//! are at most a third of the profile's shortest wavelength apart, so the average does not alias the
//! finest bumps back in.
//!
//! The line lies along the wheel's *track* (the direction its contact point moves over the ground,
//! [`wheel_track_heading`]), not along the body's heading. A skid-steer wheel in a turn slides
//! sideways as well as rolling; a line along the heading then swept across the finest bumps side-on
//! and passed them unfiltered (at 0.45 m/s and 0.5 rad/s the simulated concrete shook 4.5× more than
//! straight, with az four times larger). A real contact patch is about as wide as it is long, so it
//! envelops bumps in whichever direction it moves; a line along the motion keeps that at the cost
//! of one line. Lateral averaging across the track is left out (the wheel's vertical motion comes
//! from the profile along its track).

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

/// Heading (rad, world frame) of the ground track of a wheel at body point `wheel` (x forward, y
/// left, m) of a body at `heading` moving at `v` (m/s) and `omega` (rad/s): the direction of
/// v·x̂ + ω × r. At rest the body's heading.
pub fn wheel_track_heading(heading: f64, v: f64, omega: f64, wheel: (f64, f64)) -> f64 {
    let (along, across) = (v - omega * wheel.1, omega * wheel.0);
    if along.hypot(across) < 1e-9 {
        return heading;
    }
    heading + across.atan2(along)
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

    #[test]
    fn a_wheel_tracks_along_its_own_ground_velocity() {
        use std::f64::consts::FRAC_PI_2;
        let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
        // Straight: every wheel along the heading.
        assert!(near(wheel_track_heading(0.3, 0.5, 0.0, (0.25, 0.28)), 0.3));
        // Turning on the spot (ω > 0, counter-clockwise): the front-left wheel at (0.25, 0.28) moves
        // along ω × r = (−0.28ω, 0.25ω): back and to the left.
        let fl = wheel_track_heading(0.0, 0.0, 1.0, (0.25, 0.28));
        assert!(near(fl, 0.25f64.atan2(-0.28)), "{fl}");
        // A wheel on the turn's centre line, ahead of it, slides straight sideways on the spot.
        assert!(near(wheel_track_heading(0.0, 0.0, 1.0, (0.3, 0.0)), FRAC_PI_2));
        // Driving and turning: v − ω·y along, ω·x across (the rear-right wheel at (−0.25, −0.28)).
        let rr = wheel_track_heading(1.0, 0.45, 0.5, (-0.25, -0.28));
        assert!(near(rr, 1.0 + (-0.125f64).atan2(0.45 + 0.14)), "{rr}");
        // At rest: the heading.
        assert!(near(wheel_track_heading(-2.0, 0.0, 0.0, (0.25, 0.28)), -2.0));
    }

    /// A wheel sliding sideways over bumps shorter than the contact is not shaken by them, as when
    /// it rolls over them; the old line along the heading passed them in full.
    #[test]
    fn a_wheel_sliding_sideways_envelops_short_bumps_as_one_rolling_does() {
        let tyre = TyreContact::new(0.1, 64.0);
        let bumps = |_: f64, y: f64| (TAU * y / 0.03).sin();
        let sliding = wheel_track_heading(0.0, 0.0, 1.0, (0.3, 0.0));
        let swing = |heading: f64| {
            (0..300)
                .map(|i| tyre.height(0.0, i as f64 * 1e-4, heading, bumps).abs())
                .fold(0.0, f64::max)
        };
        assert!(swing(sliding) < 0.05, "{}", swing(sliding));
        assert!(
            swing(0.0) > 0.99,
            "a line along the heading feels the bumps: {}",
            swing(0.0)
        );
    }
}
