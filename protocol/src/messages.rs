//! The messages. Field order and types are part of the protocol: change them only with
//! [`crate::PROTOCOL_VERSION`].

use crate::keys::validate_robot_id;
use crate::wire::{Kind, Message};
use serde::{Deserialize, Serialize};

/// The cost network's architecture id: weights for any other architecture are refused.
pub const COST_NET_ARCHITECTURE: &str = "terrapn-costnet-v1";

/// Where d_error (the odometry error over the labels' window, m) sits in a label
/// λ = [σ_PC1, σ_PC2, d_error, θ_error]: the slip term and the trainer's quantile read it.
pub const D_ERROR: usize = 2;

/// One labelled training sample: what the robot saw, how it was moving, and what it then felt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Assigned when the sample is written to the robot's spool; starts at 1 and never repeats
    /// within the spool's epoch (`SampleBatch::epoch`).
    pub seq: u64,
    /// Robot clock (s) when the robot drove over the patch's ground: the moment the label was felt.
    /// The camera frame came up to `labels.toml: crossing_timeout_s` earlier (the split of held-out
    /// data goes by this time, so all views of one crossing share a side).
    pub t: f64,
    /// Patch side n (px).
    pub patch_size: u16,
    /// n×n RGB pixels, row-major.
    #[serde(with = "serde_bytes")]
    pub patch_rgb: Vec<u8>,
    /// n/2 (v, ω) pairs, oldest first, one per control period, centred on the moment the robot drove
    /// over the patch's ground: the 2×n/2 velocity input, and the speed the label was felt at.
    pub velocities: Vec<[f32; 2]>,
    /// λ = [σ_PC1, σ_PC2, d_error, θ_error].
    pub label: [f32; 4],
    /// Ground-truth surface name: diagnostics and evaluation only, never a training input.
    pub surface: Option<String>,
}

impl Sample {
    /// The speed the label was felt at: mean |v| of the velocity history (0 without one).
    pub fn speed(&self) -> f64 {
        if self.velocities.is_empty() {
            return 0.0;
        }
        self.velocities.iter().map(|v| f64::from(v[0].abs())).sum::<f64>() / self.velocities.len() as f64
    }

    /// The turn the label was felt in: mean |ω| of the velocity history (0 without one).
    pub fn mean_yaw_rate(&self) -> f64 {
        if self.velocities.is_empty() {
            return 0.0;
        }
        self.velocities.iter().map(|v| f64::from(v[1].abs())).sum::<f64>() / self.velocities.len() as f64
    }

    pub fn validate(&self) -> Result<(), String> {
        let n = usize::from(self.patch_size);
        if !(8..=512).contains(&n) {
            return Err(format!("patch size {n} outside [8, 512]"));
        }
        if self.patch_rgb.len() != n * n * 3 {
            return Err(format!(
                "seq {}: patch has {} bytes, expected {}",
                self.seq,
                self.patch_rgb.len(),
                n * n * 3
            ));
        }
        if self.velocities.len() != n / 2 {
            return Err(format!(
                "seq {}: {} velocity pairs, expected {}",
                self.seq,
                self.velocities.len(),
                n / 2
            ));
        }
        if !self.t.is_finite()
            || self
                .label
                .iter()
                .chain(self.velocities.iter().flatten())
                .any(|x| !x.is_finite())
        {
            return Err(format!("seq {}: non-finite time, label or velocity", self.seq));
        }
        if self.seq == 0 {
            return Err("seq 0 is reserved".into());
        }
        Ok(())
    }
}

/// Samples travel in batches: fewer, larger messages keep up with thousands of samples per second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleBatch {
    pub robot_id: String,
    /// The spool's epoch: random, nonzero, fixed for the life of one spool. Seqs are unique only
    /// within an epoch: a robot whose spool was lost, relocated or reset (or two robots sharing one
    /// id) starts again at seq 1 under a new epoch, which the trainer stores beside the old one.
    pub epoch: u64,
    /// Every seq below this has been acked or dropped by the robot's full spool: the trainer may
    /// stop waiting for it.
    pub floor_seq: u64,
    pub samples: Vec<Sample>,
}

impl Message for SampleBatch {
    const KIND: Kind = Kind::SampleBatch;
    fn validate(&self) -> Result<(), String> {
        validate_robot_id(&self.robot_id).map_err(|e| e.to_string())?;
        if self.epoch == 0 {
            return Err("epoch 0 is reserved".into());
        }
        if self.samples.len() > 1024 {
            return Err(format!(
                "{} samples in one batch (at most 1024)",
                self.samples.len()
            ));
        }
        self.samples.iter().try_for_each(Sample::validate)
    }
}

/// Trainer → robot: every seq of `epoch` up to and including `contiguous_seq` is stored (0: none
/// yet). A robot applies only acks of its own spool's epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleAck {
    pub robot_id: String,
    pub epoch: u64,
    pub contiguous_seq: u64,
}

impl Message for SampleAck {
    const KIND: Kind = Kind::SampleAck;
    fn validate(&self) -> Result<(), String> {
        validate_robot_id(&self.robot_id).map_err(|e| e.to_string())
    }
}

/// Training progress that produced a set of weights.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrainingMetrics {
    pub step: u64,
    pub train_loss: f32,
    pub val_loss: f32,
    pub samples: u64,
}

/// Maps c = sqrt(λ̃ᵀWλ̃) into [0, π/2]: c' = π/2 · s((c − c_low)/(c_high − c_low)), s the identity
/// between 0.05 and 0.95 with order-keeping tails beyond (`terrapn_costnet::model::soft_unit`; a
/// clamp to [0, 1] before 2026-12-18).
/// Calibrated once on training data and shipped with the weights: never normalised per frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostCalibration {
    pub c_low: f32,
    pub c_high: f32,
}

/// One tensor: name, shape, little-endian f32 values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedTensor {
    pub name: String,
    pub shape: Vec<u32>,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

impl NamedTensor {
    pub fn from_values(name: &str, shape: &[u32], values: &[f32]) -> Self {
        Self {
            name: name.into(),
            shape: shape.to_vec(),
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    /// The values, if the byte length agrees with the shape.
    pub fn values(&self) -> Result<Vec<f32>, String> {
        let count = self
            .shape
            .iter()
            .try_fold(1u64, |acc, &d| acc.checked_mul(u64::from(d)));
        match count {
            Some(c) if c.checked_mul(4) == Some(self.data.len() as u64) => Ok(self
                .data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()),
            _ => Err(format!(
                "tensor {}: {} bytes do not fit shape {:?}",
                self.name,
                self.data.len(),
                self.shape
            )),
        }
    }
}

/// Everything needed to reproduce a prediction. Hashed and signed as its exact CBOR bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeightsBody {
    pub architecture: String,
    pub version: u64,
    pub created_unix_ms: u64,
    /// The fleet these weights are for (`link.toml` `fleet_id` on both sides): a robot refuses
    /// another fleet's weights even when a key it trusts signed them.
    pub fleet_id: String,
    /// One robot these weights are for, or `None`: every robot of the fleet. Signed, so weights
    /// meant for one robot cannot be replayed to another.
    pub target_robot: Option<String>,
    /// Refused after this time (robot clock, unix ms): a captured message cannot be replayed to a
    /// robot that lost its high-water mark once the weights have expired.
    pub not_after_unix_ms: u64,
    pub metrics: TrainingMetrics,
    /// Per-component robust scale of λ: the network regresses λ / scale.
    pub label_scale: [f32; 4],
    /// Diagonal of W in c = sqrt(λ̃ᵀWλ̃).
    pub cost_weights: [f32; 4],
    pub calibration: CostCalibration,
    /// The velocity input is (v / velocity_scale[0], ω / velocity_scale[1]).
    pub velocity_scale: [f32; 2],
    pub novelty: NoveltyParams,
    /// Ground the robot cannot leave costs the most there is (`SlipCostParams`). Absent from
    /// weights made before 2026-12-23, which decode with the term off.
    #[serde(default)]
    pub slip: SlipCostParams,
    /// The network's parameters, named by module path with a `net.` prefix, plus the novelty
    /// model's `novelty.prototypes` [K, features].
    pub tensors: Vec<NamedTensor>,
}

/// Raises the cost of ground unlike anything trained on: with d the distance of a patch's image
/// features to the nearest training prototype and r = d / radius, the cost is at least
/// π/2 · clamp((r − 1) / (full_ratio − 1), 0, 1). radius 0 turns it off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoveltyParams {
    pub radius: f32,
    pub full_ratio: f32,
}

/// The no-progress term of the cost: ground where the wheels turn and the robot does not move on.
///
/// The paper's cost weighs the odometry error after the same compression as vibration, so a robot
/// sitting in mud (which barely vibrates) priced the mud below gravel it drove through. Slip is a
/// share of the commanded travel, so it needs no compression: with d_error the predicted (or
/// felt) Δd_lidar − Δd_odom over `window_s` and v̄ the mean |v| of the velocity history,
/// ρ = −d_error / max(v̄ · window_s, min_travel_m), and the cost is at least
/// π/2 · clamp((ρ − from) / (full − from), 0, 1). `window_s` 0 turns it off.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SlipCostParams {
    /// The labels' odometry interval (s): `labels.toml: odometry_window_s` of the robots.
    pub window_s: f32,
    /// Below this commanded travel over the window (m) slip is not judged: the robot's own
    /// `labels.toml: stuck_min_wheel_m`.
    pub min_travel_m: f32,
    /// Slip ratio where the term starts to cost.
    pub from: f32,
    /// Slip ratio where it reaches π/2.
    pub full: f32,
}

/// Weights as they travel and as they are stored in `.tpn` files: the body's bytes, their SHA-256,
/// and an ed25519 signature of that hash by the trainer's key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignedWeights {
    #[serde(with = "serde_bytes")]
    pub body: Vec<u8>,
    #[serde(with = "serde_bytes")]
    pub sha256: Vec<u8>,
    #[serde(with = "serde_bytes")]
    pub public_key: Vec<u8>,
    #[serde(with = "serde_bytes")]
    pub signature: Vec<u8>,
}

impl Message for SignedWeights {
    const KIND: Kind = Kind::Weights;
}

/// Per-cycle timings of the robot's control loop (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CycleTimings {
    pub perception_ms: f32,
    pub planning_ms: f32,
    pub total_ms: f32,
    /// Cycles that started more than one period late, since start.
    pub late_cycles: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    pub robot_id: String,
    pub t: f64,
    /// x, y, θ in the odometry frame.
    pub pose: [f64; 3],
    pub v: f64,
    pub omega: f64,
    /// Cost of the ground under the robot, in [0, π/2] (0 without a model).
    pub surface_cost: f32,
    pub model_version: u64,
    pub cycle: CycleTimings,
    pub spool_pending: u64,
    pub spool_dropped: u64,
}

impl Message for Telemetry {
    const KIND: Kind = Kind::Telemetry;
    fn validate(&self) -> Result<(), String> {
        validate_robot_id(&self.robot_id).map_err(|e| e.to_string())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    Robot,
    Trainer,
}

/// Liveliness: each side publishes one every second or so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Heartbeat {
    pub side: Side,
    pub id: String,
    pub uptime_s: f64,
    /// Latest weights version the sender has (trainer: published; robot: applied).
    pub weights_version: u64,
}

impl Message for Heartbeat {
    const KIND: Kind = Kind::Heartbeat;
}
