//! What the robot publishes on the ROS 2 graph: each cycle's command as `geometry_msgs/Twist`, the
//! rolling terrain cost map as `nav_msgs/OccupancyGrid` (TRANSIENT_LOCAL, so a late subscriber gets
//! the last one), and each new camera cost map as a mono8 `sensor_msgs/Image` for viewing. A
//! publish that fails is logged once and counted; it never stops the loop (a base without commands
//! stops on its own command timeout).

use super::graph::Qos;
use super::node::{Ros2Error, Ros2Node, Ros2Publisher, Topic};
use super::source::RobotEpoch;
use crate::ros2msg::messages::{self, OccupancyGrid};
use crate::ros2msg::schema;
use std::sync::atomic::{AtomicU64, Ordering};
use terrapn_core::config::Ros2Config;
use terrapn_core::geometry::Pose2;
use terrapn_core::robot_io::{CommandSink, RobotIoError, VelocityCommand};
use terrapn_core::sensors::GoalPose;
use terrapn_robot::RollingCostMap;
use terrapn_robot::{Behaviour, ControlLoop, CycleObserver, CycleOutput, CycleState, Decision};

/// The camera cost map image is the camera's size divided by this.
const COST_IMAGE_DIVISOR: u32 = 4;

/// Counts of what went out.
#[derive(Debug, Default)]
pub struct OutputCounts {
    pub commands: AtomicU64,
    pub costmaps: AtomicU64,
    pub cost_images: AtomicU64,
    pub failed: AtomicU64,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Ros2OutputStats {
    pub commands: u64,
    pub costmaps: u64,
    pub cost_images: u64,
    pub failed: u64,
}

impl OutputCounts {
    pub fn snapshot(&self) -> Ros2OutputStats {
        Ros2OutputStats {
            commands: self.commands.load(Ordering::Relaxed),
            costmaps: self.costmaps.load(Ordering::Relaxed),
            cost_images: self.cost_images.load(Ordering::Relaxed),
            failed: self.failed.load(Ordering::Relaxed),
        }
    }

    fn sent(&self, what: &AtomicU64, result: Result<(), Ros2Error>) {
        match result {
            Ok(()) => {
                what.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                if self.failed.fetch_add(1, Ordering::Relaxed) == 0 {
                    tracing::warn!("{e}; counting further failures");
                }
            }
        }
    }
}

/// Whether the robot commands its own motion, or a person drives it (teleoperation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Commands {
    Publish,
    /// No `cmd_vel` publisher is declared at all: the graph shows none, so nothing of ours can
    /// fight the operator's teleop node for the robot, and a stop from our watchdog never reaches it.
    Withheld,
}

/// The publishers, declared together so the graph shows them from the start.
pub struct Ros2Outputs {
    cmd_vel: Option<Ros2Publisher>,
    costmap: Ros2Publisher,
    cost_image: Ros2Publisher,
    odom_frame: String,
    camera_frame: String,
    costmap_period: f64,
    last_costmap: std::sync::Mutex<Option<f64>>,
    /// Robot time → graph-clock stamps (the system clock's, or the simulator's).
    epoch: RobotEpoch,
    pub counts: OutputCounts,
}

impl Ros2Outputs {
    pub fn declare(
        node: &Ros2Node,
        cfg: &Ros2Config,
        commands: Commands,
        epoch: RobotEpoch,
    ) -> Result<Self, Ros2Error> {
        let t = &cfg.topics;
        let topic = |name, ty, qos| node.publisher(&Topic { name, ty, qos });
        let cmd_vel = match commands {
            Commands::Publish => Some(topic(&t.cmd_vel, &schema::TWIST, Qos::DEFAULT)?),
            Commands::Withheld => None,
        };
        Ok(Self {
            cmd_vel,
            costmap: topic(&t.costmap, &schema::OCCUPANCY_GRID, Qos::LATCHED)?,
            cost_image: topic(&t.costmap_image, &schema::IMAGE, Qos::DEFAULT)?,
            odom_frame: cfg.frames.odom.clone(),
            camera_frame: cfg.frames.camera.clone(),
            costmap_period: 1.0 / cfg.costmap_hz,
            last_costmap: std::sync::Mutex::new(None),
            epoch,
            counts: OutputCounts::default(),
        })
    }

    /// Publish the rolling map if a costmap period has passed since the last one.
    fn maybe_publish_costmap(&self, t: f64, map: &RollingCostMap) {
        let Ok(mut last) = self.last_costmap.lock() else {
            return;
        };
        if last.is_some_and(|l| t - l < self.costmap_period) {
            return;
        }
        *last = Some(t);
        let data = occupancy(map);
        let side = map.side() as u32;
        let bytes = messages::occupancy_grid(&OccupancyGrid {
            t: self.epoch.stamp(t),
            frame: &self.odom_frame,
            resolution: map.resolution() as f32,
            width: side,
            height: side,
            origin: map.origin_m(),
            data: &data,
        });
        let r = self.costmap.put(bytes);
        self.counts.sent(&self.counts.costmaps, r);
    }
}

/// Fused cost (rad) → OccupancyGrid cell: 0 free … 100 at π/2 or worse, −1 never seen.
pub fn occupancy(map: &RollingCostMap) -> Vec<i8> {
    map.cells()
        .iter()
        .map(|c| {
            if c.count == 0 {
                -1
            } else {
                ((f64::from(c.cost) / std::f64::consts::FRAC_PI_2).clamp(0.0, 1.0) * 100.0).round() as i8
            }
        })
        .collect()
}

/// The command sink: each cycle's command on `cmd_vel`, or nowhere when commands are withheld.
pub struct CommandsOut<'a>(pub &'a Ros2Outputs);

impl CommandSink for CommandsOut<'_> {
    fn send(&mut self, command: &VelocityCommand) -> Result<(), RobotIoError> {
        if let Some(cmd_vel) = &self.0.cmd_vel {
            let r = cmd_vel.put(messages::twist(command.v, command.omega));
            self.0.counts.sent(&self.0.counts.commands, r);
        }
        Ok(())
    }
}

/// The camera cost map of every mapped frame, beside the loop.
pub struct CostImageObserver<'a>(pub &'a Ros2Outputs);

impl CycleObserver for CostImageObserver<'_> {
    fn after_cycle(&mut self, _cycle: u64, output: &CycleOutput, lp: &ControlLoop) {
        let (true, Some(map)) = (output.mapped, lp.map()) else {
            return;
        };
        let (w, h, data) = map.mono8_view(COST_IMAGE_DIVISOR);
        let bytes = messages::image_mono8(
            self.0.epoch.stamp(output.command.t),
            w,
            h,
            &data,
            &self.0.camera_frame,
        );
        let r = self.0.cost_image.put(bytes);
        self.0.counts.sent(&self.0.counts.cost_images, r);
    }
}

/// A behaviour whose rolling cost map is published as it plans: the map is the behaviour's, so the
/// wrapper sees it right after each decision.
pub struct PublishingCostmap<'a> {
    pub inner: &'a mut dyn Behaviour,
    pub outputs: &'a Ros2Outputs,
}

impl Behaviour for PublishingCostmap<'_> {
    fn done(&self, pose: &Pose2) -> bool {
        self.inner.done(pose)
    }

    fn decide(&mut self, state: &CycleState) -> Decision {
        let decision = self.inner.decide(state);
        if let Some(map) = self.inner.rolling_map() {
            self.outputs.maybe_publish_costmap(state.t, map);
        }
        decision
    }

    fn new_goal(&mut self, goal: &GoalPose) -> bool {
        self.inner.new_goal(goal)
    }

    fn rolling_map(&self) -> Option<&RollingCostMap> {
        self.inner.rolling_map()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_core::config::RollingMapConfig;

    #[test]
    fn unseen_cells_are_unknown_and_costs_scale_to_0_100() {
        let cfg = RollingMapConfig {
            size_m: 1.0,
            resolution_m: 0.5,
            fuse_range_m: 1.0,
            max_observations: 4,
            unknown_cost: 0.5,
            obstacle_memory_s: 0.0,
            route_clearance_m: 0.0,
            route_clearance_weight: 0.0,
        };
        let mut map = RollingCostMap::new(&cfg, (0.0, 0.0));
        assert_eq!(map.side(), 2);
        map.observe(0, 0.0, 1.0);
        map.observe(1, std::f64::consts::FRAC_PI_4, 1.0);
        map.observe(2, 3.0, 1.0);
        assert_eq!(occupancy(&map), vec![0, 50, 100, -1]);
    }
}
