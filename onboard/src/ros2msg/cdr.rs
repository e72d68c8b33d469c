//! CDR as ROS 2 puts it on the wire and in MCAP files: little-endian, a 4-byte encapsulation
//! header (`00 01 00 00`), every primitive aligned to its own size (at most 8) counted from the end
//! of that header, strings as a u32 length that counts a closing NUL, sequences as a u32 count.
//!
//! The reader never panics on hostile bytes: every read is bounds-checked, and a sequence whose
//! count cannot fit in what is left is refused before anything is allocated.

/// CDR little-endian, the only encapsulation ROS 2 writes.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    #[error("CDR: {0} bytes too short at offset {1}")]
    Truncated(usize, usize),
    #[error("CDR: encapsulation {0:02x?} is not little-endian CDR (00 01 00 00)")]
    Encapsulation([u8; 4]),
    #[error("CDR: a string is not NUL-terminated UTF-8")]
    BadString,
    #[error("CDR: a sequence of {count} elements cannot fit in the {left} bytes left")]
    SequenceTooLong { count: usize, left: usize },
    #[error("CDR: {0}")]
    Invalid(&'static str),
    /// A compressed image's payload that the image decoder refused (its reason).
    #[error("compressed image: {0}")]
    Image(String),
}

pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    pub fn new() -> Self {
        Self { buf: CDR_LE.to_vec() }
    }

    pub fn with_capacity(bytes: usize) -> Self {
        let mut buf = Vec::with_capacity(bytes + 4);
        buf.extend_from_slice(&CDR_LE);
        Self { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64s(&mut self, vs: &[f64]) {
        for &v in vs {
            self.f64(v);
        }
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    pub fn f32_seq(&mut self, vs: &[f32]) {
        self.u32(vs.len() as u32);
        for &v in vs {
            self.f32(v);
        }
    }
    pub fn bytes_seq(&mut self, data: &[u8]) {
        self.u32(data.len() as u32);
        self.buf.extend_from_slice(data);
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        let head: [u8; 4] = bytes
            .get(..4)
            .and_then(|h| h.try_into().ok())
            .ok_or(CdrError::Truncated(4, 0))?;
        if head != CDR_LE {
            return Err(CdrError::Encapsulation(head));
        }
        Ok(Self {
            data: &bytes[4..],
            pos: 0,
        })
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        let start = self.pos + (align - self.pos % align) % align;
        let end = start.checked_add(n).ok_or(CdrError::Invalid("length overflow"))?;
        let slice = self
            .data
            .get(start..end)
            .ok_or(CdrError::Truncated(end.saturating_sub(self.data.len()), start))?;
        self.pos = end;
        Ok(slice)
    }

    fn array<const N: usize>(&mut self, align: usize) -> Result<[u8; N], CdrError> {
        let s = self.take(N, align)?;
        let mut out = [0u8; N];
        out.copy_from_slice(s);
        Ok(out)
    }

    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1, 1)?[0])
    }
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.array::<4>(4)?))
    }
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.array::<4>(4)?))
    }
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        Ok(f32::from_le_bytes(self.array::<4>(4)?))
    }
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.array::<8>(8)?))
    }
    pub fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }

    /// A sequence's count, refused when `count × element_size` exceeds what is left (for a sequence
    /// of structures, `element_size` is the least bytes one can take).
    pub fn count(&mut self, element_size: usize) -> Result<usize, CdrError> {
        let count = self.u32()? as usize;
        let left = self.data.len().saturating_sub(self.pos);
        if count.saturating_mul(element_size) > left {
            return Err(CdrError::SequenceTooLong { count, left });
        }
        Ok(count)
    }

    pub fn string(&mut self) -> Result<String, CdrError> {
        let n = self.count(1)?;
        let bytes = self.take(n, 1)?;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_string)
                .map_err(|_| CdrError::BadString),
            _ => Err(CdrError::BadString),
        }
    }
    pub fn f32_seq(&mut self) -> Result<Vec<f32>, CdrError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.f32()).collect()
    }
    pub fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn bytes_seq(&mut self) -> Result<&'a [u8], CdrError> {
        let n = self.count(1)?;
        self.take(n, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_the_end_of_the_encapsulation_header() {
        let mut w = CdrWriter::new();
        w.u8(7);
        w.f64(1.0);
        let bytes = w.finish();
        // 4 header bytes, one u8, 7 bytes of padding, then the f64 at data offset 8.
        assert_eq!(bytes.len(), 4 + 8 + 8);
        assert_eq!(&bytes[5..12], &[0; 7]);
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(r.u8(), Ok(7));
        assert_eq!(r.f64(), Ok(1.0));
    }

    #[test]
    fn hostile_bytes_are_refused_not_panicked_on() {
        assert!(matches!(CdrReader::new(&[0, 1]), Err(CdrError::Truncated(..))));
        assert!(matches!(
            CdrReader::new(&[0, 0, 0, 0]),
            Err(CdrError::Encapsulation(_))
        ));
        // A sequence claiming 2^32 − 1 elements in 4 bytes.
        let mut bytes = CDR_LE.to_vec();
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut r = CdrReader::new(&bytes).expect("header");
        assert!(matches!(r.f32_seq(), Err(CdrError::SequenceTooLong { .. })));
        // A string without its NUL.
        let mut bytes = CDR_LE.to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(b"ab");
        assert_eq!(
            CdrReader::new(&bytes).expect("header").string(),
            Err(CdrError::BadString)
        );
        // Every prefix of a valid message fails cleanly.
        let mut w = CdrWriter::new();
        w.string("frame");
        w.f64(2.5);
        w.f32_seq(&[1.0, 2.0]);
        let full = w.finish();
        for end in 0..full.len() {
            let Ok(mut r) = CdrReader::new(&full[..end]) else {
                continue;
            };
            let read = r.string().and_then(|_| r.f64()).and_then(|_| r.f32_seq());
            assert!(read.is_err(), "prefix of {end} bytes decoded");
        }
    }
}
