//! What the ground looks like: real photographs tiled at about 1 m per tile, varied per tile in choice,
//! orientation (one of 8 rotations/flips) and brightness/colour, so that no two metres look identical.
//! Each tile keeps a mip pyramid so distant ground is averaged instead of aliasing into noise.

use crate::hash;
use crate::SimError;
use std::path::Path;
use terrapn_core::config::{ConfigSet, SurfaceConfig};

/// One photograph and its mip pyramid. Level k has side `size >> k`, RGB bytes row-major.
struct Tile {
    levels: Vec<Vec<[u8; 3]>>,
    size: usize,
}

impl Tile {
    fn new(img: &image::RgbImage) -> Self {
        let size = img.width().min(img.height()) as usize;
        let mut levels = vec![(0..size * size)
            .map(|i| img.get_pixel((i % size) as u32, (i / size) as u32).0)
            .collect::<Vec<_>>()];
        let mut side = size;
        while side > 4 {
            let prev = levels.last().map(Vec::as_slice).unwrap_or(&[]);
            let half = side / 2;
            let mut next = Vec::with_capacity(half * half);
            for y in 0..half {
                for x in 0..half {
                    let mut acc = [0u32; 3];
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let p = prev[(2 * y + dy) * side + 2 * x + dx];
                        for c in 0..3 {
                            acc[c] += u32::from(p[c]);
                        }
                    }
                    next.push(acc.map(|a| (a / 4) as u8));
                }
            }
            levels.push(next);
            side = half;
        }
        Self { levels, size }
    }
}

/// The tiles of one surface, and its mean colour (for far haze and the map legend).
pub struct SurfaceLook {
    tiles: Vec<Tile>,
    /// log2 of the tile side.
    shift: u32,
    pub mean_color: [u8; 3],
}

impl SurfaceLook {
    /// Load every PNG of `dir` (sorted by name, for determinism).
    pub fn load(dir: &Path) -> Result<Self, SimError> {
        let folder_err = |reason: String| SimError::TextureFolder {
            dir: dir.to_path_buf(),
            reason,
        };
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .map_err(|e| folder_err(e.to_string()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(folder_err("no .png files".into()));
        }
        let mut tiles = Vec::with_capacity(files.len());
        for f in &files {
            let img = image::open(f)
                .map_err(|error| SimError::Texture {
                    path: f.clone(),
                    error,
                })?
                .to_rgb8();
            if img.width() < 8
                || img.height() < 8
                || !img.width().is_power_of_two()
                || img.width() != img.height()
            {
                return Err(folder_err(format!(
                    "{} is {}×{}; tiles must be square, a power of two, ≥ 8",
                    f.display(),
                    img.width(),
                    img.height()
                )));
            }
            tiles.push(Tile::new(&img));
        }
        let first_size = tiles[0].size;
        if tiles.iter().any(|t| t.size != first_size) {
            return Err(folder_err("tiles differ in size".into()));
        }
        let mut acc = [0u64; 3];
        let mut n = 0u64;
        for t in &tiles {
            for p in &t.levels[0] {
                for c in 0..3 {
                    acc[c] += u64::from(p[c]);
                }
                n += 1;
            }
        }
        let mean_color = acc.map(|a| (a / n.max(1)) as u8);
        Ok(Self {
            shift: first_size.trailing_zeros(),
            tiles,
            mean_color,
        })
    }

    /// A look made of one flat colour (for tests that need known pixels).
    pub fn solid(color: [u8; 3]) -> Self {
        let img = image::RgbImage::from_pixel(8, 8, image::Rgb(color));
        Self {
            tiles: vec![Tile::new(&img)],
            shift: 3,
            mean_color: color,
        }
    }

    pub fn tile_size(&self) -> usize {
        self.tiles[0].size
    }
}

/// Remembers the most recent tile variant (see [`GroundAppearance::sample_cached`]).
#[derive(Default)]
pub struct VariantCache {
    entry: Option<((u8, i64, i64), TileVariant)>,
}

/// The per-tile variation, decided by a hash of the tile's cell.
#[derive(Clone, Copy)]
struct TileVariant {
    tile: usize,
    orientation: u8,
    gain: [u16; 3],
}

/// All surfaces' looks plus the variation rules.
pub struct GroundAppearance {
    looks: Vec<SurfaceLook>,
    seed: u64,
    inv_tile_metres: f64,
    jitter: f64,
}

impl GroundAppearance {
    pub fn load(config: &ConfigSet, seed: u64) -> Result<Self, SimError> {
        let looks = config
            .surfaces
            .surfaces
            .iter()
            .map(|s: &SurfaceConfig| SurfaceLook::load(&config.dir.join(&s.texture_dir)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::from_looks(
            looks,
            seed,
            config.sim.tile_metres,
            config.sim.tile_brightness_jitter,
        ))
    }

    pub fn from_looks(looks: Vec<SurfaceLook>, seed: u64, tile_metres: f64, jitter: f64) -> Self {
        Self {
            looks,
            seed,
            inv_tile_metres: 1.0 / tile_metres,
            jitter,
        }
    }

    pub fn mean_color(&self, surface: u8) -> [u8; 3] {
        self.looks
            .get(usize::from(surface))
            .map_or([255, 0, 255], |l| l.mean_color)
    }

    /// Texels per metre at mip level 0 of a surface.
    pub fn texels_per_metre(&self, surface: u8) -> f64 {
        self.looks
            .get(usize::from(surface))
            .map_or(128.0, |l| l.tile_size() as f64)
            * self.inv_tile_metres
    }

    #[inline]
    fn variant(&self, surface: u8, ix: i64, iy: i64) -> TileVariant {
        let look = &self.looks[usize::from(surface)];
        let h = hash::cell(self.seed ^ (u64::from(surface) << 56), ix, iy);
        let brightness = 1.0 + self.jitter * (2.0 * hash::unit(hash::mix(h)) - 1.0);
        let h2 = hash::mix(h ^ 0x5555);
        let gain = std::array::from_fn(|c| {
            let tint = 1.0 + 0.25 * self.jitter * (2.0 * hash::unit(hash::mix(h2 + c as u64)) - 1.0);
            (brightness * tint * 256.0).clamp(0.0, 1023.0) as u16
        });
        TileVariant {
            tile: (h % look.tiles.len() as u64) as usize,
            orientation: ((h >> 8) & 7) as u8,
            gain,
        }
    }

    /// Colour of a surface at world point (x, y), at mip `level` (0 = full detail), nearest texel.
    #[inline]
    pub fn sample(&self, surface: u8, x: f64, y: f64, level: usize) -> [u8; 3] {
        self.sample_cached(&mut VariantCache::default(), surface, x, y, level)
    }

    /// [`GroundAppearance::sample`] remembering the last tile's variant: neighbouring pixels mostly
    /// fall on the same tile, so a frame hashes once per tile run instead of once per pixel.
    #[inline]
    pub fn sample_cached(
        &self,
        cache: &mut VariantCache,
        surface: u8,
        x: f64,
        y: f64,
        level: usize,
    ) -> [u8; 3] {
        let Some(look) = self.looks.get(usize::from(surface)) else {
            return [255, 0, 255];
        };
        // Integer texel coordinates at level 0; the tile index and the in-tile texel follow by shifts.
        let size = 1i64 << look.shift;
        let scale = size as f64 * self.inv_tile_metres;
        let tx = hash::floor_i64(x * scale);
        let ty = hash::floor_i64(y * scale);
        let key = (surface, tx >> look.shift, ty >> look.shift);
        let v = match cache.entry {
            Some((k, v)) if k == key => v,
            _ => {
                let v = self.variant(surface, key.1, key.2);
                cache.entry = Some((key, v));
                v
            }
        };
        let tile = &look.tiles[v.tile];
        let level = level.min(tile.levels.len() - 1);
        let side = tile.size >> level;
        let u = ((tx & (size - 1)) >> level) as usize;
        let w = ((ty & (size - 1)) >> level) as usize;
        let (u, w) = orient(u, w, side, v.orientation);
        // Image rows run top-down; world y runs up: flip so the photo is not mirrored.
        let p = tile.levels[level][(side - 1 - w) * side + u];
        std::array::from_fn(|c| ((u32::from(p[c]) * u32::from(v.gain[c])) >> 8).min(255) as u8)
    }
}

/// One of the 8 symmetries of the square, applied to texel coordinates.
#[inline]
fn orient(u: usize, w: usize, side: usize, o: u8) -> (usize, usize) {
    let m = side - 1;
    match o {
        0 => (u, w),
        1 => (m - w, u),
        2 => (m - u, m - w),
        3 => (w, m - u),
        4 => (m - u, w),
        5 => (w, u),
        6 => (u, m - w),
        _ => (m - w, m - u),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientations_are_permutations() {
        for o in 0..8 {
            let mut seen = [false; 16];
            for u in 0..4 {
                for w in 0..4 {
                    let (a, b) = orient(u, w, 4, o);
                    seen[b * 4 + a] = true;
                }
            }
            assert!(seen.iter().all(|&s| s), "orientation {o}");
        }
    }

    #[test]
    fn neighbouring_metres_differ() {
        let mut img = image::RgbImage::new(8, 8);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = image::Rgb([(x * 30) as u8, (y * 30) as u8, 100]);
        }
        let look = SurfaceLook {
            tiles: vec![Tile::new(&img)],
            shift: 3,
            mean_color: [0; 3],
        };
        let app = GroundAppearance::from_looks(vec![look], 1, 1.0, 0.12);
        let cells: Vec<[u8; 3]> = (0..10).map(|i| app.sample(0, i as f64 + 0.1, 0.1, 0)).collect();
        let distinct = cells.iter().collect::<std::collections::HashSet<_>>().len();
        assert!(distinct >= 5, "{cells:?}");
    }
}
