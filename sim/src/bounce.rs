//! The body bouncing on its tyres: a Husky has no suspension, so its tyres are the spring and, on soft
//! ground, the soil adds damping. Each of height, roll and pitch follows the ground's through a
//! base-excited mass–spring–damper, q̈ = ω²(q_g − q) + 2ζω(q̇_g − q̇), which passes slow undulation,
//! resonates near ω, and attenuates faster shaking. The IMU then reads the body's acceleration and
//! rates, not the ground's.

/// One degree of freedom.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bounce {
    pub q: f64,
    pub rate: f64,
    pub accel: f64,
    ground_prev: Option<f64>,
}

impl Bounce {
    pub fn at_rest(q: f64) -> Self {
        Self {
            q,
            rate: 0.0,
            accel: 0.0,
            ground_prev: Some(q),
        }
    }

    /// Advance by `dt` towards the ground's value `ground`, with natural frequency `omega` (rad/s)
    /// and damping ratio `zeta` (semi-implicit Euler: stable for ω·dt < 2).
    pub fn step(&mut self, ground: f64, omega: f64, zeta: f64, dt: f64) {
        let ground_rate = self.ground_prev.map_or(0.0, |p| (ground - p) / dt);
        self.ground_prev = Some(ground);
        self.accel = omega * omega * (ground - self.q) + 2.0 * zeta * omega * (ground_rate - self.rate);
        self.rate += self.accel * dt;
        self.q += self.rate * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Steady-state amplitude of the body's acceleration under a unit-amplitude ground sinusoid.
    fn measured_accel_amplitude(f_ground: f64, f_n: f64, zeta: f64) -> f64 {
        let dt = 1e-4;
        let mut b = Bounce::at_rest(0.0);
        let settle = (20.0 / (zeta * TAU * f_n)).max(5.0 / f_ground);
        let total = settle + 4.0 / f_ground;
        let mut peak: f64 = 0.0;
        let steps = (total / dt) as usize;
        for i in 1..=steps {
            let t = i as f64 * dt;
            b.step((TAU * f_ground * t).sin(), TAU * f_n, zeta, dt);
            if t > settle {
                peak = peak.max(b.accel.abs());
            }
        }
        peak
    }

    /// Textbook base-excitation transmissibility: |X/Y| = √((1 + (2ζr)²) / ((1 − r²)² + (2ζr)²)),
    /// and the body's acceleration amplitude is ω_g² · |X|.
    fn textbook(f_ground: f64, f_n: f64, zeta: f64) -> f64 {
        let r = f_ground / f_n;
        let t =
            ((1.0 + (2.0 * zeta * r).powi(2)) / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))).sqrt();
        (TAU * f_ground).powi(2) * t
    }

    #[test]
    fn response_follows_the_textbook_transmissibility() {
        for (f, zeta) in [(3.0, 0.15), (12.0, 0.15), (36.0, 0.15), (36.0, 0.6), (12.0, 0.6)] {
            let got = measured_accel_amplitude(f, 12.0, zeta);
            let want = textbook(f, 12.0, zeta);
            assert!((got / want - 1.0).abs() < 0.03, "f {f} ζ {zeta}: {got} vs {want}");
        }
    }

    #[test]
    fn more_damping_shakes_less_above_resonance() {
        let rigid = measured_accel_amplitude(40.0, 12.0, 0.15);
        let soft = measured_accel_amplitude(40.0, 12.0, 0.6);
        // ζ helps only below ~√2·f_n; far above, the damper transmits more. The model must say so too.
        assert!(soft > rigid, "{soft} vs {rigid}");
        let (rigid, soft) = (
            measured_accel_amplitude(12.0, 12.0, 0.15),
            measured_accel_amplitude(12.0, 12.0, 0.6),
        );
        assert!(soft < 0.4 * rigid, "at resonance {soft} vs {rigid}");
    }
}
