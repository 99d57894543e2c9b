//! The per-segment coder both the batch container path and the streaming
//! path run: parameters derived from the header, prediction, the residual
//! configuration, segment coding and decoding, the symbol streams and the
//! bit tally. Nothing here knows about containers or packets.

pub(crate) mod decode;
pub(crate) mod encode;
pub(crate) mod filter;
pub(crate) mod params;
pub(crate) mod predict;
pub(crate) mod refs;
pub(crate) mod report;
pub(crate) mod residual;
pub(crate) mod symbols;
pub(crate) mod tally;

/// The last two decoded items of a track (`zero` before the start): the
/// prediction state of the next segment.
pub(crate) fn last_two<T: Copy>(out: &[T], zero: T) -> (T, T) {
    match out {
        [] => (zero, zero),
        [a] => (*a, *a),
        [.., b, a] => (*a, *b),
    }
}

/// Keeps in `keep` the last two items of `keep` followed by `new`: the
/// prediction state (last two decoded frames) of a track, on both sides.
pub(crate) fn keep_tail<T: Copy>(keep: &mut Vec<T>, new: &[T]) {
    keep.extend_from_slice(&new[new.len().saturating_sub(2)..]);
    let n = keep.len();
    if n > 2 {
        keep.drain(..n - 2);
    }
}
