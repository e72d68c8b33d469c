//! What the robot is trying to do: the one control loop drives every behaviour. [`GoToGoal`] plans
//! toward a goal with the navigator; data collection ([`crate::collect`]) drives its maneuvers.

use crate::navigation::dwa::{DwaParams, Method};
use crate::navigation::ground::GroundCost;
use crate::navigation::navigator::{NavInputs, Navigator};
use crate::navigation::recovery::{Recovery, RecoveryInputs};
use crate::navigation::rolling_map::RollingCostMap;
use terrapn_core::config::NavigationConfig;
use terrapn_core::geometry::{CameraModel, Pose2};
use terrapn_core::robot_io::{CommandReason, StopReason};
use terrapn_core::sensors::{GoalPose, WheelOdometry};

/// What one cycle knows when the behaviour decides.
pub struct CycleState<'a> {
    pub t: f64,
    /// The pose estimate, odometry frame.
    pub pose: Pose2,
    pub odom: &'a WheelOdometry,
    /// Scan end points, robot frame.
    pub points: &'a [(f64, f64)],
    /// The ground the planner reads this cycle (`None`: no surface costs known).
    pub view: Option<&'a dyn GroundCost>,
    /// The view is new this cycle (a new camera frame, or a provider's): fuse it into memory.
    pub fresh_view: bool,
    pub camera: &'a CameraModel,
}

/// A behaviour's decision for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    Drive {
        v: f64,
        omega: f64,
        reason: CommandReason,
    },
    Stop(StopReason),
}

pub trait Behaviour {
    /// Whether the behaviour has finished at `pose`: the loop stops the robot and ends. Asked before
    /// any perception, so a finished run costs nothing more.
    fn done(&self, _pose: &Pose2) -> bool {
        false
    }

    fn decide(&mut self, state: &CycleState) -> Decision;

    /// A new goal arrived from the source (the operator's `/goal_pose`); whether the behaviour took
    /// it. Behaviours without a goal (data collection) ignore it.
    fn new_goal(&mut self, _goal: &GoalPose) -> bool {
        false
    }

    /// The remembered terrain cost map the behaviour plans on, for outputs (a ROS 2 costmap topic).
    fn rolling_map(&self) -> Option<&RollingCostMap> {
        None
    }
}

/// Drive to a goal in the odometry frame, stopping a little inside its tolerance: odometry drifts,
/// and arriving is judged on where the robot truly is.
pub struct GoToGoal {
    navigator: Navigator,
    /// Backs the robot out when the planner has found no way forward for a while.
    recovery: Recovery,
    method: Method,
    goal: (f64, f64),
    stop_radius: f64,
}

/// Where a [`GoToGoal`] goes and how it plans.
pub struct GoalSpec {
    pub goal: (f64, f64),
    /// The goal area's radius (m).
    pub tolerance: f64,
    pub method: Method,
    /// Whether the ground's cost matters (TerraPN, the oracle) or only obstacles do (plain DWA).
    pub surface_aware: bool,
    pub start: Pose2,
}

impl GoToGoal {
    /// The fraction of the goal's tolerance at which the robot stops.
    const STOP_FRACTION: f64 = 0.75;

    pub fn new(spec: &GoalSpec, navigation: &NavigationConfig, params: DwaParams) -> Self {
        Self {
            navigator: Navigator::new(&navigation.rolling_map, params, spec.start, spec.surface_aware)
                .with_avoid_radius(navigation.recovery.avoid_radius_m),
            recovery: Recovery::new(&navigation.recovery),
            method: spec.method,
            goal: spec.goal,
            stop_radius: spec.tolerance * Self::STOP_FRACTION,
        }
    }
}

impl GoToGoal {
    /// The recovery's command this cycle, if one is under way; a spot it marks costly goes to the
    /// navigator's global layer.
    fn recover(&mut self, s: &CycleState) -> Option<(f64, f64)> {
        let before = self.recovery.recoveries;
        let inputs = self.nav_inputs(s);
        let navigator = &self.navigator;
        let route_bearing = || navigator.route_bearing(&inputs);
        let command = self.recovery.step(
            &RecoveryInputs {
                t: s.t,
                pose: s.pose,
                points: s.points,
                route_bearing: &route_bearing,
            },
            navigator.params(),
        );
        let started = usize::try_from(self.recovery.recoveries - before).unwrap_or(usize::MAX);
        for action in self.recovery.recent().iter().rev().take(started).rev() {
            tracing::info!(
                t = s.t,
                x = s.pose.x,
                y = s.pose.y,
                ?action,
                "no progress: recovering"
            );
        }
        if let Some(spot) = self.recovery.take_spot_to_avoid() {
            self.navigator.avoid(spot);
        }
        command
    }

    fn nav_inputs<'a>(&self, s: &CycleState<'a>) -> NavInputs<'a> {
        NavInputs {
            t: s.t,
            method: self.method,
            pose: s.pose,
            v: s.odom.v,
            omega: s.odom.omega,
            goal: self.goal,
            points: s.points,
            view: s.view,
        }
    }

    /// Why the planner chose what it chose, when someone is listening: with debug logging, for a
    /// plan that stands still while the goal is not reached (the cause of a freeze, named); with
    /// trace logging, for every cycle (what turned the robot toward a costly patch or round in a
    /// circle). Each line is one of the best few candidates (five when standing, else three) with
    /// every critic's score and the route's bearing.
    fn explain_choice(&mut self, s: &CycleState, c: &crate::navigation::dwa::Choice) {
        let standing = c.v.abs() <= 0.01 && c.omega.abs() <= 0.05;
        let every_cycle = tracing::enabled!(tracing::Level::TRACE);
        let frozen = standing && tracing::enabled!(tracing::Level::DEBUG);
        if !(every_cycle || frozen) {
            return;
        }
        let inputs = self.nav_inputs(s);
        let route = self.navigator.route_bearing(&inputs);
        let best = self.navigator.explain(&inputs, if standing { 5 } else { 3 });
        for (rank, b) in best.iter().enumerate() {
            let critics: Vec<String> = b
                .critics
                .iter()
                .map(|(name, score, weight)| format!("{name}={score:.3}×{weight}"))
                .collect();
            let critics = critics.join(" ");
            if standing {
                tracing::debug!(
                    t = s.t,
                    rank,
                    v = b.v,
                    omega = b.omega,
                    total = b.total,
                    free = b.free_distance,
                    route_bearing = ?route,
                    critics,
                    "standing still"
                );
            } else {
                tracing::trace!(
                    t = s.t,
                    rank,
                    v = b.v,
                    omega = b.omega,
                    total = b.total,
                    free = b.free_distance,
                    route_bearing = ?route,
                    critics,
                    "candidate"
                );
            }
        }
    }
}

impl Behaviour for GoToGoal {
    fn done(&self, pose: &Pose2) -> bool {
        pose.distance_to(self.goal.0, self.goal.1) <= self.stop_radius
    }

    /// Re-target: the navigator's global layer plans to the goal of each cycle, so the next plan
    /// already heads for the new one.
    fn new_goal(&mut self, goal: &GoalPose) -> bool {
        self.goal = (goal.x, goal.y);
        true
    }

    fn rolling_map(&self) -> Option<&RollingCostMap> {
        Some(self.navigator.map())
    }

    fn decide(&mut self, s: &CycleState) -> Decision {
        if let (true, Some(view)) = (s.fresh_view, s.view) {
            self.navigator.observe(&s.pose, view, s.camera, s.odom.v, s.t);
        }
        if let Some((v, omega)) = self.recover(s) {
            return Decision::Drive {
                v,
                omega,
                reason: CommandReason::Recovery,
            };
        }
        let inputs = self.nav_inputs(s);
        let choice = self.navigator.plan(&inputs);
        if let Some(c) = &choice {
            self.explain_choice(s, c);
        }
        match choice {
            Some(c) => {
                tracing::trace!(
                    t = s.t,
                    x = s.pose.x,
                    y = s.pose.y,
                    theta = s.pose.theta,
                    v_meas = s.odom.v,
                    tau = c.tau,
                    v = c.v,
                    omega = c.omega,
                    sur = c.sur,
                    "plan"
                );
                Decision::Drive {
                    v: c.v,
                    omega: c.omega,
                    reason: CommandReason::Plan,
                }
            }
            None => Decision::Stop(StopReason::NoPlan),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_core::config::ConfigSet;

    #[test]
    fn a_new_goal_moves_where_the_robot_is_done() {
        let config = ConfigSet::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config"))
            .expect("config");
        let spec = GoalSpec {
            goal: (10.0, 0.0),
            tolerance: 1.0,
            method: Method::Dwa,
            surface_aware: false,
            start: Pose2::default(),
        };
        let mut b = GoToGoal::new(
            &spec,
            &config.navigation,
            DwaParams::new(&config.robot, &config.navigation),
        );
        let here = Pose2::new(3.0, 4.0, 0.0);
        assert!(!b.done(&here));
        assert!(b.new_goal(&GoalPose {
            t: 1.0,
            x: 3.0,
            y: 4.2
        }));
        assert!(
            b.done(&here),
            "0.2 m from the new goal, inside 0.75 × its 1 m tolerance"
        );
        assert!(
            !b.done(&Pose2::new(10.0, 0.0, 0.0)),
            "the old goal no longer counts"
        );
    }
}
