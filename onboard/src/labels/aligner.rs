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

use super::odometry_error::odometry_error;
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
    pub stats: AlignerStats,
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
        let wait = self.wait_after_crossing();
        let mut out = Vec::new();
        let mut keep = VecDeque::with_capacity(self.pending.len());
        while let Some(p) = self.pending.pop_front() {
            match p.crossed {
                Some(tc) if now >= tc + wait => {
                    if let Some(w) = self.label_at(tc) {
                        let WindowLabel {
                            label,
                            stationary,
                            maneuver,
                            velocities,
                        } = w;
                        if maneuver {
                            self.stats.maneuver_skipped += 1;
                        } else if stationary && self.cfg.stationary == StationaryPolicy::Skip {
                            self.stats.stationary_skipped += 1;
                        } else {
                            self.stats.emitted += 1;
                            out.push(LabelledPatch {
                                candidate: p.candidate,
                                crossed_at: tc,
                                velocities,
                                label,
                                stationary,
                            });
                        }
                    }
                }
                None if now - p.candidate.t > self.cfg.crossing_timeout_s => self.stats.never_crossed += 1,
                _ => keep.push_back(p),
            }
        }
        self.pending = keep;
        out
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

/// The reading nearest to `t` in a time-ordered buffer (binary search: this runs every cycle).
fn nearest<T>(buf: &VecDeque<T>, t: f64, time: impl Fn(&T) -> f64) -> Option<&T> {
    let i = buf.partition_point(|x| time(x) < t);
    let after = buf.get(i);
    let before = i.checked_sub(1).and_then(|j| buf.get(j));
    match (before, after) {
        (Some(b), Some(a)) => Some(if t - time(b) <= time(a) - t { b } else { a }),
        (b, a) => b.or(a),
    }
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
