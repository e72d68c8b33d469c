//! The local samples file (`terrapn-onboard collect --samples-file`): one wire `SampleBatch` per
//! record, each prefixed by its length (u32 LE). The records are the bytes the link would send, so
//! every reader decodes them with the link's own checks.

use crate::wire::{decode, DecodeError};
use crate::SampleBatch;

/// What a samples file held: its good batches, the records that did not decode (byte offset and
/// why), and where a last record was cut short (a collection killed mid-write), if one was.
#[derive(Debug, Default)]
pub struct SamplesFile {
    pub batches: Vec<SampleBatch>,
    pub bad: Vec<(usize, DecodeError)>,
    pub truncated_at: Option<usize>,
}

/// Split a samples file into its records; a bad record is skipped (its length still says where the
/// next begins), a truncated one ends the file.
pub fn read_samples_file(bytes: &[u8]) -> SamplesFile {
    let mut out = SamplesFile::default();
    let mut at = 0usize;
    while at < bytes.len() {
        let Some(len) = bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        else {
            out.truncated_at = Some(at);
            break;
        };
        let Some(msg) = at.checked_add(4 + len).and_then(|end| bytes.get(at + 4..end)) else {
            out.truncated_at = Some(at);
            break;
        };
        match decode::<SampleBatch>(msg) {
            Ok((_, batch)) => out.batches.push(batch),
            Err(e) => out.bad.push((at, e)),
        }
        at += 4 + len;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::examples::sample_batch;
    use crate::wire::encode;

    fn record(bytes: &[u8]) -> Vec<u8> {
        let mut r = (bytes.len() as u32).to_le_bytes().to_vec();
        r.extend_from_slice(bytes);
        r
    }

    /// Two good records around a corrupt one, then half a record: both good batches come back in
    /// order, the corrupt one is reported at its offset, the cut one where it starts.
    #[test]
    fn good_records_survive_a_corrupt_one_and_a_cut_tail() {
        let (a, b) = (sample_batch("r1", 1, 2, 8), sample_batch("r1", 3, 1, 8));
        let mut file = record(&encode(&a).expect("a"));
        let corrupt_at = file.len();
        file.extend(record(&[0xff; 12]));
        file.extend(record(&encode(&b).expect("b")));
        let cut_at = file.len();
        let tail = record(&encode(&a).expect("a"));
        file.extend_from_slice(&tail[..tail.len() / 2]);
        let read = read_samples_file(&file);
        assert_eq!(read.batches, vec![a, b]);
        assert_eq!(
            read.bad.iter().map(|(at, _)| *at).collect::<Vec<_>>(),
            vec![corrupt_at]
        );
        assert_eq!(read.truncated_at, Some(cut_at));
        assert_eq!(read_samples_file(&file[..3]).truncated_at, Some(0));
    }
}
