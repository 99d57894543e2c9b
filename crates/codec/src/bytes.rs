//! Little-endian byte writer and bounds-checked reader for the container.

use crate::error::{Error, Result};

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
    /// Writes an f64 by its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Writes an unsigned LEB128 varint.
    pub fn varint(&mut self, mut v: u64) {
        loop {
            let b = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                self.buf.push(b);
                return;
            }
            self.buf.push(b | 0x80);
        }
    }
    /// Writes a varint length then the bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.varint(b.len() as u64);
        self.buf.extend_from_slice(b);
    }
}

/// Reads primitive values from a byte slice, never past its end.
#[derive(Debug, Clone)]
pub struct ByteReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> ByteReader<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        ByteReader { data, pos: 0 }
    }
    /// Current offset.
    pub fn pos(&self) -> usize {
        self.pos
    }
    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
    /// Takes `n` bytes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if n > self.remaining() {
            return Err(Error::Truncated(format!(
                "{what}: need {n} bytes at offset {}, {} left",
                self.pos,
                self.remaining()
            )));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    /// Reads one byte.
    pub fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.take(1, what)?[0])
    }
    /// Reads a little-endian u32.
    pub fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// Reads a little-endian u64.
    pub fn u64(&mut self, what: &str) -> Result<u64> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// Reads an f64 that must be finite.
    pub fn f64(&mut self, what: &str) -> Result<f64> {
        let v = f64::from_bits(self.u64(what)?);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::Malformed(format!("{what}: non-finite value")))
        }
    }
    /// Reads a canonical LEB128 varint of at most 64 bits.
    pub fn varint(&mut self, what: &str) -> Result<u64> {
        let mut v = 0u64;
        for i in 0..10 {
            let b = self.u8(what)?;
            let chunk = u64::from(b & 0x7f);
            if i == 9 && chunk > 1 {
                return Err(Error::Malformed(format!(
                    "{what}: varint overflows 64 bits"
                )));
            }
            v |= chunk << (7 * i);
            if b & 0x80 == 0 {
                if i > 0 && b == 0 {
                    return Err(Error::Malformed(format!("{what}: overlong varint")));
                }
                return Ok(v);
            }
        }
        Err(Error::Malformed(format!("{what}: varint too long")))
    }
    /// Reads a varint bounded by `limit`.
    pub fn bounded(&mut self, what: &'static str, limit: u64) -> Result<u64> {
        let v = self.varint(what)?;
        if v > limit {
            return Err(Error::LimitExceeded {
                what,
                limit,
                found: v,
            });
        }
        Ok(v)
    }
    /// Reads a length-prefixed byte string of at most `limit` bytes.
    pub fn bytes(&mut self, what: &'static str, limit: u64) -> Result<&'a [u8]> {
        let n = self.bounded(what, limit)?;
        let n = usize::try_from(n).map_err(|_| Error::Malformed(format!("{what}: length")))?;
        self.take(n, what)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_bounds() {
        let mut w = ByteWriter::default();
        w.u8(7);
        w.varint(0);
        w.varint(300);
        w.varint(u64::MAX);
        w.f64(-1.5);
        w.bytes(b"abc");
        let mut r = ByteReader::new(&w.buf);
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.varint("b").unwrap(), 0);
        assert_eq!(r.varint("c").unwrap(), 300);
        assert_eq!(r.varint("d").unwrap(), u64::MAX);
        assert_eq!(r.f64("e").unwrap(), -1.5);
        assert_eq!(r.bytes("f", 10).unwrap(), b"abc");
        assert!(matches!(r.u8("g"), Err(Error::Truncated(_))));
        let mut r = ByteReader::new(&[0x80, 0x00]);
        assert!(matches!(r.varint("h"), Err(Error::Malformed(_))));
        let mut r = ByteReader::new(&[5]);
        assert!(matches!(
            r.bounded("i", 4),
            Err(Error::LimitExceeded { .. })
        ));
    }
}
