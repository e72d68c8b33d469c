//! Cost-network inference speed on this CPU: a frame's worth of patches, and the head alone.

use super::median;
use std::time::Instant;
use terrapn_costnet::direct::DirectImageStream;
use terrapn_costnet::folded::FoldedImageStream;
use terrapn_costnet::{CostNet, PATCH, VELOCITIES};

/// A time in ms to two decimals, for the JSON report.
fn hundredths(ms: f64) -> f64 {
    (ms * 100.0).round() / 100.0
}

pub fn run(json: bool, runs: usize) -> anyhow::Result<()> {
    use burn::prelude::*;
    let dev = Device::flex();
    dev.seed(1);
    let net = CostNet::new(&dev);
    let patches = |b: usize| {
        let p: Vec<f32> = (0..b * 3 * PATCH * PATCH)
            .map(|i| ((i * 37) % 255) as f32 / 255.0)
            .collect();
        Tensor::<4>::from_data(TensorData::new(p, [b, 3, PATCH, PATCH]), &dev)
    };
    let time = |b: usize, head_only: bool| -> f64 {
        let v: Vec<f32> = (0..b * 2 * VELOCITIES).map(|i| (i % 7) as f32 * 0.1).collect();
        let patches = patches(b);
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
    let folded = FoldedImageStream::new(&net);
    // Plain and folded alternate run by run, so that a change of machine speed hits both alike.
    let stream = |b: usize| -> (f64, f64) {
        let patches = patches(b);
        let timed = |fold: bool| {
            let t = Instant::now();
            let out = if fold {
                folded.forward(patches.clone())
            } else {
                net.image_features(patches.clone())
            };
            let _ = std::hint::black_box(out.into_data());
            t.elapsed().as_secs_f64() * 1e3
        };
        let (mut plain, mut fold): (Vec<f64>, Vec<f64>) =
            (0..runs).map(|_| (timed(false), timed(true))).unzip();
        (median(&mut plain), median(&mut fold))
    };
    let ((plain_130, folded_130), (plain_46, folded_46)) = (stream(130), stream(46));
    let direct = DirectImageStream::new(&folded).map_err(anyhow::Error::msg)?;
    // The direct stream (on one thread, and over rayon's) against the folded one, on the same
    // patches as bytes, run by run in turn.
    let direct_against_folded = |b: usize| -> [f64; 3] {
        let bytes: Vec<Vec<u8>> = (0..b)
            .map(|p| {
                (0..3 * PATCH * PATCH)
                    .map(|i| ((i * 37 + p) % 255) as u8)
                    .collect()
            })
            .collect();
        let refs: Vec<&[u8]> = bytes.iter().map(Vec::as_slice).collect();
        let timed = |which: usize| {
            let t = Instant::now();
            match which {
                0 => {
                    let input = Tensor::<4>::from_data(
                        TensorData::new(terrapn_costnet::model::patch_input(&refs), [b, 3, PATCH, PATCH]),
                        &dev,
                    );
                    let _ = std::hint::black_box(folded.forward(input).into_data());
                }
                1 => {
                    let one: Vec<_> = refs.iter().map(|p| direct.features_of(p)).collect();
                    let _ = std::hint::black_box(one);
                }
                _ => {
                    let _ = std::hint::black_box(direct.forward(&refs));
                }
            }
            t.elapsed().as_secs_f64() * 1e3
        };
        let mut times: [Vec<f64>; 3] = Default::default();
        for _ in 0..runs {
            for (which, t) in times.iter_mut().enumerate() {
                t.push(timed(which));
            }
        }
        times.map(|mut t| median(&mut t))
    };
    let ([burn_130, one_130, par_130], [burn_46, one_46, par_46]) =
        (direct_against_folded(130), direct_against_folded(46));
    let uniform = time(130, false);
    let half = time(60, false);
    let head = time(130, true);
    let report = serde_json::json!({
        "patches_130_ms": hundredths(uniform),
        "patches_60_ms": hundredths(half),
        "head_only_130_ms": hundredths(head),
        "image_stream_130_ms": hundredths(plain_130),
        "image_stream_folded_130_ms": hundredths(folded_130),
        "image_stream_46_ms": hundredths(plain_46),
        "image_stream_folded_46_ms": hundredths(folded_46),
        "folded_from_bytes_130_ms": hundredths(burn_130),
        "direct_one_thread_130_ms": hundredths(one_130),
        "direct_130_ms": hundredths(par_130),
        "folded_from_bytes_46_ms": hundredths(burn_46),
        "direct_one_thread_46_ms": hundredths(one_46),
        "direct_46_ms": hundredths(par_46),
        "runs": runs,
    });
    if json {
        println!("{report}");
    } else {
        println!("median over {runs} runs: 130 patches {uniform:.2} ms, 60 patches {half:.2} ms, head only (130) {head:.2} ms");
        println!("image stream, batch norms as layers / folded: 130 patches {plain_130:.2} / {folded_130:.2} ms, 46 patches {plain_46:.2} / {folded_46:.2} ms");
        println!("image stream from bytes, folded (burn) / direct on one thread / direct on rayon's: 130 patches {burn_130:.2} / {one_130:.2} / {par_130:.2} ms, 46 patches {burn_46:.2} / {one_46:.2} / {par_46:.2} ms");
    }
    Ok(())
}
