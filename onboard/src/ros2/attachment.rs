//! The attachment rmw_zenoh puts on every published sample, and without which its subscribers drop
//! the sample: the publisher's sequence number (from 1), the source timestamp (ns since the Unix
//! epoch) and the publisher's 16-byte GID, in zenoh-ext serialization: two little-endian i64, then
//! the GID as a byte sequence (LEB128 length `0x10`, then the bytes). 33 bytes in all.

/// What an rmw_zenoh sample carries beside its payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence_number: i64,
    pub source_timestamp_ns: i64,
    pub gid: [u8; 16],
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AttachmentError {
    #[error("attachment of {0} bytes; rmw_zenoh's is 33")]
    Length(usize),
    #[error("attachment GID length byte {0:#04x}; rmw_zenoh's GID is 16 bytes (0x10)")]
    GidLength(u8),
}

impl Attachment {
    pub const LEN: usize = 33;

    pub fn encode(&self) -> [u8; Self::LEN] {
        let mut out = [0u8; Self::LEN];
        out[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        out[16] = 16;
        out[17..].copy_from_slice(&self.gid);
        out
    }

    /// Decode an attachment from the network: any length or GID prefix other than rmw_zenoh's is an
    /// error, never a panic.
    pub fn decode(bytes: &[u8]) -> Result<Self, AttachmentError> {
        let b: &[u8; Self::LEN] = bytes
            .try_into()
            .map_err(|_| AttachmentError::Length(bytes.len()))?;
        if b[16] != 16 {
            return Err(AttachmentError::GidLength(b[16]));
        }
        let (mut seq, mut ts, mut gid) = ([0u8; 8], [0u8; 8], [0u8; 16]);
        seq.copy_from_slice(&b[..8]);
        ts.copy_from_slice(&b[8..16]);
        gid.copy_from_slice(&b[17..]);
        Ok(Self {
            sequence_number: i64::from_le_bytes(seq),
            source_timestamp_ns: i64::from_le_bytes(ts),
            gid,
        })
    }
}

/// A publisher's GID as rmw_zenoh derives it: XXH3-128 of its liveliness key expression, the low
/// 64 bits then the high 64 bits, each little-endian (`liveliness_utils.cpp`, `Entity::Entity`).
/// ROS tools match a sample's GID with the graph's entity through it.
pub fn gid_of(liveliness_key: &str) -> [u8; 16] {
    let h = xxhash_rust::xxh3::xxh3_128(liveliness_key.as_bytes());
    let mut gid = [0u8; 16];
    gid[..8].copy_from_slice(&(h as u64).to_le_bytes());
    gid[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    gid
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    fn golden() -> Value {
        serde_json::from_str(include_str!("../../../fixtures/ros2/rmw_zenoh_golden.json"))
            .expect("rmw_zenoh_golden.json")
    }

    fn hex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
            .collect()
    }

    /// Bytes from eclipse-zenoh's own `zenoh.ext.z_serialize` (fixtures/ros2/make_rmw_zenoh_golden.py).
    #[test]
    fn attachments_match_zenoh_ext_serialization() {
        let g = golden();
        let cases = g["attachments"].as_array().expect("attachments");
        assert!(!cases.is_empty());
        for c in cases {
            let a = Attachment {
                sequence_number: c["seq"].as_i64().expect("seq"),
                source_timestamp_ns: c["source_timestamp_ns"].as_i64().expect("ts"),
                gid: hex(c["gid_hex"].as_str().expect("gid"))
                    .try_into()
                    .expect("16 bytes"),
            };
            let bytes = hex(c["bytes_hex"].as_str().expect("bytes"));
            assert_eq!(a.encode().to_vec(), bytes);
            assert_eq!(Attachment::decode(&bytes), Ok(a));
        }
    }

    /// GIDs from the `xxhash` package's XXH3-128, arranged as rmw_zenoh arranges them.
    #[test]
    fn gids_match_an_independent_xxh3() {
        for c in golden()["gids"].as_array().expect("gids") {
            let key = c["liveliness_key"].as_str().expect("key");
            assert_eq!(
                gid_of(key).to_vec(),
                hex(c["gid_hex"].as_str().expect("gid")),
                "{key}"
            );
        }
    }

    #[test]
    fn hostile_attachments_are_errors() {
        assert_eq!(Attachment::decode(&[]), Err(AttachmentError::Length(0)));
        assert_eq!(Attachment::decode(&[0; 34]), Err(AttachmentError::Length(34)));
        let mut b = [0u8; 33];
        b[16] = 0xff;
        assert_eq!(Attachment::decode(&b), Err(AttachmentError::GidLength(0xff)));
    }
}
