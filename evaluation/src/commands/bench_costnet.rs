//! Cost-network inference speed on this CPU: a frame's worth of patches, and the head alone.

use super::median;
use std::time::Instant;
use terrapn_costnet::{CostNet, PATCH, VELOCITIES};

pub fn run(json: bool, runs: usize) -> anyhow::Result<()> {
    use burn::prelude::*;
    let dev = Device::flex();
    dev.seed(1);
    let net = CostNet::new(&dev);
    let time = |b: usize, head_only: bool| -> f64 {
        let p: Vec<f32> = (0..b * 3 * PATCH * PATCH)
            .map(|i| ((i * 37) % 255) as f32 / 255.0)
            .collect();
        let v: Vec<f32> = (0..b * 2 * VELOCITIES).map(|i| (i % 7) as f32 * 0.1).collect();
        let patches = Tensor::<4>::from_data(TensorData::new(p, [b, 3, PATCH, PATCH]), &dev);
        let vel = Tensor::<2>::from_data(TensorData::new(v, [b, 2 * VELOCITIES]), &dev);
        let features = net.image_features(patches.clone());
        let mut ms: Vec<f64> = (0..runs)
            .map(|_| {
                let t = Instant::now();
                let out = if head_only {
                    net.head(features.clone(), vel.clone())
                } else {
                    net.forward(patches.clone(), vel.clone())
                };
                let _ = std::hint::black_box(out.into_data());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        median(&mut ms)
    };
    let uniform = time(130, false);
    let half = time(60, false);
    let head = time(130, true);
    let report = serde_json::json!({
        "patches_130_ms": (uniform * 100.0).round() / 100.0,
        "patches_60_ms": (half * 100.0).round() / 100.0,
        "head_only_130_ms": (head * 100.0).round() / 100.0,
        "runs": runs,
    });
    if json {
        println!("{report}");
    } else {
        println!("median over {runs} runs: 130 patches {uniform:.2} ms, 60 patches {half:.2} ms, head only (130) {head:.2} ms");
    }
    Ok(())
}
