//! Recoveries that escalate, as nav2's behaviour tree runs them. The planner samples forward speeds
//! only, so a robot whose every forward arc is blocked (a bar's end just ahead of a front corner,
//! the closed end of a U) stands still: safe, but it never arrives. After a while without progress
//! it recovers, and each time it is still at the same spot it runs the next round ([`ROUNDS`]):
//! back up (nav2's `BackUp`, straight, or on the gentlest reverse arc that is clear when a wall's
//! end beside a rear corner blocks straight back) and spin toward the global layer's route
//! (`Spin`); wait (`Wait`), back up further and spin; mark the spot costly so that the route goes
//! elsewhere (nav2 clears and re-plans), back up further still and spin. The same back-up at the same spot forever brought
//! the robot back to where it froze. Every motion is checked against the scan each cycle with the
//! planner's own admissibility test.

use super::dwa::DwaParams;
use super::obstacles::ObstacleField;
use std::collections::VecDeque;
use terrapn_core::config::RecoveryConfig;
use terrapn_core::geometry::{normalize_angle, Pose2};

/// A back-up may take this many times its nominal duration (backup_m / backup_speed) before it is
/// given up: on slippery ground the wheels turn and the robot barely moves.
const BACKUP_TIME_FACTOR: f64 = 2.0;
/// Recoveries due within this distance of where the last series began escalate (m).
const SAME_SPOT_M: f64 = 1.0;
/// A spin ends once the route is this close to straight ahead (rad).
const SPIN_DONE_RAD: f64 = 0.15;
/// A spin shorter than this is not worth starting (rad).
const SPIN_MIN_RAD: f64 = 0.3;
/// The longest back-up is this many times `backup_m`.
const MAX_BACKUP_ROUNDS: usize = 4;

/// The recoveries, in the order they escalate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RecoveryAction {
    BackUp,
    Spin,
    Wait,
    AvoidSpot,
}

/// The rounds of recovery at one spot, in the order they escalate; past the last, the rounds from
/// the second on repeat. A spin follows a back-up within a round: a robot nose-on to a wall cannot
/// turn until it has backed off, and once it has, the planner would drive it straight back.
const ROUNDS: [&[RecoveryAction]; 3] = [
    &[RecoveryAction::BackUp, RecoveryAction::Spin],
    &[RecoveryAction::Wait, RecoveryAction::BackUp, RecoveryAction::Spin],
    &[
        RecoveryAction::AvoidSpot,
        RecoveryAction::BackUp,
        RecoveryAction::Spin,
    ],
];

/// The round of recovery number `k` (from 0) at one spot.
fn round(k: usize) -> &'static [RecoveryAction] {
    let repeat = ROUNDS.len() - 1;
    ROUNDS[if k < ROUNDS.len() { k } else { 1 + (k - 1) % repeat }]
}

/// What a recovery knows of this cycle.
pub struct RecoveryInputs<'a> {
    pub t: f64,
    pub pose: Pose2,
    /// The scan in the robot frame.
    pub points: &'a [(f64, f64)],
    /// Where the global layer's route leads from here: its bearing in the robot frame (rad), asked
    /// only when a spin starts.
    pub route_bearing: &'a dyn Fn() -> Option<f64>,
}

/// The recovery under way.
#[derive(Debug, Clone, Copy)]
struct Active {
    action: RecoveryAction,
    started: f64,
    from: Pose2,
    /// The spin's heading to reach (odometry frame).
    target_heading: f64,
    /// How far the back-up reverses (m).
    distance: f64,
    /// The back-up's turn rate (rad/s; 0: straight back).
    omega: f64,
}

/// Watches progress and drives the recoveries.
pub struct Recovery {
    cfg: RecoveryConfig,
    /// When and where the current wait for progress began.
    anchor: Option<(f64, Pose2)>,
    active: Option<Active>,
    /// Where the current series of recoveries began, and how many rounds it has run.
    spot: Option<(f64, f64)>,
    escalation: usize,
    /// The rest of the current round, next first.
    queue: Vec<RecoveryAction>,
    /// A spot the last recovery marked costly, until the behaviour takes it.
    to_avoid: Option<(f64, f64)>,
    /// Back-ups started so far.
    pub backups: u32,
    /// Recoveries started so far, of every kind.
    pub recoveries: u64,
    /// The latest recoveries started, oldest first, at most [`RECENT`]: a robot that runs for days
    /// must not grow it.
    recent: VecDeque<RecoveryAction>,
}

/// How many of the latest recoveries [`Recovery::recent`] keeps.
pub const RECENT: usize = 32;

impl Recovery {
    pub fn new(cfg: &RecoveryConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            anchor: None,
            active: None,
            spot: None,
            escalation: 0,
            queue: Vec::new(),
            to_avoid: None,
            backups: 0,
            recoveries: 0,
            recent: VecDeque::new(),
        }
    }

    /// The latest recoveries started, oldest first (at most [`RECENT`]).
    pub fn recent(&self) -> Vec<RecoveryAction> {
        self.recent.iter().copied().collect()
    }

    /// The spot the last recovery marked costly (odometry frame), once.
    pub fn take_spot_to_avoid(&mut self) -> Option<(f64, f64)> {
        self.to_avoid.take()
    }

    /// This cycle's command while recovering, `None` to let the planner drive. `p` gives the
    /// footprint, the margin and the braking the checks use.
    pub fn step(&mut self, i: &RecoveryInputs, p: &DwaParams) -> Option<(f64, f64)> {
        if let Some(active) = self.active {
            if let Some(command) = self.continue_active(&active, i, p) {
                return Some(command);
            }
            self.active = None;
            self.anchor = Some((i.t, i.pose));
            return self.next_in_round(i, p);
        }
        let (since, at) = *self.anchor.get_or_insert((i.t, i.pose));
        if i.pose.distance_to(at.x, at.y) >= self.cfg.progress_m {
            self.anchor = Some((i.t, i.pose));
            return None;
        }
        if self.cfg.no_progress_s <= 0.0 || i.t - since < self.cfg.no_progress_s {
            return None;
        }
        self.anchor = Some((i.t, i.pose));
        let same_spot = self
            .spot
            .is_some_and(|(x, y)| i.pose.distance_to(x, y) <= SAME_SPOT_M);
        if !same_spot {
            self.spot = Some((i.pose.x, i.pose.y));
            self.escalation = 0;
        }
        self.queue = round(self.escalation).iter().rev().copied().collect();
        self.escalation += 1;
        self.next_in_round(i, p)
    }

    /// Start the round's next recovery that can run here; one that cannot (the way back blocked,
    /// the route already ahead) gives way to the one after it. `None` once the round is over.
    fn next_in_round(&mut self, i: &RecoveryInputs, p: &DwaParams) -> Option<(f64, f64)> {
        while let Some(action) = self.queue.pop() {
            if let Some(command) = self.start(action, i, p) {
                self.recoveries += 1;
                if self.recent.len() >= RECENT {
                    self.recent.pop_front();
                }
                self.recent.push_back(action);
                if command.is_some() || self.active.is_some() {
                    return command;
                }
            }
        }
        None
    }

    /// Start `action`: `None` when it cannot run here, else its first command (`Some(None)` for one
    /// that does not move).
    fn start(
        &mut self,
        action: RecoveryAction,
        i: &RecoveryInputs,
        p: &DwaParams,
    ) -> Option<Option<(f64, f64)>> {
        let mut active = Active {
            action,
            started: i.t,
            from: i.pose,
            target_heading: i.pose.theta,
            distance: self.backup_distance(),
            omega: 0.0,
        };
        match action {
            RecoveryAction::BackUp => {
                if self.cfg.backup_m <= 0.0 {
                    return None;
                }
                active.omega = self.backup_turn(i.points, p)?;
                self.backups += 1;
            }
            RecoveryAction::Spin => {
                let bearing = (i.route_bearing)().filter(|b| b.abs() >= SPIN_MIN_RAD)?;
                active.target_heading = i.pose.theta + bearing;
                if !motion_is_clear(i.points, p, 0.0, self.spin_rate(bearing, p)) {
                    return None;
                }
            }
            RecoveryAction::Wait => {
                if self.cfg.wait_s <= 0.0 {
                    return None;
                }
            }
            RecoveryAction::AvoidSpot => {
                self.to_avoid = self.spot;
                return self.spot.map(|_| None);
            }
        }
        self.active = Some(active);
        Some(self.continue_active(&active, i, p))
    }

    /// Each round at one spot backs up `backup_m` further than the last, up to four times it: a
    /// robot in a pocket too tight to turn in must back out the way it came.
    fn backup_distance(&self) -> f64 {
        self.cfg.backup_m * self.escalation.clamp(1, MAX_BACKUP_ROUNDS) as f64
    }

    fn reverse(&self, p: &DwaParams) -> f64 {
        -self.cfg.backup_speed.min(p.v_max)
    }

    /// The turn rate to back up with: straight back when that is clear, else the gentlest arc that
    /// is (half the spin speed, then the spin speed; left before right). A robot that drove into a
    /// pocket on an arc, a wall's end beside one rear corner, scrapes it backing straight and gets
    /// out only along an arc; straight back alone left it there for good.
    fn backup_turn(&self, points: &[(f64, f64)], p: &DwaParams) -> Option<f64> {
        let spin = self.cfg.spin_speed.min(p.omega_max);
        let v = self.reverse(p);
        [0.0, spin / 2.0, -spin / 2.0, spin, -spin]
            .into_iter()
            .find(|&omega| motion_is_clear(points, p, v, omega))
    }

    /// The spin's turn rate toward a heading error `remaining` (rad).
    fn spin_rate(&self, remaining: f64, p: &DwaParams) -> f64 {
        remaining.signum() * self.cfg.spin_speed.min(p.omega_max)
    }

    /// The next command of the recovery under way; `None` once it has finished or must stop.
    fn continue_active(&self, a: &Active, i: &RecoveryInputs, p: &DwaParams) -> Option<(f64, f64)> {
        let elapsed = i.t - a.started;
        match a.action {
            RecoveryAction::BackUp => {
                let time_cap = BACKUP_TIME_FACTOR * a.distance / self.cfg.backup_speed;
                let going = i.pose.distance_to(a.from.x, a.from.y) < a.distance && elapsed < time_cap;
                let v = self.reverse(p);
                (going && motion_is_clear(i.points, p, v, a.omega)).then_some((v, a.omega))
            }
            RecoveryAction::Spin => {
                let remaining = normalize_angle(a.target_heading - i.pose.theta);
                // Half a turn at the spin speed, twice over: time enough on slippery ground.
                let time_cap = 2.0 * std::f64::consts::PI / self.cfg.spin_speed.min(p.omega_max).max(1e-6);
                let omega = self.spin_rate(remaining, p);
                let going = remaining.abs() > SPIN_DONE_RAD && elapsed < time_cap;
                (going && motion_is_clear(i.points, p, 0.0, omega)).then_some((0.0, omega))
            }
            RecoveryAction::Wait => (elapsed < self.cfg.wait_s).then_some((0.0, 0.0)),
            RecoveryAction::AvoidSpot => None,
        }
    }
}

/// Whether commanding (v, ω) for one period, then braking, keeps every scan point out of the
/// margin: the planner's own admissibility test.
fn motion_is_clear(points: &[(f64, f64)], p: &DwaParams, v: f64, omega: f64) -> bool {
    let footprint = p.footprint();
    let reach = footprint.circumscribed() + v.abs() * (p.period + 1.0) + 0.5;
    ObstacleField::new(points, footprint, reach).admissible(v, omega, p.period, p.braking_decel())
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
            spin_speed: 0.5,
            wait_s: 3.0,
            avoid_radius_m: 0.6,
        }
    }

    /// Runs `Recovery` at 10 Hz for `seconds` on a robot that moves only when recovery commands it
    /// (the planner is blocked), integrating the command exactly. Returns the commands and the pose.
    fn blocked_robot(
        points_at: impl Fn(&Pose2) -> Vec<(f64, f64)>,
        seconds: f64,
    ) -> (Vec<Option<(f64, f64)>>, Pose2) {
        let (cmds, pose, _) = blocked_robot_with_route(points_at, None, seconds, true);
        (cmds, pose)
    }

    /// [`blocked_robot`] with the global layer's route leading toward odometry-frame heading
    /// `route` (rad), on wheels that move the robot or (`moves` false) spin in place; also returns
    /// the recovery.
    fn blocked_robot_with_route(
        points_at: impl Fn(&Pose2) -> Vec<(f64, f64)>,
        route: Option<f64>,
        seconds: f64,
        moves: bool,
    ) -> (Vec<Option<(f64, f64)>>, Pose2, Recovery) {
        let p = params();
        let mut r = Recovery::new(&cfg());
        let mut pose = Pose2::default();
        let mut out = Vec::new();
        for k in 0..(seconds * 10.0) as usize {
            let t = k as f64 * 0.1;
            let points = points_at(&pose);
            let bearing = || route.map(|h| normalize_angle(h - pose.theta));
            let inputs = RecoveryInputs {
                t,
                pose,
                points: &points,
                route_bearing: &bearing,
            };
            let cmd = r.step(&inputs, &p);
            if let (Some((v, w)), true) = (cmd, moves) {
                pose = pose.advance_arc(v, w, 0.1);
            }
            out.push(cmd);
        }
        (out, pose, r)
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
            cmds.iter().flatten().all(|&(v, w)| v == 0.0 && w == 0.0),
            "backed toward a wall 1 cm behind its margin"
        );
        assert_eq!(pose, Pose2::default());
        // 0.2 m behind: it reverses until the next 2 cm would enter the margin, short of 0.3 m.
        let (cmds, pose) = blocked_robot(wall(0.20), 12.0);
        assert!(cmds.iter().any(Option::is_some));
        assert!(pose.x > -0.2 && pose.x < -0.17, "{pose:?}");
    }

    /// A wall's end 1.5 cm behind the rear edge's margin and 1.5 cm inside its left side (the
    /// margin footprint is ±0.545 × ±0.385 m): straight back, the rear edge reaches it within
    /// 1.5 cm, less than the period's 1 cm plus the braking the check adds, so a straight back-up
    /// cannot start (and until now none did: the robot stayed there for good). Reversing on an arc
    /// turns the rear edge away from it, so the robot backs out on the gentlest arc tried first
    /// (left, half the 0.5 rad/s spin speed) and ends with the point outside its margin.
    #[test]
    fn a_wall_end_beside_a_rear_corner_is_backed_away_from_on_an_arc() {
        let post = (-0.56, 0.37);
        assert!(
            !motion_is_clear(&[post], &params(), -0.1, 0.0),
            "the premise: straight back is blocked"
        );
        let at = |pose: &Pose2| vec![pose.inverse_transform_point(post.0, post.1)];
        let (cmds, pose) = blocked_robot(at, 9.0);
        let backing: Vec<(f64, f64)> = cmds.iter().flatten().copied().collect();
        assert!(!backing.is_empty(), "it did not back up");
        assert!(
            backing.iter().all(|&(v, w)| v == -0.1 && w == 0.25),
            "{backing:?}"
        );
        assert!(pose.x < -0.2, "{pose:?}");
        let (px, py) = pose.inverse_transform_point(post.0, post.1);
        assert!(px.abs() > 0.545 || py.abs() > 0.385, "({px}, {py})");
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
            let inputs = RecoveryInputs {
                t,
                pose,
                points: &[],
                route_bearing: &|| Some(1.0),
            };
            assert_eq!(r.step(&inputs, &p), None, "t = {t}");
        }
        assert_eq!(r.backups, 0);
    }

    #[test]
    fn at_the_same_spot_each_round_of_recovery_escalates() {
        // Blocked for good, nothing near, the route leading off to the left (odometry heading 1.5).
        // t = 6 s: round 1, back up 0.3 m (3 s), then spin left at 0.5 rad/s until the route is
        // within 0.15 rad ahead. 6 s later, 0.3 m from where the series began: round 2, wait 3 s,
        // back up 0.6 m (6 s) along heading 1.35, no spin (the route is 0.15 rad off, less than a
        // spin's 0.3 rad minimum). 6 s later, 0.73 m from the first spot: round 3, mark that spot,
        // back up 0.9 m (9 s).
        let (cmds, pose, mut r) = blocked_robot_with_route(|_| Vec::new(), Some(1.5), 45.0, true);
        use RecoveryAction::*;
        assert_eq!(
            r.recent(),
            vec![BackUp, Spin, Wait, BackUp, AvoidSpot, BackUp],
            "{cmds:?}"
        );
        let spin_start = cmds
            .iter()
            .position(|c| c.is_some_and(|(_, w)| w > 0.0))
            .expect("spun");
        assert!(
            (90..=92).contains(&spin_start),
            "the spin follows the 3 s first back-up at once (t ≈ 9 s): {spin_start}"
        );
        assert!(cmds.iter().flatten().all(|&(_, w)| w == 0.0 || w == 0.5));
        // 1.35 rad at 0.05 rad per cycle: 27 cycles of spin (28 where rounding leaves the 27th a
        // hair short of 1.35).
        let spins = cmds.iter().flatten().filter(|&&(_, w)| w > 0.0).count();
        assert!((27..=28).contains(&spins), "{spins}");
        assert!((pose.theta - 0.05 * spins as f64).abs() < 1e-9, "{pose:?}");
        // Reversed 0.3 m along x, then 0.6 + 0.9 m along the spun heading.
        let (ex, ey) = (-0.3 - 1.5 * pose.theta.cos(), -1.5 * pose.theta.sin());
        assert!(
            (pose.x - ex).abs() < 0.03 && (pose.y - ey).abs() < 0.03,
            "{pose:?}"
        );
        assert_eq!(r.take_spot_to_avoid(), Some((0.0, 0.0)));
        assert_eq!(r.take_spot_to_avoid(), None, "taken once");
    }

    #[test]
    fn a_robot_that_cannot_move_at_all_keeps_escalating() {
        // Wheels turning, robot going nowhere: each back-up and spin runs to its time cap (twice
        // the back-up's nominal time, a full turn's time for the spin). Rounds at t = 6, ~30.6 and
        // ~64.2 s; the fourth (the second again) would come at ~100.8 s.
        let (_, pose, mut r) = blocked_robot_with_route(|_| Vec::new(), Some(1.5), 100.0, false);
        use RecoveryAction::*;
        assert_eq!(
            r.recent(),
            vec![BackUp, Spin, Wait, BackUp, Spin, AvoidSpot, BackUp, Spin]
        );
        assert_eq!(pose, Pose2::default());
        assert_eq!(r.take_spot_to_avoid(), Some((0.0, 0.0)));
    }

    #[test]
    fn a_spin_into_a_wall_beside_the_front_corner_is_not_started() {
        // A wall along the robot's left side, 5 mm outside the margin, from 1 m behind to 0.7 m
        // ahead: backing up along it is clear, turning left would swing the front-left corner
        // into it, so every spin gives way.
        let wall = |pose: &Pose2| {
            (0..=85)
                .map(|i| pose.inverse_transform_point(-1.0 + f64::from(i) * 0.02, 0.39))
                .collect::<Vec<_>>()
        };
        let (cmds, _, r) = blocked_robot_with_route(wall, Some(1.5), 16.0, true);
        let started = r.recent();
        assert!(started.contains(&RecoveryAction::BackUp) || started.contains(&RecoveryAction::Wait));
        assert!(!started.contains(&RecoveryAction::Spin), "{started:?}");
        assert!(cmds.iter().flatten().all(|&(_, w)| w == 0.0));
    }

    #[test]
    fn the_history_of_recoveries_stays_bounded() {
        // Stuck for good for 20 minutes: far more than RECENT recoveries, only the latest kept.
        let (_, _, r) = blocked_robot_with_route(|_| Vec::new(), Some(1.5), 1200.0, false);
        assert!(r.recoveries > RECENT as u64, "{}", r.recoveries);
        assert_eq!(r.recent().len(), RECENT);
    }
}
