//! `.tpn` weights files: one wire-encoded [`SignedWeights`] message, checked exactly as live weights
//! are (decode, signature, architecture, finiteness, a model that loads).

use crate::{CostModel, CostModelError};
use std::path::Path;
use terrapn_protocol::{
    check_weights, decode_as, DecodeError, SignedWeights, TrustedKeys, WeightsPolicy, WeightsRejection,
    PROTOCOL_VERSION,
};

#[derive(Debug, thiserror::Error)]
pub enum WeightsFileError {
    #[error("{file}: {error}")]
    Io { file: String, error: std::io::Error },
    #[error("{file}: not a weights file: {error}")]
    Decode { file: String, error: DecodeError },
    #[error("{file}: {error}")]
    Rejected { file: String, error: WeightsRejection },
    #[error("{file}: {error}")]
    Model { file: String, error: CostModelError },
}

/// Read, verify, check against `policy` and load a weights file into a ready cost model.
pub fn load(
    path: &Path,
    trusted: &TrustedKeys,
    policy: &WeightsPolicy,
) -> Result<CostModel, WeightsFileError> {
    let file = path.display().to_string();
    let bytes = terrapn_protocol::wire::read_message_file(path, terrapn_protocol::wire::Kind::Weights)
        .map_err(|error| WeightsFileError::Io {
            file: file.clone(),
            error,
        })?;
    let (_, signed) =
        decode_as::<SignedWeights>(&bytes, PROTOCOL_VERSION).map_err(|error| WeightsFileError::Decode {
            file: file.clone(),
            error,
        })?;
    let body = trusted
        .verify(&signed)
        .and_then(|body| check_weights(&body, policy).map(|_| body))
        .map_err(|error| WeightsFileError::Rejected {
            file: file.clone(),
            error,
        })?;
    CostModel::from_body(&body).map_err(|error| WeightsFileError::Model { file, error })
}
