//! Where the collection drives to get every surface: one stop per surface, well inside it.
//!
//! A stop is the point of its region farthest from the region's edges, the world's edges and every
//! obstacle (searched on a 0.5 m grid), so the maneuvers there stay on that surface and the stop can
//! be reached. (A region's vertex mean, used before, can sit inside an obstacle: the robot then never
//! arrived and never toured on.) The default surface's stop is the start pose. Stops are visited
//! nearest-first, starting with the surface after the start's own.

use terrapn_core::config::{ObstacleConfig, WorldConfig};
use terrapn_core::geometry::{point_in_polygon, segment_distance};

const GRID_M: f64 = 0.5;

/// Distance from a point to the nearest obstacle's outline (bounding circle for boxes).
fn obstacle_clearance(world: &WorldConfig, p: (f64, f64)) -> f64 {
    world
        .obstacles
        .iter()
        .map(|o| match *o {
            ObstacleConfig::Circle { x, y, radius, .. } => (p.0 - x).hypot(p.1 - y) - radius,
            ObstacleConfig::Box {
                x, y, length, width, ..
            } => (p.0 - x).hypot(p.1 - y) - length.hypot(width) / 2.0,
        })
        .fold(f64::INFINITY, f64::min)
}

/// The point of region `index` (where no later region covers it) farthest from every edge and obstacle.
fn interior_point(world: &WorldConfig, index: usize) -> Option<(f64, f64)> {
    let region = &world.regions[index];
    let b = world.bounds;
    let covered_later = |x: f64, y: f64| {
        world.regions[index + 1..]
            .iter()
            .any(|r| point_in_polygon(&r.polygon, x, y))
    };
    let (cols, rows) = ((b.width() / GRID_M) as usize, (b.height() / GRID_M) as usize);
    let mut best: Option<((f64, f64), f64)> = None;
    for r in 0..=rows {
        for c in 0..=cols {
            let p = (b.min_x + c as f64 * GRID_M, b.min_y + r as f64 * GRID_M);
            if !point_in_polygon(&region.polygon, p.0, p.1) || covered_later(p.0, p.1) {
                continue;
            }
            let n = region.polygon.len();
            let to_edges = (0..n)
                .map(|k| segment_distance(p, region.polygon[k], region.polygon[(k + 1) % n]))
                .fold(f64::INFINITY, f64::min);
            let to_bounds = (p.0 - b.min_x)
                .min(b.max_x - p.0)
                .min(p.1 - b.min_y)
                .min(b.max_y - p.1);
            let score = to_edges.min(to_bounds).min(obstacle_clearance(world, p));
            if best.is_none_or(|(_, s)| score > s) {
                best = Some((p, score));
            }
        }
    }
    best.map(|(p, _)| p)
}

/// One stop on each surface of the world, in visiting order.
pub fn surface_tour(world: &WorldConfig) -> Vec<(f64, f64)> {
    let mut stops: Vec<(String, (f64, f64))> =
        vec![(world.default_surface.clone(), (world.start.x, world.start.y))];
    for (i, r) in world.regions.iter().enumerate() {
        if stops.iter().any(|(s, _)| *s == r.surface) {
            continue;
        }
        if let Some(p) = interior_point(world, i) {
            stops.push((r.surface.clone(), p));
        }
    }
    let mut tour = vec![stops.remove(0).1];
    while !stops.is_empty() {
        let last = tour[tour.len() - 1];
        let (i, _) = stops
            .iter()
            .enumerate()
            .map(|(i, (_, p))| (i, (p.0 - last.0).hypot(p.1 - last.1)))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        tour.push(stops.remove(i).1);
    }
    tour.rotate_left(1);
    tour
}

/// Share of a transit's time spent heading at the stop (the rest turns toward it almost on the
/// spot): 0.35 m/s planned for the 0.45 m/s that transits used to drive.
const TRANSIT_HEADING_SHARE: f64 = 0.35 / 0.45;
/// Shortest maneuver worth driving (s): a rectangle leg or a serpentine period takes this long.
pub const MIN_MANEUVER_S: f64 = 8.0;

/// The transit speed a tour is planned with: the driver's, less its turning toward each stop.
pub fn planned_transit_speed(v_max: f64, fractions: &[f64]) -> f64 {
    crate::collect::maneuvers::mean_transit_speed(v_max, fractions) * TRANSIT_HEADING_SHARE
}

/// Seconds per (fast) maneuver so that the whole tour fits in `total_s`: `wanted` when there is time,
/// less when the stops and the transits between them would not fit (never below
/// [`MIN_MANEUVER_S`]). `stops` starts where the robot stands; `units_per_stop` counts a stop's
/// maneuvers in fast-maneuver durations. With the full 30 s per maneuver, 6 minutes over five
/// surfaces ended before the last one: that surface got no samples but those driven over in transit.
pub fn maneuver_seconds(
    stops: &[(f64, f64)],
    transit_speed: f64,
    units_per_stop: f64,
    total_s: f64,
    wanted: f64,
) -> f64 {
    let length: f64 = stops
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum();
    let units = stops.len().max(1) as f64 * units_per_stop.max(1.0);
    let available = total_s - length / transit_speed.max(1e-3);
    (available / units).clamp(MIN_MANEUVER_S, wanted.max(MIN_MANEUVER_S))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The simulator's world is the independent judge of which surface a point lies on.
    #[test]
    fn every_stop_lies_on_its_surface_clear_of_obstacles() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = terrapn_core::config::ConfigSet::load(&dir).expect("config");
        let world = WorldConfig::load(
            &terrapn_core::config::ConfigSet::training_world(&dir),
            &config.surfaces,
        )
        .expect("world");
        let sim = terrapn_sim::world::World::new(&config, &world).expect("world");
        let tour = surface_tour(&world);
        let mut seen: Vec<&str> = tour
            .iter()
            .map(|&(x, y)| sim.surface_name(sim.surface_at(x, y)))
            .collect();
        seen.sort();
        seen.dedup();
        let mut all: Vec<&str> = std::iter::once(world.default_surface.as_str())
            .chain(world.regions.iter().map(|r| r.surface.as_str()))
            .collect();
        all.sort();
        all.dedup();
        assert_eq!(seen, all, "tour {tour:?}");
        // Judged by the simulator's own obstacle geometry: at least a robot length from any obstacle.
        for &(x, y) in &tour {
            assert!(
                sim.clearance(x, y) > 1.0,
                "stop ({x}, {y}) is {} m from an obstacle",
                sim.clearance(x, y)
            );
        }
    }

    #[test]
    fn maneuvers_shrink_so_the_tour_fits_its_time() {
        // From the start, a stop 7 m away, then 7 m back: 14 m of transit = 40 s at 0.35 m/s, and
        // three stops of two maneuvers each.
        let stops = [(0.0, 0.0), (7.0, 0.0), (0.0, 0.0)];
        // 200 s: (200 − 40) / 6 maneuvers = 26.7 s each.
        assert!((maneuver_seconds(&stops, 0.35, 2.0, 200.0, 30.0) - 160.0 / 6.0).abs() < 1e-9);
        // 400 s: (400 − 40) / 6 = 60 s, capped at the wanted 30 s.
        assert_eq!(maneuver_seconds(&stops, 0.35, 2.0, 400.0, 30.0), 30.0);
        // Half the speed doubles the transit time: (200 − 80) / 6 = 20 s.
        assert!((maneuver_seconds(&stops, 0.175, 2.0, 200.0, 30.0) - 20.0).abs() < 1e-9);
        // Too little time: never below the shortest useful maneuver.
        assert_eq!(maneuver_seconds(&stops, 0.35, 2.0, 30.0, 30.0), MIN_MANEUVER_S);
    }
}
