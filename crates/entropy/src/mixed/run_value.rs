//! Run/value coefficient channels: each nonzero value of a block preceded by the length of
//! the zero run before it, both as tokens of per-channel models. Reference code: the codec
//! codes its coefficients on context channels.

use crate::model::CodingModel;
use crate::reference::{RUN_CONTINUES, VALUE_ALPHABET};
use crate::tokens::{uint_extra_bits, uint_join, uint_split, MAG_TOKENS, UINT_TOKENS};
use crate::{Error, Result};

use super::encoder::Item;
use super::header::{read_table, write_table, FieldReader, Fields};
use super::layout::MAX_IDS;
use super::{MixedDecoder, MixedEncoder, MixedLayout, Table};

/// Run token meaning "the rest of the block is zero" (end of block).
const EOB: u32 = 0;
/// Run tokens: `EOB`, then `1 + t` for hybrid-code token `t` of the run length.
const RUN_TOKENS: u32 = UINT_TOKENS + 1;

/// Identifies a coefficient channel of a mixed stream: the `n`-th channel registered (counting
/// from 0) is `CoeffChannel(n)`, independently of how models and channels are interleaved.
///
/// Reference code (feature `reference-coders`): the codec codes its coefficients on context
/// channels ([`CtxChannel`](crate::CtxChannel)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CoeffChannel(pub u16);

impl Item {
    /// A run or value token of channel `id` for the hybrid code of `v`, from token `base` on.
    fn token(table: Table, id: u16, base: u32, v: u32) -> Self {
        let (t, bits, extra) = uint_split(v);
        Self {
            table,
            // bits <= 30 for any u32.
            bits: bits as u8,
            id,
            symbol: base + t,
            extra,
        }
    }
}

/// Token counts of one channel; allocated on first use so that large layouts stay cheap.
#[derive(Debug, Clone, Default)]
pub(super) struct ChannelCounts {
    run: Vec<u64>,
    value: Vec<u64>,
}

/// The models of one channel (`None`: unused in this stream; the value model is also unused
/// in a channel of zeros only).
#[derive(Debug, Clone)]
pub(super) struct ChannelModels {
    pub(super) run: Option<CodingModel>,
    pub(super) value: Option<CodingModel>,
}

/// Writes the tables of one channel: the run table, then the value table if the run table is
/// used.
pub(super) fn write_channel_tables(
    header: &mut Fields,
    counts: &ChannelCounts,
) -> Result<ChannelModels> {
    let run = write_table(header, &counts.run)?;
    let value = if run.is_some() {
        write_table(header, &counts.value)?
    } else {
        None
    };
    Ok(ChannelModels { run, value })
}

/// Reads the tables written by [`write_channel_tables`]; an `empty` stream has none.
pub(super) fn read_channel_tables(r: &mut FieldReader<'_>, empty: bool) -> Result<ChannelModels> {
    let run = if empty {
        None
    } else {
        read_table(r, RUN_TOKENS as usize)?
    };
    let value = if run.is_some() {
        read_table(r, VALUE_ALPHABET as usize)?
    } else {
        None
    };
    Ok(ChannelModels { run, value })
}

impl MixedLayout {
    /// Registers a coefficient channel.
    pub fn add_coeff_channel(&mut self) -> CoeffChannel {
        if self.channels >= MAX_IDS {
            self.overfull = true;
            return CoeffChannel(u16::MAX);
        }
        self.channels += 1;
        CoeffChannel((self.channels - 1) as u16)
    }

    /// Number of coefficient channels.
    pub fn num_coeff_channels(&self) -> usize {
        self.channels
    }

    fn check_channel(&self, ch: CoeffChannel) -> Result<usize> {
        let i = usize::from(ch.0);
        if i >= self.channels {
            return Err(Error::UnknownId {
                what: "coefficient channel",
                id: ch.0,
            });
        }
        Ok(i)
    }
}

impl MixedEncoder {
    /// Registers a coefficient channel (see [`MixedLayout::add_coeff_channel`]).
    pub fn add_coeff_channel(&mut self) -> CoeffChannel {
        let id = self.layout.add_coeff_channel();
        self.channels
            .resize_with(self.layout.channels, ChannelCounts::default);
        id
    }

    /// Appends one block of coefficients on channel `ch`; the decoder must ask for the same
    /// number of values ([`MixedDecoder::next_coeffs`]). An empty block codes nothing.
    ///
    /// Within a block, each nonzero value is preceded by the length of the zero run before it;
    /// zeros after the last nonzero value cost a single end-of-block token.
    pub fn push_coeffs(&mut self, ch: CoeffChannel, values: &[i32]) -> Result<()> {
        self.layout.check()?;
        let index = self.layout.check_channel(ch)?;
        self.grow(values.len() as u64)?;
        let Some(counts) = self.channels.get_mut(index) else {
            return Err(Error::UnknownId {
                what: "coefficient channel",
                id: ch.0,
            });
        };
        let mut emit = |item: Item| {
            let (table, size) = if item.table == Table::Run {
                (&mut counts.run, RUN_TOKENS)
            } else {
                (&mut counts.value, VALUE_ALPHABET)
            };
            if table.is_empty() {
                table.resize(size as usize, 0);
            }
            if let Some(c) = table.get_mut(item.symbol as usize) {
                *c += 1;
            }
            self.items.push(item);
        };
        let mut run: u64 = 0;
        for &v in values {
            if v == 0 {
                run += 1;
                continue;
            }
            while run >= u64::from(RUN_CONTINUES) {
                emit(Item::token(Table::Run, ch.0, 1, RUN_CONTINUES));
                run -= u64::from(RUN_CONTINUES);
            }
            // run < RUN_CONTINUES here.
            emit(Item::token(Table::Run, ch.0, 1, run as u32));
            let base = if v > 0 { 0 } else { MAG_TOKENS };
            emit(Item::token(Table::Value, ch.0, base, v.unsigned_abs() - 1));
            run = 0;
        }
        if run > 0 {
            emit(Item {
                table: Table::Run,
                bits: 0,
                id: ch.0,
                symbol: EOB,
                extra: 0,
            });
        }
        Ok(())
    }
}

impl MixedDecoder<'_> {
    /// Decodes a block of `n` coefficients pushed on `ch` and appends them to `out`.
    ///
    /// Fails with [`Error::EndOfStream`] (decoding nothing) if fewer than `n` symbols remain
    /// in the stream, which also bounds `n` by [`Limits::max_symbols`](crate::Limits::max_symbols). On a decoding error
    /// `out` may hold part of the block.
    pub fn next_coeffs(&mut self, ch: CoeffChannel, n: usize, out: &mut Vec<i32>) -> Result<()> {
        let models = self
            .channels
            .get(usize::from(ch.0))
            .ok_or(Error::UnknownId {
                what: "coefficient channel",
                id: ch.0,
            })?;
        let n64 = n as u64;
        self.check_available(n64)?;
        if n == 0 {
            return Ok(());
        }
        let run_model = models
            .run
            .as_ref()
            .ok_or(Error::Malformed("channel has no symbols in this stream"))?;
        out.reserve(n);
        let mut left = n64;
        while left > 0 {
            let token = run_model.decode(&mut self.coder)?;
            if token == EOB {
                push_zeros(out, left);
                break;
            }
            let t = token - 1;
            let extra = self.raw.pop(&mut self.coder, uint_extra_bits(t))?;
            let run = uint_join(t, extra).ok_or(Error::Malformed("token out of range"))?;
            let run64 = u64::from(run);
            // A run is always followed by at least one more value of the block.
            if run64 >= left {
                return Err(Error::Malformed("zero run longer than the block"));
            }
            push_zeros(out, run64);
            left -= run64;
            if run == RUN_CONTINUES {
                continue;
            }
            let value_model = models
                .value
                .as_ref()
                .ok_or(Error::Malformed("channel has no value model"))?;
            let token = value_model.decode(&mut self.coder)?;
            let (t, negative) = if token < MAG_TOKENS {
                (token, false)
            } else {
                (token - MAG_TOKENS, true)
            };
            let extra = self.raw.pop(&mut self.coder, uint_extra_bits(t))?;
            let v = uint_join(t, extra).ok_or(Error::Malformed("token out of range"))?;
            let magnitude = i64::from(v) + 1;
            let value = i32::try_from(if negative { -magnitude } else { magnitude })
                .map_err(|_| Error::Malformed("value outside i32"))?;
            out.push(value);
            left -= 1;
        }
        self.remaining -= n64;
        Ok(())
    }
}

/// Appends `n` zeros; `n` never exceeds the block length the caller asked for.
fn push_zeros(out: &mut Vec<i32>, n: u64) {
    let n = usize::try_from(n).unwrap_or(usize::MAX);
    out.resize(out.len().saturating_add(n), 0);
}
