//! A reconstruction model of novelty, for comparison with the appearance mixture the robot ships
//! (`terrapn-eval novelty --fit-samples`): Wild Visual Navigation's test (unfamiliar where the
//! reconstruction error exceeds the training distribution's mean plus k standard deviations), with
//! the autoencoder linear. A linear autoencoder trained to its optimum spans the data's leading
//! principal components (Baldi & Hornik 1989), so it is fitted in closed form from the covariance's
//! eigenvectors rather than by gradient descent: the same model, no training loop to tune.
//!
//! Its input is the patch box-averaged to 10×10 RGB in [0, 1] (300 values): the pixels themselves,
//! not statistics chosen for the task.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Box-averaging factor from the n×n patch to the model's input.
const DOWN: usize = 5;

/// The model's input of an n×n RGB patch: (n/5)² RGB means in [0, 1]; `None` when the bytes do not
/// fit n.
pub fn downsampled(patch_rgb: &[u8], n: usize) -> Option<Vec<f64>> {
    if n < DOWN || patch_rgb.len() < n * n * 3 {
        return None;
    }
    let m = n / DOWN;
    let mut out = vec![0.0; m * m * 3];
    for y in 0..m * DOWN {
        for x in 0..m * DOWN {
            let (i, j) = (x / DOWN, y / DOWN);
            for c in 0..3 {
                out[(j * m + i) * 3 + c] += f64::from(patch_rgb[(y * n + x) * 3 + c]);
            }
        }
    }
    let scale = 1.0 / (255.0 * (DOWN * DOWN) as f64);
    out.iter_mut().for_each(|v| *v *= scale);
    Some(out)
}

/// Mean and the leading principal directions of the training inputs.
pub struct LinearAutoencoder {
    mean: DVector<f64>,
    /// Columns: the code's directions (orthonormal).
    basis: DMatrix<f64>,
}

impl LinearAutoencoder {
    /// Fit on `data` (each of one length) with a code of `code` values; `None` with fewer than two
    /// points, inputs of unequal length, or a code longer than the input.
    pub fn fit(data: &[Vec<f64>], code: usize) -> Option<Self> {
        let dim = data.first()?.len();
        if data.len() < 2 || code == 0 || code > dim || data.iter().any(|x| x.len() != dim) {
            return None;
        }
        let n = data.len() as f64;
        let mut mean = DVector::zeros(dim);
        for x in data {
            mean += DVector::from_column_slice(x);
        }
        mean /= n;
        let mut centred = DMatrix::zeros(dim, data.len());
        for (j, x) in data.iter().enumerate() {
            centred.set_column(j, &(DVector::from_column_slice(x) - &mean));
        }
        let covariance = &centred * centred.transpose() / n;
        let eigen = SymmetricEigen::new(covariance);
        let mut order: Vec<usize> = (0..dim).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let mut basis = DMatrix::zeros(dim, code);
        for (k, &i) in order.iter().take(code).enumerate() {
            basis.set_column(k, &eigen.eigenvectors.column(i));
        }
        Some(Self { mean, basis })
    }

    /// Squared reconstruction error of `x` (∞ for an input of the wrong length).
    pub fn error(&self, x: &[f64]) -> f64 {
        if x.len() != self.mean.len() {
            return f64::INFINITY;
        }
        let centred = DVector::from_column_slice(x) - &self.mean;
        let code = self.basis.transpose() * &centred;
        (centred - &self.basis * code).norm_squared()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_the_training_line_reconstruct_exactly_and_others_by_their_distance() {
        // Training points on the line (1, 1, 1) + t (1, 0, 0): one direction explains them all.
        let data: Vec<Vec<f64>> = (0..10).map(|t| vec![1.0 + f64::from(t), 1.0, 1.0]).collect();
        let model = LinearAutoencoder::fit(&data, 1).expect("fit");
        assert!(model.error(&[42.0, 1.0, 1.0]) < 1e-18);
        // (5, 3, 1) lies 2 off the line along y: squared error 4, by hand.
        assert!((model.error(&[5.0, 3.0, 1.0]) - 4.0).abs() < 1e-9);
        assert_eq!(model.error(&[1.0]), f64::INFINITY);
        assert!(LinearAutoencoder::fit(&data, 4).is_none());
    }

    #[test]
    fn downsampling_averages_each_block_per_channel() {
        // A 5×5 patch: one 1×1 output; red 255 everywhere, green 0, blue 0 in one pixel of 25.
        let mut patch = [255u8, 0, 0].repeat(25);
        patch[2] = 255;
        let out = downsampled(&patch, 5).expect("fits");
        assert_eq!(out.len(), 3);
        assert!((out[0] - 1.0).abs() < 1e-12 && out[1] == 0.0 && (out[2] - 1.0 / 25.0).abs() < 1e-12);
        assert!(downsampled(&patch[..10], 5).is_none());
    }
}
