//! Weights the robot will execute are hashed (SHA-256 over the body's exact bytes) and signed
//! (ed25519 over that hash). Zenoh TLS authenticates the link; this authenticates the content.

use crate::messages::{SignedWeights, WeightsBody, COST_NET_ARCHITECTURE};
use ed25519_dalek::{Signature, Signer as _, SigningKey, Verifier, VerifyingKey};
use sha2::{Digest, Sha256};
use std::path::Path;
use thiserror::Error;

/// Why a robot refused a set of weights. It keeps its current model in every case.
#[derive(Debug, Error, PartialEq)]
pub enum WeightsRejection {
    #[error("body hash does not match its SHA-256")]
    HashMismatch,
    #[error("signed by key {0}, which is not in the trusted keys")]
    UntrustedKey(String),
    #[error("signature does not verify")]
    BadSignature,
    #[error("malformed weights: {0}")]
    Malformed(String),
    #[error("architecture `{got}`, this robot runs `{expected}`")]
    ArchitectureMismatch { got: String, expected: String },
    #[error("version {got} is not newer than the current {current}")]
    NotNewer { got: u64, current: u64 },
    #[error("tensor `{0}` has a non-finite value")]
    NonFinite(String),
    #[error("weights for fleet `{got}`, this side is in fleet `{expected}`")]
    WrongFleet { got: String, expected: String },
    #[error("weights for robot `{target}`, this is `{robot}`")]
    WrongTarget { target: String, robot: String },
    #[error("weights expired at {not_after_unix_ms} (unix ms), now is {now_unix_ms}")]
    Expired {
        not_after_unix_ms: u64,
        now_unix_ms: u64,
    },
}

/// What a receiver requires of authentic weights besides a known architecture and finite values.
/// `None` skips a check: offline tools read old weights of any fleet.
#[derive(Debug, Clone, Copy, Default)]
pub struct WeightsPolicy<'a> {
    pub fleet_id: Option<&'a str>,
    /// The receiving robot: weights targeted at another robot are refused.
    pub robot_id: Option<&'a str>,
    /// Versions at or below this are refused (the robot's high-water mark).
    pub floor: u64,
    pub now_unix_ms: Option<u64>,
}

impl<'a> WeightsPolicy<'a> {
    /// Signature, architecture and finiteness only: for evaluating weights offline.
    pub fn offline() -> Self {
        Self::default()
    }

    /// Everything a robot checks before it drives on weights.
    pub fn robot(fleet_id: &'a str, robot_id: &'a str, floor: u64) -> Self {
        Self {
            fleet_id: Some(fleet_id),
            robot_id: Some(robot_id),
            floor,
            now_unix_ms: Some(crate::wire::now_unix_ms()),
        }
    }
}

impl WeightsRejection {
    pub fn label(&self) -> &'static str {
        match self {
            WeightsRejection::HashMismatch => "hash_mismatch",
            WeightsRejection::UntrustedKey(_) => "untrusted_key",
            WeightsRejection::BadSignature => "bad_signature",
            WeightsRejection::Malformed(_) => "malformed",
            WeightsRejection::ArchitectureMismatch { .. } => "architecture_mismatch",
            WeightsRejection::NotNewer { .. } => "not_newer",
            WeightsRejection::NonFinite(_) => "non_finite",
            WeightsRejection::WrongFleet { .. } => "wrong_fleet",
            WeightsRejection::WrongTarget { .. } => "wrong_target",
            WeightsRejection::Expired { .. } => "expired",
        }
    }
}

#[derive(Debug, Error)]
pub enum KeyError {
    #[error("{file}: {reason}")]
    File { file: String, reason: String },
    #[error("key `{0}`: expected 64 hex digits")]
    Hex(String),
}

/// The trainer's signing key.
pub struct WeightsSigner {
    key: SigningKey,
}

impl WeightsSigner {
    pub fn generate() -> Self {
        Self {
            key: SigningKey::generate(&mut rand::rngs::OsRng),
        }
    }

    pub fn from_hex(hex_text: &str) -> Result<Self, KeyError> {
        let bytes: [u8; 32] = hex::decode(hex_text.trim())
            .ok()
            .and_then(|b| b.try_into().ok())
            .ok_or_else(|| KeyError::Hex("<secret>".into()))?;
        Ok(Self {
            key: SigningKey::from_bytes(&bytes),
        })
    }

    /// Read a key file: 64 hex digits (comment lines starting with `#` allowed).
    pub fn from_file(path: &Path) -> Result<Self, KeyError> {
        let text = std::fs::read_to_string(path).map_err(|e| KeyError::File {
            file: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let line = text
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap_or("");
        Self::from_hex(line).map_err(|_| KeyError::File {
            file: path.display().to_string(),
            reason: "expected 64 hex digits".into(),
        })
    }

    pub fn secret_hex(&self) -> String {
        hex::encode(self.key.to_bytes())
    }

    pub fn public_hex(&self) -> String {
        hex::encode(self.key.verifying_key().to_bytes())
    }

    /// Serialise, hash and sign a body.
    pub fn sign(&self, body: &WeightsBody) -> Result<SignedWeights, String> {
        let mut bytes = Vec::new();
        ciborium::into_writer(body, &mut bytes).map_err(|e| e.to_string())?;
        let digest = Sha256::digest(&bytes);
        let signature = self.key.sign(&digest);
        Ok(SignedWeights {
            body: bytes,
            sha256: digest.to_vec(),
            public_key: self.key.verifying_key().to_bytes().to_vec(),
            signature: signature.to_bytes().to_vec(),
        })
    }
}

/// Public keys whose signatures a robot accepts.
#[derive(Debug, Clone, Default)]
pub struct TrustedKeys {
    keys: Vec<VerifyingKey>,
}

/// The public half of the development signing key shipped in `fixtures/dev-secrets/dev-trainer.key`. Its
/// secret is public, so weights it signed prove nothing: trusting it is for development only.
pub const DEV_TRAINER_PUBLIC_KEY: &str = "3e5f7966fbb519c9eba207ce56aa48873d615b15737a8d27c698c8906726aab5";

impl TrustedKeys {
    /// Whether the development key (whose secret is in the repository) is among these.
    pub fn trusts_dev_key(&self) -> bool {
        self.keys
            .iter()
            .any(|k| hex::encode(k.to_bytes()) == DEV_TRAINER_PUBLIC_KEY)
    }

    pub fn from_hex<S: AsRef<str>>(keys: &[S]) -> Result<Self, KeyError> {
        let keys = keys
            .iter()
            .map(|k| {
                let k = k.as_ref();
                let bytes: [u8; 32] = hex::decode(k)
                    .ok()
                    .and_then(|b| b.try_into().ok())
                    .ok_or_else(|| KeyError::Hex(k.into()))?;
                VerifyingKey::from_bytes(&bytes).map_err(|_| KeyError::Hex(k.into()))
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { keys })
    }

    /// Check hash and signature, then decode the body. Never panics on hostile input.
    pub fn verify(&self, signed: &SignedWeights) -> Result<WeightsBody, WeightsRejection> {
        let digest = Sha256::digest(&signed.body);
        if signed.sha256.as_slice() != digest.as_slice() {
            return Err(WeightsRejection::HashMismatch);
        }
        let key_bytes: [u8; 32] = signed
            .public_key
            .as_slice()
            .try_into()
            .map_err(|_| WeightsRejection::Malformed("public key is not 32 bytes".into()))?;
        let key = self
            .keys
            .iter()
            .find(|k| k.to_bytes() == key_bytes)
            .ok_or_else(|| WeightsRejection::UntrustedKey(hex::encode(key_bytes)))?;
        let sig_bytes: [u8; 64] = signed
            .signature
            .as_slice()
            .try_into()
            .map_err(|_| WeightsRejection::Malformed("signature is not 64 bytes".into()))?;
        key.verify(&digest, &Signature::from_bytes(&sig_bytes))
            .map_err(|_| WeightsRejection::BadSignature)?;
        ciborium::from_reader(signed.body.as_slice()).map_err(|e| WeightsRejection::Malformed(e.to_string()))
    }
}

/// The checks after authentication: architecture, version, finiteness and tensor layout.
pub fn check_weights(body: &WeightsBody, policy: &WeightsPolicy) -> Result<(), WeightsRejection> {
    if body.architecture != COST_NET_ARCHITECTURE {
        return Err(WeightsRejection::ArchitectureMismatch {
            got: body.architecture.clone(),
            expected: COST_NET_ARCHITECTURE.into(),
        });
    }
    // Before the scope: the periodic query's repeat of the running version stays a quiet NotNewer.
    if body.version <= policy.floor {
        return Err(WeightsRejection::NotNewer {
            got: body.version,
            current: policy.floor,
        });
    }
    check_scope(body, policy)?;
    let scalars = body
        .label_scale
        .iter()
        .chain(&body.cost_weights)
        .chain(&body.velocity_scale)
        .chain([
            &body.calibration.c_low,
            &body.calibration.c_high,
            &body.novelty.radius,
            &body.novelty.full_ratio,
            &body.slip.window_s,
            &body.slip.min_travel_m,
            &body.slip.from,
            &body.slip.full,
        ]);
    if scalars.into_iter().any(|x| !x.is_finite()) {
        return Err(WeightsRejection::NonFinite(
            "label_scale / cost_weights / velocity_scale / calibration / novelty / slip".into(),
        ));
    }
    let slip = &body.slip;
    if slip.window_s < 0.0 || (slip.window_s > 0.0 && (slip.min_travel_m <= 0.0 || slip.full <= slip.from)) {
        return Err(WeightsRejection::Malformed(format!(
            "slip term: window_s {} (≥ 0), min_travel_m {} (> 0), from {} < full {} needed",
            slip.window_s, slip.min_travel_m, slip.from, slip.full
        )));
    }
    for t in &body.tensors {
        let values = t.values().map_err(WeightsRejection::Malformed)?;
        if values.iter().any(|v| !v.is_finite()) {
            return Err(WeightsRejection::NonFinite(t.name.clone()));
        }
    }
    Ok(())
}

/// Fleet, target and expiry.
fn check_scope(body: &WeightsBody, policy: &WeightsPolicy) -> Result<(), WeightsRejection> {
    if let Some(fleet) = policy.fleet_id.filter(|f| *f != body.fleet_id) {
        return Err(WeightsRejection::WrongFleet {
            got: body.fleet_id.clone(),
            expected: fleet.into(),
        });
    }
    if let (Some(target), Some(robot)) = (&body.target_robot, policy.robot_id) {
        if target != robot {
            return Err(WeightsRejection::WrongTarget {
                target: target.clone(),
                robot: robot.into(),
            });
        }
    }
    if let Some(now) = policy.now_unix_ms.filter(|&now| now > body.not_after_unix_ms) {
        return Err(WeightsRejection::Expired {
            not_after_unix_ms: body.not_after_unix_ms,
            now_unix_ms: now,
        });
    }
    Ok(())
}
