//! Context channels: their per-context models, the symbols a block is coded as, and the
//! decoding of a block.

use crate::context::{
    sig_context, value_contexts, Pos, Positions, SigBits, StepSums, GT_FLAGS, MAG_CONTEXTS,
    MAX_CLASSES, MAX_REFS, SIGN_CONTEXTS, SIG_PER_CLASS,
};
use crate::model::{Ans, Binary, CodingModel, Raw};
use crate::tokens::{uint_extra_bits, uint_join, uint_split, MAG_TOKENS};
use crate::{CtxModelSet, Error, Result};

use super::{CtxSpec, Table};

/// Symbol counts of one context channel, flattened per context; allocated on first use.
#[derive(Debug, Clone, Default)]
pub(super) struct CtxCounts {
    /// `2` counts per significance context.
    pub(super) sig: Vec<u64>,
    /// `2` counts per greater-than flag context.
    pub(super) gt: Vec<u64>,
    /// `MAG_TOKENS` counts of the magnitude model.
    pub(super) mag: Vec<u64>,
    /// `2` counts per sign context.
    pub(super) sign: Vec<u64>,
}

impl CtxCounts {
    pub(super) fn count(&mut self, spec: CtxSpec, table: Table, symbol: u32) {
        let (counts, contexts, alphabet, ctx) = match table {
            Table::Sig(c) => (&mut self.sig, spec.sig_contexts(), 2, usize::from(c)),
            Table::Gt(c) => (&mut self.gt, spec.gt_contexts(), 2, usize::from(c)),
            Table::Mag => (&mut self.mag, 1, MAG_TOKENS as usize, 0),
            Table::Sign(c) => (&mut self.sign, SIGN_CONTEXTS, 2, usize::from(c)),
            _ => return,
        };
        if counts.is_empty() {
            counts.resize(contexts * alphabet, 0);
        }
        let i = ctx * alphabet + symbol as usize;
        if let Some(c) = counts.get_mut(i) {
            *c += 1;
        }
    }
}

/// The models of one context channel, per context (`None`: the context never occurred),
/// with their binary models in the compact form the coding loops index directly.
#[derive(Debug, Clone, Default)]
pub(crate) struct CtxModels {
    sig: Vec<Option<CodingModel>>,
    gt: Vec<Option<CodingModel>>,
    mag: Option<CodingModel>,
    sign: Vec<Option<CodingModel>>,
    fast: CtxTables,
}

/// [`Binary`] forms of the models of a context channel; contexts beyond a channel's models
/// are [`Binary::MISSING`].
#[derive(Debug, Clone)]
struct CtxTables {
    sig: [Binary; MAX_SIG_CONTEXTS],
    gt: [Binary; GT_PER_STATE * MAX_REFS as usize],
    sign: [Binary; SIGN_CONTEXTS],
}

/// The models of a context channel: significance, greater-than, magnitude, sign.
pub(super) type CtxParts<'a> = (
    &'a [Option<CodingModel>],
    &'a [Option<CodingModel>],
    Option<&'a CodingModel>,
    &'a [Option<CodingModel>],
);

/// The compact forms and the models of one group of binary contexts, and a context in it.
type BinaryGroup<'a> = (&'a [Binary], &'a [Option<CodingModel>], usize);

/// Significance contexts of a channel with the most classes and reference states.
const MAX_SIG_CONTEXTS: usize = MAX_CLASSES as usize * SIG_PER_CLASS * MAX_REFS as usize;

impl Default for CtxTables {
    fn default() -> Self {
        Self {
            sig: [Binary::MISSING; MAX_SIG_CONTEXTS],
            gt: [Binary::MISSING; GT_PER_STATE * MAX_REFS as usize],
            sign: [Binary::MISSING; SIGN_CONTEXTS],
        }
    }
}

/// Error of a context without a model, on the decoder's side.
const NO_MODEL_DECODE: Error = Error::Malformed("context has no model in this stream");
/// Error of a context without a model, on the encoder's side.
const NO_MODEL_ENCODE: Error = Error::Coder("context symbol without a model");

impl CtxModels {
    pub(crate) fn new(
        sig: Vec<Option<CodingModel>>,
        gt: Vec<Option<CodingModel>>,
        mag: Option<CodingModel>,
        sign: Vec<Option<CodingModel>>,
    ) -> Self {
        let mut fast = CtxTables::default();
        for (out, models) in [
            (&mut fast.sig[..], &sig),
            (&mut fast.gt[..], &gt),
            (&mut fast.sign[..], &sign),
        ] {
            for (b, m) in out.iter_mut().zip(models) {
                *b = Binary::of(m.as_ref());
            }
        }
        Self {
            sig,
            gt,
            mag,
            sign,
            fast,
        }
    }

    /// The models in header order: significance, greater-than, magnitude, sign.
    pub(super) fn parts(&self) -> CtxParts<'_> {
        (&self.sig, &self.gt, self.mag.as_ref(), &self.sign)
    }

    /// The binary models of `table`: compact forms and the models themselves.
    #[inline(always)]
    fn binary(&self, table: Table) -> Option<BinaryGroup<'_>> {
        match table {
            Table::Sig(c) => Some((&self.fast.sig, &self.sig, usize::from(c))),
            Table::Gt(c) => Some((&self.fast.gt, &self.gt, usize::from(c))),
            Table::Sign(c) => Some((&self.fast.sign, &self.sign, usize::from(c))),
            _ => None,
        }
    }

    /// Pops a binary symbol of context `c` of one of the binary groups (`fast`, `models`).
    #[inline(always)]
    fn decode_in(
        coder: &mut Ans,
        fast: &[Binary],
        models: &[Option<CodingModel>],
        c: usize,
    ) -> Result<u32> {
        fast.get(c).copied().unwrap_or_default().decode(
            coder,
            || models.get(c).and_then(Option::as_ref),
            NO_MODEL_DECODE,
        )
    }

    #[inline(always)]
    fn decode_sig(&self, coder: &mut Ans, c: usize) -> Result<u32> {
        Self::decode_in(coder, &self.fast.sig, &self.sig, c)
    }

    #[inline(always)]
    fn decode_gt(&self, coder: &mut Ans, c: usize) -> Result<u32> {
        Self::decode_in(coder, &self.fast.gt, &self.gt, c)
    }

    #[inline(always)]
    fn decode_sign(&self, coder: &mut Ans, c: usize) -> Result<u32> {
        Self::decode_in(coder, &self.fast.sign, &self.sign, c)
    }

    /// Pops a magnitude token and its extra bits; returns the magnitude minus 3.
    fn decode_mag(&self, coder: &mut Ans, raw: Raw) -> Result<u32> {
        let t = self.mag.as_ref().ok_or(NO_MODEL_DECODE)?.decode(coder)?;
        let extra = raw.pop(coder, uint_extra_bits(t))?;
        uint_join(t, extra).ok_or(Error::Malformed("token out of range"))
    }

    /// Pushes `symbol` of `table`, as the model [`get`](Self::get) returns would.
    #[inline(always)]
    pub(super) fn encode(&self, coder: &mut Ans, table: Table, symbol: u32) -> Result<()> {
        match self.binary(table) {
            Some((fast, models, c)) => fast.get(c).copied().unwrap_or_default().encode(
                coder,
                symbol,
                || models.get(c).and_then(Option::as_ref),
                NO_MODEL_ENCODE,
            ),
            None => self
                .get(table)
                .ok_or(NO_MODEL_ENCODE)?
                .encode(coder, symbol),
        }
    }

    fn get(&self, table: Table) -> Option<&CodingModel> {
        let (models, c) = match table {
            Table::Sig(c) => (&self.sig, usize::from(c)),
            Table::Gt(c) => (&self.gt, usize::from(c)),
            Table::Mag => return self.mag.as_ref(),
            Table::Sign(c) => (&self.sign, usize::from(c)),
            _ => return None,
        };
        models.get(c).and_then(Option::as_ref)
    }
}

/// Where the models of a context channel come from, on either side of the stream.
#[derive(Debug, Clone)]
pub(super) enum CtxSource {
    /// Built from the data and stored in the stream header.
    Data(Box<CtxModels>),
    /// Trained tables shared by encoder and decoder.
    External(CtxModelSet),
}

impl CtxSource {
    pub(super) fn models(&self) -> &CtxModels {
        match self {
            Self::Data(models) => models,
            Self::External(set) => set.models(),
        }
    }
}

/// Checks per-position bytes of a block of `values` values (`xs.len() == values`) against
/// the channel's `limit` on them; `out_of_range` makes the error of the first byte at or
/// above it. The largest, found without branches, says whether to look for that one.
fn check_positions(
    values: usize,
    xs: &[u8],
    limit: u8,
    out_of_range: impl FnOnce(u8) -> Error,
) -> Result<()> {
    if xs.len() != values {
        return Err(Error::LengthMismatch {
            values: values as u64,
            classes: xs.len() as u64,
        });
    }
    if xs.iter().fold(0u8, |m, &x| m.max(x)) < limit {
        return Ok(());
    }
    match xs.iter().copied().find(|&x| x >= limit) {
        Some(x) => Err(out_of_range(x)),
        None => Ok(()),
    }
}

/// Checks a block's classes against its context channel.
pub(crate) fn check_classes(spec: CtxSpec, values: usize, classes: &[u8]) -> Result<()> {
    check_positions(values, classes, spec.classes, |class| {
        Error::ClassOutOfRange {
            class,
            classes: spec.classes,
        }
    })
}

/// Checks a block's reference states against its context channel: none (every state 0) or
/// one per value, each below the channel's state count.
pub(crate) fn check_refs(spec: CtxSpec, values: usize, refs: &[u8]) -> Result<()> {
    if refs.is_empty() {
        return Ok(());
    }
    check_positions(values, refs, spec.refs, |state| Error::RefOutOfRange {
        state,
        states: spec.refs,
    })
}

/// The reference state of position `i` (0 where `refs` is empty).
#[inline(always)]
fn ref_state(refs: &[u8], i: usize) -> usize {
    refs.get(i).map_or(0, |&r| usize::from(r))
}

/// Greater-than flag contexts of one reference state.
const GT_PER_STATE: usize = GT_FLAGS * MAG_CONTEXTS;

/// Calls `emit(table, symbol, extra_bits, extra)` for every symbol of a context-channel block
/// in decoding order: per position its significance flag, then for a nonzero value the
/// greater-than flags (stopping at the first 0), the magnitude token with its extra bits if
/// both flags are 1, and the sign. `refs` holds the positions' reference states (or is
/// empty: all 0), checked by [`check_refs`].
pub(crate) fn ctx_symbols(
    values: &[i32],
    classes: &[u8],
    refs: &[u8],
    spec: CtxSpec,
    emit: impl FnMut(Table, u32, u32, u32),
) {
    ctx_symbols_at(
        values,
        refs,
        spec.class_contexts(),
        Positions::new(classes, spec.stride),
        emit,
    );
}

/// [`ctx_symbols`] for a block whose positions have the given geometry (one per value), with
/// `class_contexts` significance contexts per reference state.
pub(super) fn ctx_symbols_at(
    values: &[i32],
    refs: &[u8],
    class_contexts: usize,
    positions: impl Iterator<Item = Pos>,
    mut emit: impl FnMut(Table, u32, u32, u32),
) {
    let mut sums = StepSums::default();
    for (i, (&v, p)) in values.iter().zip(positions).enumerate() {
        sums.enter(&p);
        // Context indices are below 512, 64 and 9 (see `context`).
        let r = ref_state(refs, i);
        let sig = sig_context(values, &p, &sums) + r * class_contexts;
        emit(Table::Sig(sig as u16), u32::from(v != 0), 0, 0);
        if v == 0 {
            continue;
        }
        let (mag, sign) = value_contexts(values, &p, &sums);
        sums.add(v);
        let a = v.unsigned_abs();
        let mut above = true;
        for k in 0..GT_FLAGS {
            above = a > k as u32 + 1;
            emit(gt_table(r, k, mag), u32::from(above), 0, 0);
            if !above {
                break;
            }
        }
        if above {
            let (t, bits, extra) = uint_split(a - 1 - GT_FLAGS as u32);
            emit(Table::Mag, t, bits, extra);
        }
        emit(Table::Sign(sign as u8), u32::from(v < 0), 0, 0);
    }
}

/// The table of greater-than flag `k` in magnitude context `mag` of reference state `r`.
fn gt_table(r: usize, k: usize, mag: usize) -> Table {
    // Below MAX_REFS * GT_PER_STATE = 64.
    Table::Gt((r * GT_PER_STATE + k * MAG_CONTEXTS + mag) as u8)
}

/// Decodes the values of a context-channel block with the given geometry (one position per
/// value) into `block`, which holds zeros (and one more past the positions); on an error,
/// returns how many positions were decoded before it. `refs` and `class_contexts` are as in
/// [`ctx_symbols_at`].
pub(super) fn decode_ctx_block(
    coder: &mut Ans,
    raw: Raw,
    models: &CtxModels,
    refs: &[u8],
    class_contexts: usize,
    positions: impl Iterator<Item = Pos>,
    block: &mut [i32],
) -> core::result::Result<(), (usize, Error)> {
    let mut sums = StepSums::default();
    // Blocks whose links are all below 256 (the codec's have 96 or 192 values) keep which
    // positions are nonzero in a fixed array, read without bounds checks.
    let mut sig = SigBits::new(block.len());
    for (i, p) in positions.enumerate() {
        sums.enter(&p);
        let r = ref_state(refs, i);
        let c = match &sig {
            Some(bits) => bits.context(&p, &sums),
            None => sig_context(block, &p, &sums),
        } + r * class_contexts;
        let ctx = (c, r * GT_PER_STATE);
        let v = decode_ctx_value(coder, raw, models, block, &p, &sums, ctx).map_err(|e| (i, e))?;
        if v != 0 {
            sums.add(v);
            if let Some(slot) = block.get_mut(i) {
                *slot = v;
            }
            if let Some(bits) = &mut sig {
                bits.set(i);
            }
        }
    }
    Ok(())
}

/// Decodes position `p` of a context-channel block whose earlier values are in `block`, with
/// significance context `sig_ctx` (its [`sig_context`] and reference part) and the reference
/// part `gt_base` of its greater-than contexts.
#[inline(always)]
fn decode_ctx_value(
    coder: &mut Ans,
    raw: Raw,
    models: &CtxModels,
    block: &[i32],
    p: &Pos,
    sums: &StepSums,
    (sig_ctx, gt_base): (usize, usize),
) -> Result<i32> {
    if models.decode_sig(coder, sig_ctx)? == 0 {
        return Ok(0);
    }
    let (mag, sign) = value_contexts(block, p, sums);
    // `v` is the magnitude minus one.
    let mut v = 0u32;
    let mut above = true;
    for k in 0..GT_FLAGS {
        above = models.decode_gt(coder, gt_base + k * MAG_CONTEXTS + mag)? == 1;
        if !above {
            break;
        }
        v = k as u32 + 1;
    }
    if above {
        v = models
            .decode_mag(coder, raw)?
            .checked_add(GT_FLAGS as u32)
            .ok_or(Error::Malformed("value outside i32"))?;
    }
    let negative = models.decode_sign(coder, sign)? == 1;
    let magnitude = i64::from(v) + 1;
    i32::try_from(if negative { -magnitude } else { magnitude })
        .map_err(|_| Error::Malformed("value outside i32"))
}
