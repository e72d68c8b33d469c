//! The global layer: the cost-to-goal of every cell of the rolling map (Dijkstra, 8-connected), so the
//! path critic can prefer an arc that leads around costly ground or obstacles a 2 m arc cannot see
//! past. Driving a metre costs [`metre_cost`] (1 / cos(cost), floored at τ_min); ground never seen
//! costs `unknown_cost`; cells within the footprint's half width (plus margin) of a scan point are
//! impassable. A goal outside the window seeds every border cell with its straight-line distance to
//! the goal at the unknown-ground rate: beyond the window nothing is known.
//!
//! Surface-blind planners (plain DWA) get the same layer with every cell costing 1 per metre.
//!
//! The search is Dijkstra over a bordered copy of the grid with a bucketed frontier ([`Frontier`]):
//! the same cells finished, at the same costs and in the same order, as with std's binary heap, in
//! about 60 % of its time (the tests hold it to that search, kept there as the reference).

use super::critics::CostToGo;
use super::frontier::Frontier;
use super::ground::metre_cost;
use super::rolling_map::RollingCostMap;
use terrapn_core::config::RollingMapConfig;
use terrapn_core::geometry::Pose2;

/// What one computation of the layer needs, all in the odometry frame.
pub struct LayerInputs<'a> {
    pub map: &'a RollingCostMap,
    pub goal: (f64, f64),
    pub robot: (f64, f64),
    /// Scan points in the odometry frame.
    pub obstacles: &'a [(f64, f64)],
    /// Cells this close to a scan point are impassable (m).
    pub inflation: f64,
    /// Spots where the robot froze and recovered: cells within `costly_radius` of one cost
    /// [`COSTLY_SPOT_EXTRA`] more per metre, so the route goes elsewhere where it can.
    pub costly_spots: &'a [(f64, f64)],
    pub costly_radius: f64,
    /// Read surface costs (TerraPN, the oracle); `false`: every cell costs 1 per metre.
    pub surface_aware: bool,
    /// τ's floor: ground of cost π/2 costs 1 / this per metre.
    pub tau_floor: f64,
    /// Cells within this distance of the robot (m) get their exact cost-to-go; the search stops once
    /// they all have it, and cells it had not finished read as unreachable. Every cell on the best
    /// route from there to the goal is cheaper, so it is finished too. `f64::INFINITY`: every cell.
    pub needed_radius: f64,
}

/// The extra per-metre cost of a spot a recovery marked (a detour of up to about this many times
/// the spot's diameter is preferred to crossing it; a way through it stays open).
pub const COSTLY_SPOT_EXTRA: f32 = 5.0;

pub struct GlobalLayer {
    side: usize,
    resolution: f64,
    /// Odometry-frame corner of the first cell.
    corner: (f64, f64),
    cost_to_go: Vec<f32>,
}

/// The per-metre cost of driving over a cell.
fn cell_cost(cost: Option<f64>, cfg: &RollingMapConfig, inputs: &LayerInputs) -> f64 {
    if !inputs.surface_aware {
        return 1.0;
    }
    metre_cost(cost.unwrap_or(cfg.unknown_cost), inputs.tau_floor)
}

impl GlobalLayer {
    pub fn compute(inputs: &LayerInputs, cfg: &RollingMapConfig) -> Self {
        let map = inputs.map;
        let (side, res) = (map.side(), map.resolution());
        let (c0x, c0y) = map.centre(0);
        let corner = (c0x - res / 2.0, c0y - res / 2.0);
        let (lethal, near) = obstacle_cells(inputs, cfg, side, res, corner);
        let step = step_costs(inputs, cfg, &near);
        let needed = needed_cells(inputs, &lethal);
        let mut search = Search::new(side, res, &step, &lethal);
        search.seed_goal(inputs, cfg);
        search.run(&needed);
        Self {
            side,
            resolution: res,
            corner,
            cost_to_go: search.cost_to_go(),
        }
    }

    /// Cost-to-goal at odometry-frame (x, y), bilinear between cell centres where all four are
    /// reachable, else the cell's own; `None` off the layer or where the goal cannot be reached.
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        let fx = (x - self.corner.0) / self.resolution - 0.5;
        let fy = (y - self.corner.1) / self.resolution - 0.5;
        if !fx.is_finite() || !fy.is_finite() {
            return None;
        }
        let last = (self.side - 1) as f64;
        if fx < -0.5 || fy < -0.5 || fx > last + 0.5 || fy > last + 0.5 {
            return None;
        }
        let get = |i: usize, j: usize| f64::from(self.cost_to_go[j * self.side + i]);
        let (i0, j0) = (
            fx.floor().clamp(0.0, last) as usize,
            fy.floor().clamp(0.0, last) as usize,
        );
        let (i1, j1) = ((i0 + 1).min(self.side - 1), (j0 + 1).min(self.side - 1));
        let corners = [get(i0, j0), get(i1, j0), get(i0, j1), get(i1, j1)];
        if corners.iter().all(|c| c.is_finite()) {
            let (tx, ty) = ((fx - i0 as f64).clamp(0.0, 1.0), (fy - j0 as f64).clamp(0.0, 1.0));
            let top = corners[0] * (1.0 - tx) + corners[1] * tx;
            let bottom = corners[2] * (1.0 - tx) + corners[3] * tx;
            return Some(top * (1.0 - ty) + bottom * ty);
        }
        let own = get(
            fx.round().clamp(0.0, last) as usize,
            fy.round().clamp(0.0, last) as usize,
        );
        own.is_finite().then_some(own)
    }

    /// The point `distance` metres along the route from odometry-frame `from` to the goal: steepest
    /// descent of the cost-to-go, cell by cell (8-connected). The route ends early at the goal, at the
    /// window's border (a goal beyond it), or where no neighbour is cheaper. `None` when `from` is off
    /// the layer or cannot reach the goal.
    pub fn lookahead(&self, from: (f64, f64), distance: f64) -> Option<(f64, f64)> {
        let cell = |x: f64, y: f64| -> Option<(i64, i64)> {
            let (i, j) = (
                ((x - self.corner.0) / self.resolution).floor(),
                ((y - self.corner.1) / self.resolution).floor(),
            );
            let inside = (0.0..self.side as f64).contains(&i) && (0.0..self.side as f64).contains(&j);
            inside.then_some((i as i64, j as i64))
        };
        let side = self.side as i64;
        let cost = |i: i64, j: i64| f64::from(self.cost_to_go[(j * side + i) as usize]);
        let (mut i, mut j) = cell(from.0, from.1)?;
        if !cost(i, j).is_finite() {
            return None;
        }
        let mut travelled = 0.0;
        // Each step strictly lowers the cost-to-go, so the walk visits a cell at most once.
        // A µm of slack: ten 0.1 m steps sum to just under 1 m in floating point.
        while travelled + 1e-6 < distance && cost(i, j) > 0.0 {
            let mut next: Option<(i64, i64, f64)> = None;
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= side || nj >= side {
                    continue;
                }
                let c = cost(ni, nj);
                if c < next.map_or(cost(i, j), |n| n.2) {
                    next = Some((ni, nj, c));
                }
            }
            let Some((ni, nj, _)) = next else { break };
            travelled += self.resolution * f64::from(((ni - i).abs() + (nj - j).abs()) as u8).sqrt();
            (i, j) = (ni, nj);
        }
        Some((
            self.corner.0 + (i as f64 + 0.5) * self.resolution,
            self.corner.1 + (j as f64 + 0.5) * self.resolution,
        ))
    }

    /// The layer read in the robot frame, the robot at `pose`.
    pub fn around(&self, pose: &Pose2) -> RobotFrameLayer<'_> {
        RobotFrameLayer {
            layer: self,
            pose: *pose,
        }
    }
}

/// The per-metre cost of driving over each cell: its ground's, raised near obstacles and at spots
/// a recovery marked (`near`). Ground never seen (most of the window) shares one rate, worked out once.
fn step_costs(inputs: &LayerInputs, cfg: &RollingMapConfig, near: &[f32]) -> Vec<f64> {
    let unseen = cell_cost(None, cfg, inputs);
    inputs
        .map
        .cells()
        .iter()
        .zip(near)
        .map(|(cell, &extra)| {
            let ground = if cell.count > 0 {
                cell_cost(Some(f64::from(cell.cost)), cfg, inputs)
            } else {
                unseen
            };
            ground * (1.0 + f64::from(extra))
        })
        .collect()
}

/// Dijkstra's state over the window's cells, from the goal outwards: the grid it runs on, the
/// best cost-to-go found so far, the cells finished, and the frontier. The grid is the window with
/// a one-cell lethal border, so a neighbour is one addition away and never off the grid.
struct Search {
    side: usize,
    /// Cells per row of the bordered grid (`side + 2`).
    width: usize,
    /// Each of the 8 moves: its index offset on the bordered grid and half its length (m); a move
    /// from a to b costs that × (step(a) + step(b)), the mean of the two cells' per-metre costs.
    moves: [(isize, f64); 8],
    /// Per-metre cost of each cell ([`step_costs`]), bordered.
    step: Vec<f64>,
    /// Cells the search is done with: impassable ones (the border included) from the start,
    /// never entered or seeded, and the settled ones. One flag, so a neighbour costs one test.
    closed: Vec<bool>,
    dist: Vec<f64>,
    frontier: Frontier,
}

impl Search {
    fn new(side: usize, res: f64, step: &[f64], lethal: &[bool]) -> Self {
        let width = side + 2;
        let n = width * width;
        let w = width as isize;
        let straight = res * 0.5;
        let diagonal = std::f64::consts::SQRT_2 * res * 0.5;
        // The cheapest move (a straight one between the two cheapest cells), a little less so
        // rounding never puts a neighbour in its own bucket.
        let cheapest_step = step.iter().copied().fold(f64::INFINITY, f64::min);
        let bucket_width = 0.999 * res * cheapest_step;
        let mut search = Self {
            side,
            width,
            moves: [
                (1, straight),
                (-1, straight),
                (w, straight),
                (-w, straight),
                (w + 1, diagonal),
                (-w + 1, diagonal),
                (w - 1, diagonal),
                (-w - 1, diagonal),
            ],
            step: vec![0.0; n],
            closed: vec![true; n],
            dist: vec![f64::INFINITY; n],
            frontier: Frontier::new(bucket_width),
        };
        // Row by row: an index division per cell costs more than the copy.
        for j in 0..side {
            let (from, to) = (j * side, (j + 1) * width + 1);
            search.step[to..to + side].copy_from_slice(&step[from..from + side]);
            search.closed[to..to + side].copy_from_slice(&lethal[from..from + side]);
        }
        search
    }

    /// The bordered grid's index of window cell `i`. Row-major order is kept, so ties between
    /// equal costs break the same way on both grids.
    fn bordered(&self, i: usize) -> usize {
        (i / self.side + 1) * self.width + i % self.side + 1
    }

    /// Offers window cell `i` at cost-to-go `d`, unless it is lethal or already cheaper.
    fn seed(&mut self, i: usize, d: f64) {
        let b = self.bordered(i);
        if !self.closed[b] && d < self.dist[b] {
            self.dist[b] = d;
            self.frontier.offer(b, d);
        }
    }

    /// The goal's cell at 0; a goal outside the window seeds every border cell with its
    /// straight-line distance to the goal at the unknown-ground rate.
    fn seed_goal(&mut self, inputs: &LayerInputs, cfg: &RollingMapConfig) {
        let map = inputs.map;
        match map.index(inputs.goal.0, inputs.goal.1) {
            Some(g) => self.seed(g, 0.0),
            None => {
                let rate = cell_cost(None, cfg, inputs);
                for i in border(self.side) {
                    let (x, y) = map.centre(i);
                    let d = (x - inputs.goal.0).hypot(y - inputs.goal.1) * rate;
                    self.seed(i, d);
                }
            }
        }
    }

    /// Settles cells nearest first until the frontier is empty or every `needed` window cell is
    /// settled.
    fn run(&mut self, needed: &[bool]) {
        let mut wanted = vec![false; self.width * self.width];
        for (i, _) in needed.iter().enumerate().filter(|(_, &n)| n) {
            wanted[self.bordered(i)] = true;
        }
        let mut unsettled_needed = needed.iter().filter(|&&b| b).count();
        while let Some((i, d)) = self.frontier.pop() {
            // An entry left behind when the cell was offered again at a lower cost.
            if self.closed[i] || d > self.dist[i] {
                continue;
            }
            self.closed[i] = true;
            if wanted[i] {
                unsettled_needed -= 1;
                if unsettled_needed == 0 {
                    break;
                }
            }
            for (offset, half_length) in self.moves {
                // In range: `i` is inside the border, and the border is lethal.
                let k = i.wrapping_add_signed(offset);
                if self.closed[k] {
                    continue;
                }
                let nd = d + half_length * (self.step[i] + self.step[k]);
                if nd < self.dist[k] {
                    self.dist[k] = nd;
                    self.frontier.offer(k, nd);
                }
            }
        }
    }

    /// The settled cells' cost-to-go, window cells only; the cells the search had not finished read
    /// as unreachable. (An impassable cell is closed too, but its cost was never set: infinite.)
    fn cost_to_go(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.side * self.side);
        for j in 0..self.side {
            let row = (j + 1) * self.width + 1..(j + 1) * self.width + 1 + self.side;
            out.extend(
                self.dist[row.clone()]
                    .iter()
                    .zip(&self.closed[row])
                    .map(|(&d, &done)| if done { d as f32 } else { f32::INFINITY }),
            );
        }
        out
    }
}

/// The passable cells within `needed_radius` of the robot: the search runs until each has its cost.
fn needed_cells(inputs: &LayerInputs, lethal: &[bool]) -> Vec<bool> {
    let (rx, ry) = inputs.robot;
    let r2 = inputs.needed_radius * inputs.needed_radius;
    lethal
        .iter()
        .zip(inputs.map.centres())
        .map(|(&wall, (x, y))| !wall && (x - rx) * (x - rx) + (y - ry) * (y - ry) <= r2)
        .collect()
}

/// Impassable cells: within `inflation` of a scan point, except where the robot stands now (it is
/// there, so that ground is passable, and a layer that walls the robot in would steer nothing). And
/// each cell's extra per-metre cost for passing near an obstacle: `route_clearance_weight` at the
/// inflation's edge, falling linearly to 0 at `route_clearance_m` beyond it.
fn obstacle_cells(
    inputs: &LayerInputs,
    cfg: &RollingMapConfig,
    side: usize,
    res: f64,
    corner: (f64, f64),
) -> (Vec<bool>, Vec<f32>) {
    let mut lethal = vec![false; side * side];
    let mut near = vec![0.0f32; side * side];
    let clearance = if cfg.route_clearance_weight > 0.0 {
        cfg.route_clearance_m.max(0.0)
    } else {
        0.0
    };
    let outer = inputs.inflation + clearance;
    let reach = (outer / res).ceil() as i64;
    let (inflation2, outer2) = (inputs.inflation * inputs.inflation, outer * outer);
    let cell_of = |x: f64, y: f64| {
        (
            ((x - corner.0) / res).floor() as i64,
            ((y - corner.1) / res).floor() as i64,
        )
    };
    for &(px, py) in inputs.obstacles {
        let (ci, cj) = cell_of(px, py);
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i >= side as i64 || j >= side as i64 {
                    continue;
                }
                let (x, y) = (
                    corner.0 + (i as f64 + 0.5) * res,
                    corner.1 + (j as f64 + 0.5) * res,
                );
                // Squared: this runs for ~200 cells around each of hundreds of obstacle points.
                let d2 = (x - px) * (x - px) + (y - py) * (y - py);
                let k = j as usize * side + i as usize;
                if d2 <= inflation2 {
                    lethal[k] = true;
                } else if d2 < outer2 {
                    let extra =
                        cfg.route_clearance_weight * (1.0 - (d2.sqrt() - inputs.inflation) / clearance);
                    near[k] = near[k].max(extra as f32);
                }
            }
        }
    }
    mark_costly_spots(inputs, side, res, corner, &mut near);
    let (ri, rj) = cell_of(inputs.robot.0, inputs.robot.1);
    for dj in -1..=1 {
        for di in -1..=1 {
            let (i, j) = (ri + di, rj + dj);
            if i >= 0 && j >= 0 && i < side as i64 && j < side as i64 {
                lethal[j as usize * side + i as usize] = false;
            }
        }
    }
    (lethal, near)
}

/// Raise `near` to [`COSTLY_SPOT_EXTRA`] within `costly_radius` of each spot a recovery marked.
fn mark_costly_spots(inputs: &LayerInputs, side: usize, res: f64, corner: (f64, f64), near: &mut [f32]) {
    let reach = (inputs.costly_radius / res).ceil() as i64;
    let r2 = inputs.costly_radius * inputs.costly_radius;
    let last = side as i64 - 1;
    for &(sx, sy) in inputs.costly_spots {
        let (ci, cj) = (
            ((sx - corner.0) / res).floor() as i64,
            ((sy - corner.1) / res).floor() as i64,
        );
        for j in (cj - reach).max(0)..=(cj + reach).min(last) {
            for i in (ci - reach).max(0)..=(ci + reach).min(last) {
                let (x, y) = (
                    corner.0 + (i as f64 + 0.5) * res,
                    corner.1 + (j as f64 + 0.5) * res,
                );
                if (x - sx) * (x - sx) + (y - sy) * (y - sy) <= r2 {
                    let k = j as usize * side + i as usize;
                    near[k] = near[k].max(COSTLY_SPOT_EXTRA);
                }
            }
        }
    }
}

/// Indices of the window's border cells, in increasing order.
fn border(side: usize) -> impl Iterator<Item = usize> {
    (0..side).flat_map(move |j| {
        let edge_row = j == 0 || j + 1 == side;
        let columns: Vec<usize> = if edge_row {
            (0..side).collect()
        } else {
            vec![0, side - 1]
        };
        columns.into_iter().map(move |i| j * side + i)
    })
}

/// A [`GlobalLayer`] read in the robot frame.
pub struct RobotFrameLayer<'a> {
    layer: &'a GlobalLayer,
    pose: Pose2,
}

impl CostToGo for RobotFrameLayer<'_> {
    fn at(&self, x: f64, y: f64) -> Option<f64> {
        let (wx, wy) = self.pose.transform_point(x, y);
        self.layer.at(wx, wy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> RollingMapConfig {
        RollingMapConfig {
            resolution_m: 0.1,
            size_m: 6.0,
            fuse_range_m: 3.0,
            max_observations: 4,
            unknown_cost: 0.0,
            obstacle_memory_s: 0.0,
            route_clearance_m: 0.0,
            route_clearance_weight: 0.0,
        }
    }

    fn layer(map: &RollingCostMap, goal: (f64, f64), obstacles: &[(f64, f64)], aware: bool) -> GlobalLayer {
        layer_within(map, goal, obstacles, aware, f64::INFINITY)
    }

    /// The layer of a robot at the origin whose search may stop once the cells within
    /// `needed_radius` have their cost.
    fn layer_within(
        map: &RollingCostMap,
        goal: (f64, f64),
        obstacles: &[(f64, f64)],
        aware: bool,
        needed_radius: f64,
    ) -> GlobalLayer {
        GlobalLayer::compute(
            &LayerInputs {
                map,
                goal,
                robot: (0.0, 0.0),
                obstacles,
                inflation: 0.3,
                costly_spots: &[],
                costly_radius: 0.0,
                surface_aware: aware,
                tau_floor: 0.1,
                needed_radius,
            },
            &cfg(),
        )
    }

    /// The layer's search as first written, the independent reference for the bordered grid and
    /// the indexed frontier: every cell's cost read through `cost_at`, std's binary heap with lazy
    /// deletion, bounds checked per neighbour. Returns the cost-to-go of every cell.
    fn reference_cost_to_go(inputs: &LayerInputs, cfg: &RollingMapConfig) -> Vec<f32> {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let map = inputs.map;
        let (side, res) = (map.side(), map.resolution());
        let (c0x, c0y) = map.centre(0);
        let (lethal, near) = obstacle_cells(inputs, cfg, side, res, (c0x - res / 2.0, c0y - res / 2.0));
        let step: Vec<f64> = (0..side * side)
            .map(|i| {
                let (x, y) = map.centre(i);
                cell_cost(map.cost_at(x, y), cfg, inputs) * (1.0 + f64::from(near[i]))
            })
            .collect();
        let needed = needed_cells(inputs, &lethal);
        let mut dist = vec![f64::INFINITY; side * side];
        let mut settled = vec![false; side * side];
        let mut heap = BinaryHeap::new();
        let mut seed = |i: usize, d: f64, dist: &mut Vec<f64>| {
            if !lethal[i] && d < dist[i] {
                dist[i] = d;
                heap.push(Reverse((d.to_bits(), i)));
            }
        };
        match map.index(inputs.goal.0, inputs.goal.1) {
            Some(g) => seed(g, 0.0, &mut dist),
            None => {
                let rate = cell_cost(None, cfg, inputs);
                for i in border(side) {
                    let (x, y) = map.centre(i);
                    seed(i, (x - inputs.goal.0).hypot(y - inputs.goal.1) * rate, &mut dist);
                }
            }
        }
        let mut unsettled_needed = needed.iter().filter(|&&b| b).count();
        while let Some(Reverse((bits, i))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > dist[i] || settled[i] {
                continue;
            }
            settled[i] = true;
            if needed[i] {
                unsettled_needed -= 1;
                if unsettled_needed == 0 {
                    break;
                }
            }
            let (ci, cj) = ((i % side) as i64, (i / side) as i64);
            for (di, dj, len) in [
                (1, 0, 1.0),
                (-1, 0, 1.0),
                (0, 1, 1.0),
                (0, -1, 1.0),
                (1, 1, std::f64::consts::SQRT_2),
                (1, -1, std::f64::consts::SQRT_2),
                (-1, 1, std::f64::consts::SQRT_2),
                (-1, -1, std::f64::consts::SQRT_2),
            ] {
                let (ni, nj) = (ci + di, cj + dj);
                if ni < 0 || nj < 0 || ni >= side as i64 || nj >= side as i64 {
                    continue;
                }
                let k = nj as usize * side + ni as usize;
                if lethal[k] {
                    continue;
                }
                let nd = d + len * res * 0.5 * (step[i] + step[k]);
                if nd < dist[k] {
                    dist[k] = nd;
                    heap.push(Reverse((nd.to_bits(), k)));
                }
            }
        }
        dist.iter()
            .zip(&settled)
            .map(|(&d, &done)| if done { d as f32 } else { f32::INFINITY })
            .collect()
    }

    #[test]
    fn the_layer_matches_the_reference_search_bit_for_bit() {
        // Costs drawn from few values (ties), a window that has moved off the origin, walls and
        // scattered points, costly spots, the clearance band on, goals inside, outside and on a
        // wall, the search stopped early and not.
        let mut c = cfg();
        c.route_clearance_m = 0.6;
        c.route_clearance_weight = 2.0;
        c.unknown_cost = 0.7;
        let mut state = 11u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / f64::from(1u32 << 31)
        };
        let mut compared = 0;
        for case in 0..12 {
            let robot = (3.1 * next() - 1.5, 2.3 * next() - 1.1);
            let mut map = RollingCostMap::new(&c, robot);
            for i in 0..map.side() * map.side() {
                if next() < 0.6 {
                    map.observe(i, (next() * 8.0).floor() * 0.2, 0.0);
                }
            }
            let mut obstacles: Vec<(f64, f64)> = (0..30)
                .map(|_| (robot.0 + 6.0 * next() - 3.0, robot.1 + 6.0 * next() - 3.0))
                .collect();
            let wall_x = robot.0 + 1.0 + next();
            obstacles.extend((-15..=8).map(|k| (wall_x, robot.1 + f64::from(k) * 0.1)));
            let spots = [(robot.0 - 0.8, robot.1 + 0.4)];
            let goal = match case % 3 {
                0 => (robot.0 + 2.4 * next() - 1.2, robot.1 + 2.4 * next() - 1.2),
                1 => (robot.0 + 20.0 * next() - 10.0, robot.1 + 20.0),
                _ => (wall_x, robot.1),
            };
            let inputs = LayerInputs {
                map: &map,
                goal,
                robot,
                obstacles: &obstacles,
                inflation: 0.3,
                costly_spots: &spots,
                costly_radius: 0.5,
                surface_aware: case % 4 != 3,
                tau_floor: 0.1,
                needed_radius: if case % 2 == 0 { 1.2 } else { f64::INFINITY },
            };
            let ours = GlobalLayer::compute(&inputs, &c).cost_to_go;
            let theirs = reference_cost_to_go(&inputs, &c);
            assert_eq!(ours.len(), theirs.len());
            for (i, (a, b)) in ours.iter().zip(&theirs).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "case {case}, cell {i}: {a} vs {b}");
            }
            compared += theirs.iter().filter(|d| d.is_finite()).count();
        }
        assert!(compared > 5000, "only {compared} reachable cells compared");
    }

    #[test]
    fn passing_near_an_obstacle_costs_extra_by_the_distance_to_it() {
        // Resolution 0.1 m, inflation 0.3 m; clearance 0.6 m beyond it at weight 2. The goal cell
        // (2.05, 0.05) and its west neighbour (1.95, 0.05); an obstacle point at (1.95, 0.55) is
        // 0.5 m from the neighbour (0.2 m into the clearance band: extra 2 × (1 − 0.2 / 0.6) = 4/3)
        // and 0.51 m from the goal cell (extra 2 × (1 − 0.21 / 0.6) = 1.3). The direct step costs
        // 0.1 × ½ × (step(goal) + step(neighbour)) = 0.05 × (2.3 + 2.3333); any other way is longer
        // and crosses cells no cheaper than 1 per metre.
        let mut c = cfg();
        c.route_clearance_m = 0.6;
        c.route_clearance_weight = 2.0;
        let map = RollingCostMap::new(&c, (0.0, 0.0));
        let obstacle = [(1.95, 0.55)];
        let inputs = LayerInputs {
            map: &map,
            goal: (2.05, 0.05),
            robot: (0.0, 0.0),
            obstacles: &obstacle,
            inflation: 0.3,
            costly_spots: &[],
            costly_radius: 0.0,
            surface_aware: true,
            tau_floor: 0.1,
            needed_radius: f64::INFINITY,
        };
        let near = GlobalLayer::compute(&inputs, &c);
        let expected = 0.05 * (2.3 + (1.0 + 4.0 / 3.0));
        let got = near.at(1.95, 0.05).expect("reachable");
        assert!((got - expected).abs() < 1e-4, "{got} vs {expected}");
        // Weight 0: the plain octile distance, one step of 0.1 m.
        c.route_clearance_weight = 0.0;
        let plain = GlobalLayer::compute(&inputs, &c);
        assert!((plain.at(1.95, 0.05).expect("reachable") - 0.1).abs() < 1e-6);
    }

    #[test]
    fn on_free_ground_the_cost_to_go_is_the_octile_distance() {
        let map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        let l = layer(&map, (2.05, 0.05), &[], true);
        // Cell centres: 2 m straight along x is 20 steps of 0.1 m.
        assert!((l.at(0.05, 0.05).expect("reachable") - 2.0).abs() < 1e-5);
        // (0.05, −0.95) → (2.05, 0.05): 10 diagonal steps and 10 straight ones.
        let octile = 10.0 * 0.1 * std::f64::consts::SQRT_2 + 1.0;
        assert!((l.at(0.05, -0.95).expect("reachable") - octile).abs() < 1e-5);
        // A goal beyond the window: the border cell nearest it costs its straight-line distance.
        let far = layer(&map, (10.0, 0.05), &[], true);
        let edge = far.at(2.95, 0.05).expect("reachable");
        assert!((edge - 7.05).abs() < 1e-4, "{edge}");
        assert!(far.at(0.05, 0.05).expect("reachable") > edge);
        assert_eq!(far.at(50.0, 0.0), None);
    }

    #[test]
    fn the_lookahead_follows_the_route_around_a_wall() {
        let map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        // Free ground: the route is the straight line, so 1 m along it is 1 m toward the goal.
        let open = layer(&map, (2.05, 0.05), &[], true);
        let (x, y) = open.lookahead((0.05, 0.05), 1.0).expect("reachable");
        assert!((x - 1.05).abs() < 1e-9 && (y - 0.05).abs() < 1e-9, "({x}, {y})");
        // Past the goal's distance the walk stops on the goal's cell.
        let (x, y) = open.lookahead((0.05, 0.05), 10.0).expect("reachable");
        assert!((x - 2.05).abs() < 1e-9 && (y - 0.05).abs() < 1e-9, "({x}, {y})");
        // A wall at x = 1 from y = −2 to 1 (inflated by 0.3 m): the only way is over its top end,
        // so the point 1 m along the route lies up and to the left of the wall's end, not toward the goal.
        let wall: Vec<(f64, f64)> = (-20..=10).map(|i| (1.0, f64::from(i) * 0.1)).collect();
        let around = layer(&map, (2.05, 0.05), &wall, true);
        let (x, y) = around.lookahead((0.05, 0.05), 1.0).expect("reachable");
        assert!(
            y > 0.5 && x < 1.0,
            "({x}, {y}) should head for the wall's top end"
        );
        // The walk stops at the first cell at least 1 m along: one diagonal step (0.14 m) past at most.
        let displacement = (x - 0.05).hypot(y - 0.05);
        assert!(
            displacement <= 1.0 + 0.1 * std::f64::consts::SQRT_2 + 1e-9,
            "{displacement}"
        );
        // Off the layer, or walled in: no route.
        assert_eq!(around.lookahead((50.0, 0.0), 1.0), None);
        assert_eq!(
            around.lookahead((1.05, 0.05), 1.0),
            None,
            "inside the wall's inflation"
        );
    }

    #[test]
    fn stopping_once_the_robots_surroundings_are_known_changes_none_of_their_costs() {
        let mut map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        for i in 0..map.side() * map.side() {
            let (x, y) = map.centre(i);
            map.observe(i, (0.7 * x.sin() * y.cos()).abs() * 1.5, 0.0);
        }
        let wall: Vec<(f64, f64)> = (-20..=10).map(|i| (1.0, f64::from(i) * 0.1)).collect();
        for goal in [(2.05, 0.05), (-2.5, 1.5), (10.0, -3.0)] {
            let full = layer(&map, goal, &wall, true);
            let near = layer_within(&map, goal, &wall, true, 1.0);
            let mut skipped = 0;
            for i in 0..map.side() * map.side() {
                let (x, y) = map.centre(i);
                let (a, b) = (full.cost_to_go[i], near.cost_to_go[i]);
                if x.hypot(y) <= 1.0 || b.is_finite() {
                    assert_eq!(a, b, "cell ({x:.2}, {y:.2}), goal {goal:?}");
                } else {
                    skipped += usize::from(a.is_finite());
                }
            }
            // The route from the robot is the same, cell for cell.
            assert_eq!(
                full.lookahead((0.05, 0.05), 3.0),
                near.lookahead((0.05, 0.05), 3.0)
            );
            // A goal ahead leaves the ground behind the robot unsearched.
            if goal == (2.05, 0.05) {
                assert!(skipped > 0, "the search did not stop early");
            }
        }
    }

    #[test]
    fn a_wall_and_costly_ground_are_routed_around() {
        let mut map = RollingCostMap::new(&cfg(), (0.0, 0.0));
        // A wall at x = 1 from y = −2 to 1: the way to (2, 0) goes over its top end.
        let wall: Vec<(f64, f64)> = (-20..=10).map(|i| (1.0, f64::from(i) * 0.1)).collect();
        let l = layer(&map, (2.05, 0.05), &wall, true);
        let around = l.at(0.05, 0.05).expect("reachable");
        assert!(around > 3.0, "{around}");
        assert_eq!(l.at(1.05, 0.05), None, "inside the wall's inflation");
        // Costly ground (π/2: 10 m per metre at τ_min = 0.1) 0.8 m deep across the straight line, a free gap at y > 1.
        for i in 0..map.side() * map.side() {
            let (x, y) = map.centre(i);
            if (0.6..1.4).contains(&x) && y < 1.0 {
                map.observe(i, std::f64::consts::FRAC_PI_2, 0.0);
            }
        }
        let aware = layer(&map, (2.05, 0.05), &[], true);
        let blind = layer(&map, (2.05, 0.05), &[], false);
        let through = 2.0 + 0.8 * 9.0;
        let a = aware.at(0.05, 0.05).expect("reachable");
        assert!(
            a < through && a > 2.0,
            "{a}: the detour is cheaper than {through}"
        );
        assert!((blind.at(0.05, 0.05).expect("reachable") - 2.0).abs() < 1e-5);
    }
}
