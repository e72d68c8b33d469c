//! Simulated sensors. Each owns its noise stream, so enabling one never changes another's readings.

pub mod camera;
pub mod imu;
pub mod lidar;
pub mod odometry;

/// A fixed-rate schedule on the physics clock.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    period: f64,
    next: f64,
}

impl Schedule {
    pub fn new(rate_hz: f64) -> Self {
        Self {
            period: 1.0 / rate_hz,
            next: 0.0,
        }
    }

    /// True when a reading is due at time `t` (fires at most once per call).
    pub fn due(&mut self, t: f64) -> bool {
        if t + 1e-9 >= self.next {
            self.next += self.period;
            if self.next <= t {
                // Never build a backlog: skip to the next slot after t.
                self.next = t + self.period;
            }
            true
        } else {
            false
        }
    }

    /// The first reading falls due at `t` (a clock started there, [`crate::Simulator::with_clock_at`]),
    /// so the readings keep the phase they have on a clock started at 0.
    pub fn start_at(&mut self, t: f64) {
        self.next = t;
    }

    pub fn period(&self) -> f64 {
        self.period
    }
}

/// A Gaussian sample from a seeded stream.
pub fn gaussian(rng: &mut rand_chacha::ChaCha8Rng, std: f64) -> f64 {
    use rand_distr::Distribution;
    if std <= 0.0 {
        return 0.0;
    }
    rand_distr::Normal::new(0.0, std).map_or(0.0, |n| n.sample(rng))
}
