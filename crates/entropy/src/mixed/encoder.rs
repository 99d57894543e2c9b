//! The encoder of a mixed stream: buffers every pushed item, then codes header and items
//! in reverse at `finish`.

use crate::bytes::write_varint;
use crate::context::{GeometryCache, Layout, Positions};
use crate::model::{write_bare_payload, write_bare_words, write_payload, Ans, CodingModel, Raw};
use crate::{CategoricalModel, CtxModelSet, Error, Result, StreamKind, FORMAT_VERSION};

use super::ctx::{
    check_classes, check_refs, ctx_symbols, ctx_symbols_at, CtxCounts, CtxModels, CtxSource,
};
use super::header::{
    write_ctx_tables, write_table, write_trained_ctx_tables, write_trained_table, Fields,
};
use super::layout::{MixedLayout, Slot};
#[cfg(feature = "reference-coders")]
use super::run_value::{write_channel_tables, ChannelCounts, ChannelModels};
use super::{CtxChannel, CtxSpec, ModelId, Table};

/// One buffered symbol: a categorical symbol or a coefficient token with its raw extra bits,
/// or a placeholder for a whole context-channel block.
#[derive(Debug, Clone, Copy)]
pub(super) struct Item {
    pub(super) table: Table,
    pub(super) bits: u8,
    pub(super) id: u16,
    pub(super) symbol: u32,
    pub(super) extra: u32,
}

/// Encoder for a mixed stream: register models and channels, push symbols and coefficient
/// blocks in any interleaving, then [`finish`](Self::finish) once.
///
/// Everything is buffered and coded in reverse at the end (ANS is last-in first-out), so the
/// decoder returns items in push order.
#[derive(Debug, Clone)]
pub struct MixedEncoder {
    pub(super) layout: MixedLayout,
    /// Symbol counts per data model (empty for external models and until first use).
    counts: Vec<Vec<u64>>,
    /// Token counts per run/value channel.
    #[cfg(feature = "reference-coders")]
    pub(super) channels: Vec<ChannelCounts>,
    ctx: Vec<CtxCounts>,
    pub(super) items: Vec<Item>,
    /// Values and classes of the context-channel blocks, concatenated in push order, and
    /// each block's length; a block's symbols are derived again at `finish`, which takes
    /// far less memory than buffering one item per position.
    ctx_values: Vec<i32>,
    ctx_classes: Vec<u8>,
    /// Reference states of the context blocks' positions (0 where none were given).
    ctx_refs: Vec<u8>,
    ctx_lens: Vec<usize>,
    total: u64,
}

impl Default for MixedEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl MixedEncoder {
    /// An encoder with an empty layout.
    pub fn new() -> Self {
        Self::with_layout(MixedLayout::new())
    }

    /// An encoder for a prepared layout (more models and channels may still be added).
    pub fn with_layout(layout: MixedLayout) -> Self {
        let counts = vec![Vec::new(); layout.models.len()];
        #[cfg(feature = "reference-coders")]
        let channels = vec![ChannelCounts::default(); layout.channels];
        let ctx = vec![CtxCounts::default(); layout.ctx.len()];
        Self {
            layout,
            counts,
            #[cfg(feature = "reference-coders")]
            channels,
            ctx,
            items: Vec::new(),
            ctx_values: Vec::new(),
            ctx_classes: Vec::new(),
            ctx_refs: Vec::new(),
            ctx_lens: Vec::new(),
            total: 0,
        }
    }

    /// The layout registered so far; a decoder needs an equal one.
    pub fn layout(&self) -> &MixedLayout {
        &self.layout
    }

    /// Registers a model known to both sides (see [`MixedLayout::add_external_model`]).
    pub fn add_external_model(&mut self, model: CategoricalModel) -> ModelId {
        let id = self.layout.add_external_model(model);
        self.counts.resize_with(self.layout.models.len(), Vec::new);
        id
    }

    /// Registers a model built from the data (see [`MixedLayout::add_data_model`]).
    pub fn add_data_model(&mut self, alphabet_size: u32) -> Result<ModelId> {
        let id = self.layout.add_data_model(alphabet_size)?;
        self.counts.resize_with(self.layout.models.len(), Vec::new);
        Ok(id)
    }

    /// Registers a context-coded coefficient channel (see [`MixedLayout::add_ctx_channel`]).
    pub fn add_ctx_channel(&mut self, classes: u8) -> Result<CtxChannel> {
        self.add_ctx_channel_strided(classes, 1)
    }

    /// Registers a context-coded coefficient channel of interleaved signals (see
    /// [`MixedLayout::add_ctx_channel_strided`]).
    pub fn add_ctx_channel_strided(&mut self, classes: u8, stride: u8) -> Result<CtxChannel> {
        self.add_ctx_channel_with_refs(classes, stride, 1)
    }

    /// Registers a context-coded coefficient channel with reference states (see
    /// [`MixedLayout::add_ctx_channel_with_refs`]).
    pub fn add_ctx_channel_with_refs(
        &mut self,
        classes: u8,
        stride: u8,
        refs: u8,
    ) -> Result<CtxChannel> {
        let id = self
            .layout
            .add_ctx_channel_with_refs(classes, stride, refs)?;
        self.ctx
            .resize_with(self.layout.ctx.len(), CtxCounts::default);
        Ok(id)
    }

    /// Registers a context-coded coefficient channel with trained models known to both
    /// sides (see [`MixedLayout::add_external_ctx_channel`]).
    pub fn add_external_ctx_channel(&mut self, models: CtxModelSet) -> Result<CtxChannel> {
        let id = self.layout.add_external_ctx_channel(models)?;
        self.ctx
            .resize_with(self.layout.ctx.len(), CtxCounts::default);
        Ok(id)
    }

    /// Registers a trained model a stream may replace by its own table (see
    /// [`MixedLayout::add_trained_model`]).
    pub fn add_trained_model(&mut self, model: CategoricalModel) -> ModelId {
        let id = self.layout.add_trained_model(model);
        self.counts.resize_with(self.layout.models.len(), Vec::new);
        id
    }

    /// Registers a trained context channel whose tables a stream may replace by its own (see
    /// [`MixedLayout::add_trained_ctx_channel`]).
    pub fn add_trained_ctx_channel(&mut self, models: CtxModelSet) -> Result<CtxChannel> {
        let id = self.layout.add_trained_ctx_channel(models)?;
        self.ctx
            .resize_with(self.layout.ctx.len(), CtxCounts::default);
        Ok(id)
    }

    /// Number of symbols plus coefficient values pushed so far.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// True if nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    pub(super) fn grow(&mut self, n: u64) -> Result<()> {
        self.total = self.total.checked_add(n).ok_or(Error::LimitExceeded {
            what: "symbol count",
            value: u64::MAX,
            limit: u64::MAX,
        })?;
        Ok(())
    }

    /// Appends one symbol coded with `model`.
    ///
    /// Fails with [`Error::UnknownId`] for an unregistered model, [`Error::SymbolOutOfRange`]
    /// outside the model's alphabet and [`Error::SymbolNotInModel`] for a zero-probability
    /// symbol of an external model; nothing is pushed then.
    pub fn push(&mut self, model: ModelId, symbol: u32) -> Result<()> {
        self.layout.check()?;
        let (alphabet_size, data) = self.layout.slot(model)?.alphabet();
        if symbol >= alphabet_size {
            return Err(Error::SymbolOutOfRange {
                symbol,
                alphabet_size,
            });
        }
        if let Slot::External(m) = self.layout.slot(model)? {
            if !m.coding().contains(symbol) {
                return Err(Error::SymbolNotInModel(symbol));
            }
        }
        self.grow(1)?;
        if let (true, Some(counts)) = (data, self.counts.get_mut(usize::from(model.0))) {
            if counts.is_empty() {
                counts.resize(alphabet_size as usize, 0);
            }
            if let Some(c) = counts.get_mut(symbol as usize) {
                *c += 1;
            }
        }
        self.items.push(Item {
            table: Table::Model,
            bits: 0,
            id: model.0,
            symbol,
            extra: 0,
        });
        Ok(())
    }

    /// Appends one block of coefficients on context channel `ch`, with the class of every
    /// position (`classes.len() == values.len()`, each below the channel's class count); the
    /// decoder must pass the same classes ([`MixedDecoder::next_coeffs_ctx`](crate::MixedDecoder::next_coeffs_ctx)). An empty block
    /// codes nothing.
    ///
    /// Every position costs a significance flag modeled in its context (class, last step of
    /// its class run, nonzero neighbours); a nonzero value adds one or two "magnitude above
    /// 1 / 2" flags, for magnitudes above 2 a magnitude token with raw extra bits, and a sign,
    /// the flags and the sign modeled in contexts of their neighbours.
    ///
    /// Fails with [`Error::UnknownId`], [`Error::LengthMismatch`] or
    /// [`Error::ClassOutOfRange`] without pushing anything.
    pub fn push_coeffs_ctx(
        &mut self,
        ch: CtxChannel,
        values: &[i32],
        classes: &[u8],
    ) -> Result<()> {
        self.push_coeffs_ctx_refs(ch, values, classes, &[])
    }

    /// [`push_coeffs_ctx`](Self::push_coeffs_ctx) with a reference state per position
    /// (`refs.len() == values.len()`, each below the channel's states; see
    /// [`MixedLayout::add_ctx_channel_with_refs`](crate::MixedLayout::add_ctx_channel_with_refs)),
    /// or none (`refs` empty: every state 0). The decoder must pass the same states
    /// ([`MixedDecoder::next_coeffs_ctx_refs`](crate::MixedDecoder::next_coeffs_ctx_refs)).
    ///
    /// Fails like `push_coeffs_ctx`, and with [`Error::LengthMismatch`] or
    /// [`Error::RefOutOfRange`] for states that do not fit, without pushing anything.
    pub fn push_coeffs_ctx_refs(
        &mut self,
        ch: CtxChannel,
        values: &[i32],
        classes: &[u8],
        refs: &[u8],
    ) -> Result<()> {
        self.layout.check()?;
        let slot = self.layout.ctx_slot(ch)?;
        let (spec, data) = (slot.spec, slot.has_tables());
        check_classes(spec, values.len(), classes)?;
        check_refs(spec, values.len(), refs)?;
        let unknown = Error::UnknownId {
            what: "context channel",
            id: ch.0,
        };
        if usize::from(ch.0) >= self.ctx.len() {
            return Err(unknown);
        }
        self.grow(values.len() as u64)?;
        if values.is_empty() {
            return Ok(());
        }
        let counts = self.ctx.get_mut(usize::from(ch.0)).ok_or(unknown)?;
        // External channels code with fixed tables, so only channels with tables in the
        // header need counts.
        if data {
            ctx_symbols(values, classes, refs, spec, |table, symbol, _, _| {
                counts.count(spec, table, symbol);
            });
        }
        self.ctx_values.extend_from_slice(values);
        self.ctx_classes.extend_from_slice(classes);
        if refs.is_empty() {
            self.ctx_refs.resize(self.ctx_values.len(), 0);
        } else {
            self.ctx_refs.extend_from_slice(refs);
        }
        self.ctx_lens.push(values.len());
        self.items.push(Item {
            table: Table::CtxBlock,
            bits: 0,
            id: ch.0,
            symbol: 0,
            extra: 0,
        });
        Ok(())
    }

    /// Encodes the stream and returns its bytes.
    pub fn finish(self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        self.finish_into(&mut out)?;
        Ok(out)
    }

    /// Encodes the stream and appends its bytes to `out`.
    pub fn finish_into(self, out: &mut Vec<u8>) -> Result<()> {
        self.layout.check()?;
        out.push(FORMAT_VERSION);
        out.push(StreamKind::Mixed as u8);
        if self.total == 0 {
            // No payload words: nothing to decode, so no header is needed either.
            write_varint(out, 0);
            return Ok(());
        }
        let coder = self.encode(true, true)?;
        write_payload(out, coder)
    }

    /// Encodes the stream in the bare framing and returns its bytes (see
    /// [`finish_bare_into`](Self::finish_bare_into)).
    pub fn finish_bare(self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        self.finish_bare_into(&mut out)?;
        Ok(out)
    }

    /// Encodes the stream in the bare framing for tiny streams and appends its bytes to
    /// `out`: no version byte, no kind byte and no layout fingerprint, so the decoder
    /// ([`MixedDecoder::new_bare`](crate::MixedDecoder::new_bare)) cannot check that its layout is the encoder's; the caller
    /// vouches for that (e.g. a packet whose enclosing stream pinned the models). What
    /// remains is the symbol count and the ANS payload, with the unused high bytes of the
    /// last payload word dropped (see the crate docs, "Bare mixed streams"): an empty
    /// stream is 1 byte.
    ///
    /// Only layouts whose models and channels are all external qualify
    /// ([`MixedLayout::supports_bare`]); otherwise this fails with [`Error::BareLayout`] and
    /// appends nothing.
    pub fn finish_bare_into(self, out: &mut Vec<u8>) -> Result<()> {
        write_bare_payload(out, self.bare_coder(true)?)
    }

    /// The coder of a bare stream, after the layout checks; `counted`
    /// streams state their symbol count.
    fn bare_coder(self, counted: bool) -> Result<Ans> {
        self.layout.check()?;
        self.layout.check_bare()?;
        if self.total == 0 {
            Ok(Ans::new())
        } else {
            self.encode(false, counted)
        }
    }

    /// Encodes the stream in the bare framing without its byte length and without its symbol
    /// count and appends it to `out`: for a container that states the length itself (a
    /// packet whose payload runs to its end) and a caller that knows what to read. Read it with
    /// [`MixedDecoder::new_bare_unsized`](crate::MixedDecoder::new_bare_unsized) on exactly
    /// these bytes; an empty stream is no bytes. Fails as
    /// [`finish_bare_into`](Self::finish_bare_into) does.
    pub fn finish_bare_unsized_into(self, out: &mut Vec<u8>) -> Result<()> {
        write_bare_words(out, self.bare_coder(false)?)
    }

    /// Codes the header and every item of a non-empty stream; `framed` streams carry the
    /// layout fingerprint when the layout has external models and code raw fields at 24-bit
    /// precision, bare ones code them exactly.
    fn encode(self, framed: bool, counted: bool) -> Result<Ans> {
        let raw = if framed { Raw::Scaled } else { Raw::Exact };
        let (header, models) = self.write_header(framed, counted)?;
        let mut coder = Ans::new();
        // Context blocks are met last to first; `ctx_end` is the end of the current one.
        let mut ctx_end = self.ctx_values.len();
        let mut ctx_lens = self.ctx_lens.iter().rev();
        let mut scratch = CtxScratch::default();
        // Reverse order, and within an item the extra bits before the token, so that the
        // decoder pops token, then extra bits, in push order.
        for item in self.items.iter().rev() {
            if item.table == Table::CtxBlock {
                let i = usize::from(item.id);
                let (slot, source) = self
                    .layout
                    .ctx
                    .get(i)
                    .zip(models.ctx.get(i))
                    .ok_or(Error::Coder("context block without a channel"))?;
                let len = ctx_lens
                    .next()
                    .copied()
                    .ok_or(Error::Coder("context block without values"))?;
                let start = ctx_end
                    .checked_sub(len)
                    .ok_or(Error::Coder("context block without values"))?;
                let values = self.ctx_values.get(start..ctx_end).unwrap_or(&[]);
                let classes = self.ctx_classes.get(start..ctx_end).unwrap_or(&[]);
                let refs = self.ctx_refs.get(start..ctx_end).unwrap_or(&[]);
                ctx_end = start;
                let block = CtxBlock {
                    values,
                    classes,
                    refs,
                    spec: slot.spec,
                };
                encode_ctx_block(&mut coder, raw, source.models(), block, &mut scratch)?;
                continue;
            }
            raw.push(&mut coder, item.extra, u32::from(item.bits))?;
            let i = usize::from(item.id);
            let model = match item.table {
                Table::Model => match self.layout.models.get(i) {
                    Some(Slot::External(m)) => Some(m.coding()),
                    _ => models.data.get(i).and_then(Option::as_ref),
                },
                #[cfg(feature = "reference-coders")]
                Table::Run => models.channels.get(i).and_then(|m| m.run.as_ref()),
                #[cfg(feature = "reference-coders")]
                Table::Value => models.channels.get(i).and_then(|m| m.value.as_ref()),
                Table::Sig(_) | Table::Gt(_) | Table::Mag | Table::Sign(_) | Table::CtxBlock => {
                    None
                }
            };
            model
                .ok_or(Error::Coder("pushed item without a model"))?
                .encode(&mut coder, item.symbol)?;
        }
        // The header goes on top of the stack so the decoder reads it first.
        for &(value, bits) in header.fields.iter().rev() {
            raw.push(&mut coder, value, bits)?;
        }
        Ok(coder)
    }

    /// Builds the header fields in read order (symbol count, fingerprint, then the tables of
    /// the data models and channels) and the models the items are coded with.
    fn write_header(&self, framed: bool, counted: bool) -> Result<(Fields, Models)> {
        let mut header = Fields::default();
        if counted {
            header.put_eg0(self.total);
        }
        if framed && self.layout.has_external_models() {
            header.put(u64::from(self.layout.fingerprint()), 32);
        }
        let mut data = Vec::with_capacity(self.counts.len());
        for (slot, counts) in self.layout.models.iter().zip(&self.counts) {
            data.push(match slot {
                Slot::External(_) => None,
                Slot::Data(_) => write_table(&mut header, counts)?,
                Slot::Trained(m) => write_trained_table(&mut header, counts, m.coding())?,
            });
        }
        #[cfg(feature = "reference-coders")]
        let mut channels = Vec::with_capacity(self.channels.len());
        #[cfg(feature = "reference-coders")]
        for counts in &self.channels {
            channels.push(write_channel_tables(&mut header, counts)?);
        }
        let mut ctx = Vec::with_capacity(self.ctx.len());
        for (slot, counts) in self.layout.ctx.iter().zip(&self.ctx) {
            ctx.push(match &slot.external {
                Some(set) if slot.escape => {
                    match write_trained_ctx_tables(&mut header, slot.spec, counts, set.models())? {
                        None => CtxSource::External(set.clone()),
                        Some(m) => CtxSource::Data(Box::new(m)),
                    }
                }
                Some(set) => CtxSource::External(set.clone()),
                None => {
                    CtxSource::Data(Box::new(write_ctx_tables(&mut header, slot.spec, counts)?))
                }
            });
        }
        let models = Models {
            data,
            #[cfg(feature = "reference-coders")]
            channels,
            ctx,
        };
        Ok((header, models))
    }
}

/// The models a stream's items are coded with, as [`MixedEncoder::write_header`] stored them.
struct Models {
    /// Per categorical model: the data model's table (`None` for external or unused models).
    data: Vec<Option<CodingModel>>,
    /// Per run/value channel.
    #[cfg(feature = "reference-coders")]
    channels: Vec<ChannelModels>,
    /// Per context channel.
    ctx: Vec<CtxSource>,
}

/// Scratch space of [`encode_ctx_block`], reused across blocks.
#[derive(Default)]
struct CtxScratch {
    /// The symbols of the current block in decoding order: table, symbol, extra bits, extra.
    symbols: Vec<(Table, u32, u32, u32)>,
    /// Geometry of the recent block layouts.
    geometry: GeometryCache,
}

/// One context-channel block as pushed: values, classes and reference states of its
/// positions, and its channel's shape.
struct CtxBlock<'b> {
    values: &'b [i32],
    classes: &'b [u8],
    refs: &'b [u8],
    spec: CtxSpec,
}

/// Codes one context-channel block: its symbols in reverse, each magnitude token's extra
/// bits before the token.
fn encode_ctx_block(
    coder: &mut Ans,
    raw: Raw,
    models: &CtxModels,
    b: CtxBlock<'_>,
    scratch: &mut CtxScratch,
) -> Result<()> {
    let block = &mut scratch.symbols;
    block.clear();
    // At least one symbol per value.
    block.reserve(b.values.len());
    let emit = |table, symbol, bits, extra| block.push((table, symbol, bits, extra));
    let (values, refs, per_state) = (b.values, b.refs, b.spec.class_contexts());
    let walk = Positions::new(b.classes, b.spec.stride);
    match scratch.geometry.lookup(b.classes, b.spec.stride) {
        Layout::Known(known) => {
            ctx_symbols_at(values, refs, per_state, known.iter().copied(), emit)
        }
        Layout::Record(rec) => {
            ctx_symbols_at(
                values,
                refs,
                per_state,
                walk.inspect(|p| rec.push(*p)),
                emit,
            );
        }
        Layout::Walk => ctx_symbols_at(values, refs, per_state, walk, emit),
    }
    for &(table, symbol, bits, extra) in block.iter().rev() {
        // Only magnitude tokens carry extra bits.
        if bits > 0 {
            raw.push(coder, extra, bits)?;
        }
        models.encode(coder, table, symbol)?;
    }
    Ok(())
}
