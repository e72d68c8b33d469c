use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Wrap an angle into (−π, π].
pub fn normalize_angle(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a <= -PI {
        a += 2.0 * PI;
    } else if a > PI {
        a -= 2.0 * PI;
    }
    a
}

/// A pose in the plane: position (m) and heading θ (rad, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// `self ⊕ delta`: apply an increment expressed in this pose's own frame.
    pub fn compose(&self, delta: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: self.x + c * delta.x - s * delta.y,
            y: self.y + s * delta.x + c * delta.y,
            theta: normalize_angle(self.theta + delta.theta),
        }
    }

    /// The increment that takes `self` to `other`, in `self`'s frame (`self ⊕ result = other`).
    pub fn between(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        let dx = other.x - self.x;
        let dy = other.y - self.y;
        Pose2 {
            x: c * dx + s * dy,
            y: -s * dx + c * dy,
            theta: normalize_angle(other.theta - self.theta),
        }
    }

    /// A point given in this pose's frame, in the parent frame.
    pub fn transform_point(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        (self.x + c * x - s * y, self.y + s * x + c * y)
    }

    /// A parent-frame point, in this pose's frame.
    pub fn inverse_transform_point(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        let dx = x - self.x;
        let dy = y - self.y;
        (c * dx + s * dy, -s * dx + c * dy)
    }

    pub fn distance_to(&self, x: f64, y: f64) -> f64 {
        (x - self.x).hypot(y - self.y)
    }

    /// Drive at constant (v, ω) for `t` seconds along the exact unicycle arc (a straight line when
    /// ω = 0). Exact arcs, not the paper's first-order eq. 9, so long rollouts do not drift.
    pub fn advance_arc(&self, v: f64, omega: f64, t: f64) -> Pose2 {
        self.compose(&arc_increment(v, omega, t))
    }
}

/// The increment of a unicycle driving (v, ω) for `t`, in its starting frame.
fn arc_increment(v: f64, omega: f64, t: f64) -> Pose2 {
    let dtheta = omega * t;
    if dtheta.abs() < 1e-9 {
        // Second-order series keeps the tiny-ω case smooth and exact to machine precision.
        return Pose2::new(
            v * t * (1.0 - dtheta * dtheta / 6.0),
            v * t * dtheta / 2.0,
            dtheta,
        );
    }
    let r = v / omega;
    Pose2::new(r * dtheta.sin(), r * (1.0 - dtheta.cos()), dtheta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_then_between_is_identity() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let d = Pose2::new(0.3, 0.4, -1.2);
        let b = a.compose(&d);
        let back = a.between(&b);
        assert!((back.x - d.x).abs() < 1e-12 && (back.y - d.y).abs() < 1e-12);
        assert!((back.theta - d.theta).abs() < 1e-12);
    }

    #[test]
    fn quarter_circle_arc_ends_where_geometry_says() {
        // v = 1, ω = 1 for π/2 s is a quarter of a unit circle: from (0,0,0) to (1,1,π/2).
        let p = Pose2::default().advance_arc(1.0, 1.0, PI / 2.0);
        assert!((p.x - 1.0).abs() < 1e-12, "{p:?}");
        assert!((p.y - 1.0).abs() < 1e-12, "{p:?}");
        assert!((p.theta - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn arc_is_continuous_at_zero_omega() {
        let straight = Pose2::default().advance_arc(0.5, 0.0, 2.0);
        let almost = Pose2::default().advance_arc(0.5, 1e-7, 2.0);
        assert!((straight.x - 1.0).abs() < 1e-12);
        assert!((straight.x - almost.x).abs() < 1e-9 && (straight.y - almost.y).abs() < 1e-6);
    }

    #[test]
    fn angles_wrap() {
        assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
    }
}
