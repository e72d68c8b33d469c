//! Example messages with realistic sizes, shared by tests, fuzzing and benchmarks.

use crate::messages::*;

/// The fleet of the example weights (which never expire).
pub const EXAMPLE_FLEET: &str = "example";

/// The epoch of the example batches.
pub const EXAMPLE_EPOCH: u64 = 0x5eed_0001;

/// A batch of `count` samples with n×n patches, seqs starting at `first_seq`, epoch
/// [`EXAMPLE_EPOCH`].
pub fn sample_batch(robot: &str, first_seq: u64, count: usize, n: u16) -> SampleBatch {
    let samples = (0..count as u64)
        .map(|i| {
            let seq = first_seq + i;
            let pixels = usize::from(n) * usize::from(n) * 3;
            Sample {
                seq,
                t: seq as f64 * 0.1,
                patch_size: n,
                patch_rgb: (0..pixels)
                    .map(|k| ((k as u64 * 31 + seq * 7) % 251) as u8)
                    .collect(),
                velocities: (0..n / 2).map(|k| [0.3 + f32::from(k) * 0.001, -0.1]).collect(),
                label: [0.5, 0.1, -0.01, 0.002],
                surface: Some("grass".into()),
            }
        })
        .collect();
    SampleBatch {
        robot_id: robot.into(),
        epoch: EXAMPLE_EPOCH,
        floor_seq: first_seq,
        samples,
    }
}

/// A weights body of the right architecture with `params` parameters in two tensors.
pub fn weights_body(version: u64, params: usize) -> WeightsBody {
    let half = (params / 2).max(1);
    let a: Vec<f32> = (0..half).map(|i| (i as f32 * 0.37).sin() * 0.1).collect();
    let b: Vec<f32> = (0..params.saturating_sub(half).max(1))
        .map(|i| (i as f32 * 0.11).cos() * 0.1)
        .collect();
    WeightsBody {
        architecture: COST_NET_ARCHITECTURE.into(),
        version,
        created_unix_ms: 1_700_000_000_000 + version,
        fleet_id: EXAMPLE_FLEET.into(),
        target_robot: None,
        not_after_unix_ms: u64::MAX,
        metrics: TrainingMetrics {
            step: version * 100,
            train_loss: 0.1,
            val_loss: 0.12,
            samples: 1000,
        },
        label_scale: [1.0, 0.5, 0.05, 0.02],
        cost_weights: [1.0, 1.0, 1.0, 1.0],
        calibration: CostCalibration {
            c_low: 0.1,
            c_high: 3.0,
        },
        velocity_scale: [1.0, 1.0],
        novelty: NoveltyParams {
            radius: 0.0,
            full_ratio: 2.0,
        },
        slip: SlipCostParams::default(),
        tensors: vec![
            NamedTensor::from_values("a", &[a.len() as u32], &a),
            NamedTensor::from_values("b", &[b.len() as u32], &b),
        ],
    }
}
