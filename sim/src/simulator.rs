//! One clock for the whole simulated robot: physics at `physics_hz`, each sensor on its own schedule.

use crate::appearance::GroundAppearance;
use crate::dynamics::{Drive, SurfaceEffect};
use crate::profile::RoadProfiles;
use crate::sensors::camera::CameraRenderer;
use crate::sensors::imu::ImuModel;
use crate::sensors::lidar::Lidar;
use crate::sensors::odometry::{LidarOdometer, WheelOdometer};
use crate::sensors::Schedule;
use crate::world::World;
use crate::{hash, SimError};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_core::sensors::{CameraFrame, ImuSample, LaserScan, LidarOdometry, WheelOdometry};

const GRAVITY: f64 = 9.81;
/// How far deformable ground lets the body sink at full sinkage (m).
const MAX_SINKAGE: f64 = 0.08;

/// What a run varies.
#[derive(Debug, Clone, Copy)]
pub struct SimOptions {
    /// Seeds every noise stream and the start-pose jitter.
    pub seed: u64,
    /// Render camera frames (the most expensive sensor).
    pub render_camera: bool,
    /// Start here instead of the world's start pose (no jitter then).
    pub start: Option<Pose2>,
    /// Apply the world's start jitter (evaluation trials).
    pub jitter_start: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            render_camera: true,
            start: None,
            jitter_start: false,
        }
    }
}

#[derive(Debug, Clone)]
pub enum SensorEvent {
    Imu(ImuSample),
    WheelOdometry(WheelOdometry),
    LidarOdometry(LidarOdometry),
    Scan(LaserScan),
    Camera(CameraFrame),
}

/// The truth the robot never sees: for tests and evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct GroundTruth {
    pub t: f64,
    pub pose: Pose2,
    /// Body velocities.
    pub v: f64,
    pub omega: f64,
    /// Wheel velocities (what encoders measure).
    pub wheel_v: f64,
    pub wheel_omega: f64,
    /// Surface index under each wheel: front-left, front-right, rear-left, rear-right.
    pub wheel_surfaces: [u8; 4],
    /// Vertical position of the body (m) and its acceleration (m/s²).
    pub z: f64,
    pub z_accel: f64,
    pub roll: f64,
    pub pitch: f64,
    pub sinkage: f64,
    pub stuck: bool,
    pub in_contact: bool,
    /// Number of times the footprint has hit an obstacle.
    pub collisions: u32,
}

pub struct Simulator {
    world: World,
    look: GroundAppearance,
    profiles: RoadProfiles,
    drive: Drive,
    camera: CameraRenderer,
    imu: ImuModel,
    wheel_odometry: WheelOdometer,
    lidar_odometry: LidarOdometer,
    lidar: Lidar,
    schedules: [Schedule; 5],
    render_camera: bool,
    dt: f64,
    tick: u64,
    command: (f64, f64),
    truth: GroundTruth,
    /// Previous two body heights and the previous roll/pitch, for finite differences.
    z_hist: [f64; 2],
    tilt_prev: (f64, f64),
    /// Wheel contact points in the robot frame (FL, FR, RL, RR).
    wheel_points: [(f64, f64); 4],
}

impl Simulator {
    pub fn new(config: &ConfigSet, world_cfg: &WorldConfig, opts: SimOptions) -> Result<Self, SimError> {
        let world = World::new(config, world_cfg)?;
        // Appearance and road profile belong to the place, not the trial: seeded by the world's name.
        let place_seed = hash::of_str(&world_cfg.name);
        let look = GroundAppearance::load(config, place_seed)?;
        let gd: Vec<f64> = config.surfaces.surfaces.iter().map(|s| s.roughness_gd).collect();
        let profiles = RoadProfiles::new(
            &gd,
            config.sim.profile_min_frequency,
            config.sim.profile_max_frequency,
            place_seed,
        );
        let stream = |k: u64| ChaCha8Rng::seed_from_u64(hash::mix(opts.seed ^ hash::mix(k)));
        let mut start_rng = stream(1);
        let start = opts.start.unwrap_or_else(|| {
            let s = world_cfg.start;
            let j = world_cfg.start_jitter;
            let mut pose = Pose2::new(s.x, s.y, s.theta_deg.to_radians());
            if opts.jitter_start {
                let r = j.xy * start_rng.gen::<f64>().sqrt();
                let a = start_rng.gen_range(0.0..std::f64::consts::TAU);
                pose.x += r * a.cos();
                pose.y += r * a.sin();
                pose.theta += j.theta_deg.to_radians() * start_rng.gen_range(-1.0..=1.0);
            }
            pose
        });
        let model = CameraModel::from_config(&config.camera);
        let texels = (0..config.surfaces.surfaces.len() as u8)
            .map(|s| look.texels_per_metre(s))
            .fold(1.0, f64::max);
        let camera = CameraRenderer::new(&model, texels, config.sim.haze_distance);
        let r = &config.robot;
        let (hb, ht) = (r.wheel_base / 2.0, r.track_width / 2.0);
        let s = &config.sensors;
        let mut sim = Self {
            drive: Drive::new(r, start),
            imu: ImuModel::new(&s.imu, stream(2)),
            wheel_odometry: WheelOdometer::new(&s.wheel_odometry, r.track_width, start, stream(3)),
            lidar_odometry: LidarOdometer::new(&s.lidar_odometry, start, stream(4)),
            lidar: Lidar::new(&s.lidar, stream(5)),
            schedules: [
                Schedule::new(s.imu.rate_hz),
                Schedule::new(s.wheel_odometry.rate_hz),
                Schedule::new(s.lidar_odometry.rate_hz),
                Schedule::new(s.lidar.rate_hz),
                Schedule::new(config.camera.rate_hz),
            ],
            render_camera: opts.render_camera,
            dt: 1.0 / config.sim.physics_hz,
            tick: 0,
            command: (0.0, 0.0),
            truth: GroundTruth {
                pose: start,
                ..Default::default()
            },
            z_hist: [0.0; 2],
            tilt_prev: (0.0, 0.0),
            wheel_points: [(hb, ht), (hb, -ht), (-hb, ht), (-hb, -ht)],
            world,
            look,
            profiles,
            camera,
        };
        sim.update_contact();
        let z0 = sim.truth.z;
        sim.z_hist = [z0, z0];
        sim.tilt_prev = (sim.truth.roll, sim.truth.pitch);
        Ok(sim)
    }

    pub fn world(&self) -> &World {
        &self.world
    }
    pub fn appearance(&self) -> &GroundAppearance {
        &self.look
    }
    pub fn profiles(&self) -> &RoadProfiles {
        &self.profiles
    }
    pub fn camera_model(&self) -> &CameraModel {
        self.camera.model()
    }
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }
    pub fn time(&self) -> f64 {
        self.truth.t
    }
    pub fn physics_dt(&self) -> f64 {
        self.dt
    }

    /// The velocity command the robot tracks from now on.
    pub fn set_command(&mut self, v: f64, omega: f64) {
        self.command = (v, omega);
    }

    pub fn command(&self) -> (f64, f64) {
        self.command
    }

    /// Render the camera at the current true pose (independent of the camera schedule).
    pub fn render_camera(&self) -> image::RgbImage {
        self.camera.render(&self.truth.pose, &self.world, &self.look)
    }

    /// Advance by `seconds` (rounded to physics ticks), appending sensor readings to `out`.
    pub fn run_for(&mut self, seconds: f64, out: &mut Vec<SensorEvent>) {
        let ticks = (seconds / self.dt).round().max(0.0) as u64;
        for _ in 0..ticks {
            self.step(out);
        }
    }

    /// One physics tick.
    pub fn step(&mut self, out: &mut Vec<SensorEvent>) {
        let surfaces = self
            .truth
            .wheel_surfaces
            .map(|i| &self.world.surfaces[usize::from(i)]);
        let effect = SurfaceEffect::blend(&surfaces);
        let (cv, cw) = self.command;
        let new_contact = self.drive.step(cv, cw, &effect, self.dt, &self.world);
        self.tick += 1;
        let t = self.tick as f64 * self.dt;
        let d = self.drive.state;
        let tr = &mut self.truth;
        tr.t = t;
        tr.pose = d.pose;
        tr.v = d.body_v;
        tr.omega = d.body_omega;
        tr.wheel_v = d.wheel_v;
        tr.wheel_omega = d.wheel_omega;
        tr.sinkage = d.sinkage;
        tr.stuck = d.stuck;
        tr.in_contact = d.in_contact;
        if new_contact {
            tr.collisions += 1;
        }
        self.update_contact();
        let z = self.truth.z;
        self.truth.z_accel = (z - 2.0 * self.z_hist[0] + self.z_hist[1]) / (self.dt * self.dt);
        self.z_hist = [z, self.z_hist[0]];
        let roll_rate = (self.truth.roll - self.tilt_prev.0) / self.dt;
        let pitch_rate = (self.truth.pitch - self.tilt_prev.1) / self.dt;
        self.tilt_prev = (self.truth.roll, self.truth.pitch);
        self.wheel_odometry.integrate(d.wheel_v, d.wheel_omega, self.dt);

        if self.schedules[0].due(t) {
            let heading_frame = Vector3::new(
                d.body_accel,
                d.body_v * d.body_omega,
                self.truth.z_accel + GRAVITY,
            );
            let tilt = Rotation3::from_euler_angles(self.truth.roll, self.truth.pitch, 0.0);
            let f = tilt.inverse() * heading_frame;
            let sample = self
                .imu
                .measure(t, [f.x, f.y, f.z], [roll_rate, pitch_rate, d.body_omega]);
            out.push(SensorEvent::Imu(sample));
        }
        if self.schedules[1].due(t) {
            out.push(SensorEvent::WheelOdometry(self.wheel_odometry.reading(t)));
        }
        if self.schedules[2].due(t) {
            out.push(SensorEvent::LidarOdometry(self.lidar_odometry.reading(t, d.pose)));
        }
        if self.schedules[3].due(t) {
            out.push(SensorEvent::Scan(self.lidar.scan(t, &d.pose, &self.world)));
        }
        if self.schedules[4].due(t) && self.render_camera {
            out.push(SensorEvent::Camera(CameraFrame {
                t,
                image: self.render_camera(),
            }));
        }
    }

    /// Which surface each wheel stands on, and the body's height and tilt from the road profile.
    fn update_contact(&mut self) {
        let pose = self.truth.pose;
        let mut h = [0.0; 4];
        for (k, &(px, py)) in self.wheel_points.iter().enumerate() {
            let (x, y) = pose.transform_point(px, py);
            let s = self.world.surface_at(x, y);
            self.truth.wheel_surfaces[k] = s;
            h[k] = self.profiles.height(s, x, y);
        }
        let deform = self
            .truth
            .wheel_surfaces
            .iter()
            .map(|&s| self.world.surfaces[usize::from(s)].deformability)
            .sum::<f64>()
            / 4.0;
        let r = &self.wheel_points;
        let track = r[0].1 - r[1].1;
        let base = r[0].0 - r[2].0;
        self.truth.z = h.iter().sum::<f64>() / 4.0 - MAX_SINKAGE * deform * self.truth.sinkage;
        self.truth.roll = ((h[0] + h[2]) / 2.0 - (h[1] + h[3]) / 2.0).atan2(track);
        self.truth.pitch = ((h[2] + h[3]) / 2.0 - (h[0] + h[1]) / 2.0).atan2(base);
    }
}
