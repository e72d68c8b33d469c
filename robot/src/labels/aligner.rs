//! Label alignment: a centre-bottom patch shows ground about a metre ahead, so its label must come from
//! the moment the robot drives over that ground, not from the moment it saw it.
//!
//! Each patch's ground point is fixed in the odometry frame when the frame is taken. The aligner
//! watches the odometry for the robot's closest approach to it; once the robot has passed within
//! `crossing_radius` and moved on, the IMU window and the odometry interval centred on that moment give
//! the label. Patches whose ground is never reached (the robot turned away) are discarded after
//! `crossing_timeout_s`, counted.
//!
//! The velocity history that conditions the label is taken at the crossing too, centred on it: the
//! label says what the ground did to the robot at the speed it drove over that ground, which may be
//! seconds and a different maneuver after the frame.
//!
//! A robot that gets stuck never crosses the ground it is stuck on: [`super::stuck`] tells when,
//! and the aligner then labels the waiting patches of that ground with the stuck window instead,
//! and labels again, with the same window, the ground it crossed on its way in within
//! `stuck_lead_in_m` of where it stood (it sank over that ground before the slip showed).

use super::odometry_error::odometry_error;
use super::readings::nearest;
use super::stuck::{stuck_window, StuckParams, StuckWindow};
use super::vibration::{high_pass_width, vibration_variances};
use std::collections::VecDeque;
use terrapn_core::config::{LabelsConfig, StationaryPolicy};
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::{ImuSample, LidarOdometry, WheelOdometry};

/// A patch waiting for its label.
#[derive(Debug, Clone)]
pub struct PatchCandidate {
    pub t: f64,
    pub patch_rgb: Vec<u8>,
    /// The ground the patch shows, in the odometry frame.
    pub ground: (f64, f64),
    /// Ground-truth surface of that ground (diagnostics only).
    pub surface: Option<String>,
}

#[derive(Debug, Clone)]
pub struct LabelledPatch {
    pub candidate: PatchCandidate,
    /// When the robot drove over the patch's ground.
    pub crossed_at: f64,
    /// Wheel-odometry (v, ω), oldest first, one per control period, centred on the crossing.
    pub velocities: Vec<[f32; 2]>,
    pub label: [f32; 4],
    /// Taken while (nearly) standing still or turning in place (kept only with `stationary = "flag"`).
    /// Not read yet: the wire `Sample` has no field for it, so with `"flag"` the trainer cannot tell
    /// these samples apart (a protocol change, left open in issue 38's note).
    #[allow(dead_code)]
    pub stationary: bool,
}

#[derive(Debug, Default, Clone, Copy, serde::Serialize)]
pub struct AlignerStats {
    pub emitted: u64,
    pub never_crossed: u64,
    pub stationary_skipped: u64,
    /// Windows over which the speed or the yaw rate changed by more than `labels.toml` allows.
    pub maneuver_skipped: u64,
    pub dropped_full: u64,
    /// Times the robot got stuck ([`super::stuck`]), and the patches labelled by those windows.
    pub stuck_episodes: u64,
    pub stuck_labelled: u64,
    /// Patches not taken while stuck (the wheel odometry that places them runs ahead of the
    /// robot), and those waiting from before a stuck episode, dropped when it ended (placed in the
    /// wheel odometry's frame from before the slip, which no longer matches the robot's).
    pub stuck_skipped: u64,
    pub stuck_dropped: u64,
    /// Patches crossed on the way into a stuck episode, within `stuck_lead_in_m` of where the
    /// robot stood, labelled again with its window (each is emitted twice: crossing, then stuck).
    pub stuck_relabelled: u64,
}

/// What one crossing's windows give.
struct WindowLabel {
    label: [f32; 4],
    /// (Nearly) standing still or turning in place.
    stationary: bool,
    /// The speed or the yaw rate changed within the IMU window ([`Aligner::maneuver_at`]).
    maneuver: bool,
    velocities: Vec<[f32; 2]>,
}

/// A patch a crossing labelled, and when: all a stuck episode's lead-in needs of it.
struct Crossed {
    candidate: PatchCandidate,
    crossed_at: f64,
}

struct Pending {
    candidate: PatchCandidate,
    /// (distance, time) of the closest approach so far.
    best: Option<(f64, f64)>,
    checked_until: f64,
    crossed: Option<f64>,
}

/// How many (v, ω) a label's velocity history holds, and how far apart (the control period).
#[derive(Debug, Clone, Copy)]
pub struct VelocityHistory {
    pub count: usize,
    pub period: f64,
}

pub struct Aligner {
    cfg: LabelsConfig,
    imu_rate: f64,
    /// Samples in the vibration high-pass's moving average (0: none).
    high_pass: usize,
    history: VelocityHistory,
    imu: VecDeque<ImuSample>,
    odom: VecDeque<WheelOdometry>,
    lidar: VecDeque<LidarOdometry>,
    pending: VecDeque<Pending>,
    /// The patches labelled by a crossing within [`Self::retention`], newest last, at most
    /// `max_pending` of them (the oldest go first): the lead-in a stuck episode labels again.
    /// Kept only with both `stuck_window_s` and `stuck_lead_in_m` on; one patch each, so the
    /// bound is the pending queue's (`max_pending` × a patch).
    recent: VecDeque<Crossed>,
    /// The stuck episode under way: from its window's onset until the lidar sees the robot move
    /// `stuck_radius` away from where it stood.
    stuck: Option<StuckEpisode>,
    pub stats: AlignerStats,
}

#[derive(Debug, Clone, Copy)]
struct StuckEpisode {
    window: StuckWindow,
    /// The lidar odometry's pose at the onset: the episode ends when the robot really moves.
    lidar_at_onset: Pose2,
    /// Whether the episode's window has labelled its patches yet.
    labelled: bool,
}

impl Aligner {
    pub fn new(cfg: &LabelsConfig, imu_rate: f64, history: VelocityHistory) -> Self {
        Self {
            cfg: cfg.clone(),
            imu_rate,
            high_pass: high_pass_width(imu_rate, cfg.vibration_highpass_hz),
            history,
            imu: VecDeque::new(),
            odom: VecDeque::new(),
            lidar: VecDeque::new(),
            pending: VecDeque::new(),
            recent: VecDeque::new(),
            stuck: None,
            stats: AlignerStats::default(),
        }
    }

    /// Half the IMU samples a label reads: its window plus the high-pass's reach on either side.
    fn half_imu_context(&self) -> usize {
        self.cfg.imu_window as usize / 2 + self.high_pass / 2
    }

    fn half_imu_span(&self) -> f64 {
        self.half_imu_context() as f64 / self.imu_rate
    }

    fn half_history_span(&self) -> f64 {
        self.history.count as f64 * self.history.period / 2.0
    }

    /// How long after the crossing a label can be computed: every window it reads is complete.
    fn wait_after_crossing(&self) -> f64 {
        self.half_imu_span()
            .max(self.cfg.odometry_window_s / 2.0)
            .max(self.half_history_span())
    }

    /// How long readings must be kept: a patch may wait `crossing_timeout_s`, then needs its windows.
    fn retention(&self) -> f64 {
        self.cfg.crossing_timeout_s + 2.0 * self.wait_after_crossing() + 1.0
    }

    pub fn push_imu(&mut self, s: ImuSample) {
        self.imu.push_back(s);
        let keep = self.retention();
        while self.imu.front().is_some_and(|f| s.t - f.t > keep) {
            self.imu.pop_front();
        }
    }

    pub fn push_odom(&mut self, o: WheelOdometry) {
        self.odom.push_back(o);
        let keep = self.retention();
        while self.odom.front().is_some_and(|f| o.t - f.t > keep) {
            self.odom.pop_front();
        }
    }

    pub fn push_lidar(&mut self, l: LidarOdometry) {
        self.lidar.push_back(l);
        let keep = self.retention();
        while self.lidar.front().is_some_and(|f| l.t - f.t > keep) {
            self.lidar.pop_front();
        }
    }

    /// The wheel-odometry pose nearest to `t`.
    pub fn odom_pose_at(&self, t: f64) -> Option<Pose2> {
        nearest(&self.odom, t, |o| o.t).map(|o| o.pose)
    }

    pub fn add_patch(&mut self, candidate: PatchCandidate) {
        if self.stuck.is_some() {
            self.stats.stuck_skipped += 1;
            return;
        }
        if self.pending.len() >= self.cfg.max_pending as usize {
            self.pending.pop_front();
            self.stats.dropped_full += 1;
        }
        let t = candidate.t;
        self.pending.push_back(Pending {
            candidate,
            best: None,
            checked_until: t,
            crossed: None,
        });
    }

    /// Labels whose ground has been crossed and whose windows are complete at time `now`.
    pub fn poll(&mut self, now: f64) -> Vec<LabelledPatch> {
        self.update_stuck(now);
        let mut out = self.label_stuck(now);
        if self.stuck.is_none() {
            self.find_crossings();
        }
        let wait = self.wait_after_crossing();
        let mut keep = VecDeque::with_capacity(self.pending.len());
        while let Some(p) = self.pending.pop_front() {
            match p.crossed {
                Some(tc) if now >= tc + wait => {
                    if let Some(labelled) = self.crossing_label(p.candidate, tc) {
                        self.remember_crossing(&labelled, now);
                        out.push(labelled);
                    }
                }
                None if now - p.candidate.t > self.cfg.crossing_timeout_s => self.stats.never_crossed += 1,
                _ => keep.push_back(p),
            }
        }
        self.pending = keep;
        out
    }

    /// Keep a crossing label for a later stuck episode's lead-in (when that is on), dropping the
    /// ones older than the readings kept and the oldest beyond `max_pending`.
    fn remember_crossing(&mut self, labelled: &LabelledPatch, now: f64) {
        if self.cfg.stuck_window_s <= 0.0 || self.cfg.stuck_lead_in_m <= 0.0 {
            return;
        }
        let oldest = now - self.retention();
        while self.recent.front().is_some_and(|r| r.crossed_at < oldest)
            || self.recent.len() >= self.cfg.max_pending as usize
        {
            self.recent.pop_front();
        }
        self.recent.push_back(Crossed {
            candidate: labelled.candidate.clone(),
            crossed_at: labelled.crossed_at,
        });
    }

    /// Start a stuck episode when the last window shows the robot stuck; end it (dropping the
    /// patches placed before it) once the lidar sees the robot `stuck_radius` away from its onset.
    fn update_stuck(&mut self, now: f64) {
        let cfg = &self.cfg;
        let params = StuckParams {
            window_s: cfg.stuck_window_s,
            progress_ratio: cfg.stuck_progress_ratio,
            min_wheel_m: cfg.stuck_min_wheel_m,
        };
        match self.stuck {
            None => {
                let Some(window) = stuck_window(&self.odom, &self.lidar, now, &params) else {
                    return;
                };
                let Some(lidar) = nearest(&self.lidar, window.onset, |l| l.t) else {
                    return;
                };
                self.stats.stuck_episodes += 1;
                self.stuck = Some(StuckEpisode {
                    window,
                    lidar_at_onset: lidar.pose,
                    labelled: false,
                });
            }
            Some(episode) => {
                let moved = self.lidar.back().is_some_and(|l| {
                    l.pose
                        .distance_to(episode.lidar_at_onset.x, episode.lidar_at_onset.y)
                        >= cfg.stuck_radius
                });
                if moved {
                    self.stats.stuck_dropped += self.pending.len() as u64;
                    self.pending.clear();
                    self.stuck = None;
                }
            }
        }
    }

    /// Once per stuck episode, when its windows are complete and lie inside the stuck time: every
    /// waiting patch, seen before the onset, of the ground within `stuck_radius` of where the robot
    /// stood, labelled with the window (what the robot felt trying to drive there).
    fn label_stuck(&mut self, now: f64) -> Vec<LabelledPatch> {
        let Some(episode) = self.stuck.filter(|e| !e.labelled) else {
            return Vec::new();
        };
        let wait = self.wait_after_crossing();
        let tc = now - wait;
        if tc - wait < episode.window.onset {
            return Vec::new();
        }
        let Some(w) = self.label_at(tc) else {
            return Vec::new();
        };
        let onset = episode.window;
        let radius = self.cfg.stuck_radius;
        let (near, rest): (VecDeque<Pending>, VecDeque<Pending>) =
            std::mem::take(&mut self.pending).into_iter().partition(|p| {
                let (gx, gy) = p.candidate.ground;
                p.candidate.t <= onset.onset && onset.pose.distance_to(gx, gy) <= radius
            });
        self.pending = rest;
        self.stats.stuck_labelled += near.len() as u64;
        self.stuck = Some(StuckEpisode {
            labelled: true,
            ..episode
        });
        let lead_in = self.take_lead_in(&onset);
        self.stats.stuck_relabelled += lead_in.len() as u64;
        near.into_iter()
            .map(|p| p.candidate)
            .chain(lead_in)
            .map(|candidate| LabelledPatch {
                candidate,
                crossed_at: tc,
                velocities: w.velocities.clone(),
                label: w.label,
                stationary: false,
            })
            .collect()
    }

    /// The crossings, before the onset, of ground within `stuck_lead_in_m` of where the robot
    /// stood: taken out of [`Self::recent`], so no later episode labels them a third time.
    fn take_lead_in(&mut self, onset: &StuckWindow) -> Vec<PatchCandidate> {
        let reach = self.cfg.stuck_lead_in_m;
        let (lead_in, rest): (VecDeque<Crossed>, VecDeque<Crossed>) =
            std::mem::take(&mut self.recent).into_iter().partition(|r| {
                let (gx, gy) = r.candidate.ground;
                r.crossed_at <= onset.onset && onset.pose.distance_to(gx, gy) <= reach
            });
        self.recent = rest;
        lead_in.into_iter().map(|r| r.candidate).collect()
    }

    /// Each waiting patch's closest approach so far, on the odometry that arrived since the last
    /// poll; crossed once the robot passed within `crossing_radius` and moved on.
    fn find_crossings(&mut self) {
        let radius = self.cfg.crossing_radius;
        for p in self.pending.iter_mut().filter(|p| p.crossed.is_none()) {
            let (gx, gy) = p.candidate.ground;
            let since = p.checked_until;
            let first_new = self.odom.partition_point(|o| o.t <= since);
            for o in self.odom.range(first_new..) {
                let d = o.pose.distance_to(gx, gy);
                if p.best.is_none_or(|(bd, _)| d < bd) {
                    p.best = Some((d, o.t));
                }
                if let Some((bd, bt)) = p.best {
                    if bd < radius && d > bd + 0.05 {
                        p.crossed = Some(bt);
                        break;
                    }
                }
                p.checked_until = o.t;
            }
        }
    }

    /// The label of a patch crossed at `tc`, unless its window is a maneuver or (with `stationary =
    /// "skip"`) standing still.
    fn crossing_label(&mut self, candidate: PatchCandidate, tc: f64) -> Option<LabelledPatch> {
        let WindowLabel {
            label,
            stationary,
            maneuver,
            velocities,
        } = self.label_at(tc)?;
        if maneuver {
            self.stats.maneuver_skipped += 1;
            return None;
        }
        if stationary && self.cfg.stationary == StationaryPolicy::Skip {
            self.stats.stationary_skipped += 1;
            return None;
        }
        self.stats.emitted += 1;
        Some(LabelledPatch {
            candidate,
            crossed_at: tc,
            velocities,
            label,
            stationary,
        })
    }

    /// λ for the windows centred on `tc`, whether the robot was (nearly) standing still or
    /// maneuvering, and the velocity history centred on `tc`.
    fn label_at(&self, tc: f64) -> Option<WindowLabel> {
        let (pc1, pc2) = self.vibration_at(tc)?;
        let h = self.cfg.odometry_window_s / 2.0;
        let o0 = nearest(&self.odom, tc - h, |o| o.t)?;
        let o1 = nearest(&self.odom, tc + h, |o| o.t)?;
        let l0 = nearest(&self.lidar, tc - h, |l| l.t)?;
        let l1 = nearest(&self.lidar, tc + h, |l| l.t)?;
        let (de, te) = odometry_error((l0.pose, l1.pose), (o0.pose, o1.pose));
        let speeds: Vec<f64> = self.odom_around(tc, h).map(|o| o.v.abs()).collect();
        let mean_speed = speeds.iter().sum::<f64>() / speeds.len().max(1) as f64;
        Some(WindowLabel {
            label: [pc1 as f32, pc2 as f32, de as f32, te as f32],
            stationary: mean_speed < self.cfg.min_moving_speed,
            maneuver: self.maneuver_at(tc),
            velocities: self.velocities_around(tc)?,
        })
    }

    /// Whether the wheel-odometry speed or yaw rate kinked over the IMU window centred on `tc`: its
    /// largest distance from the least-squares line through the window's readings is above
    /// `max_speed_change` / `max_yaw_rate_change`.
    ///
    /// Why: the high-pass removes a maneuver's slow part, but an acceleration or a turn that starts or
    /// ends inside the window is a step in the accelerometer and gyro, and a step passes any
    /// high-pass. A steady ramp or a smooth sweep (a slow serpentine) stays near its line and is kept;
    /// a corner in v(t) or ω(t) does not (`docs/labels.md`).
    fn maneuver_at(&self, tc: f64) -> bool {
        if self.cfg.max_speed_change <= 0.0 && self.cfg.max_yaw_rate_change <= 0.0 {
            return false;
        }
        let half = f64::from(self.cfg.imu_window) / 2.0 / self.imu_rate;
        let window: Vec<&WheelOdometry> = self.odom_around(tc, half).collect();
        let exceeds = |limit: f64, f: fn(&WheelOdometry) -> f64| limit > 0.0 && off_line(&window, f) > limit;
        exceeds(self.cfg.max_speed_change, |o| o.v) || exceeds(self.cfg.max_yaw_rate_change, |o| o.omega)
    }

    /// The wheel-odometry readings within `half` seconds of `tc`.
    fn odom_around(&self, tc: f64, half: f64) -> impl Iterator<Item = &WheelOdometry> {
        let lo = self.odom.partition_point(|o| o.t < tc - half);
        let hi = self.odom.partition_point(|o| o.t <= tc + half);
        self.odom.range(lo..hi)
    }

    /// σ_PC1, σ_PC2 of the vibration in the IMU window centred on `tc`; `None` until the window and
    /// the high-pass's context after it have arrived.
    fn vibration_at(&self, tc: f64) -> Option<(f64, f64)> {
        let i = self.imu.partition_point(|s| s.t < tc);
        if i == self.imu.len() {
            return None;
        }
        let window = self.cfg.imu_window as usize;
        let start = i.checked_sub(window / 2)?;
        let reach = self.high_pass / 2;
        let (lo, hi) = (start.saturating_sub(reach), start + window + reach);
        if hi > self.imu.len() {
            return None;
        }
        let context: Vec<[f64; 6]> = self
            .imu
            .range(lo..hi)
            .map(|s| {
                [
                    s.accel[0], s.accel[1], s.accel[2], s.gyro[0], s.gyro[1], s.gyro[2],
                ]
            })
            .collect();
        let offset = start - lo;
        Some(vibration_variances(
            &context,
            offset..offset + window,
            self.high_pass,
        ))
    }

    /// `history.count` wheel-odometry (v, ω), one per period, oldest first, centred on `tc`.
    fn velocities_around(&self, tc: f64) -> Option<Vec<[f32; 2]>> {
        let VelocityHistory { count, period } = self.history;
        let last = tc + self.half_history_span();
        (0..count)
            .rev()
            .map(|k| {
                nearest(&self.odom, last - k as f64 * period, |o| o.t).map(|o| [o.v as f32, o.omega as f32])
            })
            .collect()
    }
}

/// The largest distance of `value` from its least-squares line in time over `readings` (0 for fewer
/// than three).
fn off_line(readings: &[&WheelOdometry], value: fn(&WheelOdometry) -> f64) -> f64 {
    if readings.len() < 3 {
        return 0.0;
    }
    let n = readings.len() as f64;
    let (mt, mv) = readings
        .iter()
        .fold((0.0, 0.0), |(t, v), o| (t + o.t / n, v + value(o) / n));
    let (cov, var) = readings.iter().fold((0.0, 0.0), |(c, s), o| {
        (c + (o.t - mt) * (value(o) - mv), s + (o.t - mt).powi(2))
    });
    let slope = if var > 0.0 { cov / var } else { 0.0 };
    readings
        .iter()
        .map(|o| (value(o) - mv - slope * (o.t - mt)).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels_config(max_speed_change: f64) -> LabelsConfig {
        LabelsConfig {
            imu_window: 150,
            vibration_highpass_hz: 1.0,
            odometry_window_s: 1.2,
            min_moving_speed: 0.05,
            stationary: StationaryPolicy::Skip,
            max_speed_change,
            max_yaw_rate_change: 0.1,
            crossing_radius: 0.3,
            crossing_timeout_s: 12.0,
            max_pending: 16,
            far_patch_distances: Vec::new(),
            stuck_window_s: 1.5,
            stuck_progress_ratio: 0.2,
            stuck_min_wheel_m: 0.15,
            stuck_radius: 0.5,
            stuck_lead_in_m: 0.0,
        }
    }

    /// Drive along x at `speed(t)` for 8 s (IMU at 100 Hz, odometry at 50 Hz, a lidar pose with each)
    /// over a patch whose ground is 2 m ahead: what the aligner emits, and its stats.
    fn drive_over_a_patch(cfg: &LabelsConfig, speed: impl Fn(f64) -> f64) -> (usize, AlignerStats) {
        let mut a = Aligner::new(
            cfg,
            100.0,
            VelocityHistory {
                count: 25,
                period: 0.1,
            },
        );
        a.add_patch(PatchCandidate {
            t: 0.0,
            patch_rgb: Vec::new(),
            ground: (2.0, 0.0),
            surface: None,
        });
        let (mut x, mut emitted) = (0.0, 0);
        for i in 0..800 {
            let t = f64::from(i) * 0.01;
            x += speed(t) * 0.01;
            let wobble = if i % 2 == 0 { 0.1 } else { -0.1 };
            a.push_imu(ImuSample {
                t,
                gyro: [0.0; 3],
                accel: [0.0, 0.0, 9.81 + wobble],
            });
            if i % 2 == 0 {
                let pose = Pose2 {
                    x,
                    y: 0.0,
                    theta: 0.0,
                };
                let v = speed(t);
                a.push_odom(WheelOdometry {
                    t,
                    pose,
                    v,
                    omega: 0.0,
                    wheel_speeds: [v, v],
                });
                a.push_lidar(LidarOdometry { t, pose });
            }
            emitted += a.poll(t).len();
        }
        (emitted, a.stats)
    }

    /// Drive along x at 0.3 m/s; from `stop_at` s the body stands still (the lidar sees no motion)
    /// while the wheels keep turning, as in mud. Every 0.1 s a frame offers a patch of the ground
    /// 1 m ahead. Returns what the aligner emitted by 12 s, and its stats.
    fn drive_into_a_stop(cfg: &LabelsConfig, stop_at: f64) -> (Vec<LabelledPatch>, AlignerStats) {
        let mut a = Aligner::new(
            cfg,
            100.0,
            VelocityHistory {
                count: 16,
                period: 0.1,
            },
        );
        let (v, mut body_x, mut out) = (0.3, 0.0, Vec::new());
        for i in 0..1200 {
            let t = f64::from(i) * 0.01;
            if t < stop_at {
                body_x += v * 0.01;
            }
            let wobble = if i % 2 == 0 { 0.1 } else { -0.1 };
            a.push_imu(ImuSample {
                t,
                gyro: [0.0; 3],
                accel: [0.0, 0.0, 9.81 + wobble],
            });
            if i % 2 == 0 {
                a.push_odom(WheelOdometry {
                    t,
                    pose: Pose2::new(v * t, 0.0, 0.0),
                    v,
                    omega: 0.0,
                    wheel_speeds: [v, v],
                });
                a.push_lidar(LidarOdometry {
                    t,
                    pose: Pose2::new(body_x, 0.0, 0.0),
                });
            }
            if i % 10 == 0 {
                a.add_patch(PatchCandidate {
                    t,
                    patch_rgb: Vec::new(),
                    ground: (v * t + 1.0, 0.0),
                    surface: None,
                });
            }
            out.extend(a.poll(t));
        }
        (out, a.stats)
    }

    #[test]
    fn a_robot_held_in_place_labels_the_ground_it_stands_on_with_its_slip() {
        // Ten patches a second, each waiting ~3.3 s for the robot to reach it.
        let cfg = LabelsConfig {
            max_pending: 256,
            ..labels_config(0.0)
        };
        let (out, stats) = drive_into_a_stop(&cfg, 6.0);
        assert_eq!(stats.stuck_episodes, 1, "{stats:?}");
        assert!(stats.stuck_labelled >= 1, "{stats:?}");
        // By hand: the robot stops at x = 0.3 · 6 = 1.8 m. A 1.5 s window shows it stuck once the
        // lidar saw less than 0.2 × the wheels' 0.45 m, 0.09 m, so from an onset just after 5.7 s,
        // where the wheel odometry says x = 1.71: the ground within 0.5 m of it is x in
        // [1.21, 2.21]. Its patches were offered by the frames at t = 0.8, 0.9, ..., 4.0 s (ground
        // 1 + 0.3 t): 33, each labelled exactly once, by a crossing (the wheel odometry runs on) or
        // by the stuck window.
        let on_it: Vec<f64> = out
            .iter()
            .map(|l| l.candidate.ground.0)
            .filter(|x| (1.215..=2.22).contains(x))
            .collect();
        assert_eq!(on_it.len(), 33, "{on_it:?} {stats:?}");
        let mut distinct = on_it.clone();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        assert_eq!(distinct.len(), on_it.len());
        // Ground the robot never reached gets no label: the crossings stop once it is stuck.
        assert!(out.iter().all(|l| l.candidate.ground.0 <= 2.22), "{stats:?}");
        // A label whose 1.2 s odometry window lies after the stop carries the slip: the wheels
        // drove 0.3 · 1.2 = 0.36 m the lidar did not see, d_error = −0.36 (± one 20 ms reading).
        let after: Vec<&LabelledPatch> = out.iter().filter(|l| l.crossed_at >= 6.6).collect();
        assert!(after.len() as u64 >= stats.stuck_labelled);
        for l in &after {
            assert!((l.label[2] + 0.36).abs() < 0.3 * 0.021, "{:?}", l.label);
            assert!(!l.stationary);
        }
        // On the way in the labels show no slip.
        for l in out.iter().filter(|l| l.crossed_at < 5.0) {
            assert!(l.label[2].abs() < 1e-3, "{:?}", l.label);
        }
        // Patches offered while stuck are placed by a wheel odometry that runs ahead: not taken.
        assert!(stats.stuck_skipped > 0, "{stats:?}");
        // Off: the spinning wheels "cross" ground the robot never reached and label it.
        let off = LabelsConfig {
            stuck_window_s: 0.0,
            ..cfg
        };
        let (out, stats) = drive_into_a_stop(&off, 6.0);
        assert_eq!(stats.stuck_episodes, 0);
        assert!(out.iter().any(|l| l.candidate.ground.0 > 2.5), "{stats:?}");
    }

    #[test]
    fn the_ground_crossed_on_the_way_into_a_stuck_episode_is_labelled_again_with_its_slip() {
        let cfg = LabelsConfig {
            max_pending: 256,
            stuck_lead_in_m: 1.0,
            ..labels_config(0.0)
        };
        let (out, stats) = drive_into_a_stop(&cfg, 6.0);
        assert_eq!(stats.stuck_episodes, 1, "{stats:?}");
        // By hand (as in the test above): the onset is just after 5.7 s, at x = 1.71 on the wheel
        // odometry. Ground crossed before it lies at x ≤ 1.71, so the lead-in is the ground in
        // [0.71, 1.71]: the frames at t = 0, 0.1, ..., 2.3 s (ground 1 + 0.3 t, 1.00 to 1.69 m),
        // 24 patches, give or take the one at the onset's 20 ms reading.
        let relabelled = out.iter().filter(|l| l.label[2] < -0.3).count() as u64;
        assert!((23..=25).contains(&stats.stuck_relabelled), "{stats:?}");
        assert!(
            relabelled >= stats.stuck_relabelled + stats.stuck_labelled,
            "{stats:?}"
        );
        // Ground crossed at t ≤ 5 s (x ≤ 1.5, its 1.2 s odometry window over before the stop at 6 s)
        // has two labels: its crossing's, without slip, and the stuck window's, d_error = −0.36.
        for k in 0..=16 {
            let x = 1.0 + 0.03 * f64::from(k);
            let labels: Vec<f32> = out
                .iter()
                .filter(|l| (l.candidate.ground.0 - x).abs() < 1e-9)
                .map(|l| l.label[2])
                .collect();
            assert_eq!(labels.len(), 2, "ground {x}: {labels:?}");
            assert!(labels[0].abs() < 1e-3, "ground {x}: {labels:?}");
            assert!((labels[1] + 0.36).abs() < 0.3 * 0.021, "ground {x}: {labels:?}");
        }
        // Ground further back than the lead-in keeps its one crossing label.
        for l in out.iter().filter(|l| l.candidate.ground.0 < 0.7) {
            assert!(l.label[2].abs() < 1e-3, "{:?}", l.label);
        }
        // Off (0 m), nothing is labelled twice.
        let off = LabelsConfig {
            stuck_lead_in_m: 0.0,
            ..cfg
        };
        let (_, stats) = drive_into_a_stop(&off, 6.0);
        assert_eq!(stats.stuck_relabelled, 0, "{stats:?}");
    }

    #[test]
    fn a_window_with_a_speed_step_is_skipped_as_a_maneuver_and_a_steady_or_ramping_one_is_labelled() {
        let cfg = labels_config(0.05);
        // Steady 0.5 m/s: the patch's ground (2 m) is crossed at 4 s, its windows are steady.
        let (emitted, stats) = drive_over_a_patch(&cfg, |_| 0.5);
        assert_eq!((emitted, stats.maneuver_skipped), (1, 0), "{stats:?}");
        // 0.5 m/s, then 0.4 from 3.8 s: the crossing (~4 s) is within 0.75 s of the change.
        let braking = |t: f64| if t < 3.8 { 0.5 } else { 0.4 };
        let (emitted, stats) = drive_over_a_patch(&cfg, braking);
        assert_eq!((emitted, stats.maneuver_skipped), (0, 1), "{stats:?}");
        // A change well before the window (at 2 s) does not count.
        let (emitted, _) = drive_over_a_patch(&cfg, |t| if t < 2.0 { 0.6 } else { 0.5 });
        assert_eq!(emitted, 1);
        // A steady ramp through the window (0.3 → 0.6 m/s over 8 s) stays on its line: kept.
        let (emitted, _) = drive_over_a_patch(&cfg, |t| 0.3 + 0.0375 * t);
        assert_eq!(emitted, 1);
        // max_speed_change = 0 keeps every window, as the paper does.
        let (emitted, stats) = drive_over_a_patch(&labels_config(0.0), braking);
        assert_eq!((emitted, stats.maneuver_skipped), (1, 0), "{stats:?}");
    }
}
