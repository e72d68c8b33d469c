//! The surface cost network's architecture.
//!
//! Two streams, as in the paper: an image stream (a strided conv, then 4 residual blocks with batch
//! norm, downsampling between them, global average pooling and a linear layer with BN) and a velocity
//! stream (fully connected layers with dropout and BN), fused by a small head that regresses λ̃ (4).
//! The image features are computed once per patch and the head is cheap, so the same patch can be
//! scored at other velocities ([`CostNet::head`]).
//!
//! Sizing (multiply-adds × 2 per 3×50×50 patch): stem 3→8 stride 2 (25×25) 0.27 M, down 8→16 (13×13)
//! 0.39 M, blocks 1–3 at 16×13×13 4.67 M, down (7×7) 0.23 M, block 4 at 16×7×7 0.45 M: ≈ 6 MFLOP.
//! Measured with `terrapn-onboard bench-costnet` on the project's 2-core Xeon (medians of 30): 130
//! patches 42.8 ms, 60 patches 18.2 ms, head alone 0.05 ms. Keeping block 1 at 25×25 (8 channels, same
//! FLOPs) took 68.6 / 33.6 ms: at these widths the cost follows the pixels a conv sweeps, not its FLOPs;
//! 16/32 channels with block 1 at 25×25 (≈ 23 MFLOP) took 128.8 / 44.2 ms.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// Patch side the network takes.
pub const PATCH: usize = 50;
/// (v, ω) pairs of the velocity input: n/2.
pub const VELOCITIES: usize = PATCH / 2;

fn conv3(c_in: usize, c_out: usize, stride: usize, dev: &Device) -> Conv2d {
    Conv2dConfig::new([c_in, c_out], [3, 3])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(dev)
}

/// conv–BN–ReLU–conv–BN plus the identity, then ReLU.
#[derive(Module, Debug)]
pub struct ResidualBlock {
    c1: Conv2d,
    b1: BatchNorm,
    c2: Conv2d,
    b2: BatchNorm,
}

impl ResidualBlock {
    fn new(c: usize, dev: &Device) -> Self {
        Self {
            c1: conv3(c, c, 1, dev),
            b1: BatchNormConfig::new(c).init(dev),
            c2: conv3(c, c, 1, dev),
            b2: BatchNormConfig::new(c).init(dev),
        }
    }

    /// (conv 1, BN 1, conv 2, BN 2), for [`crate::folded`].
    pub(crate) fn layers(&self) -> (&Conv2d, &BatchNorm, &Conv2d, &BatchNorm) {
        (&self.c1, &self.b1, &self.c2, &self.b2)
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = relu(self.b1.forward(self.c1.forward(x.clone())));
        let y = self.b2.forward(self.c2.forward(y));
        relu(y + x)
    }
}

/// A strided conv with BN: halves the resolution between blocks.
#[derive(Module, Debug)]
pub struct Down {
    c: Conv2d,
    b: BatchNorm,
}

impl Down {
    fn new(c_in: usize, c_out: usize, dev: &Device) -> Self {
        Self {
            c: conv3(c_in, c_out, 2, dev),
            b: BatchNormConfig::new(c_out).init(dev),
        }
    }
    /// (conv, BN), for [`crate::folded`].
    pub(crate) fn layers(&self) -> (&Conv2d, &BatchNorm) {
        (&self.c, &self.b)
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        relu(self.b.forward(self.c.forward(x)))
    }
}

#[derive(Module, Debug)]
pub struct CostNet {
    stem: Down,
    block1: ResidualBlock,
    down1: Down,
    block2: ResidualBlock,
    block3: ResidualBlock,
    down2: Down,
    block4: ResidualBlock,
    image_fc: Linear,
    image_bn: BatchNorm,
    vel_fc1: Linear,
    vel_dropout: Dropout,
    vel_fc2: Linear,
    vel_bn: BatchNorm,
    head_fc1: Linear,
    head_fc2: Linear,
}

/// The image stream's layers, in order, for [`crate::folded`].
pub(crate) struct ImageLayers<'a> {
    pub stem: &'a Down,
    pub block1: &'a ResidualBlock,
    pub down1: &'a Down,
    pub block2: &'a ResidualBlock,
    pub block3: &'a ResidualBlock,
    pub down2: &'a Down,
    pub block4: &'a ResidualBlock,
    pub fc: &'a Linear,
    pub fc_bn: &'a BatchNorm,
}

/// Width of the image features the head takes.
pub const IMAGE_FEATURES: usize = 64;

impl CostNet {
    pub fn new(dev: &Device) -> Self {
        let (c1, c2) = (8, 16);
        Self {
            stem: Down::new(3, c1, dev),
            block1: ResidualBlock::new(c2, dev),
            down1: Down::new(c1, c2, dev),
            block2: ResidualBlock::new(c2, dev),
            block3: ResidualBlock::new(c2, dev),
            down2: Down::new(c2, c2, dev),
            block4: ResidualBlock::new(c2, dev),
            image_fc: LinearConfig::new(c2, IMAGE_FEATURES).init(dev),
            image_bn: BatchNormConfig::new(IMAGE_FEATURES).init(dev),
            vel_fc1: LinearConfig::new(2 * VELOCITIES, 64).init(dev),
            vel_dropout: DropoutConfig::new(0.3).init(),
            vel_fc2: LinearConfig::new(64, 32).init(dev),
            vel_bn: BatchNormConfig::new(32).init(dev),
            head_fc1: LinearConfig::new(IMAGE_FEATURES + 32, 64).init(dev),
            head_fc2: LinearConfig::new(64, 4).init(dev),
        }
    }

    pub(crate) fn image_layers(&self) -> ImageLayers<'_> {
        ImageLayers {
            stem: &self.stem,
            block1: &self.block1,
            down1: &self.down1,
            block2: &self.block2,
            block3: &self.block3,
            down2: &self.down2,
            block4: &self.block4,
            fc: &self.image_fc,
            fc_bn: &self.image_bn,
        }
    }

    /// Patches [B, 3, 50, 50] (RGB in [0, 1]) → image features [B, 64]. Run once per patch.
    pub fn image_features(&self, patches: Tensor<4>) -> Tensor<2> {
        let x = self
            .block1
            .forward(self.down1.forward(self.stem.forward(patches)));
        let x = self.block3.forward(self.block2.forward(x));
        let x = self.block4.forward(self.down2.forward(x));
        let [b, c, _, _] = x.dims();
        let pooled = x.mean_dim(3).mean_dim(2).reshape([b, c]);
        relu(self.image_bn.forward(self.image_fc.forward(pooled)))
    }

    /// Image features [B, 64] and velocities [B, 2·n/2] → λ̃ [B, 4]. Cheap: call it per candidate speed.
    pub fn head(&self, features: Tensor<2>, velocities: Tensor<2>) -> Tensor<2> {
        let v = relu(self.vel_fc1.forward(velocities));
        let v = relu(
            self.vel_bn
                .forward(self.vel_fc2.forward(self.vel_dropout.forward(v))),
        );
        let x = relu(self.head_fc1.forward(Tensor::cat(vec![features, v], 1)));
        self.head_fc2.forward(x)
    }

    pub fn forward(&self, patches: Tensor<4>, velocities: Tensor<2>) -> Tensor<2> {
        self.head(self.image_features(patches), velocities)
    }
}

/// A network whose batch norms hold non-trivial statistics, for the inference streams' tests: a few
/// training-mode forward passes on an autodiff device move the running mean and variance away from
/// 0 and 1, so folding them is actually exercised.
#[cfg(test)]
pub(crate) fn with_batch_statistics(dev: &Device) -> CostNet {
    let train_dev = dev.clone().autodiff();
    train_dev.seed(3);
    let net = CostNet::new(&train_dev);
    for k in 0..4 {
        let values: Vec<f32> = (0..6 * 3 * PATCH * PATCH)
            .map(|i| (((i * 31 + k * 17) % 251) as f32 / 251.0) * (1.0 + k as f32))
            .collect();
        let x = Tensor::<4>::from_data(TensorData::new(values, [6, 3, PATCH, PATCH]), &train_dev);
        let _ = net.image_features(x);
    }
    net.valid()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(dev: &Device, b: usize) -> (Tensor<4>, Tensor<2>) {
        let p: Vec<f32> = (0..b * 3 * PATCH * PATCH)
            .map(|i| ((i * 37) % 255) as f32 / 255.0)
            .collect();
        let v: Vec<f32> = (0..b * 2 * VELOCITIES).map(|i| (i % 7) as f32 * 0.1).collect();
        (
            Tensor::<4>::from_data(TensorData::new(p, [b, 3, PATCH, PATCH]), dev),
            Tensor::<2>::from_data(TensorData::new(v, [b, 2 * VELOCITIES]), dev),
        )
    }

    #[test]
    fn forward_gives_four_values_per_patch() {
        let dev = Device::flex();
        let net = CostNet::new(&dev);
        let (p, v) = inputs(&dev, 3);
        assert_eq!(net.forward(p, v).dims(), [3, 4]);
    }

    #[test]
    fn weights_survive_as_named_tensors_with_identical_predictions() {
        let dev = Device::flex();
        dev.seed(5);
        let net = CostNet::new(&dev);
        let (p, v) = inputs(&dev, 2);
        let before = net.forward(p.clone(), v.clone()).into_data();
        let tensors = super::super::tensors::export(&net).expect("export");
        dev.seed(77);
        let loaded = super::super::tensors::import(CostNet::new(&dev), &tensors, &dev).expect("import");
        assert_eq!(before, loaded.forward(p, v).into_data());
    }

    #[test]
    fn weights_survive_a_round_trip_through_bytes_with_identical_predictions() {
        let dev = Device::flex();
        dev.seed(3);
        let net = CostNet::new(&dev);
        let (p, v) = inputs(&dev, 2);
        let before: Vec<f32> = net
            .forward(p.clone(), v.clone())
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32");
        let bytes = net.into_record().into_bytes().expect("record bytes");
        dev.seed(99);
        let record = burn::store::ModuleRecord::from_bytes(bytes).expect("decode");
        let loaded = CostNet::new(&dev)
            .try_load_record(record)
            .expect("same architecture");
        let after: Vec<f32> = loaded.forward(p, v).into_data().try_to_vec::<f32>().expect("f32");
        assert_eq!(before, after);
    }

    #[derive(Module, Debug)]
    struct Other {
        fc: Linear,
    }

    #[test]
    fn weights_of_another_architecture_are_an_error_not_a_panic() {
        let dev = Device::flex();
        let other = Other {
            fc: LinearConfig::new(3, 5).init(&dev),
        };
        let record = burn::store::ModuleRecord::from_bytes(other.into_record().into_bytes().expect("bytes"))
            .expect("decode");
        assert!(CostNet::new(&dev).try_load_record(record).is_err());
    }
}
