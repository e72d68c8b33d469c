//! Everything the robot and the trainer must agree on.
//!
//! - [`wire`]: the envelope every payload travels in (magic, protocol version, kind, size limits) and
//!   panic-free decoding of untrusted bytes into typed errors.
//! - [`messages`]: samples, acks, weights, telemetry and heartbeats.
//! - [`signing`]: SHA-256 + ed25519 for weights the robot will execute.
//! - [`keys`]: the Zenoh key expressions, in one place.
//!
//! No neural network here: the cost network and weights files are `terrapn-costnet`.

pub mod examples;
pub mod keys;
pub mod messages;
pub mod samples_file;
#[cfg(feature = "zenoh")]
pub mod session;
pub mod signing;
pub mod wire;

pub use messages::*;
pub use signing::{check_weights, TrustedKeys, WeightsPolicy, WeightsRejection, WeightsSigner};
pub use wire::{
    decode, decode_as, encode, peek_header, DecodeError, Header, Kind, Message, PROTOCOL_VERSION,
};

#[cfg(test)]
mod tests;
