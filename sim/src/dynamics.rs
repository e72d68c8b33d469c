//! The robot driving on the ground: commanded velocities are tracked under acceleration limits scaled
//! by traction; the body then moves slower than the wheels by the surface's slip; deformable ground
//! builds sinkage when driven too fast for too long, until the robot is stuck for good.

#[cfg(test)]
mod tests;

use crate::world::World;
use terrapn_core::config::{RobotConfig, SurfaceConfig};
use terrapn_core::geometry::Pose2;

/// How one wheel's ground sinks under it: only deformable ground (stuck_time > 0) has a contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SinkContact {
    pub deformability: f64,
    pub stuck_speed: f64,
    pub stuck_time: f64,
}

/// Surface parameters under the robot. Traction and slips are averaged over the four wheel contacts,
/// so a robot straddling a boundary feels a mixture. Sinkage is not averaged: each wheel on deformable
/// ground keeps its own thresholds ([`SinkContact`]), and builds strain in proportion to its share of
/// the wheels. Averaging the thresholds with the zeros of rigid ground would make one wheel on rocks
/// sink faster, at a lower speed, than four.
#[derive(Debug, Clone, Copy, Default)]
pub struct SurfaceEffect {
    pub traction: f64,
    pub slip: f64,
    pub accel_slip: f64,
    pub turn_slip: f64,
    pub deformability: f64,
    /// One entry per wheel; `None` on rigid ground.
    pub contacts: [Option<SinkContact>; 4],
}

impl SurfaceEffect {
    pub fn blend(surfaces: &[&SurfaceConfig; 4]) -> Self {
        let mean = |f: fn(&SurfaceConfig) -> f64| surfaces.iter().map(|s| f(s)).sum::<f64>() / 4.0;
        let contacts = surfaces.map(|s| {
            (s.deformability > 0.0 && s.stuck_time > 0.0).then_some(SinkContact {
                deformability: s.deformability,
                stuck_speed: s.stuck_speed,
                stuck_time: s.stuck_time,
            })
        });
        Self {
            traction: mean(|s| s.traction),
            slip: mean(|s| s.slip),
            accel_slip: mean(|s| s.accel_slip),
            turn_slip: mean(|s| s.turn_slip),
            deformability: mean(|s| s.deformability),
            contacts,
        }
    }

    /// Change of sinkage (a fraction of "stuck for good") over `dt` at wheel speed `wheel_v`. Each
    /// wheel on deformable ground driven above its own `stuck_speed` adds a quarter of √deformability ·
    /// dt / stuck_time, so four such wheels reach 1 after stuck_time / √deformability seconds and one
    /// after four times that. Wheels on rigid ground add nothing. When no wheel is over-speed, the
    /// ground releases the robot: at 0.25 · dt / stuck_time of the quickest-sinking contact, or at 0.25
    /// · dt on rigid ground only.
    pub fn sinkage_rate(&self, wheel_v: f64, dt: f64) -> f64 {
        let over: f64 = self
            .contacts
            .iter()
            .flatten()
            .filter(|c| wheel_v.abs() > c.stuck_speed)
            .map(|c| 0.25 * c.deformability.sqrt() / c.stuck_time)
            .sum();
        if over > 0.0 {
            return over * dt;
        }
        let release_time = self
            .contacts
            .iter()
            .flatten()
            .map(|c| c.stuck_time)
            .reduce(f64::min)
            .unwrap_or(1.0);
        -0.25 * dt / release_time
    }
}

/// Planar state of the simulated robot.
#[derive(Debug, Clone, Copy, Default)]
pub struct DriveState {
    /// True pose.
    pub pose: Pose2,
    /// Velocities the wheels turn at (what encoders see).
    pub wheel_v: f64,
    pub wheel_omega: f64,
    /// Velocities the body actually moves at.
    pub body_v: f64,
    pub body_omega: f64,
    /// Forward acceleration of the body (m/s²).
    pub body_accel: f64,
    /// How far the wheels have sunk, as a fraction of stuck for good, in [0, 1].
    pub sinkage: f64,
    pub stuck: bool,
    /// The footprint is touching an obstacle.
    pub in_contact: bool,
}

pub struct Drive {
    robot: RobotConfig,
    pub state: DriveState,
    /// Footprint perimeter points in the robot frame, for contact tests.
    perimeter: Vec<(f64, f64)>,
    /// Time constant with which the body follows the wheels (s); 0 = at once.
    slip_relaxation: f64,
}

impl Drive {
    pub fn new(robot: &RobotConfig, start: Pose2) -> Self {
        let (hl, hw) = (robot.footprint.length / 2.0, robot.footprint.width / 2.0);
        let step = 0.05;
        let mut perimeter = Vec::new();
        let nl = (robot.footprint.length / step).ceil() as usize;
        let nw = (robot.footprint.width / step).ceil() as usize;
        for i in 0..=nl {
            let x = -hl + robot.footprint.length * i as f64 / nl as f64;
            perimeter.push((x, hw));
            perimeter.push((x, -hw));
        }
        for j in 1..nw {
            let y = -hw + robot.footprint.width * j as f64 / nw as f64;
            perimeter.push((hl, y));
            perimeter.push((-hl, y));
        }
        Self {
            robot: robot.clone(),
            state: DriveState {
                pose: start,
                ..Default::default()
            },
            perimeter,
            slip_relaxation: 0.0,
        }
    }

    /// Let the body's velocity follow the wheels' with time constant `seconds`: slip changes build
    /// up through the tyre's deformation instead of jumping within one physics tick (which would read
    /// as metres per second squared on the IMU).
    pub fn with_slip_relaxation(mut self, seconds: f64) -> Self {
        self.slip_relaxation = seconds.max(0.0);
        self
    }

    /// Whether the footprint at `pose` overlaps an obstacle.
    pub fn collides(&self, pose: &Pose2, world: &World) -> bool {
        if world.obstacles.is_empty() {
            return false;
        }
        let hits_perimeter = self.perimeter.iter().any(|&(px, py)| {
            let (x, y) = pose.transform_point(px, py);
            world.clearance(x, y) < 0.0
        });
        hits_perimeter
            || world.obstacles.iter().any(|o| {
                let (cx, cy) = match o.shape {
                    crate::world::Shape::Circle(c) => (c.x, c.y),
                    crate::world::Shape::Box(b) => (b.x, b.y),
                };
                let (lx, ly) = pose.inverse_transform_point(cx, cy);
                lx.abs() <= self.robot.footprint.length / 2.0 && ly.abs() <= self.robot.footprint.width / 2.0
            })
    }

    /// Advance by `dt` under command (v, ω). Returns true when this step started a new contact.
    pub fn step(
        &mut self,
        cmd_v: f64,
        cmd_omega: f64,
        effect: &SurfaceEffect,
        dt: f64,
        world: &World,
    ) -> bool {
        let r = &self.robot;
        let s = &mut self.state;
        let cmd_v = if cmd_v.is_finite() {
            cmd_v.clamp(-r.v_max, r.v_max)
        } else {
            0.0
        };
        let cmd_omega = if cmd_omega.is_finite() {
            cmd_omega.clamp(-r.omega_max, r.omega_max)
        } else {
            0.0
        };
        let a_lim = r.accel_max * effect.traction * dt;
        let alpha_lim = r.omega_accel_max * effect.traction * dt;
        let prev_body_v = s.body_v;
        s.wheel_v += (cmd_v - s.wheel_v).clamp(-a_lim, a_lim);
        s.wheel_omega += (cmd_omega - s.wheel_omega).clamp(-alpha_lim, alpha_lim);
        let wheel_accel = (cmd_v - s.wheel_v).abs().min(a_lim) / dt;

        // Sinkage on deformable ground: builds while over-speed, recovers slowly otherwise.
        s.sinkage = (s.sinkage + effect.sinkage_rate(s.wheel_v, dt)).clamp(0.0, 1.0);
        if s.sinkage >= 1.0 {
            s.stuck = true;
        }

        let long_slip = if s.stuck {
            1.0
        } else {
            (effect.slip
                + effect.accel_slip * wheel_accel / r.accel_max
                + 0.5 * effect.deformability * s.sinkage)
                .min(0.95)
        };
        let turn_slip = if s.stuck { 1.0 } else { effect.turn_slip };
        let follow = if self.slip_relaxation > 0.0 {
            1.0 - (-dt / self.slip_relaxation).exp()
        } else {
            1.0
        };
        let v = s.body_v + (s.wheel_v * (1.0 - long_slip) - s.body_v) * follow;
        let omega = s.body_omega + (s.wheel_omega * (1.0 - turn_slip) - s.body_omega) * follow;
        let next = s.pose.advance_arc(v, omega, dt);
        let was_in_contact = s.in_contact;
        let collides = self.collides(&next, world);
        let s = &mut self.state;
        if collides {
            // Pushing against an obstacle: the motors stall and the body stays put.
            s.body_v = 0.0;
            s.body_omega = 0.0;
            s.wheel_v = 0.0;
            s.wheel_omega = 0.0;
            s.in_contact = true;
        } else {
            s.pose = next;
            s.body_v = v;
            s.body_omega = omega;
            s.in_contact = false;
        }
        s.body_accel = (s.body_v - prev_body_v) / dt;
        s.in_contact && !was_in_contact
    }
}
