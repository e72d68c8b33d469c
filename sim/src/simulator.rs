//! One clock for the whole simulated robot: physics at `physics_hz`, each sensor on its own schedule.

use crate::appearance::GroundAppearance;
use crate::bounce::Bounce;
use crate::dynamics::{Drive, SurfaceEffect};
use crate::profile::RoadProfiles;
use crate::sensors::camera::CameraRenderer;
use crate::sensors::imu::ImuModel;
use crate::sensors::lidar::Lidar;
use crate::sensors::odometry::{LidarOdometer, WheelOdometer};
use crate::sensors::Schedule;
use crate::tyre::{wheel_track_heading, TyreContact};
use crate::world::World;
use crate::{hash, SimError};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_core::robot_io::SensorEvent;
use terrapn_core::sensors::CameraFrame;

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
    /// Height, roll and pitch of the body on its tyres.
    bounce: [Bounce; 3],
    /// The ground's height, roll and pitch under the wheels, and the damping ratio it adds.
    ground: ([f64; 3], f64),
    tyre: TyreContact,
    /// Natural frequency (rad/s) and damping ratio of the bounce on rigid ground.
    bounce_omega: f64,
    bounce_zeta: f64,
    /// Height of the IMU above the axles (m).
    imu_height: f64,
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
            drive: Drive::new(r, start).with_slip_relaxation(config.sim.slip_relaxation_s),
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
            bounce: [Bounce::default(); 3],
            ground: ([0.0; 3], 0.0),
            tyre: TyreContact::new(config.sim.tyre_contact_length_m, config.sim.profile_max_frequency),
            bounce_omega: std::f64::consts::TAU * config.sim.body_vertical_hz,
            bounce_zeta: config.sim.body_vertical_damping,
            imu_height: s.imu.mount_height,
            wheel_points: [(hb, ht), (hb, -ht), (-hb, ht), (-hb, -ht)],
            world,
            look,
            profiles,
            camera,
        };
        sim.update_contact();
        sim.bounce = sim.ground.0.map(Bounce::at_rest);
        sim.apply_bounce();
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

    /// The simulator with its clock started at `t` s (rounded to a physics tick) instead of 0; call
    /// it before the first step. Why: a field phase drives one robot through many trials, and a real
    /// robot's clock does not restart when it is driven back to its start. The trainer holds samples
    /// out by the time they were taken (whole blocks of it), so trials that each restarted at 0 held
    /// out the same stretch of every trial: in scenario 3 the robot reaches the mud 15–20 s in, a
    /// held-out block, and every label of a stuck episode there was held out of training.
    pub fn with_clock_at(mut self, t: f64) -> Self {
        self.tick = (t / self.dt).round().max(0.0) as u64;
        self.truth.t = self.tick as f64 * self.dt;
        for schedule in &mut self.schedules {
            schedule.start_at(self.truth.t);
        }
        self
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
        let zeta = self.bounce_zeta + self.ground.1;
        for (b, &g) in self.bounce.iter_mut().zip(&self.ground.0) {
            b.step(g, self.bounce_omega, zeta, self.dt);
        }
        self.apply_bounce();
        let (roll_rate, pitch_rate) = (self.bounce[1].rate, self.bounce[2].rate);
        self.wheel_odometry.integrate(d.wheel_v, d.wheel_omega, self.dt);

        if self.schedules[0].due(t) {
            // The IMU sits `mount_height` above the axles: rocking (roll and pitch accelerations)
            // moves it too, α × r with r straight up.
            let (roll_accel, pitch_accel) = (self.bounce[1].accel, self.bounce[2].accel);
            let heading_frame = Vector3::new(
                d.body_accel + pitch_accel * self.imu_height,
                d.body_v * d.body_omega - roll_accel * self.imu_height,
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

    /// Which surface each wheel stands on, and the ground's height and tilt under the tyres: each
    /// tyre averages the blended height fields over its contact patch.
    fn update_contact(&mut self) {
        let pose = self.truth.pose;
        let world = &self.world;
        let profiles = &self.profiles;
        let blended = |x: f64, y: f64| -> f64 {
            world
                .height_weights(x, y)
                .iter()
                .map(|(s, w)| w * profiles.height(s, x, y))
                .sum()
        };
        let (v, omega) = (self.truth.v, self.truth.omega);
        let mut h = [0.0; 4];
        for (k, &(px, py)) in self.wheel_points.iter().enumerate() {
            let (x, y) = pose.transform_point(px, py);
            self.truth.wheel_surfaces[k] = world.surface_at(x, y);
            h[k] = self
                .tyre
                .height(x, y, wheel_track_heading(pose.theta, v, omega, (px, py)), blended);
        }
        let mean_of = |f: fn(&terrapn_core::config::SurfaceConfig) -> f64| {
            self.truth
                .wheel_surfaces
                .iter()
                .map(|&s| f(&world.surfaces[usize::from(s)]))
                .sum::<f64>()
                / 4.0
        };
        let (deform, damping) = (mean_of(|s| s.deformability), mean_of(|s| s.ground_damping));
        let r = &self.wheel_points;
        let track = r[0].1 - r[1].1;
        let base = r[0].0 - r[2].0;
        let z = h.iter().sum::<f64>() / 4.0 - MAX_SINKAGE * deform * self.truth.sinkage;
        let roll = ((h[0] + h[2]) / 2.0 - (h[1] + h[3]) / 2.0).atan2(track);
        let pitch = ((h[2] + h[3]) / 2.0 - (h[0] + h[1]) / 2.0).atan2(base);
        self.ground = ([z, roll, pitch], damping);
    }

    /// The body's height, vertical acceleration and tilt, from its bounce.
    fn apply_bounce(&mut self) {
        let [z, roll, pitch] = self.bounce;
        self.truth.z = z.q;
        self.truth.z_accel = z.accel;
        self.truth.roll = roll.q;
        self.truth.pitch = pitch.q;
    }
}
