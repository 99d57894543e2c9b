//! The bit-packed header at the start of a mixed stream's payload: raw fields, Exp-Golomb
//! integers, count tables and two-symbol tables, and the context channels' tables built from
//! them.

use crate::context::SIGN_CONTEXTS;
use crate::model::{normalize, Ans, CodingModel, Raw};
use crate::tokens::MAG_TOKENS;
use crate::{Error, Result, PRECISION};

use super::ctx::{CtxCounts, CtxModels};
use super::CtxSpec;

/// Width of the mantissa-precision field of a count table.
const MANTISSA_FIELD_BITS: u32 = 3;
/// Largest mantissa precision a count table can select.
const MAX_MANTISSA_BITS: u32 = (1 << MANTISSA_FIELD_BITS) - 1;

/// Writes the tables of one context channel: a used bit, then (if used) the significance
/// tables, the greater-than flag tables, the magnitude table and the sign tables, each group
/// in context order.
pub(super) fn write_ctx_tables(
    header: &mut Fields,
    spec: CtxSpec,
    counts: &CtxCounts,
) -> Result<CtxModels> {
    if counts.sig.is_empty() {
        header.put(0, 1);
        return Ok(CtxModels::default());
    }
    header.put(1, 1);
    let sig_contexts = spec.sig_contexts();
    let (mut sig, mut gt) = (Vec::new(), Vec::new());
    for (out, counts, contexts) in [
        (&mut sig, &counts.sig, sig_contexts),
        (&mut gt, &counts.gt, spec.gt_contexts()),
    ] {
        for c in 0..contexts {
            let table = counts.get(2 * c..2 * c + 2).unwrap_or(&[]);
            out.push(write_binary_table(header, table)?);
        }
    }
    let mag = write_table(header, &counts.mag)?;
    let mut sign = Vec::with_capacity(SIGN_CONTEXTS);
    for c in 0..SIGN_CONTEXTS {
        let table = counts.sign.get(2 * c..2 * c + 2).unwrap_or(&[]);
        sign.push(write_binary_table(header, table)?);
    }
    Ok(CtxModels::new(sig, gt, mag, sign))
}

/// Reads the tables written by [`write_ctx_tables`].
pub(super) fn read_ctx_tables(r: &mut FieldReader<'_>, spec: CtxSpec) -> Result<CtxModels> {
    if r.get(1)? == 0 {
        return Ok(CtxModels::default());
    }
    let sig_contexts = spec.sig_contexts();
    let mut sig = Vec::with_capacity(sig_contexts);
    for _ in 0..sig_contexts {
        sig.push(read_binary_table(r)?);
    }
    let mut gt = Vec::with_capacity(spec.gt_contexts());
    for _ in 0..spec.gt_contexts() {
        gt.push(read_binary_table(r)?);
    }
    let mag = read_table(r, MAG_TOKENS as usize)?;
    let mut sign = Vec::with_capacity(SIGN_CONTEXTS);
    for _ in 0..SIGN_CONTEXTS {
        sign.push(read_binary_table(r)?);
    }
    Ok(CtxModels::new(sig, gt, mag, sign))
}

/// Header fields in read order, each at most 32 bits wide, and their total width.
#[derive(Debug, Default)]
pub(super) struct Fields {
    pub(super) fields: Vec<(u32, u32)>,
    pub(super) bits: u64,
}

impl Fields {
    /// Appends the fields of `other`.
    pub(super) fn append(&mut self, other: Fields) {
        self.fields.extend_from_slice(&other.fields);
        self.bits += other.bits;
    }

    /// A `bits`-wide field (`bits <= 64`), low 32 bits first.
    pub(super) fn put(&mut self, value: u64, bits: u32) {
        if bits == 0 {
            return;
        }
        let lo = bits.min(32);
        self.fields.push((value as u32 & low_mask(lo), lo));
        if bits > 32 {
            self.fields
                .push(((value >> 32) as u32 & low_mask(bits - 32), bits - 32));
        }
        self.bits += u64::from(bits);
    }

    /// Exp-Golomb code of order 0: with `w = v + 1` of bit length `n + 1`, `n` zero bits, a
    /// one bit, then the low `n` bits of `w`. Prefix bits are single fields because the
    /// decoder reads them one at a time.
    pub(super) fn put_eg0(&mut self, v: u64) {
        let w = u128::from(v) + 1;
        let n = 127 - w.leading_zeros();
        for _ in 0..n {
            self.put(0, 1);
        }
        self.put(1, 1);
        self.put((w & ((1u128 << n) - 1)) as u64, n);
    }
}

fn low_mask(bits: u32) -> u32 {
    if bits >= 32 {
        u32::MAX
    } else {
        (1u32 << bits) - 1
    }
}

/// Pops header fields in the order [`Fields`] wrote them.
pub(super) struct FieldReader<'c> {
    pub(super) coder: &'c mut Ans,
    pub(super) raw: Raw,
}

impl FieldReader<'_> {
    pub(super) fn get(&mut self, bits: u32) -> Result<u64> {
        let lo_bits = bits.min(32);
        let lo = u64::from(self.raw.pop(self.coder, lo_bits)?);
        if bits <= 32 {
            return Ok(lo);
        }
        let hi = u64::from(self.raw.pop(self.coder, bits - 32)?);
        Ok(lo | (hi << 32))
    }

    pub(super) fn get_eg0(&mut self) -> Result<u64> {
        let mut n = 0u32;
        while self.get(1)? == 0 {
            n += 1;
            if n > 64 {
                return Err(Error::Malformed("header integer too long"));
            }
        }
        let w = (1u128 << n) | u128::from(self.get(n)?);
        u64::try_from(w - 1).map_err(|_| Error::Malformed("header integer too large"))
    }
}

fn bit_length(c: u64) -> u32 {
    64 - c.leading_zeros()
}

fn zigzag(d: i64) -> u64 {
    ((d << 1) ^ (d >> 63)) as u64
}

fn unzigzag(z: u64) -> i64 {
    (z >> 1) as i64 ^ -((z & 1) as i64)
}

/// Rounds `c >= 1` to the nearest value with at most `mb + 1` significant bits (half up;
/// truncated instead where rounding up would leave `u64`).
fn quantize(c: u64, mb: u32) -> u64 {
    let b = bit_length(c);
    if b <= mb + 1 {
        return c;
    }
    let s0 = b - 1 - mb;
    let mut s = s0;
    let mut m = (u128::from(c) + (1u128 << (s - 1))) >> s;
    if m >> (mb + 1) != 0 {
        m >>= 1;
        s += 1;
    }
    u64::try_from(m << s).unwrap_or((c >> s0) << s0)
}

/// `log2(p) * 2^LOG_FRAC` rounded down, for `p >= 1`, by integer squaring (portable).
const LOG_FRAC: u32 = 16;

fn log2_fixed(p: u32) -> u64 {
    let ip = 31 - p.max(1).leading_zeros();
    // Mantissa in [1, 2) as Q1.31.
    let mut x = u64::from(p.max(1)) << (31 - ip);
    let mut frac = 0u64;
    for _ in 0..LOG_FRAC {
        x = (x * x) >> 31;
        frac <<= 1;
        if x >= 1 << 32 {
            x >>= 1;
            frac |= 1;
        }
    }
    (u64::from(ip) << LOG_FRAC) | frac
}

/// Writes the counts of one table and returns the model the symbols are coded with
/// (`None` for an unused table). Tries every mantissa precision and keeps the one with the
/// smallest estimated header plus payload size.
pub(super) fn write_table(header: &mut Fields, counts: &[u64]) -> Result<Option<CodingModel>> {
    let c = table_candidate(counts)?;
    header.append(c.fields);
    Ok(c.model)
}

/// A table as the header would store it: its fields, the model it gives and the estimated
/// cost of the fields plus the symbols coded with it (bits, `LOG_FRAC` fixed point).
pub(super) struct Candidate {
    fields: Fields,
    model: Option<CodingModel>,
    cost: u128,
}

impl Candidate {
    /// A table whose symbols cost nothing beyond its fields (none used, or only one).
    fn fields_only(fields: Fields, model: Option<CodingModel>) -> Self {
        Self {
            cost: u128::from(fields.bits) << LOG_FRAC,
            fields,
            model,
        }
    }
}

/// Cost of coding `counts` with probabilities `probs` (of `2^PRECISION`, `LOG_FRAC` fixed
/// point), or `None` where a counted symbol has probability zero.
fn data_cost(counts: &[u64], probs: &[u32]) -> Option<u128> {
    let mut cost = 0u128;
    for (s, &c) in counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let p = probs.get(s).copied().filter(|&p| p > 0)?;
        let bits = (u64::from(PRECISION) << LOG_FRAC) - log2_fixed(p);
        cost += u128::from(c) * u128::from(bits);
    }
    Some(cost)
}

/// Writes a one-bit choice between `trained` and a table of the stream's own for `counts`
/// (the own table's fields after the bit), whichever codes the counts in fewer estimated
/// bits (ties: the trained model), and returns the model that codes them.
pub(super) fn write_trained_table(
    header: &mut Fields,
    counts: &[u64],
    trained: &CodingModel,
) -> Result<Option<CodingModel>> {
    let own = table_candidate(counts)?;
    if data_cost(counts, trained.probs()).is_some_and(|t| t <= own.cost) {
        header.put(0, 1);
        return Ok(Some(trained.clone()));
    }
    header.put(1, 1);
    header.append(own.fields);
    Ok(own.model)
}

/// Reads what [`write_trained_table`] wrote.
pub(super) fn read_trained_table(
    r: &mut FieldReader<'_>,
    trained: &CodingModel,
) -> Result<Option<CodingModel>> {
    if r.get(1)? == 0 {
        return Ok(Some(trained.clone()));
    }
    read_table(r, trained.alphabet_size() as usize)
}

/// Writes the tables of a trained context channel that may replace them (see
/// [`MixedLayout::add_trained_ctx_channel`](crate::MixedLayout::add_trained_ctx_channel)):
/// bit 0 when every trained table serves (the trained tables can code every symbol and the
/// stream's own would save no more than the flag bits), else bit 1 and per table, in the
/// order of [`write_ctx_tables`], bit 0 (the trained one) or bit 1 and the stream's own, each
/// chosen by estimated cost. Returns `None` for all trained, else the models that code the
/// channel.
pub(super) fn write_trained_ctx_tables(
    header: &mut Fields,
    spec: CtxSpec,
    counts: &CtxCounts,
    trained: &CtxModels,
) -> Result<Option<CtxModels>> {
    if counts.sig.is_empty() {
        header.put(0, 1);
        return Ok(None);
    }
    let (t_sig, t_gt, t_mag, t_sign) = trained.parts();
    let choice = |own: Candidate, t: Option<&CodingModel>, c: &[u64]| Choice {
        trained_cost: match t {
            Some(m) => data_cost(c, m.probs()),
            None => c.iter().all(|&x| x == 0).then_some(0),
        },
        trained: t.cloned(),
        own,
    };
    let binary = |group: &[u64], models: &[Option<CodingModel>], contexts: usize| {
        (0..contexts)
            .map(|c| {
                let table = group.get(2 * c..2 * c + 2).unwrap_or(&[]);
                let t = models.get(c).and_then(Option::as_ref);
                Ok(choice(binary_candidate(table)?, t, table))
            })
            .collect::<Result<Vec<_>>>()
    };
    // Header order: significance, greater-than, magnitude, sign.
    let groups = [
        binary(&counts.sig, t_sig, spec.sig_contexts())?,
        binary(&counts.gt, t_gt, spec.gt_contexts())?,
        vec![choice(table_candidate(&counts.mag)?, t_mag, &counts.mag)],
        binary(&counts.sign, t_sign, SIGN_CONTEXTS)?,
    ];
    // Replacing tables costs one flag bit per table of the channel: only
    // worth it when the tables replaced save more than that (or a trained
    // table cannot code the symbols at all).
    let flags = groups.iter().map(Vec::len).sum::<usize>() as u128;
    let saved = groups.iter().flatten().try_fold(0u128, |acc, t| {
        let trained = t.trained_cost?;
        Some(acc + trained.saturating_sub(t.own.cost))
    });
    if saved.is_some_and(|saved| saved <= flags << LOG_FRAC) {
        header.put(0, 1);
        return Ok(None);
    }
    header.put(1, 1);
    let [sig, gt, mag, sign] = groups.map(|g| {
        g.into_iter()
            .map(|t| {
                let own = t.own_wins();
                header.put(u64::from(own), 1);
                if own {
                    header.append(t.own.fields);
                    t.own.model
                } else {
                    t.trained
                }
            })
            .collect::<Vec<_>>()
    });
    Ok(Some(CtxModels::new(
        sig,
        gt,
        mag.into_iter().flatten().next(),
        sign,
    )))
}

/// A table of a trained context channel as the encoder weighs it: the stream's own, and
/// the trained one with the estimated cost of the symbols under it (`None`: impossible).
struct Choice {
    own: Candidate,
    trained: Option<CodingModel>,
    trained_cost: Option<u128>,
}

impl Choice {
    fn own_wins(&self) -> bool {
        self.trained_cost.map_or(true, |t| self.own.cost < t)
    }
}

/// Reads what [`write_trained_ctx_tables`] wrote (`None`: every table the trained one).
pub(super) fn read_trained_ctx_tables(
    r: &mut FieldReader<'_>,
    spec: CtxSpec,
    trained: &CtxModels,
) -> Result<Option<CtxModels>> {
    if r.get(1)? == 0 {
        return Ok(None);
    }
    let (t_sig, t_gt, t_mag, t_sign) = trained.parts();
    let binary = |r: &mut FieldReader<'_>, models: &[Option<CodingModel>], contexts: usize| {
        (0..contexts)
            .map(|c| match r.get(1)? {
                0 => Ok(models.get(c).cloned().flatten()),
                _ => read_binary_table(r),
            })
            .collect::<Result<Vec<_>>>()
    };
    let sig = binary(r, t_sig, spec.sig_contexts())?;
    let gt = binary(r, t_gt, spec.gt_contexts())?;
    let mag = match r.get(1)? {
        0 => t_mag.cloned(),
        _ => read_table(r, MAG_TOKENS as usize)?,
    };
    let sign = binary(r, t_sign, SIGN_CONTEXTS)?;
    Ok(Some(CtxModels::new(sig, gt, mag, sign)))
}

/// The cheapest way [`write_table`] has of storing `counts`.
fn table_candidate(counts: &[u64]) -> Result<Candidate> {
    let used: Vec<(usize, u64)> = counts
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, c)| c > 0)
        .collect();
    match used.as_slice() {
        [] => {
            let mut fields = Fields::default();
            fields.put_eg0(0);
            return Ok(Candidate::fields_only(fields, None));
        }
        &[(symbol, _)] => {
            let mut fields = Fields::default();
            fields.put_eg0(1);
            fields.put_eg0(symbol as u64);
            let mut one = vec![0u64; counts.len()];
            if let Some(c) = one.get_mut(symbol) {
                *c = 1;
            }
            // The only symbol costs nothing.
            return Ok(Candidate::fields_only(
                fields,
                Some(CodingModel::from_counts(&one)?),
            ));
        }
        _ => {}
    }
    let mut best: Option<(u128, Fields, Vec<u64>)> = None;
    for mb in 0..=MAX_MANTISSA_BITS {
        let mut fields = Fields::default();
        let mut quantized = vec![0u64; counts.len()];
        fields.put_eg0(used.len() as u64);
        fields.put(u64::from(mb), MANTISSA_FIELD_BITS);
        let mut next = 0usize;
        let mut prev_b = None;
        for &(symbol, c) in &used {
            let q = quantize(c, mb);
            fields.put_eg0((symbol - next) as u64);
            let b = bit_length(q);
            match prev_b {
                None => fields.put_eg0(u64::from(b - 1)),
                Some(p) => fields.put_eg0(zigzag(i64::from(b) - i64::from(p))),
            }
            let mbits = mb.min(b - 1);
            fields.put((q >> (b - 1 - mbits)) & ((1u64 << mbits) - 1), mbits);
            if let Some(slot) = quantized.get_mut(symbol) {
                *slot = q;
            }
            next = symbol + 1;
            prev_b = Some(b);
        }
        let probs = normalize(&quantized)?;
        let mut cost = u128::from(fields.bits) << LOG_FRAC;
        for &(symbol, c) in &used {
            let p = probs.get(symbol).copied().unwrap_or(1);
            let bits = (u64::from(PRECISION) << LOG_FRAC) - log2_fixed(p);
            cost += u128::from(c) * u128::from(bits);
        }
        if best.as_ref().map_or(true, |(b, _, _)| cost < *b) {
            best = Some((cost, fields, quantized));
        }
    }
    let (cost, fields, quantized) = best.ok_or(Error::Coder("no table candidate"))?;
    Ok(Candidate {
        fields,
        model: Some(CodingModel::from_counts(&quantized)?),
        cost,
    })
}

/// Writes a two-symbol table in the compact binary form and returns its model (`None` for an
/// unused table): `0` unused; `10 s:1` only symbol `s`; `11 m:1 eg(16 - b) mb:3 mantissa`
/// both, where `m` is the less frequent symbol (ties: 1) and its fixed-point probability
/// `p <= 2^15` has bit length `b` and `min(mb, b - 1)` stored bits below the leading one
/// (the rest zero). The other symbol gets `2^16 - p`. The encoder rounds the exact
/// probability to `mb + 1` significant bits, choosing `mb` by estimated size.
fn write_binary_table(header: &mut Fields, counts: &[u64]) -> Result<Option<CodingModel>> {
    let c = binary_candidate(counts)?;
    header.append(c.fields);
    Ok(c.model)
}

/// How [`write_binary_table`] stores `counts`.
fn binary_candidate(counts: &[u64]) -> Result<Candidate> {
    let n0 = counts.first().copied().unwrap_or(0);
    let n1 = counts.get(1).copied().unwrap_or(0);
    let mut header = Fields::default();
    if n0 == 0 && n1 == 0 {
        header.put(0, 1);
        return Ok(Candidate::fields_only(header, None));
    }
    if n0 == 0 || n1 == 0 {
        header.put(1, 1);
        header.put(0, 1);
        header.put(u64::from(n0 == 0), 1);
        let single = if n0 == 0 { [0, 1] } else { [1, 0] };
        return Ok(Candidate::fields_only(
            header,
            Some(CodingModel::from_counts(&single)?),
        ));
    }
    let minority = u32::from(n1 <= n0);
    let (n_min, n_maj) = if minority == 1 { (n1, n0) } else { (n0, n1) };
    let total = u128::from(n_min) + u128::from(n_maj);
    // Nearest fixed-point probability, within 1..=2^15 because n_min <= n_maj.
    let exact = ((u128::from(n_min) << PRECISION) + total / 2) / total;
    let exact = u64::try_from(exact)
        .unwrap_or(1)
        .clamp(1, 1 << (PRECISION - 1));
    let mut best: Option<(u128, u32, u64)> = None;
    for mb in 0..=MAX_MANTISSA_BITS {
        let p = quantize(exact, mb).min(1 << (PRECISION - 1));
        let b = bit_length(p);
        let mut fields = Fields::default();
        fields.put_eg0(u64::from(PRECISION - b));
        let header_bits = 2 + 1 + fields.bits + u64::from(MANTISSA_FIELD_BITS + mb.min(b - 1));
        // p <= 2^15, so both probabilities are in 1..2^16.
        let cost_min = (u64::from(PRECISION) << LOG_FRAC) - log2_fixed(p as u32);
        let cost_maj =
            (u64::from(PRECISION) << LOG_FRAC) - log2_fixed((1u32 << PRECISION) - p as u32);
        let cost = (u128::from(header_bits) << LOG_FRAC)
            + u128::from(n_min) * u128::from(cost_min)
            + u128::from(n_maj) * u128::from(cost_maj);
        if best.map_or(true, |(c, _, _)| cost < c) {
            best = Some((cost, mb, p));
        }
    }
    let (cost, mb, p) = best.ok_or(Error::Coder("no table candidate"))?;
    let b = bit_length(p);
    header.put(1, 1);
    header.put(1, 1);
    header.put(u64::from(minority), 1);
    header.put_eg0(u64::from(PRECISION - b));
    header.put(u64::from(mb), MANTISSA_FIELD_BITS);
    let mbits = mb.min(b - 1);
    header.put((p >> (b - 1 - mbits)) & ((1u64 << mbits) - 1), mbits);
    Ok(Candidate {
        fields: header,
        model: binary_model(minority, p)?,
        cost,
    })
}

/// The model of a two-symbol table whose `minority` symbol has probability `p / 2^16`.
fn binary_model(minority: u32, p: u64) -> Result<Option<CodingModel>> {
    let rest = (1u64 << PRECISION) - p;
    let probs = if minority == 1 { [rest, p] } else { [p, rest] };
    CodingModel::from_counts(&probs).map(Some)
}

/// Reads a table written by [`write_binary_table`].
fn read_binary_table(r: &mut FieldReader<'_>) -> Result<Option<CodingModel>> {
    if r.get(1)? == 0 {
        return Ok(None);
    }
    if r.get(1)? == 0 {
        let single = if r.get(1)? == 1 { [0, 1] } else { [1, 0] };
        return CodingModel::from_counts(&single).map(Some);
    }
    let minority = r.get(1)? as u32;
    let e = r.get_eg0()?;
    if e > u64::from(PRECISION - 1) {
        return Err(Error::Malformed("binary model probability out of range"));
    }
    // b in 1..=16.
    let b = PRECISION - e as u32;
    let mb = r.get(MANTISSA_FIELD_BITS)? as u32;
    let mbits = mb.min(b - 1);
    let mantissa = r.get(mbits)?;
    let p = (1u64 << (b - 1)) | (mantissa << (b - 1 - mbits));
    if p > 1 << (PRECISION - 1) {
        return Err(Error::Malformed("binary model probability out of range"));
    }
    binary_model(minority, p)
}

/// Reads a table written by [`write_table`] for an alphabet of `alphabet` symbols.
pub(super) fn read_table(r: &mut FieldReader<'_>, alphabet: usize) -> Result<Option<CodingModel>> {
    let used = r.get_eg0()?;
    if used == 0 {
        return Ok(None);
    }
    if used > alphabet as u64 {
        return Err(Error::Malformed(
            "model lists more symbols than the alphabet",
        ));
    }
    let mut counts = vec![0u64; alphabet];
    let symbol_at = |next: u64, gap: u64| {
        next.checked_add(gap)
            .and_then(|s| usize::try_from(s).ok())
            .filter(|&s| s < alphabet)
            .ok_or(Error::Malformed("model symbol out of range"))
    };
    if used == 1 {
        let symbol = symbol_at(0, r.get_eg0()?)?;
        if let Some(c) = counts.get_mut(symbol) {
            *c = 1;
        }
        return CodingModel::from_counts(&counts).map(Some);
    }
    let mb = r.get(MANTISSA_FIELD_BITS)? as u32;
    let mut next = 0u64;
    let mut prev_b: Option<u32> = None;
    for _ in 0..used {
        let symbol = symbol_at(next, r.get_eg0()?)?;
        let z = r.get_eg0()?;
        let b = match prev_b {
            None => z.checked_add(1),
            Some(p) => u64::try_from(i64::from(p) + unzigzag(z)).ok(),
        }
        .filter(|b| (1..=64).contains(b))
        .ok_or(Error::Malformed("model count out of range"))? as u32;
        let mbits = mb.min(b - 1);
        let mantissa = r.get(mbits)?;
        let q = (1u64 << (b - 1)) | (mantissa << (b - 1 - mbits));
        if let Some(c) = counts.get_mut(symbol) {
            *c = q;
        }
        next = symbol as u64 + 1;
        prev_b = Some(b);
    }
    CodingModel::from_counts(&counts).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coder_exhausted;

    #[test]
    fn log2_fixed_is_accurate() {
        for p in [1u32, 2, 3, 5, 100, 4095, 32768, 65535, 65536] {
            let exact = f64::from(p).log2() * f64::from(1u32 << LOG_FRAC);
            let got = log2_fixed(p) as f64;
            assert!((exact - got).abs() < 4.0, "p={p}: {got} vs {exact}");
        }
    }

    #[test]
    fn quantize_keeps_significant_bits() {
        assert_eq!(quantize(1, 0), 1);
        assert_eq!(quantize(3, 0), 4);
        assert_eq!(quantize(5, 1), 6);
        assert_eq!(quantize(7, 7), 7);
        assert_eq!(quantize(1000, 2), 1024);
        assert_eq!(quantize(900, 2), 896);
        assert_eq!(quantize(u64::MAX, 0), 1 << 63);
        for mb in 0..=MAX_MANTISSA_BITS {
            for c in (1..5000u64).chain([u64::MAX, u64::MAX - 1, 1 << 63]) {
                let q = quantize(c, mb);
                let b = bit_length(q);
                assert!(q >= 1);
                let mbits = mb.min(b - 1);
                assert_eq!(q & ((1u64 << (b - 1 - mbits)) - 1), 0, "c={c} mb={mb}");
                // Within half a unit of the last kept bit (or truncated at the top).
                let unit = 1u128 << (bit_length(c) - 1 - mb.min(bit_length(c) - 1));
                assert!(u128::from(q.abs_diff(c)) <= unit, "c={c} mb={mb} q={q}");
            }
        }
    }

    #[test]
    fn binary_tables_round_trip() {
        let cases: &[[u64; 2]] = &[
            [0, 0],
            [5, 0],
            [0, 1],
            [1, 1],
            [1, 1_000_000],
            [1_000_000, 1],
            [3, 7],
            [65_536, 65_535],
            [u64::MAX, 1],
            [u64::MAX / 2, u64::MAX / 2],
            [12_345, 678],
        ];
        let mut f = Fields::default();
        let mut written = Vec::new();
        for counts in cases {
            written.push(write_binary_table(&mut f, counts).unwrap());
        }
        let mut coder = Ans::new();
        for &(v, b) in f.fields.iter().rev() {
            Raw::Scaled.push(&mut coder, v, b).unwrap();
        }
        let mut dec = Ans::from_compressed(coder.into_compressed().unwrap()).unwrap();
        let mut r = FieldReader {
            coder: &mut dec,
            raw: Raw::Scaled,
        };
        for (counts, model) in cases.iter().zip(&written) {
            let read = read_binary_table(&mut r).unwrap();
            assert_eq!(
                read.as_ref().map(|m| m.probs().to_vec()),
                model.as_ref().map(|m| m.probs().to_vec()),
                "{counts:?}"
            );
            match (counts, model) {
                ([0, 0], None) => {}
                (_, Some(m)) => {
                    let p = m.probs();
                    assert_eq!(p.iter().sum::<u32>(), 1 << PRECISION);
                    assert_eq!((p[0] > 0, p[1] > 0), (counts[0] > 0, counts[1] > 0));
                    // The rounded probability stays close to the exact one, as far as
                    // 16-bit fixed point can represent it.
                    if counts[0] > 0 && counts[1] > 0 {
                        let unit = 1.0 / f64::from(1u32 << PRECISION);
                        let exact = (counts[1] as f64 / (counts[0] as f64 + counts[1] as f64))
                            .clamp(unit, 1.0 - unit);
                        let got = f64::from(p[1]) / f64::from(1u32 << PRECISION);
                        assert!(
                            (got / exact).log2().abs() < 0.5,
                            "{counts:?}: {got} vs {exact}"
                        );
                    }
                }
                _ => panic!("{counts:?}: unexpected table"),
            }
        }
        assert!(coder_exhausted(&dec));
    }

    #[test]
    fn header_integers_round_trip() {
        let values = [
            0u64,
            1,
            2,
            3,
            7,
            8,
            1000,
            u64::from(u32::MAX),
            u64::MAX - 1,
            u64::MAX,
        ];
        let mut f = Fields::default();
        for &v in &values {
            f.put_eg0(v);
            f.put(v, 64);
            f.put(v & 0x1f, 5);
        }
        let mut coder = Ans::new();
        for &(v, b) in f.fields.iter().rev() {
            Raw::Scaled.push(&mut coder, v, b).unwrap();
        }
        let mut dec = Ans::from_compressed(coder.into_compressed().unwrap()).unwrap();
        let mut r = FieldReader {
            coder: &mut dec,
            raw: Raw::Scaled,
        };
        for &v in &values {
            assert_eq!(r.get_eg0().unwrap(), v);
            assert_eq!(r.get(64).unwrap(), v);
            assert_eq!(r.get(5).unwrap(), v & 0x1f);
        }
        assert!(coder_exhausted(&dec));
        for d in [0i64, 1, -1, 63, -64, i64::MAX, i64::MIN] {
            assert_eq!(unzigzag(zigzag(d)), d);
        }
    }
}
