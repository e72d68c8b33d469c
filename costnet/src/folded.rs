//! The image stream for inference, with every batch norm folded into the layer before it.
//!
//! At inference a batch norm is a fixed per-channel affine map, y = s·(x − μ) + β with
//! s = γ / √(σ² + ε), so it folds into the conv (or linear layer) that feeds it: w' = s·w,
//! b' = s·(b − μ) + β. On the Flex CPU backend each batch norm is another full pass over an
//! activation, and the network's eleven of them cost about as much as the small convs they follow;
//! folding removes those passes and changes the result only by float rounding. Built once per
//! weights version, from the loaded [`CostNet`]; training keeps the unfolded network.

use super::net::{CostNet, Down, ResidualBlock};
use burn::nn::conv::Conv2d;
use burn::nn::{BatchNorm, Linear};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::conv2d;
use burn::tensor::ops::ConvOptions;

/// A 3×3 conv with its batch norm folded in (padding 1).
#[derive(Debug, Clone)]
struct FoldedConv {
    weight: Tensor<4>,
    bias: Tensor<1>,
    stride: usize,
}

/// The per-channel scale s and shift (β − s·μ) a batch norm applies at inference.
fn affine_of(bn: &BatchNorm) -> (Tensor<1>, Tensor<1>) {
    let scale = bn.gamma.val() / bn.running_var.value().add_scalar(bn.epsilon).sqrt();
    let shift = bn.beta.val() - scale.clone() * bn.running_mean.value();
    (scale, shift)
}

impl FoldedConv {
    fn data(&self) -> FoldedConvData {
        FoldedConvData {
            weight: plain(self.weight.clone()),
            bias: plain(self.bias.clone()),
            dims: self.weight.dims(),
            stride: self.stride,
        }
    }

    fn new(conv: &Conv2d, bn: &BatchNorm) -> Self {
        let (scale, shift) = affine_of(bn);
        let weight = conv.weight.val();
        let [out, _, _, _] = weight.dims();
        let bias = match &conv.bias {
            Some(b) => b.val() * scale.clone() + shift,
            None => shift,
        };
        Self {
            weight: weight * scale.reshape([out, 1, 1, 1]),
            bias,
            stride: conv.stride[0],
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let options = ConvOptions::new([self.stride; 2], [1, 1], [1, 1], 1);
        conv2d(x, self.weight.clone(), Some(self.bias.clone()), options)
    }
}

#[derive(Debug, Clone)]
struct FoldedBlock {
    c1: FoldedConv,
    c2: FoldedConv,
}

impl FoldedBlock {
    fn new(block: &ResidualBlock) -> Self {
        let (c1, b1, c2, b2) = block.layers();
        Self {
            c1: FoldedConv::new(c1, b1),
            c2: FoldedConv::new(c2, b2),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = relu(self.c1.forward(x.clone()));
        relu(self.c2.forward(y) + x)
    }
}

fn folded_down(down: &Down) -> FoldedConv {
    let (c, b) = down.layers();
    FoldedConv::new(c, b)
}

/// A tensor's values, row-major (empty where they would not read as f32: the consumer's shape checks
/// then refuse it).
fn plain<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

/// One folded conv's parameters as plain numbers: burn's [c_out, c_in, 3, 3] weight, row-major.
#[derive(Debug, Clone)]
pub struct FoldedConvData {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub dims: [usize; 4],
    pub stride: usize,
}

/// The folded stream's parameters, for [`crate::direct`]: the convs in the order they run (stem,
/// down1, block1's two, block2's, block3's, down2, block4's), then the linear layer as a row-major
/// [c, features] weight and a [features] bias.
#[derive(Debug, Clone)]
pub struct FoldedLayers {
    pub convs: Vec<FoldedConvData>,
    pub fc_weight: Vec<f32>,
    pub fc_bias: Vec<f32>,
}

/// The image stream of a [`CostNet`], batch norms folded; same input and output as
/// [`CostNet::image_features`].
#[derive(Debug, Clone)]
pub struct FoldedImageStream {
    stem: FoldedConv,
    block1: FoldedBlock,
    down1: FoldedConv,
    block2: FoldedBlock,
    block3: FoldedBlock,
    down2: FoldedConv,
    block4: FoldedBlock,
    /// image_fc with image_bn folded in: [in, out] weight and [1, out] bias (broadcast over the batch).
    fc_weight: Tensor<2>,
    fc_bias: Tensor<2>,
}

fn folded_linear(fc: &Linear, bn: &BatchNorm) -> (Tensor<2>, Tensor<2>) {
    let (scale, shift) = affine_of(bn);
    let weight = fc.weight.val();
    let [_, out] = weight.dims();
    let bias = match &fc.bias {
        Some(b) => b.val() * scale.clone() + shift,
        None => shift,
    };
    (weight * scale.reshape([1, out]), bias.reshape([1, out]))
}

impl FoldedImageStream {
    pub fn new(net: &CostNet) -> Self {
        let parts = net.image_layers();
        let (fc_weight, fc_bias) = folded_linear(parts.fc, parts.fc_bn);
        Self {
            stem: folded_down(parts.stem),
            block1: FoldedBlock::new(parts.block1),
            down1: folded_down(parts.down1),
            block2: FoldedBlock::new(parts.block2),
            block3: FoldedBlock::new(parts.block3),
            down2: folded_down(parts.down2),
            block4: FoldedBlock::new(parts.block4),
            fc_weight,
            fc_bias,
        }
    }

    /// The parameters as plain numbers (empty vectors where a tensor would not read as f32, which
    /// the consumer's shape checks then refuse).
    pub fn layers(&self) -> FoldedLayers {
        let blocks = [&self.block1, &self.block2, &self.block3];
        let mut convs = vec![self.stem.data(), self.down1.data()];
        for b in blocks {
            convs.extend([b.c1.data(), b.c2.data()]);
        }
        convs.extend([self.down2.data(), self.block4.c1.data(), self.block4.c2.data()]);
        FoldedLayers {
            convs,
            fc_weight: plain(self.fc_weight.clone()),
            fc_bias: plain(self.fc_bias.clone()),
        }
    }

    /// Patches [B, 3, 50, 50] (RGB in [0, 1]) → image features [B, 64].
    pub fn forward(&self, patches: Tensor<4>) -> Tensor<2> {
        let x = relu(self.stem.forward(patches));
        let x = self.block1.forward(relu(self.down1.forward(x)));
        let x = self.block3.forward(self.block2.forward(x));
        let x = self.block4.forward(relu(self.down2.forward(x)));
        let [b, c, _, _] = x.dims();
        let pooled = x.mean_dim(3).mean_dim(2).reshape([b, c]);
        relu(pooled.matmul(self.fc_weight.clone()) + self.fc_bias.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::PATCH;

    #[test]
    fn the_folded_stream_gives_the_networks_features() {
        let dev = Device::flex();
        let net = crate::net::with_batch_statistics(&dev);
        let values: Vec<f32> = (0..5 * 3 * PATCH * PATCH)
            .map(|i| ((i * 53) % 255) as f32 / 255.0)
            .collect();
        let x = Tensor::<4>::from_data(TensorData::new(values, [5, 3, PATCH, PATCH]), &dev);
        let reference: Vec<f32> = net
            .image_features(x.clone())
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let folded: Vec<f32> = FoldedImageStream::new(&net)
            .forward(x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(reference.len(), folded.len());
        let scale = reference.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        assert!(scale > 0.0, "the reference features are all zero");
        let worst = reference
            .iter()
            .zip(&folded)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-4 * scale,
            "largest difference {worst} (features up to {scale})"
        );
    }
}
