//! An exponential moving average of the network's parameters (Polyak averaging), for validation and
//! publication.
//!
//! Why: with Adam at a fixed learning rate the network wanders around the minimum. Measured on one
//! store, the online validation loss jumped by 0.1–0.15 between checks 25 steps apart while the
//! training loss moved by 0.01, and networks trained with different seeds ranked one speed bin at
//! 0.55–0.95. The average of the last ~1/(1 − decay) steps sits nearer the centre of that wander than
//! any one step does. Training itself goes on with the raw network: only what is validated, kept as
//! the best and published is the average.
//!
//! Every float tensor is averaged, BatchNorm running statistics included (as timm's `ModelEmaV2`
//! does): those are themselves running means, and the average's statistics then describe activations
//! of networks near the averaged one.

use terrapn_costnet::{tensors, CostNet};
use terrapn_protocol::NamedTensor;

/// Updates during which the decay ramps up as (1 + n) / (10 + n), so that the first steps, far from
/// any minimum, do not linger in the average (timm's warm-up).
fn warmed_decay(decay: f32, updates: u64) -> f32 {
    let n = updates as f32;
    decay.min((1.0 + n) / (10.0 + n))
}

#[derive(Debug, thiserror::Error)]
pub enum AverageError {
    #[error("weight average: {0}")]
    Tensors(#[from] tensors::TensorError),
    #[error("weight average: tensor {name} changed from {was} to {now} values")]
    Shape { name: String, was: usize, now: usize },
}

/// One averaged tensor: its name and shape as [`tensors::export`] gives them, and its values.
struct Averaged {
    name: String,
    shape: Vec<u32>,
    values: Vec<f32>,
}

pub struct WeightAverage {
    decay: f32,
    updates: u64,
    tensors: Vec<Averaged>,
}

impl WeightAverage {
    /// An average that starts at `net`. `decay` in [0, 1): 0 keeps only the latest network.
    pub fn start(net: &CostNet, decay: f32) -> Result<Self, AverageError> {
        let tensors = tensors::export(net)?
            .iter()
            .map(|t| {
                Ok(Averaged {
                    name: t.name.clone(),
                    shape: t.shape.clone(),
                    values: t.values().map_err(tensors::TensorError::Invalid)?,
                })
            })
            .collect::<Result<_, AverageError>>()?;
        Ok(Self {
            decay,
            updates: 0,
            tensors,
        })
    }

    /// An average resumed from a checkpoint: it already holds many steps, so it starts warm.
    pub fn resume(net: &CostNet, decay: f32) -> Result<Self, AverageError> {
        let mut average = Self::start(net, decay)?;
        average.updates = u64::MAX / 2;
        Ok(average)
    }

    pub fn decay(&self) -> f32 {
        self.decay
    }

    /// Fold the network after one more step into the average.
    pub fn update(&mut self, net: &CostNet) -> Result<(), AverageError> {
        let d = warmed_decay(self.decay, self.updates);
        let now = tensors::export(net)?;
        for (avg, t) in self.tensors.iter_mut().zip(&now) {
            let values = t.values().map_err(tensors::TensorError::Invalid)?;
            if t.name != avg.name || values.len() != avg.values.len() {
                return Err(AverageError::Shape {
                    name: avg.name.clone(),
                    was: avg.values.len(),
                    now: values.len(),
                });
            }
            for (a, x) in avg.values.iter_mut().zip(values) {
                *a = d * *a + (1.0 - d) * x;
            }
        }
        self.updates = self.updates.saturating_add(1);
        Ok(())
    }

    /// The averaged network, for inference on `device`.
    pub fn network(&self, device: &burn::prelude::Device) -> Result<CostNet, AverageError> {
        let named: Vec<NamedTensor> = self
            .tensors
            .iter()
            .map(|t| NamedTensor::from_values(&t.name, &t.shape, &t.values))
            .collect();
        Ok(tensors::import(CostNet::new(device), &named, device)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::prelude::*;

    fn first_values(net: &CostNet) -> Vec<f32> {
        tensors::export(net).expect("export")[0].values().expect("values")
    }

    /// The average after a known sequence of networks, against the recurrence worked by hand.
    #[test]
    fn the_average_follows_the_warmed_up_recurrence() {
        let dev = Device::flex();
        let nets: Vec<CostNet> = (0..4).map(|_| CostNet::new(&dev)).collect();
        let xs: Vec<f32> = nets.iter().map(|n| first_values(n)[0]).collect();
        let mut average = WeightAverage::start(&nets[0], 0.5).expect("start");
        for n in &nets[1..] {
            average.update(n).expect("update");
        }
        // Decays: min(0.5, 1/10) = 0.1, min(0.5, 2/11) = 2/11, min(0.5, 3/12) = 0.25.
        let a1 = 0.1 * xs[0] + 0.9 * xs[1];
        let a2 = (2.0 / 11.0) * a1 + (9.0 / 11.0) * xs[2];
        let a3 = 0.25 * a2 + 0.75 * xs[3];
        let got = first_values(&average.network(&dev).expect("network"))[0];
        assert!((got - a3).abs() < 1e-6, "{got} vs {a3}");
    }

    /// A warm average with decay d moves (1 − d) of the way towards a new network, in every tensor.
    #[test]
    fn a_warm_average_moves_one_minus_decay_of_the_way() {
        let dev = Device::flex();
        let (a, b) = (CostNet::new(&dev), CostNet::new(&dev));
        let mut average = WeightAverage::resume(&a, 0.9).expect("resume");
        average.update(&b).expect("update");
        let got = tensors::export(&average.network(&dev).expect("network")).expect("export");
        let (ta, tb) = (tensors::export(&a).expect("a"), tensors::export(&b).expect("b"));
        for ((g, x), y) in got.iter().zip(&ta).zip(&tb) {
            let (g, x, y) = (g.values().unwrap(), x.values().unwrap(), y.values().unwrap());
            for ((g, x), y) in g.iter().zip(&x).zip(&y) {
                let want = 0.9 * x + 0.1 * y;
                assert!((g - want).abs() < 1e-6, "{}: {g} vs {want}", ta[0].name);
            }
        }
    }
}
