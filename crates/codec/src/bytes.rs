//! Little-endian byte writer and bounds-checked reader for the container.
//!
//! Both are the shared ones of [`mocap_core::bytes`]; the reader is wrapped
//! only to name the field being read in this crate's [`Error`].

use mocap_core::bytes::ReadError;

use crate::error::{Error, Result};

pub use mocap_core::bytes::ByteWriter;

/// Reads primitive values from a byte slice, never past its end.
#[derive(Debug, Clone)]
pub struct ByteReader<'a>(mocap_core::bytes::ByteReader<'a>);

/// `e`, met while reading `what`, as this crate's error.
fn error(what: &str, e: ReadError) -> Error {
    match e {
        ReadError::Truncated { .. } => Error::Truncated(format!("{what}: {e}")),
        ReadError::VarintOverflow | ReadError::VarintOverlong | ReadError::VarintTooLong => {
            Error::malformed_at("bad field", format!("{what}: {e}"))
        }
    }
}

impl<'a> ByteReader<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        ByteReader(mocap_core::bytes::ByteReader::new(data))
    }
    /// Current offset.
    pub fn pos(&self) -> usize {
        self.0.position()
    }
    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.0.remaining()
    }
    /// Takes `n` bytes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        self.0.take(n).map_err(|e| error(what, e))
    }
    /// Reads one byte.
    pub fn u8(&mut self, what: &str) -> Result<u8> {
        self.0.u8().map_err(|e| error(what, e))
    }
    /// Reads a little-endian u32.
    pub fn u32(&mut self, what: &str) -> Result<u32> {
        self.0.u32_le().map_err(|e| error(what, e))
    }
    /// Reads a little-endian u64.
    pub fn u64(&mut self, what: &str) -> Result<u64> {
        self.0.u64_le().map_err(|e| error(what, e))
    }
    /// Reads an f64 that must be finite.
    pub fn f64(&mut self, what: &str) -> Result<f64> {
        let v = f64::from_bits(self.u64(what)?);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::malformed_at(
                "non-finite value",
                format!("{what}: non-finite value"),
            ))
        }
    }
    /// Reads a canonical LEB128 varint of at most 64 bits.
    pub fn varint(&mut self, what: &str) -> Result<u64> {
        self.0.varint().map_err(|e| error(what, e))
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
        let n = usize::try_from(n).map_err(|_| {
            Error::malformed_at("length does not fit memory", format!("{what}: length"))
        })?;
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
        assert!(matches!(r.varint("h"), Err(Error::Malformed { .. })));
        let mut r = ByteReader::new(&[5]);
        assert!(matches!(
            r.bounded("i", 4),
            Err(Error::LimitExceeded { .. })
        ));
    }

    #[test]
    fn messages_name_the_field() {
        let msg = |e: Error| match e {
            Error::Truncated(m) | Error::Malformed { detail: m, .. } => m,
            other => panic!("{other:?}"),
        };
        let mut r = ByteReader::new(&[1, 2]);
        r.u8("x").unwrap();
        assert_eq!(
            msg(r.u32("len").unwrap_err()),
            "len: need 4 bytes at offset 1, 1 left"
        );
        assert_eq!(
            msg(ByteReader::new(&[0x80, 0x00]).varint("v").unwrap_err()),
            "v: overlong varint"
        );
        let mut overflow = vec![0xff; 9];
        overflow.push(0x02);
        assert_eq!(
            msg(ByteReader::new(&overflow).varint("v").unwrap_err()),
            "v: varint overflows 64 bits"
        );
        let mut long = vec![0x80; 9];
        long.push(0x81);
        assert_eq!(
            msg(ByteReader::new(&long).varint("v").unwrap_err()),
            "v: varint too long"
        );
        let nan = f64::NAN.to_bits().to_le_bytes();
        assert_eq!(
            msg(ByteReader::new(&nan).f64("f").unwrap_err()),
            "f: non-finite value"
        );
    }
}
