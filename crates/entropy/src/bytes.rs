//! Little helpers for the byte-level header: LEB128 varints and a bounds-checked reader.

use crate::{Error, Result};

/// Appends `value` as an unsigned LEB128 varint (7 bits per byte, low group first).
pub(crate) fn write_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8 & 0x7f) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// Bounds-checked cursor over untrusted bytes.
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    pub(crate) fn position(&self) -> usize {
        self.pos
    }

    pub(crate) fn remaining(&self) -> usize {
        self.buf.len().saturating_sub(self.pos)
    }

    pub(crate) fn u8(&mut self, what: &'static str) -> Result<u8> {
        let byte = *self.buf.get(self.pos).ok_or(Error::Truncated(what))?;
        self.pos += 1;
        Ok(byte)
    }

    pub(crate) fn bytes(&mut self, len: usize, what: &'static str) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(len).ok_or(Error::Truncated(what))?;
        let slice = self.buf.get(self.pos..end).ok_or(Error::Truncated(what))?;
        self.pos = end;
        Ok(slice)
    }

    pub(crate) fn u32_le(&mut self, what: &'static str) -> Result<u32> {
        let b = self.bytes(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Reads a canonical LEB128 varint; overlong encodings and values above `u64::MAX` are
    /// rejected so that every value has exactly one byte representation.
    pub(crate) fn varint(&mut self, what: &'static str) -> Result<u64> {
        let mut value: u64 = 0;
        for i in 0..10u32 {
            let byte = self.u8(what)?;
            let group = u64::from(byte & 0x7f);
            if i == 9 && group > 1 {
                return Err(Error::Malformed("varint overflows 64 bits"));
            }
            value |= group << (7 * i);
            if byte & 0x80 == 0 {
                if byte == 0 && i > 0 {
                    return Err(Error::Malformed("non-canonical varint"));
                }
                return Ok(value);
            }
        }
        Err(Error::Malformed("varint longer than 10 bytes"))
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
