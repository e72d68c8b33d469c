//! Obstacle shapes with exact ray casts (for the lidar) and point tests (for collisions).

/// Even-odd point-in-polygon test; works for either winding and for concave polygons.
pub fn point_in_polygon(polygon: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let n = polygon.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let [xi, yi] = polygon[i];
        let [xj, yj] = polygon[j];
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from point `p` to the segment from `a` to `b` (a point when they coincide).
pub fn segment_distance(p: (f64, f64), a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a[0]) * dx + (p.1 - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a[0] - t * dx).hypot(p.1 - a[1] - t * dy)
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
}

impl Circle {
    /// Distance along the unit ray (ox, oy) + t·(dx, dy) to the first hit with t ≥ 0, if any.
    pub fn ray_hit(&self, ox: f64, oy: f64, dx: f64, dy: f64) -> Option<f64> {
        let fx = ox - self.x;
        let fy = oy - self.y;
        let b = fx * dx + fy * dy;
        let c = fx * fx + fy * fy - self.radius * self.radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let t0 = -b - sq;
        let t1 = -b + sq;
        if t0 >= 0.0 {
            Some(t0)
        } else if t1 >= 0.0 {
            Some(0.0) // the origin is inside
        } else {
            None
        }
    }

    /// Signed distance from a point to the circle's boundary (negative inside).
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        (x - self.x).hypot(y - self.y) - self.radius
    }
}

/// A rectangle of `length` along its heading `yaw` and `width` across, centred at (x, y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    pub x: f64,
    pub y: f64,
    pub length: f64,
    pub width: f64,
    pub yaw: f64,
}

impl OrientedBox {
    fn local_coordinates(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        let dx = x - self.x;
        let dy = y - self.y;
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// Slab-method ray cast; `(dx, dy)` must be a unit vector.
    pub fn ray_hit(&self, ox: f64, oy: f64, dx: f64, dy: f64) -> Option<f64> {
        let (lx, ly) = self.local_coordinates(ox, oy);
        let (s, c) = self.yaw.sin_cos();
        let ldx = c * dx + s * dy;
        let ldy = -s * dx + c * dy;
        let hx = self.length / 2.0;
        let hy = self.width / 2.0;
        let mut t_min = f64::NEG_INFINITY;
        let mut t_max = f64::INFINITY;
        for (o, d, h) in [(lx, ldx, hx), (ly, ldy, hy)] {
            if d.abs() < 1e-15 {
                if o.abs() > h {
                    return None;
                }
            } else {
                let t1 = (-h - o) / d;
                let t2 = (h - o) / d;
                t_min = t_min.max(t1.min(t2));
                t_max = t_max.min(t1.max(t2));
            }
        }
        if t_max < t_min || t_max < 0.0 {
            None
        } else {
            Some(t_min.max(0.0))
        }
    }

    /// Signed distance from a point to the box boundary (negative inside).
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        let (lx, ly) = self.local_coordinates(x, y);
        let qx = lx.abs() - self.length / 2.0;
        let qy = ly.abs() - self.width / 2.0;
        let outside = qx.max(0.0).hypot(qy.max(0.0));
        outside + qx.max(qy).min(0.0)
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let hx = self.length / 2.0;
        let hy = self.width / 2.0;
        [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
            .map(|(lx, ly)| [self.x + c * lx - s * ly, self.y + s * lx + c * ly])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_contains_its_centre_not_outside() {
        let square = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(point_in_polygon(&square, 1.0, 1.0));
        assert!(!point_in_polygon(&square, 3.0, 1.0));
        let l_shape = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        assert!(!point_in_polygon(&l_shape, 1.5, 1.5));
        assert!(point_in_polygon(&l_shape, 0.5, 1.5));
    }

    #[test]
    fn ray_hits_circle_front_surface() {
        let c = Circle {
            x: 5.0,
            y: 0.0,
            radius: 1.0,
        };
        assert!((c.ray_hit(0.0, 0.0, 1.0, 0.0).unwrap() - 4.0).abs() < 1e-12);
        assert!(c.ray_hit(0.0, 0.0, -1.0, 0.0).is_none());
        assert!(c.ray_hit(0.0, 2.0, 1.0, 0.0).is_none());
    }

    #[test]
    fn ray_hits_rotated_box() {
        let b = OrientedBox {
            x: 3.0,
            y: 0.0,
            length: 2.0,
            width: 2.0,
            yaw: std::f64::consts::FRAC_PI_4,
        };
        // A square rotated 45°: its near corner is at x = 3 − √2.
        let t = b.ray_hit(0.0, 0.0, 1.0, 0.0).unwrap();
        assert!((t - (3.0 - 2f64.sqrt())).abs() < 1e-12, "{t}");
        assert!(b.signed_distance(3.0, 0.0) < 0.0);
        assert!((b.signed_distance(0.0, 0.0) - (3.0 - 2f64.sqrt())).abs() < 1e-9);
    }
}
