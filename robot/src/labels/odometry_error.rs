//! d_error = Δd_lidar − Δd_odom and θ_error = Δθ_lidar − Δθ_odom over one interval. Deltas are
//! frame-independent, so the two odometries need not share an origin.

use terrapn_core::geometry::{normalize_angle, Pose2};

pub fn odometry_error(lidar: (Pose2, Pose2), odom: (Pose2, Pose2)) -> (f64, f64) {
    let d = |a: Pose2, b: Pose2| a.distance_to(b.x, b.y);
    let dl = d(lidar.0, lidar.1);
    let dw = d(odom.0, odom.1);
    let tl = normalize_angle(lidar.1.theta - lidar.0.theta);
    let tw = normalize_angle(odom.1.theta - odom.0.theta);
    (dl - dw, normalize_angle(tl - tw))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slipping_wheels_give_a_negative_distance_error() {
        let lidar = (Pose2::new(5.0, 5.0, 0.0), Pose2::new(5.8, 5.0, 0.1));
        let odom = (Pose2::new(0.0, 0.0, 1.0), Pose2::new(0.0, 1.0, 1.3));
        let (d, t) = odometry_error(lidar, odom);
        assert!((d + 0.2).abs() < 1e-12 && (t + 0.2).abs() < 1e-12, "{d} {t}");
    }
}
