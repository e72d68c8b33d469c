//! 2D lidar: beams over a full turn, ray-cast against the obstacles.

use super::gaussian;
use crate::world::World;
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::LidarConfig;
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::LaserScan;

pub struct Lidar {
    cfg: LidarConfig,
    /// Unit directions of the beams in the robot frame.
    beams: Vec<(f64, f64)>,
    angle_min: f64,
    angle_increment: f64,
    rng: ChaCha8Rng,
}

impl Lidar {
    pub fn new(cfg: &LidarConfig, rng: ChaCha8Rng) -> Self {
        let angle_min = -std::f64::consts::PI;
        let angle_increment = std::f64::consts::TAU / f64::from(cfg.beams);
        let beams = (0..cfg.beams)
            .map(|i| (angle_min + f64::from(i) * angle_increment).sin_cos())
            .map(|(s, c)| (c, s))
            .collect();
        Self {
            cfg: cfg.clone(),
            beams,
            angle_min,
            angle_increment,
            rng,
        }
    }

    pub fn scan(&mut self, t: f64, pose: &Pose2, world: &World) -> LaserScan {
        let (s, c) = pose.theta.sin_cos();
        let max = self.cfg.range_max;
        let ranges = self
            .beams
            .iter()
            .map(|&(bx, by)| {
                let (dx, dy) = (c * bx - s * by, s * bx + c * by);
                match world.ray_cast(pose.x, pose.y, dx, dy, max) {
                    Some((d, _)) => {
                        let r = d + gaussian(&mut self.rng, self.cfg.range_noise);
                        if r < self.cfg.range_min || r >= max {
                            max as f32
                        } else {
                            r as f32
                        }
                    }
                    None => max as f32,
                }
            })
            .collect();
        LaserScan {
            t,
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            range_min: self.cfg.range_min,
            range_max: max,
            ranges,
        }
    }
}
