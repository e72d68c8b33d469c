//! 6-DOF IMU: specific force (gravity included) and angular velocity in the body frame, with white
//! noise and a constant per-run bias.

use super::gaussian;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::ImuConfig;
use terrapn_core::sensors::ImuSample;

pub struct ImuModel {
    cfg: ImuConfig,
    accel_bias: [f64; 3],
    gyro_bias: [f64; 3],
    rng: ChaCha8Rng,
}

impl ImuModel {
    pub fn new(cfg: &ImuConfig, mut rng: ChaCha8Rng) -> Self {
        let mut draw = |max: f64| -> [f64; 3] {
            std::array::from_fn(|_| if max > 0.0 { rng.gen_range(-max..=max) } else { 0.0 })
        };
        let accel_bias = draw(cfg.accel_bias);
        let gyro_bias = draw(cfg.gyro_bias);
        Self {
            cfg: cfg.clone(),
            accel_bias,
            gyro_bias,
            rng,
        }
    }

    /// A reading of the true specific force and angular velocity (body frame).
    pub fn measure(&mut self, t: f64, specific_force: [f64; 3], angular_velocity: [f64; 3]) -> ImuSample {
        let mut accel = [0.0; 3];
        let mut gyro = [0.0; 3];
        for i in 0..3 {
            accel[i] = specific_force[i] + self.accel_bias[i] + gaussian(&mut self.rng, self.cfg.accel_noise);
            gyro[i] = angular_velocity[i] + self.gyro_bias[i] + gaussian(&mut self.rng, self.cfg.gyro_noise);
        }
        ImuSample { t, gyro, accel }
    }
}
