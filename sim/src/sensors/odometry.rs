//! Wheel odometry (integrates wheel speeds, so slip and sinkage make it overestimate) and lidar
//! odometry (true motion plus small noise: a stand-in for LOAM).

use super::gaussian;
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::{LidarOdometryConfig, WheelOdometryConfig};
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::{LidarOdometry, WheelOdometry};

pub struct WheelOdometer {
    cfg: WheelOdometryConfig,
    track_width: f64,
    pose: Pose2,
    /// Encoder gain error of each wheel, redrawn at every reading.
    gain: [f64; 2],
    last_speeds: [f64; 2],
    rng: ChaCha8Rng,
}

impl WheelOdometer {
    pub fn new(cfg: &WheelOdometryConfig, track_width: f64, start: Pose2, rng: ChaCha8Rng) -> Self {
        Self {
            cfg: cfg.clone(),
            track_width,
            pose: start,
            gain: [1.0; 2],
            last_speeds: [0.0; 2],
            rng,
        }
    }

    /// Integrate one physics tick of wheel motion.
    pub fn integrate(&mut self, wheel_v: f64, wheel_omega: f64, dt: f64) {
        let half = wheel_omega * self.track_width / 2.0;
        let left = (wheel_v - half) * self.gain[0];
        let right = (wheel_v + half) * self.gain[1];
        self.last_speeds = [left, right];
        let v = (left + right) / 2.0;
        let omega = (right - left) / self.track_width;
        self.pose = self.pose.advance_arc(v, omega, dt);
    }

    pub fn reading(&mut self, t: f64) -> WheelOdometry {
        let [left, right] = self.last_speeds;
        let out = WheelOdometry {
            t,
            pose: self.pose,
            v: (left + right) / 2.0,
            omega: (right - left) / self.track_width,
            wheel_speeds: [left, right],
        };
        for g in &mut self.gain {
            *g = 1.0 + gaussian(&mut self.rng, self.cfg.encoder_noise);
        }
        out
    }
}

pub struct LidarOdometer {
    cfg: LidarOdometryConfig,
    pose: Pose2,
    last_true: Pose2,
    rng: ChaCha8Rng,
}

impl LidarOdometer {
    pub fn new(cfg: &LidarOdometryConfig, start: Pose2, rng: ChaCha8Rng) -> Self {
        Self {
            cfg: cfg.clone(),
            pose: start,
            last_true: start,
            rng,
        }
    }

    pub fn reading(&mut self, t: f64, true_pose: Pose2) -> LidarOdometry {
        let inc = self.last_true.between(&true_pose);
        let moved = inc.x.hypot(inc.y) > 1e-6 || inc.theta.abs() > 1e-6;
        let noisy = if moved {
            Pose2::new(
                inc.x + gaussian(&mut self.rng, self.cfg.translation_noise),
                inc.y + gaussian(&mut self.rng, self.cfg.translation_noise),
                inc.theta + gaussian(&mut self.rng, self.cfg.rotation_noise),
            )
        } else {
            // Scan matching of a static robot returns (almost exactly) no motion.
            inc
        };
        self.pose = self.pose.compose(&noisy);
        self.last_true = true_pose;
        LidarOdometry { t, pose: self.pose }
    }
}
