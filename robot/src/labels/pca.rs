//! σ_PC1, σ_PC2: the variances of a centred 6-D IMU window (linear acceleration and angular velocity)
//! along its first two principal components, i.e. the two largest eigenvalues of its covariance.

use nalgebra::{Matrix6, SymmetricEigen, Vector6};

/// One IMU reading as a 6-vector: [ax, ay, az, wx, wy, wz].
pub type ImuVector = [f64; 6];

/// (σ_PC1, σ_PC2) of a window; (0, 0) for fewer than two samples. Uses the population covariance.
pub fn principal_variances(window: &[ImuVector]) -> (f64, f64) {
    if window.len() < 2 {
        return (0.0, 0.0);
    }
    let n = window.len() as f64;
    let mean = window
        .iter()
        .fold(Vector6::zeros(), |acc, s| acc + Vector6::from_row_slice(s))
        / n;
    let mut cov = Matrix6::zeros();
    for s in window {
        let d = Vector6::from_row_slice(s) - mean;
        cov += d * d.transpose();
    }
    cov /= n;
    let eig = SymmetricEigen::new(cov);
    let mut values: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0)).collect();
    values.sort_by(|a, b| b.total_cmp(a));
    (values[0], values[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_covariance_gives_its_eigenvalues() {
        // Points spread along two orthogonal, rotated directions with known variances 4 and 1
        // (a 3-4-5 rotation in the ax–wz plane, and the ay axis): σ_PC1 = 4, σ_PC2 = 1.
        let (u, v) = ([0.6, 0.0, 0.0, 0.0, 0.0, 0.8], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let mut w = Vec::new();
        for (a, b) in [(2.0, 1.0), (-2.0, 1.0), (2.0, -1.0), (-2.0, -1.0)] {
            w.push(std::array::from_fn(|i| a * u[i] + b * v[i] + 10.0)); // offset: centring matters
        }
        let (p1, p2) = principal_variances(&w);
        assert!((p1 - 4.0).abs() < 1e-9 && (p2 - 1.0).abs() < 1e-9, "{p1} {p2}");
    }

    #[test]
    fn a_constant_window_has_no_variance() {
        let (p1, p2) = principal_variances(&[[1.0, 2.0, 9.81, 0.0, 0.0, 0.1]; 20]);
        assert!(p1 < 1e-20 && p2 < 1e-20, "{p1} {p2}");
    }
}
