//! Reference coders, behind the `reference-coders` feature: standalone categorical and
//! coefficient streams (kinds 1 to 3) and the run/value channels of mixed streams. The codec
//! uses none of them; they document the simpler formats and serve as baselines for the mixed
//! stream's context channels in tests and benchmarks.

mod categorical;
mod coefficients;

pub use categorical::{CategoricalDecoder, CategoricalEncoder};
pub use coefficients::{CoefficientDecoder, CoefficientEncoder};

use crate::bytes::{write_varint, Reader};
use crate::model::{normalize, TOTAL};
use crate::tokens::{MAG_TOKENS, UINT_TOKENS};
use crate::{Error, Limits, Result, StreamKind, FORMAT_VERSION};

/// Size of the run-length token alphabet (run lengths are any `u32`).
pub(crate) const RUN_ALPHABET: u32 = UINT_TOKENS;
/// Size of the value token alphabet: positive magnitudes, then negative magnitudes.
pub(crate) const VALUE_ALPHABET: u32 = 2 * MAG_TOKENS;

/// A run of this length is followed by another run instead of a value, which lets runs of
/// any `u64` length be split into `u32`-sized pieces.
pub(crate) const RUN_CONTINUES: u32 = u32::MAX;

/// Writes version, kind and symbol count.
pub(crate) fn write_stream_header(out: &mut Vec<u8>, kind: StreamKind, count: u64) {
    out.push(FORMAT_VERSION);
    out.push(kind as u8);
    write_varint(out, count);
}

/// Reads version, kind and symbol count, checking the count against `limits`.
pub(crate) fn read_stream_header(
    r: &mut Reader<'_>,
    expected: StreamKind,
    limits: &Limits,
) -> Result<u64> {
    let version = r.u8("version byte")?;
    if version != FORMAT_VERSION {
        return Err(Error::UnsupportedVersion(version));
    }
    let kind = r.u8("stream kind")?;
    if kind != expected as u8 {
        return Err(Error::WrongStreamKind {
            found: kind,
            expected: expected as u8,
        });
    }
    let count = r.varint("symbol count")?;
    if count > limits.max_symbols {
        return Err(Error::LimitExceeded {
            what: "symbol count",
            value: count,
            limit: limits.max_symbols,
        });
    }
    Ok(count)
}

/// Chooses what a self-describing stream stores as its model: raw counts while they are
/// small (cheaper to write), otherwise the normalized table, which renormalizes to itself.
pub(crate) fn counts_to_store(counts: &[u64], total: u64) -> Result<Vec<u64>> {
    if total <= u64::from(TOTAL) {
        Ok(counts.to_vec())
    } else {
        Ok(normalize(counts)?.into_iter().map(u64::from).collect())
    }
}
