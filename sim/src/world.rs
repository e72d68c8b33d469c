//! Surface regions and obstacles, rasterised once so that per-pixel surface lookups cost O(1).

use crate::height_blend::{HeightBlend, Weights};
use crate::SimError;
use terrapn_core::config::{ConfigSet, ObstacleConfig, SurfaceConfig, WorldConfig};
use terrapn_core::geometry::{point_in_polygon, Circle, OrientedBox};

/// An obstacle: a vertical prism over a circle or a box.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    Circle(Circle),
    Box(OrientedBox),
}

#[derive(Debug, Clone, Copy)]
pub struct Obstacle {
    pub shape: Shape,
    pub height: f64,
}

impl Obstacle {
    pub fn ray_hit(&self, ox: f64, oy: f64, dx: f64, dy: f64) -> Option<f64> {
        match &self.shape {
            Shape::Circle(c) => c.ray_hit(ox, oy, dx, dy),
            Shape::Box(b) => b.ray_hit(ox, oy, dx, dy),
        }
    }

    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        match &self.shape {
            Shape::Circle(c) => c.signed_distance(x, y),
            Shape::Box(b) => b.signed_distance(x, y),
        }
    }
}

const BLOCK: usize = 8;

#[inline(always)]
fn block_index(block_cols: usize, row: usize, col: usize) -> usize {
    (((row / BLOCK) * block_cols + col / BLOCK) * BLOCK + row % BLOCK) * BLOCK + col % BLOCK
}

/// The world: which surface lies where, and the obstacles.
pub struct World {
    pub config: WorldConfig,
    pub surfaces: Vec<SurfaceConfig>,
    pub obstacles: Vec<Obstacle>,
    /// Surface index per cell, in 8×8-cell blocks of one cache line each: an image row sweeps the
    /// ground along any direction, and blocks keep consecutive pixels in the same cache line.
    raster: Vec<u8>,
    cols: usize,
    rows: usize,
    block_cols: usize,
    cell: f64,
    inv_cell: f64,
    default_surface: u8,
    height_blend: HeightBlend,
}

/// The default surface's index and each region's, into `surfaces`: a name that
/// `surfaces.toml` lacks is refused here, naming the key, rather than painted as some other surface.
fn surface_indices(surfaces: &[SurfaceConfig], world: &WorldConfig) -> Result<(u8, Vec<u8>), SimError> {
    let index = |name: &str| surfaces.iter().position(|s| s.name == name).map(|i| i as u8);
    let missing = |key: &str, name: &str| {
        SimError::Config(terrapn_core::config::ConfigError::Invalid {
            file: world.name.clone().into(),
            key: key.into(),
            value: name.into(),
            allowed: "a surface of surfaces.toml".into(),
        })
    };
    let default_surface =
        index(&world.default_surface).ok_or_else(|| missing("default_surface", &world.default_surface))?;
    let mut region_surface = Vec::with_capacity(world.regions.len());
    for (i, r) in world.regions.iter().enumerate() {
        region_surface
            .push(index(&r.surface).ok_or_else(|| missing(&format!("region[{i}].surface"), &r.surface))?);
    }
    Ok((default_surface, region_surface))
}

/// The raster's cell size and extent over the world's bounds, in cells and in 8×8 blocks.
struct Grid {
    cell: f64,
    cols: usize,
    rows: usize,
    block_cols: usize,
}

impl Grid {
    fn over(world: &WorldConfig, cell: f64) -> Self {
        let b = world.bounds;
        let cols = (b.width() / cell).ceil() as usize;
        let rows = (b.height() / cell).ceil() as usize;
        let block_cols = cols.div_ceil(BLOCK);
        Self {
            cell,
            cols,
            rows,
            block_cols,
        }
    }
}

/// The surface raster: the default everywhere, then the regions painted in order (later on top),
/// scan-line by scan-line within each polygon's box, so a lookup later costs one index.
fn paint_regions(world: &WorldConfig, region_surface: &[u8], default_surface: u8, g: &Grid) -> Vec<u8> {
    let (cell, cols, rows, block_cols) = (g.cell, g.cols, g.rows, g.block_cols);
    let b = world.bounds;
    let mut raster = vec![default_surface; block_cols * rows.div_ceil(BLOCK) * BLOCK * BLOCK];
    for (r, &surface) in world.regions.iter().zip(region_surface) {
        let (min_x, max_x, min_y, max_y) = r.polygon.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
            |(a, b2, c, d), p| (a.min(p[0]), b2.max(p[0]), c.min(p[1]), d.max(p[1])),
        );
        let c0 = (((min_x - b.min_x) / cell).floor().max(0.0) as usize).min(cols);
        let c1 = (((max_x - b.min_x) / cell).ceil().max(0.0) as usize).min(cols);
        let r0 = (((min_y - b.min_y) / cell).floor().max(0.0) as usize).min(rows);
        let r1 = (((max_y - b.min_y) / cell).ceil().max(0.0) as usize).min(rows);
        for row in r0..r1 {
            let y = b.min_y + (row as f64 + 0.5) * cell;
            for col in c0..c1 {
                let x = b.min_x + (col as f64 + 0.5) * cell;
                if point_in_polygon(&r.polygon, x, y) {
                    raster[block_index(block_cols, row, col)] = surface;
                }
            }
        }
    }
    raster
}

/// An obstacle of the world file as the simulator's shape (the box's yaw from degrees to radians).
fn obstacle_of(o: &ObstacleConfig) -> Obstacle {
    match *o {
        ObstacleConfig::Circle { x, y, radius, height } => Obstacle {
            shape: Shape::Circle(Circle { x, y, radius }),
            height,
        },
        ObstacleConfig::Box {
            x,
            y,
            length,
            width,
            yaw_deg,
            height,
        } => Obstacle {
            shape: Shape::Box(OrientedBox {
                x,
                y,
                length,
                width,
                yaw: yaw_deg.to_radians(),
            }),
            height,
        },
    }
}

impl World {
    pub fn new(config: &ConfigSet, world: &WorldConfig) -> Result<Self, SimError> {
        let surfaces = config.surfaces.surfaces.clone();
        let (default_surface, region_surface) = surface_indices(&surfaces, world)?;
        let grid = Grid::over(world, config.sim.surface_raster);
        let raster = paint_regions(world, &region_surface, default_surface, &grid);
        let obstacles = world.obstacles.iter().map(obstacle_of).collect();
        let Grid {
            cell,
            cols,
            rows,
            block_cols,
        } = grid;
        let mut world = Self {
            config: world.clone(),
            surfaces,
            obstacles,
            raster,
            cols,
            rows,
            block_cols,
            cell,
            inv_cell: 1.0 / cell,
            default_surface,
            height_blend: HeightBlend::new((0.0, 0.0), (0.0, 0.0), 1.0, |_, _| 0),
        };
        let b = world.config.bounds;
        world.height_blend = HeightBlend::new(
            (b.min_x, b.min_y),
            (b.max_x, b.max_y),
            config.sim.height_blend_m,
            |x, y| world.surface_at(x, y),
        );
        Ok(world)
    }

    /// Smooth weights of the surfaces around (x, y), for blending their height fields.
    #[inline]
    pub fn height_weights(&self, x: f64, y: f64) -> Weights {
        self.height_blend.weights(x, y, self.default_surface)
    }

    /// Index (into `surfaces`) of the surface at a world point. Outside the bounds: the default.
    #[inline]
    pub fn surface_at(&self, x: f64, y: f64) -> u8 {
        let col = crate::hash::floor_i64((x - self.config.bounds.min_x) * self.inv_cell);
        let row = crate::hash::floor_i64((y - self.config.bounds.min_y) * self.inv_cell);
        if col < 0 || row < 0 || col >= self.cols as i64 || row >= self.rows as i64 {
            return self.default_surface;
        }
        self.raster[block_index(self.block_cols, row as usize, col as usize)]
    }

    pub fn surface_index(&self, name: &str) -> Option<u8> {
        self.surfaces.iter().position(|s| s.name == name).map(|i| i as u8)
    }

    pub fn surface_name(&self, index: u8) -> &str {
        self.surfaces
            .get(usize::from(index))
            .map_or("?", |s| s.name.as_str())
    }

    /// Raster cell size (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Nearest obstacle hit along a ray, as (distance, obstacle index).
    pub fn ray_cast(&self, ox: f64, oy: f64, dx: f64, dy: f64, max: f64) -> Option<(f64, usize)> {
        let mut best: Option<(f64, usize)> = None;
        for (i, o) in self.obstacles.iter().enumerate() {
            if let Some(t) = o.ray_hit(ox, oy, dx, dy) {
                if t <= max && best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, i));
                }
            }
        }
        best
    }

    /// Smallest signed distance from a point to any obstacle (∞ with none).
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        self.obstacles
            .iter()
            .map(|o| o.signed_distance(x, y))
            .fold(f64::INFINITY, f64::min)
    }
}
