//! A stuck robot is a label too: wheels that turn while the lidar sees the robot stand still.
//!
//! A robot held in mud never "crosses" the ground it is stuck on (it never moves on), so the
//! aligner's crossing rule would give that ground no label at all: the one surface the robot most
//! needs to learn about would teach it nothing. Over a window of `stuck_window_s`, the wheel
//! odometry's path length against the lidar odometry's displacement tells slip from progress; when
//! the wheels drove at least `stuck_min_wheel_m` and the lidar saw less than `stuck_progress_ratio`
//! of it, the robot is stuck, and the ground it stood on when the window began is labelled with
//! what it felt there (the odometry error at its worst).
//!
//! Only the lidar sees the truth here: wheel odometry keeps integrating the spinning wheels, so
//! after the onset its poses run ahead of the robot. The onset pose (the wheel odometry at the
//! window's start) is where the robot really stands, in the frame the pending patches were placed in.

use super::readings::nearest;
use std::collections::VecDeque;
use terrapn_core::geometry::Pose2;
use terrapn_core::sensors::{LidarOdometry, WheelOdometry};

/// `labels.toml`'s stuck keys, as the detector uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckParams {
    /// Seconds of wheel and lidar odometry compared (0: off).
    pub window_s: f64,
    /// Stuck while the lidar's displacement is below this share of the wheels' path.
    pub progress_ratio: f64,
    /// The wheels must have driven at least this far (m) over the window: a robot told to stand
    /// still or to turn in place is not stuck.
    pub min_wheel_m: f64,
}

/// The window that shows the robot stuck: its start (the onset) and the wheel odometry's pose
/// there, the last pose that matches where the robot stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckWindow {
    pub onset: f64,
    pub pose: Pose2,
    /// Wheel path (m) and lidar displacement (m) over the window.
    pub wheel_m: f64,
    pub lidar_m: f64,
}

/// Whether the readings of the last `window_s` seconds before `now` show the robot stuck; `None`
/// also when either odometry does not cover the window yet.
pub fn stuck_window(
    odom: &VecDeque<WheelOdometry>,
    lidar: &VecDeque<LidarOdometry>,
    now: f64,
    p: &StuckParams,
) -> Option<StuckWindow> {
    if p.window_s <= 0.0 {
        return None;
    }
    let onset = now - p.window_s;
    let first = odom.partition_point(|o| o.t < onset);
    let start = odom.get(first)?;
    // The window must be covered from its start: a reading well after the onset would make a
    // robot that just started look stuck over less than the window.
    if start.t - onset > p.window_s * 0.25 || odom.back()?.t < now - p.window_s * 0.25 {
        return None;
    }
    let wheel_m = odom
        .range(first..)
        .take_while(|o| o.t <= now)
        .zip(odom.range(first + 1..))
        .map(|(a, b)| a.pose.distance_to(b.pose.x, b.pose.y))
        .sum::<f64>();
    let l0 = nearest(lidar, onset, |l| l.t)?;
    let l1 = nearest(lidar, now, |l| l.t)?;
    if (l0.t - onset).abs() > p.window_s * 0.25 || (l1.t - now).abs() > p.window_s * 0.25 {
        return None;
    }
    let lidar_m = l0.pose.distance_to(l1.pose.x, l1.pose.y);
    (wheel_m >= p.min_wheel_m && lidar_m < p.progress_ratio * wheel_m).then_some(StuckWindow {
        onset,
        pose: start.pose,
        wheel_m,
        lidar_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: StuckParams = StuckParams {
        window_s: 1.5,
        progress_ratio: 0.2,
        min_wheel_m: 0.15,
    };

    /// 50 Hz readings over `seconds`: the wheels at `wheel_v`, the body at `body_v` (m/s), along x.
    fn drive(seconds: f64, wheel_v: f64, body_v: f64) -> (VecDeque<WheelOdometry>, VecDeque<LidarOdometry>) {
        let (mut odom, mut lidar) = (VecDeque::new(), VecDeque::new());
        for i in 0..=(seconds * 50.0) as usize {
            let t = i as f64 * 0.02;
            odom.push_back(WheelOdometry {
                t,
                pose: Pose2::new(wheel_v * t, 0.0, 0.0),
                v: wheel_v,
                omega: 0.0,
                wheel_speeds: [wheel_v, wheel_v],
            });
            lidar.push_back(LidarOdometry {
                t,
                pose: Pose2::new(5.0 + body_v * t, 2.0, 0.3),
            });
        }
        (odom, lidar)
    }

    #[test]
    fn spinning_wheels_on_a_still_body_are_stuck_and_the_onset_pose_is_the_window_start() {
        let (odom, lidar) = drive(4.0, 0.3, 0.0);
        let w = stuck_window(&odom, &lidar, 4.0, &PARAMS).expect("stuck");
        // By hand: the window starts at 2.5 s, where the wheel odometry says x = 0.3 · 2.5 = 0.75,
        // and the wheels drove 0.3 · 1.5 = 0.45 m over it.
        assert!((w.onset - 2.5).abs() < 1e-9, "{w:?}");
        assert!(
            (w.pose.x - 0.75).abs() < 1e-9 && (w.wheel_m - 0.45).abs() < 1e-9,
            "{w:?}"
        );
        assert_eq!(w.lidar_m, 0.0);
    }

    #[test]
    fn progress_slip_standing_still_and_short_buffers_are_not_stuck() {
        // Slipping by half still makes progress: 0.225 m seen against 0.45 driven.
        let (odom, lidar) = drive(4.0, 0.3, 0.15);
        assert_eq!(stuck_window(&odom, &lidar, 4.0, &PARAMS), None);
        // Told to stand still: the wheels drove 0.03 m, under stuck_min_wheel_m.
        let (odom, lidar) = drive(4.0, 0.02, 0.0);
        assert_eq!(stuck_window(&odom, &lidar, 4.0, &PARAMS), None);
        // Readings of only 1 s cannot show 1.5 s of being stuck.
        let (odom, lidar) = drive(1.0, 0.3, 0.0);
        assert_eq!(stuck_window(&odom, &lidar, 1.0, &PARAMS), None);
        // Off.
        let (odom, lidar) = drive(4.0, 0.3, 0.0);
        let off = StuckParams {
            window_s: 0.0,
            ..PARAMS
        };
        assert_eq!(stuck_window(&odom, &lidar, 4.0, &off), None);
    }
}
