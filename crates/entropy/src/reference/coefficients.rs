//! Signed-integer coefficient streams: zero runs and nonzero values as entropy-coded tokens
//! with raw extra bits.

use crate::bytes::Reader;
use crate::model::{
    coder_exhausted, pop_raw, push_raw, read_count_table, read_payload, write_count_table,
    write_payload, Ans, CodingModel,
};
use crate::tokens::{uint_extra_bits, uint_join, uint_split, MAG_TOKENS};
use crate::{Error, Limits, Result, StreamKind};

use super::{
    counts_to_store, read_stream_header, write_stream_header, RUN_ALPHABET, RUN_CONTINUES,
    VALUE_ALPHABET,
};

/// One coded token with its raw extra bits.
#[derive(Debug, Clone, Copy)]
struct Item {
    /// True for a run-length token, false for a value token.
    run: bool,
    token: u8,
    bits: u8,
    extra: u32,
}

impl Item {
    fn new(run: bool, base: u32, v: u32) -> Self {
        let (t, bits, extra) = uint_split(v);
        Self {
            run,
            // base + t < VALUE_ALPHABET (140) and bits <= 30.
            token: (base + t) as u8,
            bits: bits as u8,
            extra,
        }
    }
}

/// Encoder for one stream of `i32` coefficients; push values from any number of segments,
/// then [`finish`](Self::finish) once.
///
/// The stream alternates zero-run lengths and nonzero values, each coded as a token from its
/// own model (built from the data and stored in the header) plus raw extra bits in the same
/// ANS payload.
///
/// Reference code (feature `reference-coders`): the codec codes its coefficients on context
/// channels of a mixed stream ([`MixedEncoder::push_coeffs_ctx`](crate::MixedEncoder::push_coeffs_ctx)).
///
/// ```
/// use mocap_entropy::{CoefficientDecoder, CoefficientEncoder, Limits};
///
/// # fn main() -> mocap_entropy::Result<()> {
/// // One coefficient stream for all residuals.
/// let mut coeffs = CoefficientEncoder::new();
/// coeffs.extend_from_slice(&[0, 0, 0, 5, -1, 0, i32::MIN, i32::MAX])?;
/// coeffs.push_zeros(1_000_000)?;
/// let coeff_bytes = coeffs.finish()?;
///
/// let mut dec = CoefficientDecoder::new(&coeff_bytes, &Limits::default())?;
/// let mut values = Vec::new();
/// dec.decode_n(8, &mut values)?;
/// assert_eq!(values, [0, 0, 0, 5, -1, 0, i32::MIN, i32::MAX]);
/// values.clear();
/// dec.decode_n(1_000_000, &mut values)?;
/// assert!(values.iter().all(|&v| v == 0));
/// dec.finish()?;
/// assert!(coeff_bytes.len() < 64);
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone)]
pub struct CoefficientEncoder {
    items: Vec<Item>,
    run_counts: Vec<u64>,
    value_counts: Vec<u64>,
    run: u64,
    len: u64,
}

impl Default for CoefficientEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl CoefficientEncoder {
    /// Creates an empty encoder.
    pub fn new() -> Self {
        Self {
            items: Vec::new(),
            run_counts: vec![0; RUN_ALPHABET as usize],
            value_counts: vec![0; VALUE_ALPHABET as usize],
            run: 0,
            len: 0,
        }
    }

    /// Number of values pushed so far.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// True if nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn grow(&mut self, n: u64) -> Result<()> {
        self.len = self.len.checked_add(n).ok_or(Error::LimitExceeded {
            what: "symbol count",
            value: u64::MAX,
            limit: u64::MAX,
        })?;
        Ok(())
    }

    fn emit(&mut self, item: Item) {
        let counts = if item.run {
            &mut self.run_counts
        } else {
            &mut self.value_counts
        };
        if let Some(c) = counts.get_mut(usize::from(item.token)) {
            *c += 1;
        }
        self.items.push(item);
    }

    /// Emits the pending zero run. Before a value the run is always written (possibly 0);
    /// at the end of the stream only a nonzero remainder is.
    fn flush_run(&mut self, before_value: bool) {
        while self.run >= u64::from(RUN_CONTINUES) {
            self.emit(Item::new(true, 0, RUN_CONTINUES));
            self.run -= u64::from(RUN_CONTINUES);
        }
        if before_value || self.run > 0 {
            // run < RUN_CONTINUES here.
            self.emit(Item::new(true, 0, self.run as u32));
        }
        self.run = 0;
    }

    /// Appends one value. Fails only if the total count would overflow `u64`.
    pub fn push(&mut self, value: i32) -> Result<()> {
        self.grow(1)?;
        if value == 0 {
            self.run += 1;
        } else {
            self.flush_run(true);
            let magnitude_minus_one = value.unsigned_abs() - 1;
            let base = if value > 0 { 0 } else { MAG_TOKENS };
            self.emit(Item::new(false, base, magnitude_minus_one));
        }
        Ok(())
    }

    /// Appends `n` zeros without materializing them.
    pub fn push_zeros(&mut self, n: u64) -> Result<()> {
        self.grow(n)?;
        self.run += n;
        Ok(())
    }

    /// Appends every value of `values`.
    pub fn extend_from_slice(&mut self, values: &[i32]) -> Result<()> {
        values.iter().try_for_each(|&v| self.push(v))
    }

    /// Encodes the stream and returns its bytes.
    pub fn finish(self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        self.finish_into(&mut out)?;
        Ok(out)
    }

    /// Encodes the stream and appends its bytes to `out`.
    pub fn finish_into(mut self, out: &mut Vec<u8>) -> Result<()> {
        self.flush_run(false);
        write_stream_header(out, StreamKind::Coefficients, self.len);
        if self.len == 0 {
            return Ok(());
        }
        let run_total: u64 = self.run_counts.iter().sum();
        let value_total: u64 = self.value_counts.iter().sum();
        let run_stored = counts_to_store(&self.run_counts, run_total)?;
        write_count_table(out, &run_stored);
        let run_model = CodingModel::from_counts(&run_stored)?;
        let value_model = if value_total > 0 {
            let stored = counts_to_store(&self.value_counts, value_total)?;
            write_count_table(out, &stored);
            Some(CodingModel::from_counts(&stored)?)
        } else {
            write_count_table::<u64>(out, &[]);
            None
        };
        let mut coder = Ans::new();
        // Reverse order, and within an item the extra bits before the token, so the decoder
        // pops token, then extra bits, in stream order.
        for item in self.items.iter().rev() {
            push_raw(&mut coder, item.extra, u32::from(item.bits))?;
            let model = if item.run {
                Some(&run_model)
            } else {
                value_model.as_ref()
            };
            model
                .ok_or(Error::Coder("value without a value model"))?
                .encode(&mut coder, u32::from(item.token))?;
        }
        write_payload(out, coder)
    }
}

/// Pull-style decoder for a coefficient stream.
#[derive(Debug, Clone)]
pub struct CoefficientDecoder {
    run_model: Option<CodingModel>,
    value_model: Option<CodingModel>,
    coder: Ans,
    remaining: u64,
    total: u64,
    pending_zeros: u64,
    expect_value: bool,
    encoded_len: usize,
}

impl CoefficientDecoder {
    /// Opens a coefficient stream at the start of `bytes` (which may continue past it).
    pub fn new(bytes: &[u8], limits: &Limits) -> Result<Self> {
        let mut r = Reader::new(bytes);
        let n = read_stream_header(&mut r, StreamKind::Coefficients, limits)?;
        let mut run_model = None;
        let mut value_model = None;
        let coder = if n == 0 {
            Ans::new()
        } else {
            let counts = read_count_table(&mut r, RUN_ALPHABET as usize, false)?;
            run_model = Some(CodingModel::from_counts(&counts)?);
            let counts = read_count_table(&mut r, VALUE_ALPHABET as usize, true)?;
            if counts.iter().any(|&c| c > 0) {
                value_model = Some(CodingModel::from_counts(&counts)?);
            }
            read_payload(&mut r, limits)?
        };
        Ok(Self {
            run_model,
            value_model,
            coder,
            remaining: n,
            total: n,
            pending_zeros: 0,
            expect_value: false,
            encoded_len: r.position(),
        })
    }

    /// Total number of values in the stream.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// True if the stream holds no values.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Number of values not yet decoded.
    pub fn remaining(&self) -> u64 {
        self.remaining
    }

    /// Number of bytes the stream occupies at the start of the input.
    pub fn encoded_len(&self) -> usize {
        self.encoded_len
    }

    fn read_uint(&mut self, run: bool) -> Result<(u32, bool)> {
        let model = if run {
            self.run_model.as_ref()
        } else {
            self.value_model.as_ref()
        };
        let model = model.ok_or(Error::Malformed("token kind has no model"))?;
        let token = model.decode(&mut self.coder)?;
        let (t, negative) = if run || token < MAG_TOKENS {
            (token, false)
        } else {
            (token - MAG_TOKENS, true)
        };
        let extra = pop_raw(&mut self.coder, uint_extra_bits(t))?;
        let v = uint_join(t, extra).ok_or(Error::Malformed("token out of range"))?;
        Ok((v, negative))
    }

    /// Produces the next value when `remaining > 0` and no zeros are pending: reads a run
    /// (returning its first zero) or the value that follows a run.
    fn step(&mut self) -> Result<i32> {
        // At most two rounds: a zero-length run is followed by its value.
        loop {
            if self.expect_value {
                let (v, negative) = self.read_uint(false)?;
                let magnitude = i64::from(v) + 1;
                let value = if negative { -magnitude } else { magnitude };
                let value =
                    i32::try_from(value).map_err(|_| Error::Malformed("value outside i32"))?;
                self.expect_value = false;
                self.remaining -= 1;
                return Ok(value);
            }
            let (r, _) = self.read_uint(true)?;
            let r64 = u64::from(r);
            if r64 > self.remaining {
                return Err(Error::Malformed("zero run longer than the stream"));
            }
            self.expect_value = r != RUN_CONTINUES;
            if r64 > 0 {
                self.pending_zeros = r64 - 1;
                self.remaining -= 1;
                return Ok(0);
            }
        }
    }

    /// Decodes the next value, or returns `Ok(None)` once all values were read.
    pub fn next_symbol(&mut self) -> Result<Option<i32>> {
        if self.remaining == 0 {
            return Ok(None);
        }
        if self.pending_zeros > 0 {
            self.pending_zeros -= 1;
            self.remaining -= 1;
            return Ok(Some(0));
        }
        self.step().map(Some)
    }

    fn check_available(&self, n: usize) -> Result<()> {
        if n as u64 > self.remaining {
            return Err(Error::EndOfStream {
                requested: n as u64,
                remaining: self.remaining,
            });
        }
        Ok(())
    }

    /// Decodes `n` values and appends them to `out`; fails with [`Error::EndOfStream`]
    /// (decoding nothing) if fewer than `n` remain. Zero runs are written in bulk.
    ///
    /// On a decoding error `out` may hold part of the requested values.
    pub fn decode_n(&mut self, n: usize, out: &mut Vec<i32>) -> Result<()> {
        self.check_available(n)?;
        out.reserve(n);
        let mut left = n;
        while left > 0 {
            if self.pending_zeros > 0 {
                // `left` fits usize, so the minimum does too.
                let k = self.pending_zeros.min(left as u64) as usize;
                out.resize(out.len() + k, 0);
                self.pending_zeros -= k as u64;
                self.remaining -= k as u64;
                left -= k;
            } else {
                out.push(self.step()?);
                left -= 1;
            }
        }
        Ok(())
    }

    /// Fills `out` with the next `out.len()` values; fails with [`Error::EndOfStream`]
    /// (decoding nothing) if fewer remain.
    pub fn decode_into(&mut self, out: &mut [i32]) -> Result<()> {
        self.check_available(out.len())?;
        let mut filled = 0;
        while filled < out.len() {
            if self.pending_zeros > 0 {
                let k = self.pending_zeros.min((out.len() - filled) as u64) as usize;
                if let Some(zeros) = out.get_mut(filled..filled + k) {
                    zeros.fill(0);
                }
                self.pending_zeros -= k as u64;
                self.remaining -= k as u64;
                filled += k;
            } else {
                let v = self.step()?;
                if let Some(slot) = out.get_mut(filled) {
                    *slot = v;
                }
                filled += 1;
            }
        }
        Ok(())
    }

    /// Checks that every value was read and the payload was consumed exactly; returns
    /// [`encoded_len`](Self::encoded_len).
    pub fn finish(self) -> Result<usize> {
        if self.remaining > 0 {
            return Err(Error::Incomplete {
                remaining: self.remaining,
            });
        }
        if !coder_exhausted(&self.coder) {
            return Err(Error::Malformed("entropy payload has data left over"));
        }
        Ok(self.encoded_len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Limits;

    #[test]
    fn runs_longer_than_u32_are_split() {
        let limits = Limits {
            max_symbols: u64::MAX,
            ..Limits::default()
        };
        let max = u64::from(RUN_CONTINUES);
        for (before, trailing) in [
            (max, 0),
            (max - 1, max),
            (2 * max + 5, 3 << 32),
            (0, 2 * max),
            (1 << 40, 1),
        ] {
            let mut enc = CoefficientEncoder::new();
            enc.push_zeros(before).unwrap();
            enc.push(-9).unwrap();
            enc.push_zeros(trailing).unwrap();
            let bytes = enc.finish().unwrap();
            let mut dec = CoefficientDecoder::new(&bytes, &limits).unwrap();
            assert_eq!(dec.len(), before + 1 + trailing);
            // Skip pending zeros through the internal counter: materializing billions of
            // zeros would be slow.
            let mut zeros = 0u64;
            let mut seen_value = false;
            while let Some(v) = dec.next_symbol().unwrap() {
                if v == 0 {
                    zeros += 1 + dec.pending_zeros;
                    dec.remaining -= dec.pending_zeros;
                    dec.pending_zeros = 0;
                } else {
                    assert_eq!((v, zeros, seen_value), (-9, before, false));
                    seen_value = true;
                    zeros = 0;
                }
            }
            assert!(seen_value);
            assert_eq!(zeros, trailing);
            dec.finish().unwrap();
        }
    }
}
