//! The envelope every payload travels in, and panic-free decoding of untrusted bytes.
//!
//! Layout: a fixed 16-byte header, then one CBOR item.
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `TPN\0` |
//! | 4..6 | protocol version, u16 little-endian |
//! | 6 | message kind |
//! | 7 | reserved (0) |
//! | 8..16 | sender's wall clock at send time, unix ms, u64 little-endian (informational, unsigned) |
//!
//! The header is fixed-size binary so a peer with another protocol version is recognised before any
//! of its body is parsed. Each kind has a size limit checked before decoding; ciborium's decoder grows
//! buffers only as bytes actually arrive and limits nesting depth, so a hostile length prefix cannot
//! make it allocate or recurse without bound.

use serde::{de::DeserializeOwned, Serialize};
use thiserror::Error;

/// Bumped on any incompatible change to a message.
pub const PROTOCOL_VERSION: u16 = 3;
pub const MAGIC: [u8; 4] = *b"TPN\0";
pub const HEADER_LEN: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    SampleBatch = 1,
    SampleAck = 2,
    Weights = 3,
    Telemetry = 4,
    Heartbeat = 5,
}

impl Kind {
    pub fn from_byte(b: u8) -> Option<Kind> {
        Some(match b {
            1 => Kind::SampleBatch,
            2 => Kind::SampleAck,
            3 => Kind::Weights,
            4 => Kind::Telemetry,
            5 => Kind::Heartbeat,
            _ => return None,
        })
    }

    /// Largest accepted payload of this kind, header included.
    pub fn max_len(self) -> usize {
        match self {
            Kind::SampleBatch => 4 << 20,
            Kind::SampleAck => 1 << 10,
            Kind::Weights => 64 << 20,
            Kind::Telemetry => 16 << 10,
            Kind::Heartbeat => 4 << 10,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::SampleBatch => "sample batch",
            Kind::SampleAck => "sample ack",
            Kind::Weights => "weights",
            Kind::Telemetry => "telemetry",
            Kind::Heartbeat => "heartbeat",
        }
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A message type with its wire kind and its own semantic checks.
pub trait Message: Serialize + DeserializeOwned {
    const KIND: Kind;
    /// Rules serde cannot express (lengths that must agree, finite numbers, valid ids).
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub version: u16,
    pub kind: Kind,
    pub sent_unix_ms: u64,
}

#[derive(Debug, Error, PartialEq)]
pub enum DecodeError {
    #[error("payload of {len} bytes is shorter than the {HEADER_LEN}-byte header")]
    TooShort { len: usize },
    #[error("not a TerraPN payload (bad magic)")]
    BadMagic,
    #[error("peer speaks protocol version {got}, this side speaks {ours}: refusing its messages")]
    WrongVersion { got: u16, ours: u16 },
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    #[error("expected a {expected} message, got a {got}")]
    WrongKind { expected: Kind, got: Kind },
    #[error("{kind} payload of {len} bytes exceeds the limit of {max}")]
    Oversize { kind: Kind, len: usize, max: usize },
    #[error("malformed {kind}: {reason}")]
    Malformed { kind: Kind, reason: String },
    #[error("{kind} has {count} trailing bytes after its body")]
    TrailingBytes { kind: Kind, count: usize },
    #[error("invalid {kind}: {reason}")]
    Invalid { kind: Kind, reason: String },
}

impl DecodeError {
    /// A short stable label for counters.
    pub fn label(&self) -> &'static str {
        match self {
            DecodeError::TooShort { .. } => "too_short",
            DecodeError::BadMagic => "bad_magic",
            DecodeError::WrongVersion { .. } => "wrong_version",
            DecodeError::UnknownKind(_) => "unknown_kind",
            DecodeError::WrongKind { .. } => "wrong_kind",
            DecodeError::Oversize { .. } => "oversize",
            DecodeError::Malformed { .. } => "malformed",
            DecodeError::TrailingBytes { .. } => "trailing_bytes",
            DecodeError::Invalid { .. } => "invalid",
        }
    }
}

#[derive(Debug, Error)]
#[error("cannot encode {kind}: {reason}")]
pub struct EncodeError {
    pub kind: Kind,
    pub reason: String,
}

pub fn now_unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

/// Encode with the current protocol version.
pub fn encode<T: Message>(msg: &T) -> Result<Vec<u8>, EncodeError> {
    encode_with_version(msg, PROTOCOL_VERSION)
}

/// Encode claiming another protocol version (to test how peers refuse each other).
pub fn encode_with_version<T: Message>(msg: &T, version: u16) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.push(T::KIND as u8);
    out.push(0);
    out.extend_from_slice(&now_unix_ms().to_le_bytes());
    ciborium::into_writer(msg, &mut out).map_err(|e| EncodeError {
        kind: T::KIND,
        reason: e.to_string(),
    })?;
    if out.len() > T::KIND.max_len() {
        return Err(EncodeError {
            kind: T::KIND,
            reason: format!("{} bytes exceed the limit of {}", out.len(), T::KIND.max_len()),
        });
    }
    Ok(out)
}

/// Read and check the header only.
pub fn peek_header(bytes: &[u8]) -> Result<Header, DecodeError> {
    peek_header_as(bytes, PROTOCOL_VERSION)
}

/// [`peek_header`] for a side that speaks protocol version `ours`.
pub fn peek_header_as(bytes: &[u8], ours: u16) -> Result<Header, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::TooShort { len: bytes.len() });
    }
    if bytes[0..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != ours {
        return Err(DecodeError::WrongVersion { got: version, ours });
    }
    let kind = Kind::from_byte(bytes[6]).ok_or(DecodeError::UnknownKind(bytes[6]))?;
    let mut ms = [0u8; 8];
    ms.copy_from_slice(&bytes[8..16]);
    Ok(Header {
        version,
        kind,
        sent_unix_ms: u64::from_le_bytes(ms),
    })
}

/// Decode a message of type `T` from untrusted bytes. Never panics.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<(Header, T), DecodeError> {
    decode_as(bytes, PROTOCOL_VERSION)
}

/// [`decode`] for a side that speaks protocol version `ours`.
pub fn decode_as<T: Message>(bytes: &[u8], ours: u16) -> Result<(Header, T), DecodeError> {
    let header = peek_header_as(bytes, ours)?;
    if header.kind != T::KIND {
        return Err(DecodeError::WrongKind {
            expected: T::KIND,
            got: header.kind,
        });
    }
    let max = T::KIND.max_len();
    if bytes.len() > max {
        return Err(DecodeError::Oversize {
            kind: T::KIND,
            len: bytes.len(),
            max,
        });
    }
    let mut body = &bytes[HEADER_LEN..];
    let msg: T = ciborium::from_reader(&mut body).map_err(|e| DecodeError::Malformed {
        kind: T::KIND,
        reason: e.to_string(),
    })?;
    if !body.is_empty() {
        return Err(DecodeError::TrailingBytes {
            kind: T::KIND,
            count: body.len(),
        });
    }
    msg.validate().map_err(|reason| DecodeError::Invalid {
        kind: T::KIND,
        reason,
    })?;
    Ok((header, msg))
}

/// The largest message of any kind: what a Zenoh session may reassemble (its default is 1 GiB).
pub fn max_message_len() -> usize {
    [
        Kind::SampleBatch,
        Kind::SampleAck,
        Kind::Weights,
        Kind::Telemetry,
        Kind::Heartbeat,
    ]
    .into_iter()
    .map(Kind::max_len)
    .max()
    .unwrap_or(0)
}

/// Read a file holding one message of `kind`, refusing it (`InvalidData`) past the kind's limit
/// without reading further: a path such as `/dev/zero` or a huge file must not exhaust memory.
pub fn read_message_file(path: &std::path::Path, kind: Kind) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let max = kind.max_len();
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(max as u64 + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() > max {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the {max} bytes a {} message may have", kind.name()),
        ));
    }
    Ok(bytes)
}
