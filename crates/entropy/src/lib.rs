//! Run-length coding of zero runs and ANS entropy coding with portable fixed-point models.
//!
//! The crate codes whole *streams*: an encoder accepts any number of symbols (typically from
//! many segments) and produces one self-delimiting byte string; the matching decoder hands them
//! back one at a time or in batches, in push order. Three stream types exist:
//!
//! * **Categorical** ([`CategoricalEncoder`] / [`CategoricalDecoder`]): symbols from a small
//!   alphabet `0..K` (`K <= MAX_ALPHABET`), e.g. primitive ids. The model is either built from
//!   the data and embedded in the stream, or supplied from outside as a [`CategoricalModel`]
//!   (then only a 4-byte fingerprint is stored).
//! * **Coefficients** ([`CoefficientEncoder`] / [`CoefficientDecoder`]): arbitrary `i32`
//!   values, coded as alternating zero-run lengths and nonzero values; both token models are
//!   built from the data and embedded.
//! * **Mixed** ([`MixedEncoder`] / [`MixedDecoder`]): everything of a clip in one stream —
//!   symbols under any number of categorical models (external ones, or data models built from
//!   the pushed symbols) and coefficient blocks on any number of channels, interleaved freely.
//!   One ANS payload, one final coder state, and bit-packed model tables make it much smaller
//!   than the equivalent set of separate streams when there is little data per model.
//!   Coefficient blocks go either to run/value channels ([`CoeffChannel`]: zero runs and
//!   values as tokens) or to context channels ([`CtxChannel`]: a significance flag per
//!   position, modeled by the caller's class of the position and by already coded
//!   neighbours, which suits wavelet coefficients with their subband structure). A context
//!   channel either builds its tables from the data and stores them in the stream, or codes
//!   with tables trained offline ([`CtxTrainer`] → [`CtxModelSet`]) that both sides know,
//!   like an external categorical model. A stream whose models and channels are all
//!   external may use the *bare* framing ([`MixedEncoder::finish_bare_into`]), which drops
//!   the version and kind bytes and the layout fingerprint: the form for tiny streams such
//!   as one network packet each.
//!
//! All coding uses `constriction`'s ANS stack coder (32-bit words, 64-bit state). Because ANS
//! is last-in first-out, encoders buffer their input and code it in reverse at `finish`.
//!
//! # Determinism
//!
//! Models are integer tables summing to `2^PRECISION`, computed from integer frequencies `c_i`
//! (sum `S`) by a fixed integer procedure that is part of the format:
//!
//! 1. if `S == 2^PRECISION` the frequencies are the table; otherwise
//! 2. `p_i = max(1, floor(c_i 2^PRECISION / S))` for every `c_i > 0` (zero stays zero);
//! 3. a deficit is handed out one unit each, in order of decreasing remainder
//!    `c_i 2^PRECISION mod S` (ties: smaller symbol first), to the symbols not raised to 1
//!    in step 2;
//! 4. a surplus is removed one unit at a time from the symbol with the currently largest
//!    `p_i` (ties: smaller symbol first).
//!
//! No floating point is involved anywhere, so the same input gives the same bytes on every
//! platform, and every platform decodes them identically.
//!
//! # Example
//!
//! ```
//! use mocap_entropy::{
//!     CategoricalDecoder, CategoricalEncoder, CoefficientDecoder, CoefficientEncoder, Limits,
//! };
//!
//! # fn main() -> mocap_entropy::Result<()> {
//! // One categorical stream for all segments' primitive ids.
//! let mut ids = CategoricalEncoder::new(16)?;
//! for segment in [[3u32, 3, 7], [3, 1, 3]] {
//!     ids.extend_from_slice(&segment)?;
//! }
//! let id_bytes = ids.finish()?;
//!
//! // One coefficient stream for all residuals.
//! let mut coeffs = CoefficientEncoder::new();
//! coeffs.extend_from_slice(&[0, 0, 0, 5, -1, 0, i32::MIN, i32::MAX])?;
//! coeffs.push_zeros(1_000_000)?;
//! let coeff_bytes = coeffs.finish()?;
//!
//! let limits = Limits::default();
//! let mut dec = CategoricalDecoder::new(&id_bytes, &limits)?;
//! assert_eq!(dec.next_symbol()?, Some(3));
//! let mut rest = Vec::new();
//! dec.decode_n(5, &mut rest)?;
//! assert_eq!(rest, [3, 7, 3, 1, 3]);
//! assert_eq!(dec.next_symbol()?, None);
//! assert_eq!(dec.finish()?, id_bytes.len());
//!
//! let mut dec = CoefficientDecoder::new(&coeff_bytes, &limits)?;
//! let mut values = Vec::new();
//! dec.decode_n(8, &mut values)?;
//! assert_eq!(values, [0, 0, 0, 5, -1, 0, i32::MIN, i32::MAX]);
//! values.clear();
//! dec.decode_n(1_000_000, &mut values)?;
//! assert!(values.iter().all(|&v| v == 0));
//! dec.finish()?;
//! assert!(coeff_bytes.len() < 64);
//! # Ok(())
//! # }
//! ```
//!
//! A mixed stream; the decoder calls `next` / `next_coeffs` in the encoder's push order, with
//! a [`MixedLayout`] built by the same sequence of `add_*` calls:
//!
//! ```
//! use mocap_entropy::{CategoricalModel, Limits, MixedDecoder, MixedEncoder, MixedLayout};
//!
//! # fn main() -> mocap_entropy::Result<()> {
//! let trained = CategoricalModel::from_frequencies(&[10, 3, 0, 1])?;
//! let mut enc = MixedEncoder::new();
//! let lengths = enc.add_data_model(64)?;
//! let ids = enc.add_external_model(trained.clone());
//! let residual = enc.add_coeff_channel();
//! for (len, id) in [(30, 0), (42, 3)] {
//!     enc.push(lengths, len)?;
//!     enc.push(ids, id)?;
//!     enc.push_coeffs(residual, &[4, 0, -1, 0, 0, 0])?;
//! }
//! let bytes = enc.finish()?;
//!
//! let mut layout = MixedLayout::new();
//! let lengths = layout.add_data_model(64)?;
//! let ids = layout.add_external_model(trained);
//! let residual = layout.add_coeff_channel();
//! let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default())?;
//! for (len, id) in [(30, 0), (42, 3)] {
//!     assert_eq!(dec.next(lengths)?, len);
//!     assert_eq!(dec.next(ids)?, id);
//!     let mut block = Vec::new();
//!     dec.next_coeffs(residual, 6, &mut block)?;
//!     assert_eq!(block, [4, 0, -1, 0, 0, 0]);
//! }
//! assert_eq!(dec.finish()?, bytes.len());
//! # Ok(())
//! # }
//! ```
//!
//! Trained context models for packet-sized streams: train once offline, ship the models
//! (or their serialized bytes) to both sides, then code every packet as its own bare
//! stream, which stores no tables:
//!
//! ```
//! use mocap_entropy::{CtxModelSet, CtxTrainer, Limits, MixedDecoder, MixedEncoder, MixedLayout};
//!
//! # fn main() -> mocap_entropy::Result<()> {
//! let classes = [0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2];
//! let mut trainer = CtxTrainer::new(3, 3)?;
//! for block in [[9, -3, 1, 0, 2, 0, 0, 0, 0, 1, 0, 0], [8, -2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]] {
//!     trainer.observe(&block, &classes)?;
//! }
//! let models = trainer.build()?;
//! let mut shipped = Vec::new();
//! models.write_to(&mut shipped);
//! let (received, _) = CtxModelSet::read_from(&shipped, &Limits::default())?;
//! assert_eq!(received.fingerprint(), models.fingerprint());
//!
//! // One packet; values never seen in training are still encodable.
//! let packet_values = [7, -2, 0, 0, 0, 0, 0, 0, i32::MIN, 0, 0, 0];
//! let mut enc = MixedEncoder::new();
//! let ch = enc.add_external_ctx_channel(models)?;
//! enc.push_coeffs_ctx(ch, &packet_values, &classes)?;
//! let mut packet = Vec::new();
//! enc.finish_bare_into(&mut packet)?;
//!
//! let mut layout = MixedLayout::new();
//! let ch = layout.add_external_ctx_channel(received)?;
//! let mut dec = MixedDecoder::new_bare(&packet, &layout, &Limits::default())?;
//! let mut out = Vec::new();
//! dec.next_coeffs_ctx(ch, &classes, &mut out)?;
//! assert_eq!(out, packet_values);
//! assert_eq!(dec.finish()?, packet.len());
//! # Ok(())
//! # }
//! ```
//!
//! Wavelet coefficients on a context channel: every position comes with a class (here the
//! subband of a 4-frame, 3-channel block: approximation, then two detail levels), and the
//! decoder passes the same classes:
//!
//! ```
//! use mocap_entropy::{Limits, MixedDecoder, MixedEncoder, MixedLayout};
//!
//! # fn main() -> mocap_entropy::Result<()> {
//! let classes = [0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2];
//! let blocks = [[9, -3, 1, 0, 2, 0, 0, 0, 0, 1, 0, 0], [7, -2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0]];
//! let mut enc = MixedEncoder::new();
//! // Three interleaved signals per frame: stride 3.
//! let residual = enc.add_ctx_channel_strided(3, 3)?;
//! for block in &blocks {
//!     enc.push_coeffs_ctx(residual, block, &classes)?;
//! }
//! let bytes = enc.finish()?;
//!
//! let mut layout = MixedLayout::new();
//! let residual = layout.add_ctx_channel_strided(3, 3)?;
//! let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default())?;
//! for block in &blocks {
//!     let mut out = Vec::new();
//!     dec.next_coeffs_ctx(residual, &classes, &mut out)?;
//!     assert_eq!(out, block);
//! }
//! dec.finish()?;
//! # Ok(())
//! # }
//! ```
//!
//! # Byte layout (format version 1)
//!
//! `varint` is unsigned LEB128 (7 bits per byte, low group first, canonical: no redundant
//! trailing zero groups). `u32le` is 4 bytes little-endian.
//!
//! ```text
//! stream  := version:u8 (= 1)  kind:u8  count:varint  body      (kinds 1-3; see below
//!                                                                 for kind 4)
//! body, kind 1 (categorical, embedded model):  alphabet:varint  [table payload]
//! body, kind 2 (categorical, external model):  fingerprint:u32le  [payload]
//! body, kind 3 (coefficients):                 [run_table value_table payload]
//!          ([..] is present only when count > 0)
//! table   := used:varint  { gap:varint  freq:varint } * used
//!          (symbols in increasing order; symbol = previous + 1 + gap, the first is gap;
//!           freq >= 1; used >= 1 except for a value_table of a stream without nonzero
//!           values; the model is the normalization of these frequencies; encoders
//!           store raw counts when they sum to at most 2^PRECISION, else the normalized
//!           table, which normalizes to itself)
//! payload := words:varint  { word:u32le } * words
//!          (the words of constriction's `AnsCoder::into_compressed`, bulk first and the
//!           final state last; a stream is thus self-delimiting)
//! ```
//!
//! An empty stream is 3 bytes (coefficients), 4 bytes (categorical with an alphabet below 128)
//! or 7 bytes (external model). A model with a single used symbol codes it in zero bits.
//! [`CategoricalModel::write_to`] uses `alphabet:varint table` with the normalized table.
//!
//! The model fingerprint is 32-bit FNV-1a over the alphabet size and then every fixed-point
//! probability, each as `u32le`.
//!
//! **Coefficient tokens.** The values are coded as `run, value, run, value, ..., [run]`:
//! before every nonzero value the number of zeros preceding it (possibly 0), and at the end
//! the trailing zeros if there are any. A run of exactly `2^32 - 1` is followed by another run
//! instead of a value, so longer runs are split. Runs use a 72-token alphabet coding
//! `u = run`; values use a 140-token alphabet, `0..70` for `x > 0` and `70..140` for `x < 0`,
//! coding `u = |x| - 1` (so `i32::MIN` is representable). Both use a hybrid integer code:
//! `u < 16` is token `u`; otherwise with `n = floor(log2 u)` the token is
//! `16 + 2 (n - 4) + (bit n-1 of u)` and the low `n - 1` bits of `u` follow as raw bits. Each
//! alphabet has its own order-0 model. Raw bits are coded in the same ANS payload as exact
//! power-of-two uniform symbols (at most 24 bits per symbol, low chunk first), so they cost
//! exactly their width and no separate bit buffer is needed.
//!
//! ## Mixed streams (kind 4)
//!
//! ```text
//! stream := version:u8 (= 1)  kind:u8 (= 4)  payload
//! ```
//!
//! A stream into which nothing was pushed has a payload of zero words (3 bytes in all) and no
//! header. Otherwise everything else lives inside the ANS payload, in decoding order:
//!
//! ```text
//! content := header  item*                   (items in push order)
//! header  := eg(total)  [fingerprint:32]  table*  channel*  ctx_channel*
//!            total: categorical symbols plus coefficient values, >= 1;
//!            fingerprint: MixedLayout::fingerprint, present iff the layout has an
//!            external model or an external context channel; one table per data model
//!            in ModelId order (external models have none); channels in CoeffChannel
//!            order; one ctx_channel per data context channel in CtxChannel order
//!            (external context channels have none)
//! channel := table(run tokens, K = 73)  [table(value tokens, K = 140)]
//!            (the value table is present iff the run table is non-empty)
//! ctx_channel := used:1  [ bin^(8 * classes)  bin^16  table(magnitude tokens, K = 70)
//!                          bin^9 ]      (significance, greater-than flags, magnitude, sign;
//!                                        present iff used = 1)
//! bin     := 0                                       model unused
//!          | 1 0 s:1                                 only symbol s: coded in zero bits
//!          | 1 1 m:1 eg(16 - b) mb:3 mantissa        both symbols
//! table   := eg(0)                                   model unused
//!          | eg(1)  eg(symbol)                       one symbol: coded in zero bits
//!          | eg(used)  mb:3  { eg(gap)  eg(len)  mantissa }*used       (used >= 2)
//! ```
//!
//! Header fields are raw bits coded in the payload like the coefficient extra bits (each
//! field one raw symbol of its width, fields over 32 bits low half first), so they cost
//! exactly their width and need no byte alignment. `eg(v)` is Exp-Golomb of order 0: with
//! `v + 1` of bit length `n + 1`, `n` single zero bits, a one bit, then the low `n` bits of
//! `v + 1` as one field. In a table, `gap` places the symbols as in the byte tables above;
//! each symbol has a count `q` with bit length `b`: `len` is `b - 1` for the first symbol and
//! `zigzag(b - previous b)` after that (`zigzag(d) = 2d` for `d >= 0`, `-2d - 1` otherwise),
//! and `mantissa` holds the `m = min(mb, b - 1)` bits of `q` below its leading one, so
//! `q = 2^(b-1) + mantissa * 2^(b-1-m)`. The model is the normalization of these counts. The
//! encoder rounds the true counts to `mb + 1` significant bits, choosing `mb` per table to
//! minimize header plus payload size (estimated in integer arithmetic); decoders just read
//! `mb`.
//!
//! A two-symbol table (`bin`) stores only the fixed-point probability `p` of its less
//! frequent symbol `m` (ties: `m = 1`), `1 <= p <= 2^15`: `b` is the bit length of `p` and
//! `mantissa` its `min(mb, b - 1)` bits below the leading one (lower bits zero); the other
//! symbol has `2^16 - p`. The encoder rounds the exact probability to `mb + 1` significant
//! bits, choosing `mb` by estimated size like above.
//!
//! A coefficient block of `n` values (`n` known to the decoder) is coded as, for every
//! nonzero value, a run token for the zeros before it followed by a value token, and, if the
//! block ends in zeros, the end-of-block run token `0`. Run token `1 + t` is hybrid token `t`
//! of the run length (with its extra bits); a run of `2^32 - 1` is followed by another run
//! instead of a value. Value tokens are those of coefficient streams. An empty block codes
//! nothing, and runs never cross blocks.
//!
//! ## Context channels
//!
//! A context channel has `classes` (`1..=16`) and a `stride` (`1..=16`, the number of
//! interleaved signals; 1 for [`MixedEncoder::add_ctx_channel`]). A block of `n` values comes
//! with `n` classes, known to the decoder. Its *runs* are the maximal stretches of equal
//! class. In a run at `a..e`, position `i` has offset `o = i - a`, signal `o % stride` and
//! step `o / stride`; its neighbours, all earlier in the block, are
//!
//! * the earlier signals of its step, positions `i - o % stride .. i`;
//! * `prev`, the same signal one step back, `i - stride`, if `o >= stride`;
//! * `parent`, if a run `p..a` precedes: the same signal at step
//!   `floor(step * ceil((a - p) / stride) / ceil((e - a) / stride))` of that run, if that
//!   position is below `a` (for a dyadic wavelet layout this is the coefficient at the same
//!   time in the next coarser band); `parent_prev` and `parent_next` are the positions one
//!   stride before and after it, if they lie in `p..a`.
//!
//! `nz(x)` is 1 if neighbour `x` exists and is nonzero, `s(x)` is 0 if it does not exist or
//! is zero, 1 if positive, 2 if negative. Each position is coded as
//!
//! 1. its significance flag (`value != 0`) in context `(class * 2 + run_end) * 4 +
//!    min(3, score)`, with `run_end` 1 if `i + stride >= e` and the neighbourhood score
//!    `n_step + 2 nz(prev) + 2 nz(parent) + nz(parent_prev) + nz(parent_next)`, where
//!    `n_step` counts the nonzero earlier signals of the step;
//! 2. for a nonzero value with magnitude `m`: the flag `m > 1`, and if it is 1 the flag
//!    `m > 2`, both in magnitude context `has_parent * 4 + bucket(|prev| + |parent| +
//!    floor(step_sum / 2))` (flag `k` uses `bin` number `8 k + context`), where
//!    `has_parent` is 1 if `parent` exists, `step_sum` is the sum of the magnitudes of the
//!    earlier signals of the step and `bucket` is 0 below 2, 1 below 6, 2 below 16 and 3
//!    otherwise;
//! 3. if both flags are 1: the magnitude token, hybrid token of `m - 3` with its extra bits
//!    (as the value tokens above, positive half only);
//! 4. the sign (1 for negative) in context `3 s(prev) + s(parent)`.
//!
//! Every context has its own two-symbol model (built from the data, stored as `bin`); the
//! magnitude tokens share one table per channel. An empty block codes nothing. An external
//! context channel codes the same symbols in the same contexts with its [`CtxModelSet`].
//!
//! ## Trained context models
//!
//! [`CtxTrainer::observe`] counts the symbols above per context; [`CtxTrainer::build`] adds
//! one to the count of every symbol of every context (so all `8 * classes + 16 + 9`
//! two-symbol tables and the 70-token magnitude table give every symbol a nonzero
//! probability) and normalizes each by the procedure of "Determinism".
//! [`CtxModelSet::write_to`] stores them as
//!
//! ```text
//! model_set := version:u8 (= 1)  classes:u8 (1..=16)  stride:u8 (1..=16)
//!              sig:u16le^(8 * classes)  gt:u16le^16  mag:u16le^70  sign:u16le^9
//!              fingerprint:u32le
//! ```
//!
//! in context order, `2 * (8 * classes + 95) + 7` bytes. A two-symbol entry is the
//! fixed-point probability `p` of symbol 1 (`1 <= p < 2^16`; symbol 0 has `2^16 - p`); the
//! magnitude entries are the 70 probabilities, each at least 1, summing to `2^16`. The
//! fingerprint ([`CtxModelSet::fingerprint`]) is 32-bit FNV-1a over every byte between the
//! version byte and itself; [`CtxModelSet::read_from`] checks it and every table.
//!
//! ## Bare mixed streams
//!
//! ```text
//! bare    := len:varint  byte^len
//! ```
//!
//! The bytes are the ANS payload words as little-endian `u32`s with the trailing zero bytes
//! of the last word dropped (it is nonzero, so the last stored byte is nonzero; `len = 0`
//! for an empty stream). The content is that of a framed mixed stream whose layout has only
//! external models and channels, without the fingerprint: `eg(total)` and the items. Raw
//! fields (header fields and extra bits) are coded exactly: a `w`-bit field `v` is one
//! uniform symbol at precision `w`, so the coder state becomes `state * 2^w + v` and costs
//! exactly `w` bits even at the bottom of the stack, where framed streams' 24-bit raw
//! symbols would cost up to 24. An empty bare stream is 1 byte; a stream holding one symbol
//! that has the lowest cumulative frequency of its model (e.g. a zero value under a trained
//! context model) is 2 bytes.
//!
//! # Integrity
//!
//! Decoders validate every header field, check sizes against the caller's [`Limits`] before
//! allocating, and return typed [`Error`]s instead of panicking. The ANS payload itself carries
//! no checksum: corrupt payload words can decode to wrong symbols without an error (never out
//! of bounds). [`CategoricalDecoder::finish`] / [`CoefficientDecoder::finish`] /
//! [`MixedDecoder::finish`] verify that the
//! payload was consumed exactly, which catches many corruptions; end-to-end integrity is the
//! job of the enclosing container's CRC. Bare mixed streams carry no layout fingerprint
//! either: decoding one with other models gives wrong values (still never out of bounds)
//! instead of [`Error::ModelMismatch`].

mod bytes;
mod categorical;
mod coefficients;
mod context;
mod error;
mod mixed;
mod model;
mod trained;

pub use categorical::{CategoricalDecoder, CategoricalEncoder, CategoricalModel};
pub use coefficients::{CoefficientDecoder, CoefficientEncoder};
pub use error::{Error, Result};
pub use mixed::{CoeffChannel, CtxChannel, MixedDecoder, MixedEncoder, MixedLayout, ModelId};
pub use trained::{CtxModelSet, CtxTrainer, CTX_MODEL_FORMAT_VERSION};

use bytes::{write_varint, Reader};

/// Version byte written at the start of every stream.
pub const FORMAT_VERSION: u8 = 1;

/// Fixed-point precision of all categorical models: probabilities are integers summing to
/// `2^PRECISION`, so the rarest symbol costs at most `PRECISION` bits.
pub const PRECISION: u32 = 16;

/// Largest categorical alphabet the format supports.
pub const MAX_ALPHABET: u32 = 1 << 12;

/// Caller-chosen bounds that decoders enforce before allocating anything sized by the input.
///
/// Encoders do not consult limits: a decoder's limits must admit the streams it is meant to
/// read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest symbol count a stream header may declare. Decoding all of a stream into memory
    /// takes up to this many elements, so pick it to fit the application.
    pub max_symbols: u64,
    /// Largest categorical alphabet accepted (further capped by [`MAX_ALPHABET`]).
    pub max_alphabet: u32,
    /// Largest ANS payload, in bytes, accepted (payloads are also bounded by the input length).
    pub max_payload_bytes: u64,
}

impl Default for Limits {
    /// `max_symbols = 2^28`, `max_alphabet = MAX_ALPHABET`, `max_payload_bytes = 2^30`.
    fn default() -> Self {
        Self {
            max_symbols: 1 << 28,
            max_alphabet: MAX_ALPHABET,
            max_payload_bytes: 1 << 30,
        }
    }
}

/// The kind of a stream, as recorded in its second byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
#[repr(u8)]
pub enum StreamKind {
    /// Categorical stream with its model embedded (kind byte 1).
    Categorical = 1,
    /// Categorical stream coded with an external model (kind byte 2).
    CategoricalExternal = 2,
    /// Coefficient stream (kind byte 3).
    Coefficients = 3,
    /// Mixed stream of several models and coefficient channels (kind byte 4).
    Mixed = 4,
}

impl StreamKind {
    fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            1 => Some(Self::Categorical),
            2 => Some(Self::CategoricalExternal),
            3 => Some(Self::Coefficients),
            4 => Some(Self::Mixed),
            _ => None,
        }
    }
}

/// Reads the version and kind bytes of the stream at the start of `bytes`.
///
/// Lets a container dispatch to the right decoder without parsing the rest.
pub fn stream_kind(bytes: &[u8]) -> Result<StreamKind> {
    let mut r = Reader::new(bytes);
    let version = r.u8("version byte")?;
    if version != FORMAT_VERSION {
        return Err(Error::UnsupportedVersion(version));
    }
    let kind = r.u8("stream kind")?;
    StreamKind::from_byte(kind).ok_or(Error::Malformed("unknown stream kind"))
}

fn write_stream_header(out: &mut Vec<u8>, kind: StreamKind, count: u64) {
    out.push(FORMAT_VERSION);
    out.push(kind as u8);
    write_varint(out, count);
}

/// Reads version, kind and symbol count, checking the count against `limits`.
fn read_stream_header(r: &mut Reader<'_>, expected: StreamKind, limits: &Limits) -> Result<u64> {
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
