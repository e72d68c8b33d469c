//! Backing out of a dead end (nav2's `BackUp` recovery). The planner samples forward speeds only, so
//! a robot whose every forward arc is blocked (a bar's end just ahead of a front corner, a cul-de-sac)
//! stands still: safe, but it never arrives. After a while without progress it reverses a short
//! distance, checked against the scan every cycle, and hands back to the planner, which then has room
//! to turn.

use super::dwa::DwaParams;
use super::obstacles::ObstacleField;
use terrapn_core::config::RecoveryConfig;
use terrapn_core::geometry::Pose2;

/// A back-up may take this many times its nominal duration (backup_m / backup_speed) before it is
/// given up: on slippery ground the wheels turn and the robot barely moves.
const BACKUP_TIME_FACTOR: f64 = 2.0;

/// Watches progress and drives the back-ups.
pub struct Recovery {
    cfg: RecoveryConfig,
    /// When and where the current wait for progress began.
    anchor: Option<(f64, Pose2)>,
    /// The back-up under way: when and where it began.
    backing: Option<(f64, Pose2)>,
    /// Back-ups started so far.
    pub backups: u32,
}

impl Recovery {
    pub fn new(cfg: &RecoveryConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            anchor: None,
            backing: None,
            backups: 0,
        }
    }

    /// This cycle's command while recovering, `None` to let the planner drive. `points` is the scan
    /// in the robot frame; `p` gives the footprint, the margin and the braking the check uses.
    pub fn step(&mut self, t: f64, pose: &Pose2, points: &[(f64, f64)], p: &DwaParams) -> Option<(f64, f64)> {
        let reverse = -self.cfg.backup_speed.min(p.v_max);
        if let Some((started, from)) = self.backing {
            let time_cap = BACKUP_TIME_FACTOR * self.cfg.backup_m / self.cfg.backup_speed;
            let going = pose.distance_to(from.x, from.y) < self.cfg.backup_m && t - started < time_cap;
            if going && way_back_is_clear(points, p, reverse) {
                return Some((reverse, 0.0));
            }
            self.backing = None;
            self.anchor = Some((t, *pose));
            return None;
        }
        let (since, at) = *self.anchor.get_or_insert((t, *pose));
        if pose.distance_to(at.x, at.y) >= self.cfg.progress_m {
            self.anchor = Some((t, *pose));
            return None;
        }
        let due =
            self.cfg.no_progress_s > 0.0 && self.cfg.backup_m > 0.0 && t - since >= self.cfg.no_progress_s;
        if !due {
            return None;
        }
        // Due: back up if the way back is clear; if not, wait another period of no progress.
        self.anchor = Some((t, *pose));
        if !way_back_is_clear(points, p, reverse) {
            return None;
        }
        self.backing = Some((t, *pose));
        self.backups += 1;
        Some((reverse, 0.0))
    }
}

/// Whether reversing straight at `v` (< 0) for one period, then braking, keeps every scan point out
/// of the margin: the planner's own admissibility test, on the reverse arc.
fn way_back_is_clear(points: &[(f64, f64)], p: &DwaParams, v: f64) -> bool {
    let footprint = p.footprint();
    let reach = footprint.circumscribed() + v.abs() * (p.period + 1.0) + 0.5;
    ObstacleField::new(points, footprint, reach).admissible(v, 0.0, p.period, p.braking_decel())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::dwa::tests::params;

    fn cfg() -> RecoveryConfig {
        RecoveryConfig {
            no_progress_s: 6.0,
            progress_m: 0.15,
            backup_m: 0.3,
            backup_speed: 0.1,
        }
    }

    /// Runs `Recovery` at 10 Hz for `seconds` on a robot that moves only when recovery commands it
    /// (the planner is blocked), integrating the command exactly. Returns the commands and the pose.
    fn blocked_robot(
        points_at: impl Fn(&Pose2) -> Vec<(f64, f64)>,
        seconds: f64,
    ) -> (Vec<Option<(f64, f64)>>, Pose2) {
        let p = params();
        let mut r = Recovery::new(&cfg());
        let mut pose = Pose2::default();
        let mut out = Vec::new();
        for k in 0..(seconds * 10.0) as usize {
            let t = k as f64 * 0.1;
            let cmd = r.step(t, &pose, &points_at(&pose), &p);
            if let Some((v, w)) = cmd {
                pose = pose.advance_arc(v, w, 0.1);
            }
            out.push(cmd);
        }
        (out, pose)
    }

    #[test]
    fn a_blocked_robot_backs_up_once_it_has_waited_and_then_hands_back() {
        // Nothing behind: after 6 s of standing, it reverses 0.3 m at 0.1 m/s (3 s) and stops
        // recovering; then 6 s more of standing before the next back-up.
        let (cmds, pose) = blocked_robot(|_| Vec::new(), 9.55);
        let first = cmds.iter().position(Option::is_some).expect("it backed up");
        assert_eq!(first, 60, "backs up at t = 6.0 s");
        assert!(cmds[first..].iter().take(30).all(|c| *c == Some((-0.1, 0.0))));
        assert!((pose.x + 0.3).abs() < 0.011 && pose.y.abs() < 1e-12, "{pose:?}");
        assert!(
            cmds[91..].iter().all(Option::is_none),
            "hands back once 0.3 m is reversed"
        );
    }

    #[test]
    fn a_wall_close_behind_keeps_the_robot_where_it_is() {
        // A wall 5 cm behind the rear edge's margin (half length 0.495 + margin 0.05): reversing at
        // 0.1 m/s for 0.1 s and braking at 0.5 m/s² covers 0.01 + 0.01 m: clear. At 1 cm behind the
        // margin it is not, and the robot must not move at all.
        let wall = |gap: f64| {
            move |pose: &Pose2| {
                (-20..=20)
                    .map(|i| pose.inverse_transform_point(-0.545 - gap, f64::from(i) * 0.05))
                    .collect::<Vec<_>>()
            }
        };
        let (cmds, pose) = blocked_robot(wall(0.01), 20.0);
        assert!(
            cmds.iter().all(Option::is_none),
            "backed toward a wall 1 cm behind its margin"
        );
        assert_eq!(pose, Pose2::default());
        // 0.2 m behind: it reverses until the next 2 cm would enter the margin, short of 0.3 m.
        let (cmds, pose) = blocked_robot(wall(0.20), 12.0);
        assert!(cmds.iter().any(Option::is_some));
        assert!(pose.x > -0.2 && pose.x < -0.17, "{pose:?}");
    }

    #[test]
    fn progress_restarts_the_wait() {
        // A robot that the planner moves 0.2 m every 5 s never waits 6 s without progress.
        let p = params();
        let mut r = Recovery::new(&cfg());
        let mut pose = Pose2::default();
        for k in 0..400 {
            let t = f64::from(k) * 0.1;
            if k % 50 == 49 {
                pose = pose.advance_arc(0.2, 0.0, 1.0);
            }
            assert_eq!(r.step(t, &pose, &[], &p), None, "t = {t}");
        }
        assert_eq!(r.backups, 0);
    }
}
