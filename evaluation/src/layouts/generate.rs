//! Layouts nobody wrote: a start and a goal 8–25 m apart, posts, trees, walls, crates, U-shapes and
//! corridors at random (most of them near the straight line, where they matter), and regions of
//! trained and untrained surfaces, some across the line. A layout with no way to the goal for the
//! robot ([`super::way`]) is redrawn.

use super::way::{clearance, shortest_way, WayQuery};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use terrapn_core::config::{
    Bounds, ConfigSet, GoalConfig, ObstacleConfig, RegionConfig, StartConfig, StartJitter, SurfacesConfig,
    WorldConfig,
};

/// What the generator needs to know of the robot and the surfaces.
pub struct GeneratorSettings<'a> {
    pub surfaces: &'a SurfacesConfig,
    /// Radius of the disk round the footprint that a way must keep clear (m).
    pub robot_radius: f64,
}

impl<'a> GeneratorSettings<'a> {
    /// The config's surfaces, and the disk a way must keep clear: the footprint's circumscribed
    /// circle grown by the safety margin.
    pub fn for_robot(config: &'a ConfigSet) -> Self {
        let f = &config.robot.footprint;
        Self {
            surfaces: &config.surfaces,
            robot_radius: (f.length / 2.0).hypot(f.width / 2.0) + config.navigation.safety_margin,
        }
    }
}

/// A generated layout and what it took to draw it.
pub struct Layout {
    pub world: WorldConfig,
    /// Draws until one had a way (1: the first did).
    pub draws: u32,
    /// The shortest way's length on the search grid (m).
    pub way_m: f64,
}

/// The goal area's radius in every generated layout (m), as in the shipped scenarios.
const GOAL_TOLERANCE: f64 = 0.6;
/// Nothing is placed within this distance of the start or the goal (m), beyond the robot's disk.
const KEEP_CLEAR: f64 = 0.9;
/// Draws before a layout is given up (a seed that never yields a way is a generator bug).
const MAX_DRAWS: u32 = 200;

/// Layout `index` of the set drawn from `seed`: the same pair gives the same layout.
pub fn generate(seed: u64, index: u32, s: &GeneratorSettings) -> anyhow::Result<Layout> {
    if s.surfaces.surfaces.is_empty() {
        anyhow::bail!("surfaces.toml names no surface: a layout needs at least one");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ u64::from(index));
    for draws in 1..=MAX_DRAWS {
        let world = draw(&mut rng, index, s);
        let goal = world.goal.unwrap_or(GoalConfig {
            x: 0.0,
            y: 0.0,
            tolerance: GOAL_TOLERANCE,
        });
        let way = shortest_way(&WayQuery {
            obstacles: &world.obstacles,
            bounds: world.bounds,
            start: (world.start.x, world.start.y),
            goal: (goal.x, goal.y),
            tolerance: goal.tolerance,
            radius: s.robot_radius,
        });
        if let Some(way_m) = way {
            return Ok(Layout { world, draws, way_m });
        }
    }
    anyhow::bail!("layout {index} of seed {seed}: no draw in {MAX_DRAWS} had a way to the goal")
}

fn draw(rng: &mut ChaCha8Rng, index: u32, s: &GeneratorSettings) -> WorldConfig {
    let distance = rng.gen_range(8.0..=25.0);
    let bearing = rng.gen_range(-PI..PI);
    let goal = (distance * bearing.cos(), distance * bearing.sin());
    let heading = bearing + rng.gen_range(-PI / 2.0..PI / 2.0);
    let margin = 6.0;
    let bounds = Bounds {
        min_x: goal.0.min(0.0) - margin,
        min_y: goal.1.min(0.0) - margin,
        max_x: goal.0.max(0.0) + margin,
        max_y: goal.1.max(0.0) + margin,
    };
    let line = Line {
        from: (0.0, 0.0),
        to: goal,
    };
    let wanted = (distance / 3.0).round() as usize + rng.gen_range(0..=4);
    let obstacles = place_obstacles(rng, &line, wanted, s.robot_radius + KEEP_CLEAR);
    let all: Vec<&str> = s.surfaces.names();
    let mut trained: Vec<&str> = s
        .surfaces
        .surfaces
        .iter()
        .filter(|x| x.trained)
        .map(|x| x.name.as_str())
        .collect();
    if trained.is_empty() {
        trained.clone_from(&all);
    }
    let default_surface = trained[rng.gen_range(0..trained.len())].to_string();
    let mut regions = Vec::new();
    for _ in 0..rng.gen_range(1..=4) {
        let surface = all[rng.gen_range(0..all.len())];
        if surface != default_surface {
            regions.push(region(rng, &line, &bounds, surface));
        }
    }
    let mut untrained: Vec<String> = regions
        .iter()
        .map(|r| r.surface.clone())
        .filter(|n| s.surfaces.find(n).is_some_and(|(_, x)| !x.trained))
        .collect();
    untrained.sort();
    untrained.dedup();
    WorldConfig {
        name: format!("layout-{index:04}"),
        description: format!(
            "Generated: goal {distance:.1} m away, {} obstacles, {} surface regions.",
            obstacles.len(),
            regions.len()
        ),
        default_surface,
        bounds,
        untrained,
        start: StartConfig {
            x: 0.0,
            y: 0.0,
            theta_deg: heading.to_degrees(),
        },
        start_jitter: StartJitter::default(),
        goal: Some(GoalConfig {
            x: goal.0,
            y: goal.1,
            tolerance: GOAL_TOLERANCE,
        }),
        regions,
        obstacles,
    }
}

/// At least `wanted` obstacle shapes near the line (a U's walls count one each, and its last group
/// may take it past `wanted`), none within `keep_clear` of its ends; fewer when too many draws land
/// on an end.
fn place_obstacles(rng: &mut ChaCha8Rng, line: &Line, wanted: usize, keep_clear: f64) -> Vec<ObstacleConfig> {
    let mut obstacles = Vec::new();
    for _ in 0..wanted * 4 {
        if obstacles.len() >= wanted {
            break;
        }
        let group = obstacle_group(rng, line);
        let clear_of = |p: (f64, f64)| clearance(&group, p.0, p.1) >= keep_clear;
        if clear_of(line.from) && clear_of(line.to) {
            obstacles.extend(group);
        }
    }
    obstacles
}

/// The straight line from the start to the goal.
struct Line {
    from: (f64, f64),
    to: (f64, f64),
}

impl Line {
    /// The point a fraction `u` along the line, moved `lateral` metres to its left.
    fn at(&self, u: f64, lateral: f64) -> (f64, f64) {
        let (dx, dy) = (self.to.0 - self.from.0, self.to.1 - self.from.1);
        let len = dx.hypot(dy).max(1e-9);
        (
            self.from.0 + u * dx - lateral * dy / len,
            self.from.1 + u * dy + lateral * dx / len,
        )
    }

    fn bearing(&self) -> f64 {
        (self.to.1 - self.from.1).atan2(self.to.0 - self.from.0)
    }
}

/// A wall of `length` m centred at `c`, running along `yaw` (rad), 0.2 m thick.
fn wall(c: (f64, f64), length: f64, yaw: f64) -> ObstacleConfig {
    ObstacleConfig::Box {
        x: c.0,
        y: c.1,
        length,
        width: 0.2,
        yaw_deg: yaw.to_degrees(),
        height: 1.0,
    }
}

/// `p` rotated by `yaw` about the origin and moved to `c`.
fn placed(c: (f64, f64), yaw: f64, p: (f64, f64)) -> (f64, f64) {
    let (s, k) = yaw.sin_cos();
    (c.0 + k * p.0 - s * p.1, c.1 + s * p.0 + k * p.1)
}

/// One obstacle, or the walls of one U-shape or corridor, placed near the straight line.
fn obstacle_group(rng: &mut ChaCha8Rng, line: &Line) -> Vec<ObstacleConfig> {
    let c = line.at(rng.gen_range(0.15..0.85), rng.gen_range(-3.0..3.0));
    let yaw = rng.gen_range(-PI..PI);
    match rng.gen_range(0..6) {
        0 => vec![ObstacleConfig::Circle {
            x: c.0,
            y: c.1,
            radius: rng.gen_range(0.1..0.3),
            height: 1.0,
        }],
        1 => vec![ObstacleConfig::Circle {
            x: c.0,
            y: c.1,
            radius: rng.gen_range(0.3..0.7),
            height: 3.0,
        }],
        2 => vec![wall(c, rng.gen_range(2.0..6.0), yaw)],
        3 => {
            let side = rng.gen_range(0.6..1.2);
            vec![ObstacleConfig::Box {
                x: c.0,
                y: c.1,
                length: side,
                width: side,
                yaw_deg: yaw.to_degrees(),
                height: 0.8,
            }]
        }
        4 => u_shape(rng, line, c),
        _ => corridor(rng, line, c),
    }
}

/// Three walls; the open side faces the start one time in three (the goal behind the closed end),
/// else any way.
fn u_shape(rng: &mut ChaCha8Rng, line: &Line, c: (f64, f64)) -> Vec<ObstacleConfig> {
    let (width, depth) = (rng.gen_range(2.0..3.5), rng.gen_range(2.0..3.5));
    // In the U's own frame the opening faces −x; `yaw` turns +x (the closed end) toward the goal
    // when the opening should face the start.
    let yaw = if rng.gen_bool(1.0 / 3.0) {
        line.bearing()
    } else {
        rng.gen_range(-PI..PI)
    };
    vec![
        wall(placed(c, yaw, (0.0, width / 2.0)), depth, yaw),
        wall(placed(c, yaw, (0.0, -width / 2.0)), depth, yaw),
        wall(placed(c, yaw, (depth / 2.0, 0.0)), width + 0.2, yaw + PI / 2.0),
    ]
}

/// Two parallel walls 1.6–2.5 m apart, along the line one time in two.
fn corridor(rng: &mut ChaCha8Rng, line: &Line, c: (f64, f64)) -> Vec<ObstacleConfig> {
    let (length, gap) = (rng.gen_range(3.0..6.0), rng.gen_range(1.6..2.5));
    let yaw = if rng.gen_bool(0.5) {
        line.bearing()
    } else {
        rng.gen_range(-PI..PI)
    };
    let half = gap / 2.0 + 0.1;
    vec![
        wall(placed(c, yaw, (0.0, half)), length, yaw),
        wall(placed(c, yaw, (0.0, -half)), length, yaw),
    ]
}

/// A rotated rectangle of `surface`, 2–6 m a side: across the line one time in two, else anywhere.
fn region(rng: &mut ChaCha8Rng, line: &Line, bounds: &Bounds, surface: &str) -> RegionConfig {
    let c = if rng.gen_bool(0.5) {
        line.at(rng.gen_range(0.2..0.8), rng.gen_range(-1.0..1.0))
    } else {
        (
            rng.gen_range(bounds.min_x..bounds.max_x),
            rng.gen_range(bounds.min_y..bounds.max_y),
        )
    };
    let (a, b) = (rng.gen_range(1.0..3.0), rng.gen_range(1.0..3.0));
    let yaw = rng.gen_range(-PI..PI);
    let polygon = [(-a, -b), (a, -b), (a, b), (-a, b)]
        .iter()
        .map(|&p| {
            let q = placed(c, yaw, p);
            [q.0, q.1]
        })
        .collect();
    RegionConfig {
        surface: surface.to_string(),
        polygon,
    }
}
