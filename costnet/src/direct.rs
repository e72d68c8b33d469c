//! The folded image stream once more, as direct 3×3 convolutions over channel-last buffers, one
//! patch at a time: what the robot runs at every frame.
//!
//! Why not burn's conv here: at 8–16 channels on grids of 7–25 pixels, burn-flex's im2col + gemm
//! spends most of its time outside the multiply-adds (`perf` on `terrapn-eval bench-costnet`: its
//! gemm microkernels were about 15 % of the stream's time, the rest laying out, copying and
//! element-wise passes). A direct loop keeps a patch's activations (at most 52 × 52 × 3 floats,
//! 32 kB) in the core's cache and a pixel's output channels in vector registers;
//! `terrapn-eval bench-costnet` times both on the same patches. Everything that runs a loaded
//! weights file goes through it ([`crate::CostModel::features`]: the robot, `terrapn-trainer eval`,
//! `terrapn-eval`'s tools); training and its validation keep burn ([`crate::net`]). This module's
//! tests hold it to burn's features.
//!
//! Two builds of the kernels, picked at run time: on x86-64 CPUs with AVX2 and FMA
//! (`is_x86_feature_detected!`), one written with the vector intrinsics, four output pixels at a
//! time; everywhere else, plain loops the compiler vectorises for the target. So one binary runs on
//! any x86-64 (and on other architectures) and uses the vector units where the CPU has them. The
//! two differ only in rounding (FMA rounds once per multiply-add), far below the tests' tolerance.

use super::folded::FoldedImageStream;
use super::net::{IMAGE_FEATURES, PATCH};

/// A 3×3 convolution with padding 1: weights as [ky][kx][c_in][c_out], so the inner loop runs over
/// contiguous output channels.
#[derive(Debug, Clone)]
struct Conv {
    c_in: usize,
    c_out: usize,
    stride: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

/// An activation of one patch: `side × side × channels`, stored with a one-pixel zero border so that
/// every 3×3 window reads inside the buffer.
#[derive(Debug, Clone)]
struct Padded {
    side: usize,
    channels: usize,
    data: Vec<f32>,
}

impl Padded {
    fn zeros(side: usize, channels: usize) -> Self {
        Self {
            side,
            channels,
            data: vec![0.0; (side + 2) * (side + 2) * channels],
        }
    }
    /// Index of the first channel of interior pixel (y, x).
    fn at(&self, y: usize, x: usize) -> usize {
        ((y + 1) * (self.side + 2) + x + 1) * self.channels
    }
}

/// What goes into an output pixel after the convolution.
#[derive(Clone, Copy)]
enum Then<'a> {
    Relu,
    /// Add a residual of the same shape, then ReLU.
    AddRelu(&'a Padded),
}

impl Conv {
    /// From a folded conv: burn's [c_out, c_in, 3, 3] weight and [c_out] bias.
    fn from_burn(weight: &[f32], bias: &[f32], dims: [usize; 4], stride: usize) -> Result<Self, String> {
        let [c_out, c_in, kh, kw] = dims;
        if kh != 3 || kw != 3 || weight.len() != c_out * c_in * 9 || bias.len() != c_out {
            return Err(format!(
                "a conv of shape {dims:?} with {} weights and {} biases is not a 3×3 conv",
                weight.len(),
                bias.len()
            ));
        }
        let mut reordered = vec![0.0; weight.len()];
        for co in 0..c_out {
            for ci in 0..c_in {
                for k in 0..9 {
                    reordered[(k * c_in + ci) * c_out + co] = weight[(co * c_in + ci) * 9 + k];
                }
            }
        }
        Ok(Self {
            c_in,
            c_out,
            stride,
            weight: reordered,
            bias: bias.to_vec(),
        })
    }

    fn out_side(&self, in_side: usize) -> usize {
        (in_side - 1) / self.stride + 1
    }

    fn run(&self, src: &Padded, then: Then, kernels: Kernels) -> Padded {
        let mut dst = Padded::zeros(self.out_side(src.side), self.c_out);
        match (self.c_in, self.c_out) {
            (3, 8) => kernels.conv::<3, 1>(self, src, &mut dst, then),
            (8, 16) => kernels.conv::<8, 2>(self, src, &mut dst, then),
            (16, 16) => kernels.conv::<16, 2>(self, src, &mut dst, then),
            _ => conv_any(self, src, &mut dst, then),
        }
        dst
    }
}

/// Which build of the kernels this CPU runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernels {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Kernels {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Self::Avx2Fma;
        }
        Self::Portable
    }

    /// CI input channels, G groups of [`LANES`] output channels.
    fn conv<const CI: usize, const G: usize>(self, conv: &Conv, src: &Padded, dst: &mut Padded, then: Then) {
        match self {
            Self::Portable => conv_fixed::<CI, G>(conv, src, dst, then),
            // SAFETY: `Avx2Fma` is only ever made by `detect`, after the CPU reported both features.
            #[cfg(target_arch = "x86_64")]
            Self::Avx2Fma => unsafe { avx2::conv::<CI, G>(conv, src, dst, then) },
        }
    }
}

/// Output channels are computed in groups of this many: one 256-bit vector of f32.
const LANES: usize = 8;

/// The convolution with its channel counts known at compile time (CI inputs, G groups of
/// [`LANES`] outputs), so the compiler unrolls the channel loops and vectorises each group's
/// accumulators: the build for CPUs without AVX2 and FMA, and for other architectures.
#[inline(always)]
fn conv_fixed<const CI: usize, const G: usize>(conv: &Conv, src: &Padded, dst: &mut Padded, then: Then) {
    let stride = conv.stride;
    let row = (src.side + 2) * CI;
    let co = G * LANES;
    let mut bias = [[0.0f32; LANES]; G];
    for (g, b) in bias.iter_mut().enumerate() {
        b.copy_from_slice(&conv.bias[g * LANES..][..LANES]);
    }
    for oy in 0..dst.side {
        for ox in 0..dst.side {
            let mut acc = bias;
            // The window's top-left corner in the padded source (the border is the conv's padding).
            let corner = (oy * stride) * row + (ox * stride) * CI;
            for k in 0..9 {
                let px = &src.data[corner + (k / 3) * row + (k % 3) * CI..][..CI];
                let taps = &conv.weight[k * CI * co..][..CI * co];
                for ci in 0..CI {
                    let a = px[ci];
                    for (g, lanes) in acc.iter_mut().enumerate() {
                        let w = &taps[ci * co + g * LANES..][..LANES];
                        for l in 0..LANES {
                            lanes[l] += a * w[l];
                        }
                    }
                }
            }
            let at = dst.at(oy, ox);
            let out = &mut dst.data[at..at + co];
            for (chunk, lanes) in out.chunks_exact_mut(LANES).zip(&acc) {
                chunk.copy_from_slice(lanes);
            }
            finish(out, at, then);
        }
    }
}

/// The AVX2 + FMA build, written with the vector intrinsics: the compiler's own vectorisation of
/// the loop above was lost as soon as several pixels were computed together.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{finish, Conv, Padded, Then, LANES};
    use std::arch::x86_64::{__m256, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps, _mm256_storeu_ps};

    /// Adjacent output pixels computed together: their accumulators are independent, so the core
    /// keeps several multiply-adds in flight instead of waiting on one chain of 9 × CI.
    const PIXELS: usize = 4;

    /// Safe to call only from code compiled with the same features, or (unsafe) where the CPU
    /// was seen to have them.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn conv<const CI: usize, const G: usize>(
        conv: &Conv,
        src: &Padded,
        dst: &mut Padded,
        then: Then,
    ) {
        let side = dst.side;
        for oy in 0..side {
            let mut ox = 0;
            while ox + PIXELS <= side {
                pixels::<CI, G, PIXELS>(conv, src, dst, (oy, ox), then);
                ox += PIXELS;
            }
            for x in ox..side {
                pixels::<CI, G, 1>(conv, src, dst, (oy, x), then);
            }
        }
    }

    /// P output pixels of one row, from (oy, ox) on. Every load and store goes through a slice
    /// of exactly [`LANES`] floats, so each is in bounds.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn pixels<const CI: usize, const G: usize, const P: usize>(
        conv: &Conv,
        src: &Padded,
        dst: &mut Padded,
        (oy, ox): (usize, usize),
        then: Then,
    ) {
        let stride = conv.stride;
        let row = (src.side + 2) * CI;
        let co = G * LANES;
        let lanes = |s: &[f32]| -> __m256 {
            // SAFETY: `s` holds at least LANES floats (each caller slices exactly LANES).
            unsafe { _mm256_loadu_ps(s[..LANES].as_ptr()) }
        };
        let mut acc: [[__m256; G]; P] = [[_mm256_set1_ps(0.0); G]; P];
        for pixel in acc.iter_mut() {
            for (g, a) in pixel.iter_mut().enumerate() {
                *a = lanes(&conv.bias[g * LANES..]);
            }
        }
        // The first window's top-left corner in the padded source (the border is the conv's
        // padding); the next pixel's window starts `stride` pixels to the right.
        let corner = (oy * stride) * row + (ox * stride) * CI;
        let step = stride * CI;
        for k in 0..9 {
            let window = &src.data[corner + (k / 3) * row + (k % 3) * CI..][..(P - 1) * step + CI];
            let taps = &conv.weight[k * CI * co..][..CI * co];
            for ci in 0..CI {
                for g in 0..G {
                    let w = lanes(&taps[ci * co + g * LANES..]);
                    for (p, pixel) in acc.iter_mut().enumerate() {
                        pixel[g] = _mm256_fmadd_ps(_mm256_set1_ps(window[p * step + ci]), w, pixel[g]);
                    }
                }
            }
        }
        for (p, pixel) in acc.iter().enumerate() {
            let at = dst.at(oy, ox + p);
            let out = &mut dst.data[at..at + co];
            for (chunk, v) in out.chunks_exact_mut(LANES).zip(pixel) {
                // SAFETY: `chunk` is exactly LANES floats.
                unsafe { _mm256_storeu_ps(chunk.as_mut_ptr(), *v) };
            }
            finish(out, at, then);
        }
    }
}

/// The residual (if any) and the ReLU, for the output pixel at `at`.
#[inline(always)]
fn finish(acc: &mut [f32], at: usize, then: Then) {
    if let Then::AddRelu(residual) = then {
        for (a, r) in acc.iter_mut().zip(&residual.data[at..]) {
            *a += r;
        }
    }
    for a in acc.iter_mut() {
        *a = a.max(0.0);
    }
}

/// Any channel counts (a network this module was not specialised for): the same sums, unspecialised.
fn conv_any(conv: &Conv, src: &Padded, dst: &mut Padded, then: Then) {
    let (ci_n, co_n, stride) = (conv.c_in, conv.c_out, conv.stride);
    let row = (src.side + 2) * ci_n;
    let mut acc = vec![0.0f32; co_n];
    for oy in 0..dst.side {
        for ox in 0..dst.side {
            acc.copy_from_slice(&conv.bias);
            let corner = (oy * stride) * row + (ox * stride) * ci_n;
            for k in 0..9 {
                let (ky, kx) = (k / 3, k % 3);
                let px = &src.data[corner + ky * row + kx * ci_n..][..ci_n];
                for (ci, &a) in px.iter().enumerate() {
                    let w = &conv.weight[(k * ci_n + ci) * co_n..][..co_n];
                    for (s, wv) in acc.iter_mut().zip(w) {
                        *s += a * wv;
                    }
                }
            }
            let at = dst.at(oy, ox);
            let out = &mut dst.data[at..at + co_n];
            out.copy_from_slice(&acc);
            finish(out, at, then);
        }
    }
}

/// conv–ReLU–conv, plus the identity, then ReLU (batch norms already folded in).
#[derive(Debug, Clone)]
struct Block {
    c1: Conv,
    c2: Conv,
}

impl Block {
    fn run(&self, x: &Padded, kernels: Kernels) -> Padded {
        let y = self.c1.run(x, Then::Relu, kernels);
        self.c2.run(&y, Then::AddRelu(x), kernels)
    }
}

/// The image stream of a [`crate::CostNet`], batch norms folded, as direct convolutions: the same
/// input and output as [`FoldedImageStream::forward`], computed patch by patch.
#[derive(Debug, Clone)]
pub struct DirectImageStream {
    stem: Conv,
    block1: Block,
    down1: Conv,
    block2: Block,
    block3: Block,
    down2: Conv,
    block4: Block,
    /// [c, IMAGE_FEATURES], row-major, and [IMAGE_FEATURES].
    fc_weight: Vec<f32>,
    fc_bias: Vec<f32>,
    kernels: Kernels,
}

impl DirectImageStream {
    /// The folded stream's parameters, reordered. Errors name a layer whose shape is not the one the
    /// stream was built for.
    pub fn new(folded: &FoldedImageStream) -> Result<Self, String> {
        let layers = folded.layers();
        let conv = |name: &str, i: usize| -> Result<Conv, String> {
            let c = &layers.convs[i];
            Conv::from_burn(&c.weight, &c.bias, c.dims, c.stride).map_err(|e| format!("{name}: {e}"))
        };
        let block = |name: &str, i: usize| -> Result<Block, String> {
            Ok(Block {
                c1: conv(name, i)?,
                c2: conv(name, i + 1)?,
            })
        };
        let stream = Self {
            stem: conv("stem", 0)?,
            down1: conv("down1", 1)?,
            block1: block("block1", 2)?,
            block2: block("block2", 4)?,
            block3: block("block3", 6)?,
            down2: conv("down2", 8)?,
            block4: block("block4", 9)?,
            fc_weight: layers.fc_weight.clone(),
            fc_bias: layers.fc_bias.clone(),
            kernels: Kernels::detect(),
        };
        let c = stream.block4.c2.c_out;
        if stream.fc_weight.len() != c * IMAGE_FEATURES || stream.fc_bias.len() != IMAGE_FEATURES {
            return Err(format!(
                "image_fc has {} weights and {} biases, needs {c} × {IMAGE_FEATURES} and {IMAGE_FEATURES}",
                stream.fc_weight.len(),
                stream.fc_bias.len()
            ));
        }
        Ok(stream)
    }

    /// One n×n RGB patch (row-major HWC bytes, n = [`PATCH`]) → its [`IMAGE_FEATURES`] features.
    /// A patch shorter than n×n×3 bytes reads as black beyond its end.
    pub fn features_of(&self, patch: &[u8]) -> [f32; IMAGE_FEATURES] {
        let mut input = Padded::zeros(PATCH, 3);
        for (i, px) in patch.chunks_exact(3).take(PATCH * PATCH).enumerate() {
            let at = input.at(i / PATCH, i % PATCH);
            for (value, &byte) in input.data[at..at + 3].iter_mut().zip(px) {
                *value = f32::from(byte) / 255.0;
            }
        }
        let k = self.kernels;
        let x = self.stem.run(&input, Then::Relu, k);
        let x = self.block1.run(&self.down1.run(&x, Then::Relu, k), k);
        let x = self.block3.run(&self.block2.run(&x, k), k);
        let x = self.block4.run(&self.down2.run(&x, Then::Relu, k), k);
        self.head(&x)
    }

    /// Global average pooling, the folded linear layer, ReLU.
    fn head(&self, x: &Padded) -> [f32; IMAGE_FEATURES] {
        let c = x.channels;
        let mut pooled = vec![0.0f32; c];
        for y in 0..x.side {
            for xx in 0..x.side {
                let at = x.at(y, xx);
                for (p, v) in pooled.iter_mut().zip(&x.data[at..at + c]) {
                    *p += v;
                }
            }
        }
        let n = (x.side * x.side) as f32;
        let mut out = [0.0f32; IMAGE_FEATURES];
        out.copy_from_slice(&self.fc_bias);
        for (ci, p) in pooled.iter().enumerate() {
            let mean = p / n;
            for (o, w) in out.iter_mut().zip(&self.fc_weight[ci * IMAGE_FEATURES..]) {
                *o += mean * w;
            }
        }
        out.map(|v| v.max(0.0))
    }

    /// Every patch's features, row-major [len, IMAGE_FEATURES], the patches split over rayon's
    /// threads (each patch is computed alone, so the split changes no number).
    pub fn forward(&self, patches: &[&[u8]]) -> Vec<f32> {
        use rayon::prelude::*;
        let features: Vec<[f32; IMAGE_FEATURES]> = patches.par_iter().map(|p| self.features_of(p)).collect();
        features.into_iter().flatten().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::prelude::*;

    fn patches(count: usize) -> Vec<Vec<u8>> {
        (0..count)
            .map(|p| {
                (0..PATCH * PATCH * 3)
                    .map(|i| ((i * 53 + p * 101 + (i / 150) * 7) % 256) as u8)
                    .collect()
            })
            .collect()
    }

    /// burn's unfolded network (batch norms as layers), the independent reference, against the
    /// direct stream, with each build of the kernels this CPU has.
    #[test]
    fn the_direct_stream_gives_the_networks_features() {
        let dev = Device::flex();
        let net = crate::net::with_batch_statistics(&dev);
        let patches = patches(5);
        let refs: Vec<&[u8]> = patches.iter().map(Vec::as_slice).collect();
        let input = Tensor::<4>::from_data(
            TensorData::new(crate::model::patch_input(&refs), [5, 3, PATCH, PATCH]),
            &dev,
        );
        let reference: Vec<f32> = net.image_features(input).into_data().try_to_vec::<f32>().unwrap();
        let mut stream = DirectImageStream::new(&FoldedImageStream::new(&net)).unwrap();
        let mut builds = vec![Kernels::Portable];
        if Kernels::detect() != Kernels::Portable {
            builds.push(Kernels::detect());
        }
        let scale = reference.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        assert!(scale > 0.0, "the reference features are all zero");
        for kernels in builds {
            stream.kernels = kernels;
            let direct = stream.forward(&refs);
            assert_eq!(reference.len(), direct.len());
            let worst = reference
                .iter()
                .zip(&direct)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst <= 1e-4 * scale,
                "{kernels:?}: largest difference {worst} (features up to {scale})"
            );
        }
    }

    /// The unspecialised loop (other channel counts) against the specialised one, on one conv.
    #[test]
    fn the_general_loop_matches_the_specialised_one() {
        let weight: Vec<f32> = (0..16 * 8 * 9)
            .map(|i| ((i * 37 % 97) as f32 - 48.0) / 97.0)
            .collect();
        let bias: Vec<f32> = (0..16).map(|i| i as f32 * 0.01 - 0.05).collect();
        let conv = Conv::from_burn(&weight, &bias, [16, 8, 3, 3], 2).unwrap();
        let mut src = Padded::zeros(25, 8);
        for y in 0..25 {
            for x in 0..25 {
                let at = src.at(y, x);
                for c in 0..8 {
                    src.data[at + c] = ((y * 7 + x * 3 + c * 11) % 17) as f32 / 17.0;
                }
            }
        }
        let mut general = Padded::zeros(13, 16);
        conv_any(&conv, &src, &mut general, Then::Relu);
        let special = conv.run(&src, Then::Relu, Kernels::Portable);
        let worst = general
            .data
            .iter()
            .zip(&special.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "largest difference {worst}");
        assert!(general.data.iter().any(|v| *v > 0.0));
    }

    #[test]
    fn a_conv_of_the_wrong_shape_is_refused() {
        let err = Conv::from_burn(&[0.0; 10], &[0.0; 2], [2, 1, 3, 3], 1).unwrap_err();
        assert!(err.contains("not a 3×3 conv"), "{err}");
    }
}
