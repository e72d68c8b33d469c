//! Whether a generated layout can be driven at all: a breadth-first search over a 0.1 m grid of the
//! positions where a disk round the whole footprint (its circumscribed circle, grown by the safety
//! margin) touches no obstacle. A way of such positions can be driven at any heading, turning on the
//! spot anywhere along it, so a layout that passes leaves the planner no excuse; one that fails is
//! redrawn. It is stricter than the rectangle needs (a gap between the rectangle's width and the
//! disk's diameter is refused), which is what "at least 1 m of free gap wherever a way must exist"
//! asks for.

use std::collections::VecDeque;
use terrapn_core::config::{Bounds, ObstacleConfig};
use terrapn_core::geometry::{Circle, OrientedBox};

/// Grid step of the search (m).
pub const STEP: f64 = 0.1;

/// Signed distance from (x, y) to the nearest obstacle (negative inside one; +∞ with none).
pub fn clearance(obstacles: &[ObstacleConfig], x: f64, y: f64) -> f64 {
    obstacles
        .iter()
        .map(|o| match *o {
            ObstacleConfig::Circle {
                x: cx, y: cy, radius, ..
            } => Circle { x: cx, y: cy, radius }.signed_distance(x, y),
            ObstacleConfig::Box {
                x: bx,
                y: by,
                length,
                width,
                yaw_deg,
                ..
            } => OrientedBox {
                x: bx,
                y: by,
                length,
                width,
                yaw: yaw_deg.to_radians(),
            }
            .signed_distance(x, y),
        })
        .fold(f64::INFINITY, f64::min)
}

/// What the search asks of a layout.
pub struct WayQuery<'a> {
    pub obstacles: &'a [ObstacleConfig],
    pub bounds: Bounds,
    pub start: (f64, f64),
    pub goal: (f64, f64),
    /// The goal counts as reached within this distance (m).
    pub tolerance: f64,
    /// Radius of the disk that must stay clear (m).
    pub radius: f64,
}

/// Length (m) of the shortest 8-connected grid way from the start to within the tolerance of the
/// goal, keeping the disk clear and inside the bounds; `None` when there is none.
pub fn shortest_way(q: &WayQuery) -> Option<f64> {
    let b = q.bounds;
    let cols = ((b.width() / STEP).floor() as usize).max(1);
    let rows = ((b.height() / STEP).floor() as usize).max(1);
    let centre = |i: usize, j: usize| {
        (
            b.min_x + (i as f64 + 0.5) * STEP,
            b.min_y + (j as f64 + 0.5) * STEP,
        )
    };
    let inside = |x: f64, y: f64| {
        x - q.radius >= b.min_x
            && x + q.radius <= b.max_x
            && y - q.radius >= b.min_y
            && y + q.radius <= b.max_y
    };
    let free: Vec<bool> = (0..rows * cols)
        .map(|k| {
            let (x, y) = centre(k % cols, k / cols);
            inside(x, y) && clearance(q.obstacles, x, y) >= q.radius
        })
        .collect();
    let cell = |x: f64, y: f64| {
        let (i, j) = (((x - b.min_x) / STEP).floor(), ((y - b.min_y) / STEP).floor());
        ((0.0..cols as f64).contains(&i) && (0.0..rows as f64).contains(&j))
            .then(|| j as usize * cols + i as usize)
    };
    let start = cell(q.start.0, q.start.1).filter(|&k| free[k])?;
    let mut dist = vec![f64::INFINITY; rows * cols];
    dist[start] = 0.0;
    let mut queue = VecDeque::from([start]);
    let mut best: Option<f64> = None;
    // Breadth-first over 8 neighbours with their lengths: a label-correcting search (a cell is
    // queued again when a shorter way reaches it), exact for the grid's octile distances.
    while let Some(k) = queue.pop_front() {
        let (i, j) = ((k % cols) as i64, (k / cols) as i64);
        let (x, y) = centre(i as usize, j as usize);
        if (x - q.goal.0).hypot(y - q.goal.1) <= q.tolerance {
            best = Some(best.map_or(dist[k], |d| d.min(dist[k])));
        }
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
            if ni < 0 || nj < 0 || ni >= cols as i64 || nj >= rows as i64 {
                continue;
            }
            let n = nj as usize * cols + ni as usize;
            let d = dist[k]
                + if di != 0 && dj != 0 {
                    STEP * std::f64::consts::SQRT_2
                } else {
                    STEP
                };
            if free[n] && d + 1e-9 < dist[n] {
                dist[n] = d;
                queue.push_back(n);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(x: f64, y: f64, length: f64) -> ObstacleConfig {
        ObstacleConfig::Box {
            x,
            y,
            length: 0.2,
            width: length,
            yaw_deg: 0.0,
            height: 1.0,
        }
    }

    /// A wall across the way at x = 5 from y = −10 to 10, but for a gap from y = −g/2 to g/2.
    fn gap_query(gap: f64) -> (Vec<ObstacleConfig>, Bounds) {
        let half = (20.0 - gap) / 2.0;
        let obstacles = vec![
            wall(5.0, gap / 2.0 + half / 2.0, half),
            wall(5.0, -gap / 2.0 - half / 2.0, half),
        ];
        let bounds = Bounds {
            min_x: -2.0,
            min_y: -10.0,
            max_x: 12.0,
            max_y: 10.0,
        };
        (obstacles, bounds)
    }

    fn way(obstacles: &[ObstacleConfig], bounds: Bounds, radius: f64) -> Option<f64> {
        shortest_way(&WayQuery {
            obstacles,
            bounds,
            start: (0.0, 0.0),
            goal: (10.0, 0.0),
            tolerance: 0.6,
            radius,
        })
    }

    #[test]
    fn a_gap_narrower_than_the_disk_blocks_and_a_wider_one_lets_through() {
        // Disk radius 0.65: it passes a gap of 1.4 m (0.05 m each side) and not one of 1.2 m.
        let (wide, bounds) = gap_query(1.4);
        let d = way(&wide, bounds, 0.65).expect("a 1.4 m gap passes a 1.3 m disk");
        // Straight through the gap: 10 m less the 0.6 m tolerance, within a grid step or two.
        assert!((d - 9.4).abs() < 0.25, "{d}");
        let (narrow, bounds) = gap_query(1.2);
        assert_eq!(way(&narrow, bounds, 0.65), None);
    }

    #[test]
    fn the_way_goes_round_a_post_on_the_line() {
        let post = [ObstacleConfig::Circle {
            x: 5.0,
            y: 0.0,
            radius: 1.0,
            height: 1.0,
        }];
        let bounds = Bounds {
            min_x: -3.0,
            min_y: -5.0,
            max_x: 13.0,
            max_y: 5.0,
        };
        let d = way(&post, bounds, 0.5).expect("round the post");
        // Tangent lines to the 1.5 m disk round the post and back: longer than straight (9.4 m).
        assert!(d > 9.6 && d < 11.5, "{d}");
        // Bounds too tight to pass either side: |y| ≤ 2 leaves 0.5 m beside the 1.5 m disk, less
        // than the disk's own radius from the edge.
        let tight = Bounds {
            min_y: -1.9,
            max_y: 1.9,
            ..bounds
        };
        assert_eq!(way(&post, tight, 0.5), None);
    }

    #[test]
    fn clearance_is_the_distance_to_the_nearest_face() {
        let obstacles = [wall(5.0, 0.0, 2.0)];
        assert!((clearance(&obstacles, 3.0, 0.0) - 1.9).abs() < 1e-9);
        assert!((clearance(&obstacles, 5.0, 3.0) - 2.0).abs() < 1e-9);
        assert!(clearance(&obstacles, 5.0, 0.0) < 0.0);
        assert_eq!(clearance(&[], 0.0, 0.0), f64::INFINITY);
    }
}
