//! Weights bodies whose networks run, for tests and benchmarks.

use terrapn_protocol::WeightsBody;

/// A weights body that runs: a freshly initialised [`crate::CostNet`] (seeded) with a
/// neutral label scale and calibration. What tests and benchmarks publish when they need weights the
/// robot will actually load.
pub fn costnet_body(version: u64, seed: u64) -> WeightsBody {
    use burn::prelude::Device;
    let device = Device::flex();
    device.seed(seed);
    let net = crate::CostNet::new(&device);
    WeightsBody {
        tensors: crate::tensors::export(&net).unwrap_or_default(),
        ..terrapn_protocol::examples::weights_body(version, 1)
    }
}
