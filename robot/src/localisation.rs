//! Where the robot is: an EKF over wheel odometry, the IMU gyro and lidar odometry, in the spirit of
//! robot_localization on a Husky. The state is (x, y, θ, b): the pose in the odometry frame and the
//! gyro's yaw-rate bias.
//!
//! - **Predict** at every wheel-odometry reading: the wheels give the distance, the gyro (less its
//!   bias) the turn. Wheels alone over-count turns by the surface's turn slip; the gyro does not.
//!   Without a gyro the wheels' yaw rate is used.
//! - **Zero-velocity update**: while the wheels stand still the robot does too, so the gyro's mean
//!   reading is its bias. That is how the bias is learnt, at start-up and at every stop.
//! - **Lidar odometry** (when present) is fused as an absolute pose in its own frame, aligned to ours
//!   at its first reading (robot_localization's absolute mode for a LOAM-like `/odom`).
//!
//! Wheel slip along the track is modelled as noise growing with the distance driven, so the slip that
//! makes a wheel-only robot stop short on grass stays, as far as the physics gives it, when no lidar
//! odometry corrects it.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};
use terrapn_core::config::LocalisationConfig;
use terrapn_core::geometry::{normalize_angle, Pose2};
use terrapn_core::sensors::{ImuSample, LidarOdometry, WheelOdometry};

/// Wheels below these rates read as standing still (m/s, rad/s).
const STILL_V: f64 = 1e-3;
const STILL_OMEGA: f64 = 1e-3;

pub struct PoseEstimator {
    cfg: LocalisationConfig,
    x: Vector4<f64>,
    p: Matrix4<f64>,
    last_wheel_t: Option<f64>,
    /// Gyro z readings since the last wheel reading.
    gyro_sum: f64,
    gyro_n: u32,
    /// Lidar frame → our frame, fixed at the first lidar reading.
    lidar_to_odom: Option<Pose2>,
}

impl PoseEstimator {
    /// Starts at `start` (the first wheel-odometry pose, or a known start) with a small uncertainty.
    pub fn new(cfg: &LocalisationConfig, start: Pose2) -> Self {
        let mut p = Matrix4::zeros();
        p[(0, 0)] = 1e-4;
        p[(1, 1)] = 1e-4;
        p[(2, 2)] = 1e-4;
        // A MEMS gyro's bias: a few mrad/s until the first stop teaches it.
        p[(3, 3)] = 0.01f64.powi(2);
        Self {
            cfg: cfg.clone(),
            x: Vector4::new(start.x, start.y, start.theta, 0.0),
            p,
            last_wheel_t: None,
            gyro_sum: 0.0,
            gyro_n: 0,
            lidar_to_odom: None,
        }
    }

    pub fn pose(&self) -> Pose2 {
        Pose2::new(self.x[0], self.x[1], normalize_angle(self.x[2]))
    }

    /// The estimated gyro bias (rad/s): what the tests check the filter against.
    #[cfg(test)]
    pub fn gyro_bias(&self) -> f64 {
        self.x[3]
    }

    pub fn imu(&mut self, s: &ImuSample) {
        if self.cfg.use_gyro && s.gyro[2].is_finite() {
            self.gyro_sum += s.gyro[2];
            self.gyro_n += 1;
        }
    }

    /// Predict over the interval since the last wheel reading.
    pub fn wheel(&mut self, o: &WheelOdometry) {
        let dt = match self.last_wheel_t {
            Some(t0) if o.t > t0 => o.t - t0,
            Some(_) => return,
            None => {
                self.last_wheel_t = Some(o.t);
                self.gyro_sum = 0.0;
                self.gyro_n = 0;
                return;
            }
        };
        self.last_wheel_t = Some(o.t);
        let (v, omega_wheels) = (finite_or_zero(o.v), finite_or_zero(o.omega));
        let gyro = (self.gyro_n > 0).then(|| self.gyro_sum / f64::from(self.gyro_n));
        let n = self.gyro_n;
        self.gyro_sum = 0.0;
        self.gyro_n = 0;
        let still = v.abs() < STILL_V && omega_wheels.abs() < STILL_OMEGA;
        let rate = match (still, gyro) {
            (true, _) => 0.0,
            (false, Some(g)) => g - self.x[3],
            (false, None) => omega_wheels,
        };
        self.predict(v, rate, gyro.is_some() && !still, dt);
        if let (true, Some(g)) = (still, gyro) {
            self.zero_velocity_update(g, n);
        }
    }

    fn predict(&mut self, v: f64, rate: f64, uses_bias: bool, dt: f64) {
        let theta_mid = self.x[2] + 0.5 * rate * dt;
        let (s, c) = theta_mid.sin_cos();
        let ds = v * dt;
        self.x[0] += ds * c;
        self.x[1] += ds * s;
        self.x[2] += rate * dt;
        let mut f = Matrix4::identity();
        f[(0, 2)] = -ds * s;
        f[(1, 2)] = ds * c;
        if uses_bias {
            f[(2, 3)] = -dt;
        }
        // Along-track slip: variance k² per metre driven; a tenth of it across the track.
        let along = self.cfg.wheel_distance_noise.powi(2) * ds.abs();
        let rot = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let local = Matrix3::from_diagonal(&Vector3::new(
            along,
            0.01 * along,
            self.cfg.yaw_rate_noise.powi(2) * dt,
        ));
        let q3 = rot * local * rot.transpose();
        let mut q = Matrix4::zeros();
        q.fixed_view_mut::<3, 3>(0, 0).copy_from(&q3);
        q[(3, 3)] = self.cfg.gyro_bias_walk.powi(2) * dt;
        self.p = f * self.p * f.transpose() + q;
    }

    /// Standing still: the mean gyro reading over `n` samples measures the bias.
    fn zero_velocity_update(&mut self, gyro_mean: f64, n: u32) {
        let r = self.cfg.yaw_rate_noise.powi(2) / f64::from(n.max(1));
        let innovation = gyro_mean - self.x[3];
        let s = self.p[(3, 3)] + r;
        let k = self.p.column(3) / s;
        self.x += k * innovation;
        self.p -= k * self.p.row(3);
        self.symmetrise();
    }

    pub fn lidar(&mut self, l: &LidarOdometry) {
        let usable = l.pose.x.is_finite() && l.pose.y.is_finite() && l.pose.theta.is_finite();
        if !(self.cfg.use_lidar_odometry && usable) {
            return;
        }
        let offset = *self.lidar_to_odom.get_or_insert_with(|| {
            let here = Pose2::new(self.x[0], self.x[1], self.x[2]);
            here.compose(&inverse(&l.pose))
        });
        let z = offset.compose(&l.pose);
        let h = Matrix3x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let innovation = Vector3::new(
            z.x - self.x[0],
            z.y - self.x[1],
            normalize_angle(z.theta - self.x[2]),
        );
        let r = Matrix3::from_diagonal(&Vector3::new(
            self.cfg.lidar_position_noise.powi(2),
            self.cfg.lidar_position_noise.powi(2),
            self.cfg.lidar_heading_noise.powi(2),
        ));
        let s = h * self.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else { return };
        let k = self.p * h.transpose() * s_inv;
        self.x += k * innovation;
        self.p = (Matrix4::identity() - k * h) * self.p;
        self.symmetrise();
    }

    fn symmetrise(&mut self) {
        self.p = 0.5 * (self.p + self.p.transpose());
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

fn inverse(p: &Pose2) -> Pose2 {
    p.between(&Pose2::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(lidar: bool, gyro: bool) -> LocalisationConfig {
        LocalisationConfig {
            use_lidar_odometry: lidar,
            use_gyro: gyro,
            wheel_distance_noise: 0.05,
            yaw_rate_noise: 0.01,
            gyro_bias_walk: 0.0005,
            lidar_position_noise: 0.02,
            lidar_heading_noise: 0.01,
        }
    }

    fn wheel(t: f64, v: f64, omega: f64) -> WheelOdometry {
        WheelOdometry {
            t,
            pose: Pose2::default(),
            v,
            omega,
            wheel_speeds: [v, v],
        }
    }

    fn imu(t: f64, yaw_rate: f64) -> ImuSample {
        ImuSample {
            t,
            gyro: [0.0, 0.0, yaw_rate],
            accel: [0.0, 0.0, 9.81],
        }
    }

    /// Drive a circle of radius 2 at 0.4 m/s for `seconds`, the wheels over-reading the turn by 20 %
    /// (turn slip) and the gyro carrying a constant bias; stand still first for `still_s`.
    fn circle(est: &mut PoseEstimator, bias: f64, still_s: f64, seconds: f64) -> Pose2 {
        let (v, omega) = (0.4, 0.2);
        let mut truth = Pose2::default();
        let dt = 0.02;
        let mut t = 0.0;
        est.wheel(&wheel(t, 0.0, 0.0));
        while t < still_s + seconds {
            let moving = t >= still_s;
            for k in 1..=2 {
                est.imu(&imu(
                    t + f64::from(k) * dt / 2.0,
                    if moving { omega } else { 0.0 } + bias,
                ));
            }
            t += dt;
            if moving {
                truth = truth.advance_arc(v, omega, dt);
                est.wheel(&wheel(t, v, omega * 1.2));
            } else {
                est.wheel(&wheel(t, 0.0, 0.0));
            }
        }
        truth
    }

    #[test]
    fn the_gyro_bias_is_learnt_standing_and_the_turn_comes_from_the_gyro() {
        let bias = 0.004;
        let mut est = PoseEstimator::new(&cfg(false, true), Pose2::default());
        let truth = circle(&mut est, bias, 5.0, 20.0);
        assert!((est.gyro_bias() - bias).abs() < 2e-4, "bias {}", est.gyro_bias());
        let e = est.pose();
        // 8 m of arc: the wheels' 20 % turn over-read would put the heading 0.8 rad off.
        assert!(
            normalize_angle(e.theta - truth.theta).abs() < 0.01,
            "{e:?} vs {truth:?}"
        );
        assert!(e.distance_to(truth.x, truth.y) < 0.05, "{e:?} vs {truth:?}");
        // Wheels only: the heading is off by the turn slip (a check that the test can tell).
        let mut wheels = PoseEstimator::new(&cfg(false, false), Pose2::default());
        let truth = circle(&mut wheels, bias, 5.0, 20.0);
        assert!((normalize_angle(wheels.pose().theta - truth.theta) - 0.8).abs() < 0.02);
    }

    #[test]
    fn lidar_odometry_pulls_the_estimate_back_when_the_wheels_slip() {
        let mut est = PoseEstimator::new(&cfg(true, true), Pose2::new(1.0, 2.0, 0.5));
        // The lidar's frame starts elsewhere: it is aligned at its first reading.
        let lidar0 = Pose2::new(-3.0, 4.0, -1.0);
        est.lidar(&LidarOdometry { t: 0.0, pose: lidar0 });
        est.wheel(&wheel(0.0, 0.0, 0.0));
        // 10 s straight at 0.5 m/s by the wheels; the body moved 10 % less (slip).
        let mut t = 0.0;
        for i in 1..=500 {
            t = f64::from(i) * 0.02;
            est.imu(&imu(t, 0.0));
            est.wheel(&wheel(t, 0.5, 0.0));
            if i % 5 == 0 {
                let moved = lidar0.compose(&Pose2::new(0.45 * t, 0.0, 0.0));
                est.lidar(&LidarOdometry { t, pose: moved });
            }
        }
        let truth = Pose2::new(1.0, 2.0, 0.5).compose(&Pose2::new(0.45 * t, 0.0, 0.0));
        let e = est.pose();
        assert!(e.distance_to(truth.x, truth.y) < 0.03, "{e:?} vs {truth:?}");
        // The wheels alone would be 0.5 m ahead.
        let mut wheels = PoseEstimator::new(&cfg(false, true), Pose2::new(1.0, 2.0, 0.5));
        wheels.wheel(&wheel(0.0, 0.0, 0.0));
        for i in 1..=500 {
            let t = f64::from(i) * 0.02;
            wheels.imu(&imu(t, 0.0));
            wheels.wheel(&wheel(t, 0.5, 0.0));
        }
        assert!((wheels.pose().distance_to(truth.x, truth.y) - 0.5).abs() < 0.01);
    }
}
