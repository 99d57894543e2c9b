//! Little-endian byte writer, bounds-checked byte reader and LEB128 varints,
//! shared by every binary format of the project (container, stream packets,
//! entropy model headers).
//!
//! The reader never reads past its slice and reports what went wrong as a
//! [`ReadError`] without context; each format maps it into its own error
//! type, adding the name of the field being read.

use std::fmt;

/// Appends `value` as an unsigned LEB128 varint (7 bits per byte, low group
/// first, high bit set on every byte but the last). This is the canonical
/// encoding: the shortest one, the only one [`ByteReader::varint`] accepts.
pub fn write_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8 & 0x7f) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// Appends primitive values to a byte buffer.
#[derive(Debug, Default, Clone)]
pub struct ByteWriter {
    /// The bytes written so far.
    pub buf: Vec<u8>,
}

impl ByteWriter {
    /// Writes one byte.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// Writes a little-endian u32.
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a little-endian u64.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes an f64 by its bits (little-endian).
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Writes an unsigned LEB128 varint (see [`write_varint`]).
    pub fn varint(&mut self, v: u64) {
        write_varint(&mut self.buf, v);
    }
    /// Writes a varint length then the bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.varint(b.len() as u64);
        self.buf.extend_from_slice(b);
    }
}

/// Why a [`ByteReader`] read failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadError {
    /// Fewer bytes are left than the read needs.
    Truncated {
        /// Bytes the read needs.
        need: usize,
        /// Offset at which the read started.
        offset: usize,
        /// Bytes left from that offset.
        left: usize,
    },
    /// The tenth byte of a varint carries bits beyond the 64th.
    VarintOverflow,
    /// A varint ends in a zero group: a shorter encoding of the same value
    /// exists, so the bytes are not canonical.
    VarintOverlong,
    /// A varint continues past ten bytes.
    VarintTooLong,
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ReadError::Truncated { need, offset, left } => {
                write!(f, "need {need} bytes at offset {offset}, {left} left")
            }
            ReadError::VarintOverflow => f.write_str("varint overflows 64 bits"),
            ReadError::VarintOverlong => f.write_str("overlong varint"),
            ReadError::VarintTooLong => f.write_str("varint too long"),
        }
    }
}

impl std::error::Error for ReadError {}

/// Reads primitive values from a byte slice, never past its end. A failed
/// read does not move the cursor, except a varint, which stops at the byte
/// found wrong.
#[derive(Debug, Clone)]
pub struct ByteReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> ByteReader<'a> {
    /// A reader at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        ByteReader { data, pos: 0 }
    }
    /// Current offset from the start of the slice.
    pub fn position(&self) -> usize {
        self.pos
    }
    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
    /// Takes the next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], ReadError> {
        if n > self.remaining() {
            return Err(ReadError::Truncated {
                need: n,
                offset: self.pos,
                left: self.remaining(),
            });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    /// Reads one byte.
    pub fn u8(&mut self) -> Result<u8, ReadError> {
        Ok(self.take(1)?[0])
    }
    /// Reads a little-endian u32.
    pub fn u32_le(&mut self) -> Result<u32, ReadError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// Reads a little-endian u64.
    pub fn u64_le(&mut self) -> Result<u64, ReadError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// Reads a canonical LEB128 varint of at most 64 bits. Overlong
    /// encodings and values above `u64::MAX` are rejected, so every value
    /// has exactly one byte representation.
    pub fn varint(&mut self) -> Result<u64, ReadError> {
        let mut v = 0u64;
        for i in 0..10 {
            let b = self.u8()?;
            let chunk = u64::from(b & 0x7f);
            if i == 9 && chunk > 1 {
                return Err(ReadError::VarintOverflow);
            }
            v |= chunk << (7 * i);
            if b & 0x80 == 0 {
                if i > 0 && b == 0 {
                    return Err(ReadError::VarintOverlong);
                }
                return Ok(v);
            }
        }
        Err(ReadError::VarintTooLong)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VALUES: [u64; 12] = [
        0,
        1,
        127,
        128,
        300,
        16_383,
        16_384,
        u32::MAX as u64,
        1 << 56,
        (1 << 63) - 1,
        1 << 63,
        u64::MAX,
    ];

    #[test]
    fn varint_round_trip_is_shortest() {
        for v in VALUES {
            let mut out = Vec::new();
            write_varint(&mut out, v);
            let bits = 64 - v.leading_zeros() as usize;
            assert_eq!(out.len(), bits.div_ceil(7).max(1), "{v}");
            let mut r = ByteReader::new(&out);
            assert_eq!(r.varint(), Ok(v));
            assert_eq!(r.remaining(), 0);
        }
    }

    #[test]
    fn writer_varint_is_write_varint() {
        for v in VALUES {
            let mut w = ByteWriter::default();
            w.varint(v);
            let mut out = Vec::new();
            write_varint(&mut out, v);
            assert_eq!(w.buf, out);
        }
        // The other common formulation of the loop (emit, then test for the
        // end) writes the same bytes.
        for v in VALUES.into_iter().chain((0..4096).map(|i| i * 0x0123_4567)) {
            let (mut rest, mut other) = (v, Vec::new());
            loop {
                let b = (rest & 0x7f) as u8;
                rest >>= 7;
                if rest == 0 {
                    other.push(b);
                    break;
                }
                other.push(b | 0x80);
            }
            let mut out = Vec::new();
            write_varint(&mut out, v);
            assert_eq!(out, other, "{v}");
        }
        let mut w = ByteWriter::default();
        w.varint(300);
        assert_eq!(w.buf, [0xac, 0x02]);
    }

    #[test]
    fn varint_rejects_non_canonical_and_oversized() {
        assert_eq!(
            ByteReader::new(&[0x80, 0x00]).varint(),
            Err(ReadError::VarintOverlong)
        );
        let mut overflow = vec![0xff; 9];
        overflow.push(0x02);
        assert_eq!(
            ByteReader::new(&overflow).varint(),
            Err(ReadError::VarintOverflow)
        );
        let mut long = vec![0x80; 9];
        long.push(0x81);
        long.push(0x00);
        assert_eq!(
            ByteReader::new(&long).varint(),
            Err(ReadError::VarintTooLong)
        );
        assert_eq!(
            ByteReader::new(&[0x80]).varint(),
            Err(ReadError::Truncated {
                need: 1,
                offset: 1,
                left: 0
            })
        );
    }

    #[test]
    fn fixed_width_round_trip_and_bounds() {
        let mut w = ByteWriter::default();
        w.u8(7);
        w.u32(0xdead_beef);
        w.u64(u64::MAX - 1);
        w.f64(-1.5);
        w.bytes(b"abc");
        assert_eq!(w.buf.len(), 1 + 4 + 8 + 8 + 1 + 3);
        let mut r = ByteReader::new(&w.buf);
        assert_eq!(r.u8(), Ok(7));
        assert_eq!(r.u32_le(), Ok(0xdead_beef));
        assert_eq!(r.u64_le(), Ok(u64::MAX - 1));
        assert_eq!(r.u64_le().map(f64::from_bits), Ok(-1.5));
        assert_eq!(r.varint(), Ok(3));
        assert_eq!(r.position(), 22);
        let err = r.take(4).unwrap_err();
        assert_eq!(
            err,
            ReadError::Truncated {
                need: 4,
                offset: 22,
                left: 3
            }
        );
        assert_eq!(err.to_string(), "need 4 bytes at offset 22, 3 left");
        // A failed fixed-width read leaves the cursor where it was.
        assert_eq!(r.position(), 22);
        assert_eq!(r.take(3), Ok(&b"abc"[..]));
        assert_eq!(r.remaining(), 0);
        assert!(r.u8().is_err());
        assert!(ByteReader::new(&[]).take(usize::MAX).is_err());
    }
}
