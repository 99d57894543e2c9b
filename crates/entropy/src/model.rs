//! Integer fixed-point models: deterministic normalization, the compact count table format, and
//! the adapters that feed them to `constriction`'s ANS coder.

use core::num::NonZeroU32;

use constriction::stream::model::{
    ContiguousCategoricalEntropyModel, DecoderModel, EncoderModel, EntropyModel,
};
use constriction::stream::stack::DefaultAnsCoder;
use constriction::stream::{Decode, Encode};

use crate::bytes::{write_varint, Reader};
use crate::{Error, Limits, Result, MAX_ALPHABET, PRECISION};

/// The ANS coder used for every stream: 32-bit words, 64-bit state.
pub(crate) type Ans = DefaultAnsCoder;

const PREC: usize = PRECISION as usize;
/// Total probability mass of every categorical model.
pub(crate) const TOTAL: u32 = 1 << PRECISION;

type Categorical = ContiguousCategoricalEntropyModel<u32, Vec<u32>, PREC>;

/// Maps integer frequencies to fixed-point probabilities summing to exactly `2^PRECISION`.
///
/// Zero frequencies stay zero, every nonzero frequency gets at least 1. The procedure uses only
/// integer arithmetic and fully ordered tie-breaks, so every platform computes the same table:
/// 1. `p_i = max(1, floor(c_i * 2^P / sum))` for every `c_i > 0`;
/// 2. a deficit is handed out one unit each to the symbols with the largest remainders
///    `c_i * 2^P mod sum` (ties: smaller symbol first), skipping symbols raised to 1 in step 1;
/// 3. a surplus (caused only by the `max(1, ..)` bumps) is removed one unit at a time from the
///    symbol with the currently largest `p_i` (ties: smaller symbol first), never below 1.
///
/// A table that already sums to `2^P` is returned unchanged, which is what lets the stream
/// header store pre-normalized tables.
pub(crate) fn normalize(counts: &[u64]) -> Result<Vec<u32>> {
    let used = counts.iter().filter(|&&c| c > 0).count();
    if used == 0 {
        return Err(Error::InvalidModel("no symbol has a nonzero frequency"));
    }
    if used > TOTAL as usize {
        return Err(Error::InvalidModel(
            "more used symbols than fixed-point probability slots",
        ));
    }
    let sum: u128 = counts.iter().map(|&c| u128::from(c)).sum();
    let total = u128::from(TOTAL);
    if sum == total {
        // Every count is <= 2^P here, so the narrowing is exact.
        return Ok(counts.iter().map(|&c| c as u32).collect());
    }

    let mut probs = vec![0u32; counts.len()];
    let mut assigned: u64 = 0;
    for (p, &c) in probs.iter_mut().zip(counts) {
        if c > 0 {
            // floor(c * 2^P / sum) <= 2^P because c <= sum.
            let q = (u128::from(c) * total / sum) as u32;
            *p = q.max(1);
            assigned += u64::from(*p);
        }
    }

    let total64 = u64::from(TOTAL);
    if assigned < total64 {
        let mut deficit = total64 - assigned;
        let mut order: Vec<(u128, usize)> = counts
            .iter()
            .enumerate()
            .filter(|&(i, &c)| {
                c > 0
                    && probs
                        .get(i)
                        .is_some_and(|&p| u128::from(p) * sum <= u128::from(c) * total)
            })
            .map(|(i, &c)| ((u128::from(c) * total) % sum, i))
            .collect();
        if order.is_empty() {
            return Err(Error::InvalidModel("normalization failed"));
        }
        // Largest remainder first, then smaller symbol index.
        order.sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        // The deficit is below the number of used symbols, so one pass suffices; the outer
        // loop only guards the invariant.
        while deficit > 0 {
            for &(_, i) in &order {
                if deficit == 0 {
                    break;
                }
                if let Some(p) = probs.get_mut(i) {
                    *p += 1;
                    deficit -= 1;
                }
            }
        }
    } else if assigned > total64 {
        let mut surplus = assigned - total64;
        let mut heap: std::collections::BinaryHeap<(u32, core::cmp::Reverse<usize>)> = probs
            .iter()
            .enumerate()
            .filter(|&(_, &p)| p > 1)
            .map(|(i, &p)| (p, core::cmp::Reverse(i)))
            .collect();
        while surplus > 0 {
            let Some((p, core::cmp::Reverse(i))) = heap.pop() else {
                return Err(Error::InvalidModel("normalization failed"));
            };
            let slot = probs
                .get_mut(i)
                .ok_or(Error::InvalidModel("normalization failed"))?;
            *slot = p - 1;
            surplus -= 1;
            if p - 1 > 1 {
                heap.push((p - 1, core::cmp::Reverse(i)));
            }
        }
    }
    Ok(probs)
}

/// Writes the count table format: `varint m` (number of nonzero entries), then for each nonzero
/// entry in increasing symbol order `varint gap, varint count`, where the symbol is
/// `previous + 1 + gap` (the first symbol is `gap`).
pub(crate) fn write_count_table<C: Copy + Into<u64>>(out: &mut Vec<u8>, counts: &[C]) {
    let used = counts.iter().filter(|&&c| c.into() > 0).count();
    write_varint(out, used as u64);
    let mut next = 0u64;
    for (symbol, &c) in counts.iter().enumerate() {
        let c: u64 = c.into();
        if c > 0 {
            write_varint(out, symbol as u64 - next);
            write_varint(out, c);
            next = symbol as u64 + 1;
        }
    }
}

/// Reads a count table written by [`write_count_table`] for an alphabet of `alphabet` symbols
/// (already checked against the limits by the caller). An empty table is accepted only where
/// `allow_empty` says the format permits one.
pub(crate) fn read_count_table(
    r: &mut Reader<'_>,
    alphabet: usize,
    allow_empty: bool,
) -> Result<Vec<u64>> {
    let used = r.varint("model symbol count")?;
    if used == 0 && !allow_empty {
        return Err(Error::Malformed("model has no symbols"));
    }
    if used > alphabet as u64 {
        return Err(Error::Malformed(
            "model lists more symbols than the alphabet",
        ));
    }
    let mut counts = vec![0u64; alphabet];
    let mut next = 0u64;
    for _ in 0..used {
        let gap = r.varint("model symbol gap")?;
        let count = r.varint("model count")?;
        let symbol = next
            .checked_add(gap)
            .ok_or(Error::Malformed("model symbol out of range"))?;
        let slot = usize::try_from(symbol)
            .ok()
            .and_then(|s| counts.get_mut(s))
            .ok_or(Error::Malformed("model symbol out of range"))?;
        if count == 0 {
            return Err(Error::Malformed("model lists a zero count"));
        }
        *slot = count;
        next = symbol + 1;
    }
    Ok(counts)
}

const NOT_USED: u32 = u32::MAX;

/// A normalized model plus the lookup tables and `constriction` model needed to code with it.
#[derive(Debug, Clone)]
pub(crate) struct CodingModel {
    /// Fixed-point probability per symbol (0 = symbol cannot occur).
    probs: Vec<u32>,
    /// Dense index of each symbol among the used ones, or `NOT_USED`.
    index_of: Vec<u32>,
    /// Used symbols in increasing order.
    used: Vec<u32>,
    /// `None` when a single symbol carries all the mass: such a symbol costs zero bits and
    /// `constriction` does not represent degenerate distributions.
    categorical: Option<Categorical>,
}

impl CodingModel {
    pub(crate) fn from_counts(counts: &[u64]) -> Result<Self> {
        if counts.len() > MAX_ALPHABET as usize {
            return Err(Error::InvalidModel("alphabet larger than MAX_ALPHABET"));
        }
        let probs = normalize(counts)?;
        let mut index_of = vec![NOT_USED; probs.len()];
        let mut used = Vec::new();
        for (symbol, (&p, idx)) in probs.iter().zip(index_of.iter_mut()).enumerate() {
            if p > 0 {
                *idx = used.len() as u32;
                used.push(symbol as u32);
            }
        }
        let categorical = if used.len() >= 2 {
            let nonzero = probs.iter().copied().filter(|&p| p > 0);
            Some(
                Categorical::from_nonzero_fixed_point_probabilities(nonzero, false)
                    .map_err(|()| Error::InvalidModel("fixed-point table rejected"))?,
            )
        } else {
            None
        };
        Ok(Self {
            probs,
            index_of,
            used,
            categorical,
        })
    }

    pub(crate) fn alphabet_size(&self) -> u32 {
        self.probs.len() as u32
    }

    pub(crate) fn probs(&self) -> &[u32] {
        &self.probs
    }

    pub(crate) fn contains(&self, symbol: u32) -> bool {
        self.index_of
            .get(symbol as usize)
            .is_some_and(|&i| i != NOT_USED)
    }

    /// Pushes `symbol` onto the ANS stack.
    pub(crate) fn encode(&self, coder: &mut Ans, symbol: u32) -> Result<()> {
        let index = match self.index_of.get(symbol as usize) {
            Some(&i) if i != NOT_USED => i as usize,
            _ => return Err(Error::SymbolNotInModel(symbol)),
        };
        match &self.categorical {
            None => Ok(()),
            Some(model) => coder
                .encode_symbol(index, model)
                .map_err(|_| Error::Coder("symbol rejected by the categorical model")),
        }
    }

    /// Pops one symbol from the ANS stack.
    pub(crate) fn decode(&self, coder: &mut Ans) -> Result<u32> {
        let index = match &self.categorical {
            None => 0,
            Some(model) => coder
                .decode_symbol(model)
                .map_err(|_| Error::Coder("categorical decode failed"))?,
        };
        self.used
            .get(index)
            .copied()
            .ok_or(Error::Coder("decoded index outside the model"))
    }

    /// 32-bit FNV-1a over the alphabet size and the fixed-point table (all little-endian u32).
    pub(crate) fn fingerprint(&self) -> u32 {
        let mut h: u32 = 0x811c_9dc5;
        let mut feed = |v: u32| {
            for b in v.to_le_bytes() {
                h ^= u32::from(b);
                h = h.wrapping_mul(0x0100_0193);
            }
        };
        feed(self.alphabet_size());
        for &p in &self.probs {
            feed(p);
        }
        h
    }
}

/// Two-symbol model with both symbols possible: symbol 0 on the quantiles `0..p0`, symbol 1
/// on `p0..2^PRECISION`, which is exactly how `constriction` codes the categorical model of
/// the same table, without its table search and indirections.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct BinaryModel {
    p0: NonZeroU32,
    p1: NonZeroU32,
}

impl EntropyModel<PREC> for BinaryModel {
    type Symbol = u32;
    type Probability = u32;
}

impl EncoderModel<PREC> for BinaryModel {
    #[inline(always)]
    fn left_cumulative_and_probability(
        &self,
        symbol: impl core::borrow::Borrow<u32>,
    ) -> Option<(u32, NonZeroU32)> {
        match *symbol.borrow() {
            0 => Some((0, self.p0)),
            1 => Some((self.p0.get(), self.p1)),
            _ => None,
        }
    }
}

impl DecoderModel<PREC> for BinaryModel {
    #[inline(always)]
    fn quantile_function(&self, quantile: u32) -> (u32, u32, NonZeroU32) {
        if quantile < self.p0.get() {
            (0, 0, self.p0)
        } else {
            (1, self.p0.get(), self.p1)
        }
    }
}

/// A [`CodingModel`] of a binary context in the form the coding loops use: the common case,
/// both symbols of a two-symbol alphabet possible, is tested with one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Binary {
    /// Set when both symbols of a two-symbol alphabet are possible.
    two: Option<BinaryModel>,
    /// What the model is otherwise.
    other: Other,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Other {
    /// The context has no model.
    Missing,
    /// One symbol carries all the mass and costs nothing.
    Only(u32),
    /// Any other model: code with the [`CodingModel`] itself.
    General,
}

impl Default for Binary {
    fn default() -> Self {
        Self::MISSING
    }
}

impl Binary {
    /// A context without a model.
    pub(crate) const MISSING: Self = Self {
        two: None,
        other: Other::Missing,
    };

    pub(crate) fn of(model: Option<&CodingModel>) -> Self {
        let other = |other| Self { two: None, other };
        let Some(m) = model else {
            return Self::MISSING;
        };
        // Both symbols of a two-symbol table possible: `constriction` codes it over the
        // table `[0, p0, 2^PRECISION]`.
        if let (&[p0, p1], Some(_)) = (m.probs.as_slice(), &m.categorical) {
            if let (Some(p0), Some(p1)) = (NonZeroU32::new(p0), NonZeroU32::new(p1)) {
                return Self {
                    two: Some(BinaryModel { p0, p1 }),
                    other: Other::General,
                };
            }
        }
        match m.used.as_slice() {
            // A single used symbol has no categorical model and costs nothing.
            &[s] => other(Other::Only(s)),
            _ => other(Other::General),
        }
    }

    /// Pops one symbol, as [`CodingModel::decode`] of the model this was made from; `general`
    /// gives that model, needed only for models of other shapes.
    #[inline(always)]
    pub(crate) fn decode<'m>(
        self,
        coder: &mut Ans,
        general: impl FnOnce() -> Option<&'m CodingModel>,
        missing: Error,
    ) -> Result<u32> {
        if let Some(m) = self.two {
            return coder
                .decode_symbol(m)
                .map_err(|_| Error::Coder("categorical decode failed"));
        }
        match self.other {
            Other::Only(s) => Ok(s),
            Other::General => general().ok_or(missing)?.decode(coder),
            Other::Missing => Err(missing),
        }
    }

    /// Pushes `symbol`, as [`CodingModel::encode`] of the model this was made from.
    #[inline(always)]
    pub(crate) fn encode<'m>(
        self,
        coder: &mut Ans,
        symbol: u32,
        general: impl FnOnce() -> Option<&'m CodingModel>,
        missing: Error,
    ) -> Result<()> {
        if let Some(m) = self.two {
            if symbol > 1 {
                return Err(Error::SymbolNotInModel(symbol));
            }
            return coder
                .encode_symbol(symbol, m)
                .map_err(|_| Error::Coder("symbol rejected by the categorical model"));
        }
        match self.other {
            Other::Only(s) if s == symbol => Ok(()),
            Other::Only(_) => Err(Error::SymbolNotInModel(symbol)),
            Other::General => general().ok_or(missing)?.encode(coder, symbol),
            Other::Missing => Err(missing),
        }
    }
}

/// Precision of the raw-bit pseudo-model; chunks of up to this many bits cost exactly their width.
const RAW_PREC: usize = 24;

/// Uniform model over `0..2^bits` (1 <= bits <= 24): exact powers of two, so raw bits cost
/// exactly `bits` bits inside the ANS stream and need no separate bit buffer.
#[derive(Debug, Clone, Copy)]
struct RawBits {
    shift: u32,
    prob: NonZeroU32,
}

impl RawBits {
    fn new(bits: u32) -> Option<Self> {
        if !(1..=RAW_PREC as u32).contains(&bits) {
            return None;
        }
        let shift = RAW_PREC as u32 - bits;
        Some(Self {
            shift,
            prob: NonZeroU32::new(1 << shift)?,
        })
    }
}

impl EntropyModel<RAW_PREC> for RawBits {
    type Symbol = u32;
    type Probability = u32;
}

impl EncoderModel<RAW_PREC> for RawBits {
    fn left_cumulative_and_probability(
        &self,
        symbol: impl core::borrow::Borrow<u32>,
    ) -> Option<(u32, NonZeroU32)> {
        let s = *symbol.borrow();
        if s >> (RAW_PREC as u32 - self.shift) != 0 {
            return None;
        }
        Some((s << self.shift, self.prob))
    }
}

impl DecoderModel<RAW_PREC> for RawBits {
    fn quantile_function(&self, quantile: u32) -> (u32, u32, NonZeroU32) {
        let s = quantile >> self.shift;
        (s, s << self.shift, self.prob)
    }
}

/// Pushes the low `bits` bits of `value` (0 <= bits <= 32) onto the ANS stack so that
/// [`pop_raw`] returns them.
pub(crate) fn push_raw(coder: &mut Ans, value: u32, bits: u32) -> Result<()> {
    if bits == 0 {
        return Ok(());
    }
    if bits > 32 {
        return Err(Error::Coder("raw field wider than 32 bits"));
    }
    let lo_bits = bits.min(RAW_PREC as u32);
    let hi_bits = bits - lo_bits;
    let lo = value & (u32::MAX >> (32 - lo_bits));
    // Stack order: the chunk decoded last is pushed first.
    if hi_bits > 0 {
        let hi = (value >> lo_bits) & (u32::MAX >> (32 - hi_bits));
        let model = RawBits::new(hi_bits).ok_or(Error::Coder("bad raw chunk width"))?;
        coder
            .encode_symbol(hi, model)
            .map_err(|_| Error::Coder("raw chunk rejected"))?;
    }
    let model = RawBits::new(lo_bits).ok_or(Error::Coder("bad raw chunk width"))?;
    coder
        .encode_symbol(lo, model)
        .map_err(|_| Error::Coder("raw chunk rejected"))
}

/// Pops a `bits`-wide raw field pushed by [`push_raw`].
pub(crate) fn pop_raw(coder: &mut Ans, bits: u32) -> Result<u32> {
    if bits == 0 {
        return Ok(0);
    }
    if bits > 32 {
        return Err(Error::Coder("raw field wider than 32 bits"));
    }
    let lo_bits = bits.min(RAW_PREC as u32);
    let hi_bits = bits - lo_bits;
    let model = RawBits::new(lo_bits).ok_or(Error::Coder("bad raw chunk width"))?;
    let lo = coder
        .decode_symbol(model)
        .map_err(|_| Error::Coder("raw decode failed"))?;
    if hi_bits == 0 {
        return Ok(lo);
    }
    let model = RawBits::new(hi_bits).ok_or(Error::Coder("bad raw chunk width"))?;
    let hi = coder
        .decode_symbol(model)
        .map_err(|_| Error::Coder("raw decode failed"))?;
    Ok(lo | (hi << lo_bits))
}

/// Uniform model over `0..2^W` at precision `W`: every value has probability 1 of `2^W`,
/// so coding a value shifts it into the coder state exactly (`state * 2^W + value`). Unlike
/// [`RawBits`], a field coded onto a nearly empty state costs no more than its width, which
/// is what makes tiny bare streams small.
#[derive(Debug, Clone, Copy)]
struct ExactBits<const W: usize>;

impl<const W: usize> EntropyModel<W> for ExactBits<W> {
    type Symbol = u32;
    type Probability = u32;
}

impl<const W: usize> EncoderModel<W> for ExactBits<W> {
    fn left_cumulative_and_probability(
        &self,
        symbol: impl core::borrow::Borrow<u32>,
    ) -> Option<(u32, NonZeroU32)> {
        let s = *symbol.borrow();
        if W < 32 && s >> W != 0 {
            return None;
        }
        Some((s, NonZeroU32::MIN))
    }
}

impl<const W: usize> DecoderModel<W> for ExactBits<W> {
    fn quantile_function(&self, quantile: u32) -> (u32, u32, NonZeroU32) {
        (quantile, quantile, NonZeroU32::MIN)
    }
}

fn push_exact<const W: usize>(coder: &mut Ans, value: u32) -> Result<()> {
    coder
        .encode_symbol(value, ExactBits::<W>)
        .map_err(|_| Error::Coder("raw field rejected"))
}

fn pop_exact<const W: usize>(coder: &mut Ans) -> Result<u32> {
    coder
        .decode_symbol(ExactBits::<W>)
        .map_err(|_| Error::Coder("raw decode failed"))
}

/// How raw fields (header fields, extra bits) are coded in a payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Raw {
    /// [`push_raw`] / [`pop_raw`]: 24-bit precision, in chunks of at most 24 bits (framed
    /// streams).
    Scaled,
    /// One exact symbol of its width per field (bare streams).
    Exact,
}

macro_rules! exact_widths {
    ($bits:expr, $f:ident $args:tt; $($w:literal)*) => {
        match $bits {
            $($w => $f::<$w> $args,)*
            _ => Err(Error::Coder("raw field wider than 32 bits")),
        }
    };
}

impl Raw {
    /// Pushes the low `bits` bits of `value` (0 <= bits <= 32) so that [`pop`](Self::pop)
    /// returns them.
    pub(crate) fn push(self, coder: &mut Ans, value: u32, bits: u32) -> Result<()> {
        match (self, bits) {
            (_, 0) => Ok(()),
            (Self::Scaled, _) => push_raw(coder, value, bits),
            (Self::Exact, _) => {
                let v = if bits >= 32 {
                    value
                } else {
                    value & ((1 << bits) - 1)
                };
                exact_widths!(bits, push_exact (coder, v);
                    1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16
                    17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32)
            }
        }
    }

    /// Pops a `bits`-wide field pushed by [`push`](Self::push).
    pub(crate) fn pop(self, coder: &mut Ans, bits: u32) -> Result<u32> {
        match (self, bits) {
            (_, 0) => Ok(0),
            (Self::Scaled, _) => pop_raw(coder, bits),
            (Self::Exact, _) => exact_widths!(bits, pop_exact (coder);
                1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16
                17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32),
        }
    }
}

/// Writes the ANS payload: `varint w` then `w` little-endian 32-bit words.
pub(crate) fn write_payload(out: &mut Vec<u8>, coder: Ans) -> Result<()> {
    let words = coder
        .into_compressed()
        .map_err(|_| Error::Coder("could not flush the coder"))?;
    write_varint(out, words.len() as u64);
    out.reserve(words.len() * 4);
    for w in words {
        out.extend_from_slice(&w.to_le_bytes());
    }
    Ok(())
}

/// Reads an ANS payload; the word buffer is bounded by the input length and `limits`.
pub(crate) fn read_payload(r: &mut Reader<'_>, limits: &Limits) -> Result<Ans> {
    let words = r.varint("payload length")?;
    let bytes = words.saturating_mul(4);
    if bytes > limits.max_payload_bytes {
        return Err(Error::LimitExceeded {
            what: "payload bytes",
            value: bytes,
            limit: limits.max_payload_bytes,
        });
    }
    if bytes > r.remaining() as u64 {
        return Err(Error::Truncated("entropy payload"));
    }
    let raw = r.bytes(bytes as usize, "entropy payload")?;
    let buf: Vec<u32> = raw
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ans::from_compressed(buf).map_err(|_| Error::Malformed("entropy payload ends in a zero word"))
}

/// Writes a bare ANS payload: `varint n`, then the `n` bytes of
/// [`write_bare_words`].
pub(crate) fn write_bare_payload(out: &mut Vec<u8>, coder: Ans) -> Result<()> {
    let mut bytes = Vec::new();
    write_bare_words(&mut bytes, coder)?;
    write_varint(out, bytes.len() as u64);
    out.extend_from_slice(&bytes);
    Ok(())
}

/// Writes the words of a bare ANS payload as little-endian `u32`s in order, without the
/// trailing zero bytes (the last word is nonzero, so at most its three high bytes are
/// dropped, and the last stored byte is nonzero). Nothing states the length: the caller's
/// framing does.
pub(crate) fn write_bare_words(out: &mut Vec<u8>, coder: Ans) -> Result<()> {
    let words = coder
        .into_compressed()
        .map_err(|_| Error::Coder("could not flush the coder"))?;
    let last_len = words
        .last()
        .map_or(0, |&w| 4 - (w.leading_zeros() / 8) as usize);
    let len = words.len().saturating_sub(1) * 4 + last_len;
    out.reserve(len);
    let start = out.len();
    for w in words {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.truncate(start + len);
    Ok(())
}

/// Reads a payload written by [`write_bare_payload`]; the word buffer is bounded by the input
/// length and `limits`.
pub(crate) fn read_bare_payload(r: &mut Reader<'_>, limits: &Limits) -> Result<Ans> {
    let len = r.varint("payload length")?;
    check_bare_len(len, limits)?;
    if len > r.remaining() as u64 {
        return Err(Error::Truncated("entropy payload"));
    }
    let raw = r.bytes(len as usize, "entropy payload")?;
    read_bare_words(raw, limits)
}

fn check_bare_len(len: u64, limits: &Limits) -> Result<()> {
    if len > limits.max_payload_bytes {
        return Err(Error::LimitExceeded {
            what: "payload bytes",
            value: len,
            limit: limits.max_payload_bytes,
        });
    }
    Ok(())
}

/// Reads the words written by [`write_bare_words`]: all of `raw`, bounded by `limits`.
pub(crate) fn read_bare_words(raw: &[u8], limits: &Limits) -> Result<Ans> {
    check_bare_len(raw.len() as u64, limits)?;
    // One representation per payload: the encoder drops every trailing zero byte.
    if raw.last() == Some(&0) {
        return Err(Error::Malformed("bare payload ends in a zero byte"));
    }
    let buf: Vec<u32> = raw
        .chunks(4)
        .map(|c| {
            let mut b = [0u8; 4];
            b.iter_mut().zip(c).for_each(|(d, &s)| *d = s);
            u32::from_le_bytes(b)
        })
        .collect();
    Ans::from_compressed(buf).map_err(|_| Error::Malformed("entropy payload ends in a zero word"))
}

/// True once a decoder has consumed exactly what the encoder produced.
pub(crate) fn coder_exhausted(coder: &Ans) -> bool {
    coder.is_empty() && coder.bulk().is_empty()
}

/// Reads and validates an alphabet size field.
pub(crate) fn read_alphabet(r: &mut Reader<'_>, limits: &Limits) -> Result<usize> {
    let k = r.varint("alphabet size")?;
    if k == 0 {
        return Err(Error::Malformed("empty alphabet"));
    }
    let limit = u64::from(limits.max_alphabet.min(MAX_ALPHABET));
    if k > limit {
        return Err(Error::LimitExceeded {
            what: "alphabet size",
            value: k,
            limit,
        });
    }
    Ok(k as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_normalized(counts: &[u64]) {
        let p = normalize(counts).unwrap();
        assert_eq!(p.len(), counts.len());
        assert_eq!(
            p.iter().map(|&x| u64::from(x)).sum::<u64>(),
            u64::from(TOTAL)
        );
        for (&c, &q) in counts.iter().zip(&p) {
            assert_eq!(c == 0, q == 0);
        }
        // Idempotent: a normalized table maps to itself.
        let again: Vec<u64> = p.iter().map(|&x| u64::from(x)).collect();
        assert_eq!(normalize(&again).unwrap(), p);
    }

    #[test]
    fn normalization_invariants() {
        check_normalized(&[1]);
        check_normalized(&[0, 5, 0]);
        check_normalized(&[1, 1]);
        check_normalized(&[3, 0, 7, 1]);
        check_normalized(&[u64::MAX, 1, 1, 0, 1]);
        check_normalized(&[1_000_000, 1, 1, 1, 1, 1, 1, 1]);
        let mut big = vec![1u64; 4096];
        big[17] = u64::MAX / 2;
        check_normalized(&big);
        check_normalized(&[u64::MAX; 4096]);
    }

    #[test]
    fn normalization_is_proportional_when_exact() {
        assert_eq!(normalize(&[1, 3]).unwrap(), vec![TOTAL / 4, 3 * TOTAL / 4]);
    }

    #[test]
    fn normalization_rejects_empty() {
        assert!(normalize(&[]).is_err());
        assert!(normalize(&[0, 0]).is_err());
    }

    #[test]
    fn exact_raw_fields_round_trip_and_cost_their_width() {
        let fields = [
            (0u32, 0u32),
            (1, 1),
            (0xabc, 12),
            (0xff_ffff, 24),
            (0x1ff_ffff, 25),
            (u32::MAX, 32),
            (0x1234_5678, 31),
            (5, 3),
        ];
        let mut coder = Ans::new();
        for &(v, b) in fields.iter().rev() {
            Raw::Exact.push(&mut coder, v, b).unwrap();
        }
        let width: u32 = fields.iter().map(|&(_, b)| b).sum();
        // The bottom field (5, 3 bits wide) has its top bit set, so the payload holds
        // exactly the fields' bits (`num_valid_bits` discounts a leading one).
        assert_eq!(coder.num_valid_bits() + 1, width as usize);
        let words = coder.into_compressed().unwrap();
        let mut dec = Ans::from_compressed(words).unwrap();
        for &(v, b) in &fields {
            assert_eq!(Raw::Exact.pop(&mut dec, b).unwrap(), v);
        }
        assert!(coder_exhausted(&dec));
        assert!(Raw::Exact.push(&mut Ans::new(), 1, 33).is_err());
    }

    #[test]
    fn raw_bits_round_trip() {
        let fields = [
            (0u32, 0u32),
            (1, 1),
            (0xabc, 12),
            (0xff_ffff, 24),
            (0x1ff_ffff, 25),
            (u32::MAX, 32),
            (0x1234_5678, 31),
        ];
        let mut coder = Ans::new();
        for &(v, b) in fields.iter().rev() {
            push_raw(&mut coder, v, b).unwrap();
        }
        let words = coder.into_compressed().unwrap();
        let mut dec = Ans::from_compressed(words).unwrap();
        for &(v, b) in &fields {
            assert_eq!(pop_raw(&mut dec, b).unwrap(), v);
        }
        assert!(coder_exhausted(&dec));
    }
}
