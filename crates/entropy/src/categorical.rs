//! Fixed-point categorical models over small alphabets (e.g. primitive ids), shared by both
//! sides of a stream or built from the data.

use crate::bytes::{write_varint, Reader};
use crate::model::{read_alphabet, read_count_table, write_count_table, CodingModel};
use crate::{Error, Limits, Result, MAX_ALPHABET};

/// A fixed-point categorical model over the alphabet `0..alphabet_size`.
///
/// Built from integer frequencies by a deterministic integer normalization to `2^PRECISION`
/// (see [`PRECISION`](crate::PRECISION)); symbols with zero frequency cannot be encoded. Use it
/// as an external model shared by encoder and decoder (e.g. trained on a database), so that
/// streams need not carry their own table.
#[derive(Debug, Clone)]
pub struct CategoricalModel {
    inner: CodingModel,
}

impl PartialEq for CategoricalModel {
    fn eq(&self, other: &Self) -> bool {
        self.inner.probs() == other.inner.probs()
    }
}

impl Eq for CategoricalModel {}

impl CategoricalModel {
    /// Builds a model from per-symbol frequencies: `frequencies[s]` is the weight of symbol `s`,
    /// and the alphabet size is `frequencies.len()`.
    ///
    /// Fails with [`Error::InvalidModel`] if the slice is empty, longer than
    /// [`MAX_ALPHABET`], or all zero.
    pub fn from_frequencies(frequencies: &[u64]) -> Result<Self> {
        if frequencies.is_empty() {
            return Err(Error::InvalidModel("empty alphabet"));
        }
        Ok(Self {
            inner: CodingModel::from_counts(frequencies)?,
        })
    }

    /// Builds a model from the histogram of `symbols` over `0..alphabet_size`.
    pub fn from_symbols(symbols: &[u32], alphabet_size: u32) -> Result<Self> {
        let counts = histogram(symbols, alphabet_size)?;
        Self::from_frequencies(&counts)
    }

    /// Number of symbols in the alphabet (including zero-frequency ones).
    pub fn alphabet_size(&self) -> u32 {
        self.inner.alphabet_size()
    }

    /// Fixed-point probabilities, one per symbol, summing to `2^PRECISION`.
    pub fn fixed_point_probabilities(&self) -> &[u32] {
        self.inner.probs()
    }

    /// Fixed-point probability of `symbol` (0 if it cannot be encoded or is out of range).
    pub fn probability(&self, symbol: u32) -> u32 {
        self.inner
            .probs()
            .get(symbol as usize)
            .copied()
            .unwrap_or(0)
    }

    pub(crate) fn coding(&self) -> &CodingModel {
        &self.inner
    }

    /// 32-bit FNV-1a fingerprint of the alphabet size and probability table; streams coded with
    /// an external model store it so a decoder given the wrong model fails cleanly.
    pub fn fingerprint(&self) -> u32 {
        self.inner.fingerprint()
    }

    /// Appends the serialized model: `varint alphabet_size` followed by the count table
    /// (see the crate docs) holding the fixed-point probabilities.
    pub fn write_to(&self, out: &mut Vec<u8>) {
        write_varint(out, u64::from(self.alphabet_size()));
        write_count_table(out, self.inner.probs());
    }

    /// Parses a model written by [`write_to`](Self::write_to), returning it and the number of
    /// bytes consumed. The alphabet size is checked against `limits` before any allocation.
    pub fn read_from(bytes: &[u8], limits: &Limits) -> Result<(Self, usize)> {
        let mut r = Reader::new(bytes);
        let k = read_alphabet(&mut r, limits)?;
        let counts = read_count_table(&mut r, k, false)?;
        let model = Self::from_frequencies(&counts)?;
        Ok((model, r.position()))
    }
}

fn histogram(symbols: &[u32], alphabet_size: u32) -> Result<Vec<u64>> {
    check_alphabet(alphabet_size)?;
    let mut counts = vec![0u64; alphabet_size as usize];
    for &s in symbols {
        let slot = counts.get_mut(s as usize).ok_or(Error::SymbolOutOfRange {
            symbol: s,
            alphabet_size,
        })?;
        *slot += 1;
    }
    Ok(counts)
}

pub(crate) fn check_alphabet(alphabet_size: u32) -> Result<()> {
    if alphabet_size == 0 {
        return Err(Error::InvalidModel("empty alphabet"));
    }
    if alphabet_size > MAX_ALPHABET {
        return Err(Error::LimitExceeded {
            what: "alphabet size",
            value: u64::from(alphabet_size),
            limit: u64::from(MAX_ALPHABET),
        });
    }
    Ok(())
}
