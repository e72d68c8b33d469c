//! The remembered cost map: a square grid in the odometry frame that moves with the robot, like nav2's
//! `costmap_2d` rolling window. Every cost map the robot projects onto the ground is fused into it,
//! so ground that has fallen into the blind zone under the camera, or behind it, keeps the cost it
//! was seen with, and the global layer can route around ground seen seconds ago.
//!
//! Each cell holds the mean of its last `max_observations` observations, the count, and when it was
//! last seen. Cells that leave the window are forgotten.

use super::ground::GroundCost;
use terrapn_core::config::RollingMapConfig;
use terrapn_core::geometry::{CameraModel, Pose2};

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cell {
    /// Fused cost (rad), meaningful when `count > 0`.
    pub cost: f32,
    pub count: u16,
    /// Robot time of the last observation (s).
    pub seen: f32,
    /// Robot time the lidar last hit something in this cell (s), if it ever did.
    pub hit: Option<f32>,
}

pub struct RollingCostMap {
    resolution: f64,
    side: usize,
    fuse_range: f64,
    max_observations: u16,
    /// Odometry-frame cell index of the window's first cell.
    origin: (i64, i64),
    cells: Vec<Cell>,
}

impl RollingCostMap {
    pub fn new(cfg: &RollingMapConfig, centre: (f64, f64)) -> Self {
        let side = ((cfg.size_m / cfg.resolution_m).round() as usize).max(2);
        let mut map = Self {
            resolution: cfg.resolution_m,
            side,
            fuse_range: cfg.fuse_range_m,
            max_observations: cfg.max_observations.clamp(1, u32::from(u16::MAX)) as u16,
            origin: (0, 0),
            cells: vec![Cell::default(); side * side],
        };
        map.origin = map.origin_centred_on(centre);
        map
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    pub fn side(&self) -> usize {
        self.side
    }

    /// The window's first cell's outer corner in the odometry frame (m): cells run row-major from
    /// there, x fastest, as nav_msgs/OccupancyGrid lays them out.
    pub fn origin_m(&self) -> (f64, f64) {
        (
            self.origin.0 as f64 * self.resolution,
            self.origin.1 as f64 * self.resolution,
        )
    }

    /// Every cell, row-major from [`Self::origin_m`].
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    fn origin_centred_on(&self, (x, y): (f64, f64)) -> (i64, i64) {
        let half = (self.side / 2) as i64;
        (
            (x / self.resolution).floor() as i64 - half,
            (y / self.resolution).floor() as i64 - half,
        )
    }

    /// Move the window when the robot is more than a quarter of it from the centre; cells still inside
    /// keep their content.
    pub fn follow(&mut self, x: f64, y: f64) {
        let wanted = self.origin_centred_on((x, y));
        let quarter = (self.side / 4) as i64;
        if (wanted.0 - self.origin.0).abs() <= quarter && (wanted.1 - self.origin.1).abs() <= quarter {
            return;
        }
        let mut cells = vec![Cell::default(); self.side * self.side];
        let n = self.side as i64;
        for j in 0..n {
            for i in 0..n {
                let (gi, gj) = (wanted.0 + i, wanted.1 + j);
                let (oi, oj) = (gi - self.origin.0, gj - self.origin.1);
                if (0..n).contains(&oi) && (0..n).contains(&oj) {
                    cells[(j * n + i) as usize] = self.cells[(oj * n + oi) as usize];
                }
            }
        }
        self.cells = cells;
        self.origin = wanted;
    }

    /// Index of the cell holding odometry-frame point (x, y), if inside the window.
    pub fn index(&self, x: f64, y: f64) -> Option<usize> {
        if !x.is_finite() || !y.is_finite() {
            return None;
        }
        let i = (x / self.resolution).floor() as i64 - self.origin.0;
        let j = (y / self.resolution).floor() as i64 - self.origin.1;
        let n = self.side as i64;
        ((0..n).contains(&i) && (0..n).contains(&j)).then(|| (j * n + i) as usize)
    }

    /// Odometry-frame centre of cell `index`.
    pub fn centre(&self, index: usize) -> (f64, f64) {
        let (i, j) = ((index % self.side) as i64, (index / self.side) as i64);
        (
            ((self.origin.0 + i) as f64 + 0.5) * self.resolution,
            ((self.origin.1 + j) as f64 + 0.5) * self.resolution,
        )
    }

    /// Every cell's centre, in index order: [`Self::centre`] without a division per cell.
    pub fn centres(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let n = self.side as i64;
        (0..n).flat_map(move |j| {
            let y = ((self.origin.1 + j) as f64 + 0.5) * self.resolution;
            (0..n).map(move |i| (((self.origin.0 + i) as f64 + 0.5) * self.resolution, y))
        })
    }

    pub fn cell(&self, index: usize) -> Option<&Cell> {
        self.cells.get(index)
    }

    /// The fused cost at odometry-frame point (x, y); `None` where never seen.
    pub fn cost_at(&self, x: f64, y: f64) -> Option<f64> {
        let c = self.cells[self.index(x, y)?];
        (c.count > 0).then_some(f64::from(c.cost))
    }

    /// Remember where this scan hit something (`points` in the robot frame, the robot at `pose`),
    /// at robot time `t`.
    pub fn mark_obstacles(&mut self, pose: &Pose2, points: &[(f64, f64)], t: f64) {
        for &(px, py) in points {
            let (wx, wy) = pose.transform_point(px, py);
            if let Some(i) = self.index(wx, wy) {
                self.cells[i].hit = Some(t as f32);
            }
        }
    }

    /// Centres of the cells hit within `memory_s` before `t` (odometry frame): the obstacles the
    /// global layer keeps although the current scan no longer shows them.
    pub fn remembered_obstacles(&self, t: f64, memory_s: f64) -> Vec<(f64, f64)> {
        if memory_s <= 0.0 {
            return Vec::new();
        }
        let since = (t - memory_s) as f32;
        self.cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.hit.is_some_and(|h| h >= since))
            .map(|(i, _)| self.centre(i))
            .collect()
    }

    /// Fuse one observation into a cell.
    pub fn observe(&mut self, index: usize, cost: f64, t: f64) {
        let max = self.max_observations;
        if let Some(c) = self.cells.get_mut(index) {
            let n = (c.count + 1).min(max);
            c.cost += (cost as f32 - c.cost) / f32::from(n);
            c.count = n;
            c.seen = t as f32;
        }
    }

    /// Fuse what `ground` knows (robot frame, robot at `pose`) over every cell within the fuse range
    /// that the camera sees. Returns how many cells were updated.
    pub fn fuse_view(
        &mut self,
        pose: &Pose2,
        ground: &dyn GroundCost,
        camera: &CameraModel,
        v: f64,
        t: f64,
    ) -> usize {
        self.follow(pose.x, pose.y);
        let r = self.fuse_range;
        let cells_r = (r / self.resolution).ceil() as i64;
        let centre = (
            (pose.x / self.resolution).floor() as i64,
            (pose.y / self.resolution).floor() as i64,
        );
        let mut updated = 0;
        for dj in -cells_r..=cells_r {
            for di in -cells_r..=cells_r {
                let (wx, wy) = (
                    ((centre.0 + di) as f64 + 0.5) * self.resolution,
                    ((centre.1 + dj) as f64 + 0.5) * self.resolution,
                );
                let (lx, ly) = pose.inverse_transform_point(wx, wy);
                if lx <= 0.0 || lx.hypot(ly) > r {
                    continue;
                }
                let visible = camera
                    .ground_to_pixel(lx, ly)
                    .is_some_and(|(u, pv)| camera.in_image(u, pv));
                if !visible {
                    continue;
                }
                if let (Some(index), Some(c)) = (self.index(wx, wy), ground.cost(lx, ly, v)) {
                    self.observe(index, c, t);
                    updated += 1;
                }
            }
        }
        updated
    }

    /// The map as ground costs in the robot frame, the robot at `pose`.
    pub fn around<'a>(&'a self, pose: &Pose2) -> RobotFrameMap<'a> {
        RobotFrameMap {
            map: self,
            pose: *pose,
        }
    }
}

/// A [`RollingCostMap`] read in the robot frame.
pub struct RobotFrameMap<'a> {
    map: &'a RollingCostMap,
    pose: Pose2,
}

impl GroundCost for RobotFrameMap<'_> {
    fn cost(&self, x: f64, y: f64, _v: f64) -> Option<f64> {
        let (wx, wy) = self.pose.transform_point(x, y);
        self.map.cost_at(wx, wy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> RollingMapConfig {
        RollingMapConfig {
            resolution_m: 0.1,
            size_m: 4.0,
            fuse_range_m: 3.0,
            max_observations: 4,
            unknown_cost: 0.6,
            obstacle_memory_s: 0.0,
            route_clearance_m: 0.0,
            route_clearance_weight: 0.0,
        }
    }

    #[test]
    fn a_cell_is_the_mean_of_its_last_observations() {
        let mut map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        let i = map.index(0.55, -0.25).expect("inside");
        assert_eq!(map.centre(i), (0.55, -0.25));
        assert_eq!(map.cost_at(0.55, -0.25), None);
        for (k, z) in [1.0, 2.0, 3.0].iter().enumerate() {
            map.observe(i, *z, k as f64);
        }
        assert!((map.cost_at(0.52, -0.29).expect("seen") - 2.0).abs() < 1e-6);
        // Beyond max_observations a new value weighs 1/4: 2 + (6 − 2)/4 after the fourth … fifth.
        map.observe(i, 6.0, 3.0);
        assert!((map.cost_at(0.55, -0.25).expect("seen") - 3.0).abs() < 1e-6);
        map.observe(i, 7.0, 4.0);
        assert!((map.cost_at(0.55, -0.25).expect("seen") - 4.0).abs() < 1e-6);
        let c = map.cell(i).expect("cell");
        assert_eq!((c.count, c.seen), (4, 4.0));
    }

    #[test]
    fn lidar_hits_are_remembered_for_the_memory_time_where_they_were_seen() {
        let mut map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        // The robot at (0.5, 0) facing +y: a hit 1 m ahead in its frame is at (0.5, 1.0).
        let pose = Pose2::new(0.5, 0.0, std::f64::consts::FRAC_PI_2);
        map.mark_obstacles(&pose, &[(1.0, 0.0)], 10.0);
        let centres = map.remembered_obstacles(12.0, 5.0);
        assert_eq!(centres.len(), 1);
        let (x, y) = centres[0];
        assert!((x - 0.55).abs() < 1e-9 && (y - 1.05).abs() < 1e-9, "({x}, {y})");
        // 5 s later it is still remembered, later than that it is not; memory 0 keeps nothing.
        assert_eq!(map.remembered_obstacles(15.0, 5.0).len(), 1);
        assert!(map.remembered_obstacles(15.1, 5.0).is_empty());
        assert!(map.remembered_obstacles(10.0, 0.0).is_empty());
        // The window moves with the robot, and the hit moves with the window's cells.
        map.follow(1.5, 1.0);
        assert_eq!(map.remembered_obstacles(12.0, 5.0), vec![(0.55, 1.05)]);
    }

    #[test]
    fn moving_the_window_keeps_what_is_still_inside_and_forgets_the_rest() {
        let mut map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        let keep = map.index(1.5, 0.0).expect("inside");
        let lose = map.index(-1.9, 0.0).expect("inside");
        map.observe(keep, 0.7, 0.0);
        map.observe(lose, 0.9, 0.0);
        // 0.5 m is less than a quarter of the 4 m window: nothing moves.
        map.follow(0.5, 0.0);
        assert_eq!(map.cost_at(-1.9, 0.0), Some(0.9f32.into()));
        map.follow(1.5, 0.0);
        assert!((map.cost_at(1.5, 0.0).expect("kept") - 0.7).abs() < 1e-6);
        assert_eq!(map.cost_at(-1.9, 0.0), None, "outside the window now");
        assert!(map.index(3.4, 0.0).is_some() && map.index(-0.6, 0.0).is_none());
    }
}
