//! Little helpers for the byte-level header: LEB128 varints and a bounds-checked reader.
//!
//! Both are the shared ones of [`mocap_core::bytes`]; the reader is wrapped only to report
//! failures as this crate's [`Error`] with the name of the field being read.

use mocap_core::bytes::{ByteReader, ReadError};

use crate::{Error, Result};

pub(crate) use mocap_core::bytes::write_varint;

/// Bounds-checked cursor over untrusted bytes.
pub(crate) struct Reader<'a>(ByteReader<'a>);

/// `e`, met while reading `what`, as this crate's error.
fn error(what: &'static str, e: ReadError) -> Error {
    match e {
        ReadError::Truncated { .. } => Error::Truncated(what),
        ReadError::VarintOverflow => Error::Malformed("varint overflows 64 bits"),
        ReadError::VarintOverlong => Error::Malformed("non-canonical varint"),
        ReadError::VarintTooLong => Error::Malformed("varint longer than 10 bytes"),
    }
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self(ByteReader::new(buf))
    }

    pub(crate) fn position(&self) -> usize {
        self.0.position()
    }

    pub(crate) fn remaining(&self) -> usize {
        self.0.remaining()
    }

    pub(crate) fn u8(&mut self, what: &'static str) -> Result<u8> {
        self.0.u8().map_err(|e| error(what, e))
    }

    pub(crate) fn bytes(&mut self, len: usize, what: &'static str) -> Result<&'a [u8]> {
        self.0.take(len).map_err(|e| error(what, e))
    }

    pub(crate) fn u32_le(&mut self, what: &'static str) -> Result<u32> {
        self.0.u32_le().map_err(|e| error(what, e))
    }

    /// Reads a canonical LEB128 varint; overlong encodings and values above `u64::MAX` are
    /// rejected so that every value has exactly one byte representation.
    pub(crate) fn varint(&mut self, what: &'static str) -> Result<u64> {
        self.0.varint().map_err(|e| error(what, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varint_round_trip_and_canonical() {
        for v in [
            0u64,
            1,
            127,
            128,
            300,
            16_383,
            16_384,
            u32::MAX as u64,
            u64::MAX,
        ] {
            let mut out = Vec::new();
            write_varint(&mut out, v);
            let mut r = Reader::new(&out);
            assert_eq!(r.varint("v").unwrap(), v);
            assert_eq!(r.remaining(), 0);
        }
        assert!(matches!(
            Reader::new(&[0x80, 0x00]).varint("v"),
            Err(Error::Malformed(_))
        ));
        assert!(matches!(
            Reader::new(&[0x80]).varint("v"),
            Err(Error::Truncated(_))
        ));
        let mut too_big = vec![0xff; 9];
        too_big.push(0x02);
        assert!(matches!(
            Reader::new(&too_big).varint("v"),
            Err(Error::Malformed(_))
        ));
    }
}
