//! Smooth weights of the surfaces around a point, so that the road profile blends from one surface's
//! height field into the next instead of stepping.
//!
//! Each surface has its own, independent height field. Where two meet, picking the field of whichever
//! surface lies under a wheel makes a step of centimetres within one physics tick, about 100 m/s² of
//! vertical acceleration that no real boundary produces. Here a grid of nodes `spacing` apart stores
//! the share of each surface within a `spacing`-wide square around the node; between nodes the shares
//! are interpolated with the quintic fade of value noise. The weights are C2 in position (the fade's
//! first two derivatives vanish at the nodes) and sum to one, so the blended height is as smooth as
//! the fields it mixes, and the transition is about two node spacings wide.

/// Most surfaces that can meet around one point (the four nodes of a cell, each a mixture).
pub const MAX_MIXED: usize = 8;

/// Surfaces and their weights at one point; weights sum to 1.
#[derive(Debug, Clone, Copy)]
pub struct Weights {
    pub len: usize,
    pub entries: [(u8, f64); MAX_MIXED],
}

impl Weights {
    fn single(surface: u8) -> Self {
        let mut entries = [(0, 0.0); MAX_MIXED];
        entries[0] = (surface, 1.0);
        Self { len: 1, entries }
    }

    fn add(&mut self, surface: u8, weight: f64) {
        if weight <= 0.0 {
            return;
        }
        if let Some(e) = self.entries[..self.len].iter_mut().find(|e| e.0 == surface) {
            e.1 += weight;
        } else if self.len < MAX_MIXED {
            self.entries[self.len] = (surface, weight);
            self.len += 1;
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = (u8, f64)> + '_ {
        self.entries[..self.len].iter().copied()
    }
}

/// A node is one surface (`value < MIXED_FLAG`) or an index into the mixtures, offset by the flag.
const MIXED_FLAG: u32 = 1 << 16;
/// Samples per side of a node's square when measuring its shares.
const STENCIL: usize = 5;

pub struct HeightBlend {
    nodes: Vec<u32>,
    mixtures: Vec<Vec<(u8, f64)>>,
    cols: usize,
    rows: usize,
    spacing: f64,
    origin: (f64, f64),
}

impl HeightBlend {
    /// Nodes over `[min, max]` (one spacing beyond on every side), shares measured by `surface_at`.
    pub fn new(min: (f64, f64), max: (f64, f64), spacing: f64, surface_at: impl Fn(f64, f64) -> u8) -> Self {
        let origin = (min.0 - spacing, min.1 - spacing);
        let cols = ((max.0 - min.0) / spacing).ceil() as usize + 3;
        let rows = ((max.1 - min.1) / spacing).ceil() as usize + 3;
        let mut nodes = Vec::with_capacity(cols * rows);
        let mut mixtures: Vec<Vec<(u8, f64)>> = Vec::new();
        let step = spacing / STENCIL as f64;
        for row in 0..rows {
            for col in 0..cols {
                let (x, y) = (origin.0 + col as f64 * spacing, origin.1 + row as f64 * spacing);
                let mut counts: Vec<(u8, usize)> = Vec::new();
                for i in 0..STENCIL {
                    for j in 0..STENCIL {
                        let sx = x - spacing / 2.0 + (i as f64 + 0.5) * step;
                        let sy = y - spacing / 2.0 + (j as f64 + 0.5) * step;
                        let s = surface_at(sx, sy);
                        match counts.iter_mut().find(|c| c.0 == s) {
                            Some(c) => c.1 += 1,
                            None => counts.push((s, 1)),
                        }
                    }
                }
                if let [(s, _)] = counts.as_slice() {
                    nodes.push(u32::from(*s));
                } else {
                    let total = (STENCIL * STENCIL) as f64;
                    nodes.push(MIXED_FLAG + mixtures.len() as u32);
                    mixtures.push(counts.iter().map(|&(s, c)| (s, c as f64 / total)).collect());
                }
            }
        }
        Self {
            nodes,
            mixtures,
            cols,
            rows,
            spacing,
            origin,
        }
    }

    /// The surfaces' weights at (x, y). Beyond the grid: the surface `surface_at` gives there, whole.
    pub fn weights(&self, x: f64, y: f64, outside: u8) -> Weights {
        let gx = (x - self.origin.0) / self.spacing;
        let gy = (y - self.origin.1) / self.spacing;
        let (col, row) = (gx.floor(), gy.floor());
        if col < 0.0 || row < 0.0 || col + 1.0 >= self.cols as f64 || row + 1.0 >= self.rows as f64 {
            return Weights::single(outside);
        }
        let (col, row) = (col as usize, row as usize);
        let at = |c: usize, r: usize| self.nodes[r * self.cols + c];
        let corners = [
            at(col, row),
            at(col + 1, row),
            at(col, row + 1),
            at(col + 1, row + 1),
        ];
        if corners[0] < MIXED_FLAG && corners.iter().all(|&n| n == corners[0]) {
            return Weights::single(corners[0] as u8);
        }
        let (tx, ty) = (fade(gx - col as f64), fade(gy - row as f64));
        let share = [(1.0 - tx) * (1.0 - ty), tx * (1.0 - ty), (1.0 - tx) * ty, tx * ty];
        let mut w = Weights {
            len: 0,
            entries: [(0, 0.0); MAX_MIXED],
        };
        for (&node, &k) in corners.iter().zip(&share) {
            if node < MIXED_FLAG {
                w.add(node as u8, k);
            } else {
                for &(s, f) in &self.mixtures[(node - MIXED_FLAG) as usize] {
                    w.add(s, k * f);
                }
            }
        }
        w
    }
}

/// 6t⁵ − 15t⁴ + 10t³: zero first and second derivatives at 0 and 1.
#[inline]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Surface 0 left of x = 0, surface 1 right of it.
    fn half_plane() -> HeightBlend {
        HeightBlend::new((-2.0, -2.0), (2.0, 2.0), 0.1, |x, _| u8::from(x >= 0.0))
    }

    fn weight_of(w: &Weights, s: u8) -> f64 {
        w.iter().filter(|e| e.0 == s).map(|e| e.1).sum()
    }

    #[test]
    fn weights_sum_to_one_and_are_pure_away_from_the_boundary() {
        let b = half_plane();
        for i in 0..400 {
            let x = -1.0 + i as f64 * 0.005;
            let w = b.weights(x, 0.37, 9);
            let total: f64 = w.iter().map(|e| e.1).sum();
            assert!((total - 1.0).abs() < 1e-12, "x {x}: {total}");
        }
        // Two spacings (0.2 m) from the boundary the nearest nodes hold one surface only.
        assert_eq!(weight_of(&b.weights(-0.21, 0.0, 9), 0), 1.0);
        assert_eq!(weight_of(&b.weights(0.21, 0.0, 9), 1), 1.0);
        // On the boundary the two are near half and half (the node at x = 0 sees 3 of 5 columns right).
        let mid = weight_of(&b.weights(0.0, 0.0, 9), 1);
        assert!((0.4..=0.7).contains(&mid), "{mid}");
    }

    #[test]
    fn blended_height_has_no_step_at_the_boundary() {
        // Two flat surfaces 3 cm apart: a point lookup steps by 3 cm; the blend moves by at most
        // 3 cm × (largest slope of the fade, 15/8) × step / spacing over each 1 mm step.
        let b = half_plane();
        let height = |x: f64| -> f64 {
            b.weights(x, 0.0, 9)
                .iter()
                .map(|(s, w)| w * if s == 1 { 0.03 } else { 0.0 })
                .sum()
        };
        let step = 0.001;
        let largest = (0..400)
            .map(|i| -0.2 + i as f64 * step)
            .map(|x| (height(x + step) - height(x)).abs())
            .fold(0.0, f64::max);
        assert!(
            largest <= 0.03 * 1.875 * step / 0.1 + 1e-12,
            "largest step {largest}"
        );
        assert!((height(0.3) - 0.03).abs() < 1e-12 && height(-0.3).abs() < 1e-12);
    }

    #[test]
    fn outside_the_grid_the_given_surface_is_whole() {
        let b = half_plane();
        let w = b.weights(50.0, 0.0, 7);
        assert_eq!((w.len, w.entries[0]), (1, (7, 1.0)));
    }
}
