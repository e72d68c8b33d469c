//! The paper's section V-B metrics, per trial and over trials.
//!
//! - success: the *true* pose ends within the goal's tolerance (the robot itself navigates on its
//!   pose estimate and stops where it believes the goal is);
//! - normalised trajectory length: true path length / straight-line start–goal distance (successful
//!   trials only);
//! - vibration cost: the summed vertical motion's gradient, Σ|Δz| of the body over every physics tick
//!   (metres of up-and-down travel);
//! - mean velocity: the time average of the true forward speed;
//! - beyond the paper: time to goal, stuck, collisions, the mean speed over high-cost ground, and how
//!   far the robot's own pose estimate ended from the truth.

use serde::Serialize;

/// One recorded instant of a trial.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct PathPoint {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub v: f64,
    /// The true cost of the ground under the robot (the oracle's), in [0, π/2].
    pub true_cost: f64,
}

/// Ground at or above this true cost counts as "high-cost" for the speed figure.
pub const HIGH_COST: f64 = 0.75;

#[derive(Debug, Default)]
pub struct TrialRecorder {
    pub path: Vec<PathPoint>,
    last_z: Option<f64>,
    pub vibration: f64,
}

impl TrialRecorder {
    pub fn push_z(&mut self, z: f64) {
        if let Some(last) = self.last_z {
            self.vibration += (z - last).abs();
        }
        self.last_z = Some(z);
    }

    pub fn push_point(&mut self, p: PathPoint) {
        self.path.push(p);
    }

    pub fn finish(&self, goal: (f64, f64), tolerance: f64, stuck: bool, collisions: u32) -> TrialMetrics {
        let Some(first) = self.path.first() else {
            return TrialMetrics::default();
        };
        let last = self.path.last().copied().unwrap_or(*first);
        let length: f64 = self
            .path
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum();
        let straight = (goal.0 - first.x).hypot(goal.1 - first.y);
        let success = (goal.0 - last.x).hypot(goal.1 - last.y) <= tolerance;
        let duration = last.t - first.t;
        let time_weighted = |filter: &dyn Fn(&PathPoint) -> bool| {
            let (mut sum, mut time) = (0.0, 0.0);
            for w in self.path.windows(2) {
                if filter(&w[0]) {
                    let dt = w[1].t - w[0].t;
                    sum += w[0].v.abs() * dt;
                    time += dt;
                }
            }
            (time > 0.0).then(|| sum / time)
        };
        TrialMetrics {
            success,
            traj_length_m: length,
            straight_line_m: straight,
            norm_traj_length: (straight > 0.0).then(|| length / straight),
            vibration_cost: self.vibration,
            mean_velocity: time_weighted(&|_| true).unwrap_or(0.0),
            mean_velocity_high_cost: time_weighted(&|p| p.true_cost >= HIGH_COST),
            time_s: duration,
            time_to_goal_s: success.then_some(duration),
            closest_to_goal_m: self
                .path
                .iter()
                .map(|p| (goal.0 - p.x).hypot(goal.1 - p.y))
                .fold(f64::INFINITY, f64::min),
            reached_goal_area: self
                .path
                .iter()
                .any(|p| (goal.0 - p.x).hypot(goal.1 - p.y) <= tolerance),
            stuck,
            collisions,
            end_pose_error_m: 0.0,
        }
    }
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct TrialMetrics {
    pub success: bool,
    pub traj_length_m: f64,
    pub straight_line_m: f64,
    pub norm_traj_length: Option<f64>,
    pub vibration_cost: f64,
    pub mean_velocity: f64,
    pub mean_velocity_high_cost: Option<f64>,
    pub time_s: f64,
    pub time_to_goal_s: Option<f64>,
    /// Closest the true path came to the goal (m): reaching the goal area is not stopping on it,
    /// since the robot stops where its drifting wheel odometry puts the goal.
    pub closest_to_goal_m: f64,
    pub reached_goal_area: bool,
    pub stuck: bool,
    pub collisions: u32,
    /// Distance between the robot's own pose estimate and the truth at the end of the trial (m).
    pub end_pose_error_m: f64,
}

/// What `eval --json` prints for one scenario and method.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    pub trials: usize,
    pub success_rate: f64,
    /// Over successful trials (null when none succeeded).
    pub norm_traj_length: Option<f64>,
    pub vibration_cost: f64,
    pub mean_velocity: f64,
    pub mean_velocity_high_cost: Option<f64>,
    pub time_to_goal_s: Option<f64>,
    /// Trials whose true path came within the goal's tolerance at some moment (stopped there or not).
    pub reached_goal_area_rate: f64,
    /// Trials in which the robot got stuck.
    pub stuck: usize,
    /// Collisions summed over trials (ground truth: the true footprint against the true obstacles).
    pub collisions: u32,
    /// Median over trials of the estimate's end-pose error (m), and of that error over the trial's
    /// true path length (trials that drove at least 1 m).
    pub end_pose_error_m: Option<f64>,
    pub end_pose_error_ratio: Option<f64>,
}

fn median(mut values: Vec<f64>) -> Option<f64> {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

pub fn summarise(trials: &[TrialMetrics]) -> Summary {
    let ok: Vec<&TrialMetrics> = trials.iter().filter(|t| t.success).collect();
    Summary {
        trials: trials.len(),
        success_rate: if trials.is_empty() {
            0.0
        } else {
            ok.len() as f64 / trials.len() as f64
        },
        norm_traj_length: mean(ok.iter().filter_map(|t| t.norm_traj_length)),
        vibration_cost: mean(trials.iter().map(|t| t.vibration_cost)).unwrap_or(0.0),
        mean_velocity: mean(trials.iter().map(|t| t.mean_velocity)).unwrap_or(0.0),
        mean_velocity_high_cost: mean(trials.iter().filter_map(|t| t.mean_velocity_high_cost)),
        time_to_goal_s: mean(ok.iter().filter_map(|t| t.time_to_goal_s)),
        reached_goal_area_rate: if trials.is_empty() {
            0.0
        } else {
            trials.iter().filter(|t| t.reached_goal_area).count() as f64 / trials.len() as f64
        },
        stuck: trials.iter().filter(|t| t.stuck).count(),
        collisions: trials.iter().map(|t| t.collisions).sum(),
        end_pose_error_m: median(trials.iter().map(|t| t.end_pose_error_m).collect()),
        end_pose_error_ratio: median(
            trials
                .iter()
                .filter(|t| t.traj_length_m >= 1.0)
                .map(|t| t.end_pose_error_m / t.traj_length_m)
                .collect(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scripted L-shaped drive: 3 m east at 0.5 m/s on smooth ground, then 4 m north at 0.25 m/s
    /// on rough ground, with the body bobbing ±1 cm on the rough leg.
    fn scripted() -> TrialRecorder {
        let mut r = TrialRecorder::default();
        let mut t = 0.0;
        for i in 0..=6 {
            r.push_point(PathPoint {
                t,
                x: f64::from(i) * 0.5,
                y: 0.0,
                v: 0.5,
                true_cost: 0.1,
            });
            r.push_z(0.0);
            t += 1.0;
        }
        for i in 1..=16 {
            r.push_point(PathPoint {
                t,
                x: 3.0,
                y: f64::from(i) * 0.25,
                v: 0.25,
                true_cost: 1.2,
            });
            r.push_z(if i % 2 == 0 { 0.01 } else { -0.01 });
            t += 1.0;
        }
        r
    }

    #[test]
    fn metrics_match_hand_computed_values() {
        let m = scripted().finish((3.0, 4.0), 0.3, false, 0);
        assert!(m.success);
        assert!((m.traj_length_m - 7.0).abs() < 1e-12);
        assert!((m.straight_line_m - 5.0).abs() < 1e-12);
        assert!((m.norm_traj_length.expect("some") - 1.4).abs() < 1e-12);
        // z: 0 ×7, then −0.01, +0.01, … (16 values): |Δz| = 0.01 once, then 0.02 × 15.
        assert!((m.vibration_cost - 0.31).abs() < 1e-12, "{}", m.vibration_cost);
        // 22 s in all: 6 s at 0.5 (the last east point starts the north leg at 0.5 too: 7 × 0.5),
        // then 15 s at 0.25 → (7 × 0.5 + 15 × 0.25) / 22.
        assert!(
            (m.mean_velocity - (3.5 + 3.75) / 22.0).abs() < 1e-12,
            "{}",
            m.mean_velocity
        );
        assert!((m.mean_velocity_high_cost.expect("rough leg") - 0.25).abs() < 1e-12);
        assert_eq!(m.time_to_goal_s, Some(22.0));
        assert!(m.closest_to_goal_m.abs() < 1e-12 && m.reached_goal_area);
    }

    #[test]
    fn stopping_short_is_a_failure_and_summaries_skip_failures_for_length() {
        let ok = scripted().finish((3.0, 4.0), 0.3, false, 0);
        let short = scripted().finish((3.0, 5.0), 0.3, true, 1);
        assert!(!short.success && short.time_to_goal_s.is_none());
        assert!((short.closest_to_goal_m - 1.0).abs() < 1e-12 && !short.reached_goal_area);
        let s = summarise(&[ok, short]);
        assert_eq!(s.trials, 2);
        assert!((s.success_rate - 0.5).abs() < 1e-12);
        assert!((s.norm_traj_length.expect("one success") - 1.4).abs() < 1e-12);
        assert_eq!((s.stuck, s.collisions), (1, 1));
        assert!((s.reached_goal_area_rate - 0.5).abs() < 1e-12);
    }
}
