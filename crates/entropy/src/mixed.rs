//! Mixed streams: every symbol of a clip (categorical symbols under several models and
//! coefficient blocks on several channels, interleaved arbitrarily) in one ANS payload, with
//! one final coder state and bit-packed model headers.
//!
//! The byte layout and the header coding are described in the crate docs.

use core::marker::PhantomData;
use std::sync::Arc;

use crate::bytes::{write_varint, Reader};
use crate::categorical::check_alphabet;
use crate::coefficients::{
    uint_extra_bits, uint_join, uint_split, MAG_TOKENS, RUN_CONTINUES, UINT_TOKENS, VALUE_ALPHABET,
};
use crate::context::{
    sig_context, value_contexts, GeometryCache, Layout, Pos, Positions, StepSums, GT_FLAGS,
    MAG_CONTEXTS, MAX_CLASSES, MAX_STRIDE, SIGN_CONTEXTS, SIG_PER_CLASS,
};
use crate::model::{
    coder_exhausted, normalize, read_bare_payload, read_payload, write_bare_payload, write_payload,
    Ans, Binary, CodingModel, Raw,
};
use crate::{
    CategoricalModel, CtxModelSet, Error, Limits, Result, StreamKind, FORMAT_VERSION, PRECISION,
};

/// Run token meaning "the rest of the block is zero" (end of block).
const EOB: u32 = 0;
/// Run tokens: `EOB`, then `1 + t` for hybrid-code token `t` of the run length.
const RUN_TOKENS: u32 = UINT_TOKENS + 1;
/// Ids are `u16`, so a layout holds at most this many models and as many channels.
const MAX_IDS: usize = 1 << 16;
/// Width of the mantissa-precision field of a count table.
const MANTISSA_FIELD_BITS: u32 = 3;
/// Largest mantissa precision a count table can select.
const MAX_MANTISSA_BITS: u32 = (1 << MANTISSA_FIELD_BITS) - 1;

/// Identifies a categorical model (external or data) of a mixed stream.
///
/// External and data models share one numbering: the `n`-th categorical model registered
/// (by `add_external_model` or `add_data_model`, counting from 0) has id `ModelId(n)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModelId(pub u16);

/// Identifies a coefficient channel of a mixed stream: the `n`-th channel registered (counting
/// from 0) is `CoeffChannel(n)`, independently of how models and channels are interleaved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CoeffChannel(pub u16);

/// Identifies a context-coded coefficient channel of a mixed stream: the `n`-th one registered
/// (counting from 0, numbered separately from models and run/value channels) is
/// `CtxChannel(n)`.
///
/// Such a channel codes every position of a block with a significance flag whose model
/// depends on the caller's class of the position and on already coded neighbours, then the
/// magnitude and sign of nonzero values (see the crate docs, "Context channels").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CtxChannel(pub u16);

/// Shape of a context channel: how many classes positions fall into and how many signals
/// are interleaved in a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct CtxSpec {
    pub(crate) classes: u8,
    pub(crate) stride: u8,
}

impl CtxSpec {
    /// Checks the bounds shared by every way of defining a context channel.
    pub(crate) fn new(classes: u8, stride: u8) -> Result<Self> {
        if classes == 0 || classes > MAX_CLASSES {
            return Err(Error::InvalidModel(
                "a context channel needs 1 to 16 classes",
            ));
        }
        if stride == 0 || stride > MAX_STRIDE {
            return Err(Error::InvalidModel(
                "a context channel needs a stride of 1 to 16",
            ));
        }
        Ok(Self { classes, stride })
    }
}

/// A context channel of a layout: its shape and, for an external channel, its trained
/// models (a data channel's models are built from the pushed blocks).
#[derive(Debug, Clone, PartialEq, Eq)]
struct CtxSlot {
    spec: CtxSpec,
    external: Option<CtxModelSet>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Slot {
    /// Known to both sides; only the layout fingerprint is stored.
    External(Arc<CategoricalModel>),
    /// Built from the data over `0..alphabet`; its table is stored in the header.
    Data(u32),
}

/// The models and channels of a mixed stream, shared by encoder and decoder.
///
/// Build it with the same sequence of `add_*` calls as the encoder (or take the encoder's
/// [`MixedEncoder::layout`]); the ids returned are those the encoder returns. Externals and data
/// models are numbered together ([`ModelId`]), channels separately ([`CoeffChannel`]); where
/// channel registrations fall between model registrations does not matter.
///
/// A layout holds at most `2^16` categorical models and `2^16` channels. Registering more
/// external models or channels (which cannot report an error) marks the layout as overfull:
/// every later push, `finish` and decoder construction then fails with
/// [`Error::LimitExceeded`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MixedLayout {
    models: Vec<Slot>,
    channels: usize,
    ctx: Vec<CtxSlot>,
    overfull: bool,
}

impl MixedLayout {
    /// An empty layout.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers a model known to both sides; the stream stores none of it beyond one layout
    /// fingerprint.
    pub fn add_external_model(&mut self, model: CategoricalModel) -> ModelId {
        self.add_slot(Slot::External(Arc::new(model)))
            .unwrap_or(ModelId(u16::MAX))
    }

    /// Registers a model over `0..alphabet_size` (`1..=MAX_ALPHABET`) that the encoder builds
    /// from the symbols pushed under it.
    pub fn add_data_model(&mut self, alphabet_size: u32) -> Result<ModelId> {
        check_alphabet(alphabet_size)?;
        self.add_slot(Slot::Data(alphabet_size))
    }

    /// Registers a coefficient channel.
    pub fn add_coeff_channel(&mut self) -> CoeffChannel {
        if self.channels >= MAX_IDS {
            self.overfull = true;
            return CoeffChannel(u16::MAX);
        }
        self.channels += 1;
        CoeffChannel((self.channels - 1) as u16)
    }

    /// Registers a context-coded coefficient channel whose positions fall into `classes`
    /// classes (`1..=16`), e.g. the subband of a wavelet coefficient. Positions are one
    /// signal: the neighbours of position `i` are `i - 1`, `i - 2`, ... within its class run.
    /// Use [`add_ctx_channel_strided`](Self::add_ctx_channel_strided) for interleaved signals.
    ///
    /// Fails with [`Error::InvalidModel`] for 0 or more than 16 classes and with
    /// [`Error::LimitExceeded`] beyond `2^16` context channels.
    pub fn add_ctx_channel(&mut self, classes: u8) -> Result<CtxChannel> {
        self.add_ctx_channel_strided(classes, 1)
    }

    /// Registers a context-coded coefficient channel for blocks of `stride` (`1..=16`)
    /// interleaved signals: position `i` belongs to signal `i % stride` of its class run's
    /// step `i / stride` (offsets counted from the run start), e.g. `stride = 3` for
    /// frame-major blocks of three channels. Contexts then use the same signal's previous step,
    /// the earlier signals of the same step, and the same signal in the previous class run,
    /// so a class should stay the same for all signals of a step (e.g. per frame).
    ///
    /// Fails like [`add_ctx_channel`](Self::add_ctx_channel), and with
    /// [`Error::InvalidModel`] for a stride of 0 or above 16.
    pub fn add_ctx_channel_strided(&mut self, classes: u8, stride: u8) -> Result<CtxChannel> {
        let spec = CtxSpec::new(classes, stride)?;
        self.add_ctx_slot(CtxSlot {
            spec,
            external: None,
        })
    }

    /// Registers a context-coded coefficient channel coded with trained `models` known to
    /// both sides (see [`CtxTrainer`](crate::CtxTrainer)); its class count and stride are
    /// those of the models. The stream stores none of its tables, only the layout
    /// fingerprint (which covers [`CtxModelSet::fingerprint`]), so a decoder with other
    /// models fails with [`Error::ModelMismatch`]. Blocks are pushed and decoded exactly as
    /// on a data context channel, and every block is encodable because trained tables give
    /// every symbol a nonzero probability.
    ///
    /// Fails with [`Error::LimitExceeded`] beyond `2^16` context channels.
    pub fn add_external_ctx_channel(&mut self, models: CtxModelSet) -> Result<CtxChannel> {
        self.add_ctx_slot(CtxSlot {
            spec: models.spec(),
            external: Some(models),
        })
    }

    fn add_ctx_slot(&mut self, slot: CtxSlot) -> Result<CtxChannel> {
        if self.ctx.len() >= MAX_IDS {
            return Err(too_many_ids());
        }
        self.ctx.push(slot);
        Ok(CtxChannel((self.ctx.len() - 1) as u16))
    }

    fn add_slot(&mut self, slot: Slot) -> Result<ModelId> {
        if self.models.len() >= MAX_IDS {
            if matches!(slot, Slot::External(_)) {
                self.overfull = true;
            }
            return Err(too_many_ids());
        }
        self.models.push(slot);
        Ok(ModelId((self.models.len() - 1) as u16))
    }

    /// Number of categorical models (external and data).
    pub fn num_models(&self) -> usize {
        self.models.len()
    }

    /// Number of coefficient channels.
    pub fn num_coeff_channels(&self) -> usize {
        self.channels
    }

    /// Number of context-coded coefficient channels.
    pub fn num_ctx_channels(&self) -> usize {
        self.ctx.len()
    }

    /// True if at least one external categorical model or external context channel is
    /// registered (then framed streams carry the layout fingerprint).
    pub fn has_external_models(&self) -> bool {
        self.models.iter().any(|s| matches!(s, Slot::External(_)))
            || self.ctx.iter().any(|c| c.external.is_some())
    }

    /// True if every model and channel is external (no data model, no run/value channel,
    /// no data context channel), so that streams hold no tables and may use the bare framing
    /// ([`MixedEncoder::finish_bare_into`], [`MixedDecoder::new_bare`]).
    pub fn supports_bare(&self) -> bool {
        self.check_bare().is_ok()
    }

    /// 32-bit FNV-1a over the categorical models in id order (per model: tag byte 0 and the
    /// external model's [`fingerprint`](CategoricalModel::fingerprint), or tag byte 1 and the
    /// data model's alphabet size, as `u32le`), then tag byte 2 and the channel count as
    /// `u32le`, then, only if context channels exist, tag byte 3 and per context channel in
    /// [`CtxChannel`] order: for a data channel its class count and stride bytes; for an
    /// external one its class count plus `0x80`, its stride, and the
    /// [`CtxModelSet::fingerprint`] as `u32le`. (Class counts are at most 16, so the two
    /// kinds cannot be confused.)
    pub fn fingerprint(&self) -> u32 {
        let mut h: u32 = 0x811c_9dc5;
        let mut feed = |bytes: &[u8]| {
            for &b in bytes {
                h ^= u32::from(b);
                h = h.wrapping_mul(0x0100_0193);
            }
        };
        for slot in &self.models {
            match slot {
                Slot::External(m) => {
                    feed(&[0]);
                    feed(&m.fingerprint().to_le_bytes());
                }
                Slot::Data(k) => {
                    feed(&[1]);
                    feed(&k.to_le_bytes());
                }
            }
        }
        feed(&[2]);
        feed(&(self.channels as u32).to_le_bytes());
        if !self.ctx.is_empty() {
            feed(&[3]);
            for slot in &self.ctx {
                match &slot.external {
                    None => feed(&[slot.spec.classes, slot.spec.stride]),
                    Some(models) => {
                        feed(&[slot.spec.classes | 0x80, slot.spec.stride]);
                        feed(&models.fingerprint().to_le_bytes());
                    }
                }
            }
        }
        h
    }

    fn check(&self) -> Result<()> {
        if self.overfull {
            return Err(too_many_ids());
        }
        Ok(())
    }

    fn slot(&self, id: ModelId) -> Result<&Slot> {
        self.models.get(usize::from(id.0)).ok_or(Error::UnknownId {
            what: "model",
            id: id.0,
        })
    }

    /// Fails with [`Error::BareLayout`] unless every model and channel is external.
    fn check_bare(&self) -> Result<()> {
        if self.models.iter().any(|s| matches!(s, Slot::Data(_))) {
            return Err(Error::BareLayout("the layout has a data model"));
        }
        if self.channels > 0 {
            return Err(Error::BareLayout(
                "the layout has a run/value coefficient channel",
            ));
        }
        if self.ctx.iter().any(|c| c.external.is_none()) {
            return Err(Error::BareLayout("the layout has a data context channel"));
        }
        Ok(())
    }

    fn ctx_slot(&self, ch: CtxChannel) -> Result<&CtxSlot> {
        self.ctx.get(usize::from(ch.0)).ok_or(Error::UnknownId {
            what: "context channel",
            id: ch.0,
        })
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

fn too_many_ids() -> Error {
    Error::LimitExceeded {
        what: "models or channels in a layout",
        value: MAX_IDS as u64 + 1,
        limit: MAX_IDS as u64,
    }
}

/// What a buffered item is coded with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Table {
    Model,
    Run,
    Value,
    /// Significance flag of a context channel, in the given context.
    Sig(u8),
    /// "Magnitude above `k + 1`" flag of a context channel, in context `k * MAG_CONTEXTS + c`.
    Gt(u8),
    /// Magnitude token of a context channel (one model per channel).
    Mag,
    /// Sign of a context channel value, in the given context.
    Sign(u8),
    /// A whole block of a context channel, kept as values and classes until `finish`.
    CtxBlock,
}

/// One buffered symbol: a categorical symbol or a coefficient token with its raw extra bits,
/// or a placeholder for a whole context-channel block.
#[derive(Debug, Clone, Copy)]
struct Item {
    table: Table,
    bits: u8,
    id: u16,
    symbol: u32,
    extra: u32,
}

impl Item {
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
struct ChannelCounts {
    run: Vec<u64>,
    value: Vec<u64>,
}

/// Symbol counts of one context channel, flattened per context; allocated on first use.
#[derive(Debug, Clone, Default)]
struct CtxCounts {
    /// `2` counts per significance context.
    sig: Vec<u64>,
    /// `2` counts per greater-than flag context.
    gt: Vec<u64>,
    /// `MAG_TOKENS` counts of the magnitude model.
    mag: Vec<u64>,
    /// `2` counts per sign context.
    sign: Vec<u64>,
}

impl CtxCounts {
    fn count(&mut self, spec: CtxSpec, table: Table, symbol: u32) {
        let (counts, contexts, alphabet, ctx) = match table {
            Table::Sig(c) => (
                &mut self.sig,
                usize::from(spec.classes) * SIG_PER_CLASS,
                2,
                c,
            ),
            Table::Gt(c) => (&mut self.gt, GT_FLAGS * MAG_CONTEXTS, 2, c),
            Table::Mag => (&mut self.mag, 1, MAG_TOKENS as usize, 0),
            Table::Sign(c) => (&mut self.sign, SIGN_CONTEXTS, 2, c),
            _ => return,
        };
        if counts.is_empty() {
            counts.resize(contexts * alphabet, 0);
        }
        let i = usize::from(ctx) * alphabet + symbol as usize;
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
    gt: [Binary; GT_FLAGS * MAG_CONTEXTS],
    sign: [Binary; SIGN_CONTEXTS],
}

/// The compact forms and the models of one group of binary contexts, and a context in it.
type BinaryGroup<'a> = (&'a [Binary], &'a [Option<CodingModel>], usize);

/// Significance contexts of a channel with the most classes.
const MAX_SIG_CONTEXTS: usize = MAX_CLASSES as usize * SIG_PER_CLASS;

impl Default for CtxTables {
    fn default() -> Self {
        Self {
            sig: [Binary::MISSING; MAX_SIG_CONTEXTS],
            gt: [Binary::MISSING; GT_FLAGS * MAG_CONTEXTS],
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
    fn encode(&self, coder: &mut Ans, table: Table, symbol: u32) -> Result<()> {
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
            Table::Sig(c) => (&self.sig, c),
            Table::Gt(c) => (&self.gt, c),
            Table::Mag => return self.mag.as_ref(),
            Table::Sign(c) => (&self.sign, c),
            _ => return None,
        };
        models.get(usize::from(c)).and_then(Option::as_ref)
    }
}

/// Where the models of a context channel come from, on either side of the stream.
#[derive(Debug, Clone)]
enum CtxSource {
    /// Built from the data and stored in the stream header.
    Data(Box<CtxModels>),
    /// Trained tables shared by encoder and decoder.
    External(CtxModelSet),
}

impl CtxSource {
    fn models(&self) -> &CtxModels {
        match self {
            Self::Data(models) => models,
            Self::External(set) => set.models(),
        }
    }
}

/// Encoder for a mixed stream: register models and channels, push symbols and coefficient
/// blocks in any interleaving, then [`finish`](Self::finish) once.
///
/// Everything is buffered and coded in reverse at the end (ANS is last-in first-out), so the
/// decoder returns items in push order.
#[derive(Debug, Clone)]
pub struct MixedEncoder {
    layout: MixedLayout,
    /// Symbol counts per data model (empty for external models and until first use).
    counts: Vec<Vec<u64>>,
    channels: Vec<ChannelCounts>,
    ctx: Vec<CtxCounts>,
    items: Vec<Item>,
    /// Values and classes of the context-channel blocks, concatenated in push order, and
    /// each block's length; a block's symbols are derived again at `finish`, which takes
    /// far less memory than buffering one item per position.
    ctx_values: Vec<i32>,
    ctx_classes: Vec<u8>,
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
        let channels = vec![ChannelCounts::default(); layout.channels];
        let ctx = vec![CtxCounts::default(); layout.ctx.len()];
        Self {
            layout,
            counts,
            channels,
            ctx,
            items: Vec::new(),
            ctx_values: Vec::new(),
            ctx_classes: Vec::new(),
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

    /// Registers a coefficient channel (see [`MixedLayout::add_coeff_channel`]).
    pub fn add_coeff_channel(&mut self) -> CoeffChannel {
        let id = self.layout.add_coeff_channel();
        self.channels
            .resize_with(self.layout.channels, ChannelCounts::default);
        id
    }

    /// Registers a context-coded coefficient channel (see [`MixedLayout::add_ctx_channel`]).
    pub fn add_ctx_channel(&mut self, classes: u8) -> Result<CtxChannel> {
        self.add_ctx_channel_strided(classes, 1)
    }

    /// Registers a context-coded coefficient channel of interleaved signals (see
    /// [`MixedLayout::add_ctx_channel_strided`]).
    pub fn add_ctx_channel_strided(&mut self, classes: u8, stride: u8) -> Result<CtxChannel> {
        let id = self.layout.add_ctx_channel_strided(classes, stride)?;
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

    /// Number of symbols plus coefficient values pushed so far.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// True if nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    fn grow(&mut self, n: u64) -> Result<()> {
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
        let (alphabet_size, data) = match self.layout.slot(model)? {
            Slot::External(m) => (m.alphabet_size(), false),
            &Slot::Data(k) => (k, true),
        };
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

    /// Appends one block of coefficients on context channel `ch`, with the class of every
    /// position (`classes.len() == values.len()`, each below the channel's class count); the
    /// decoder must pass the same classes ([`MixedDecoder::next_coeffs_ctx`]). An empty block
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
        self.layout.check()?;
        let slot = self.layout.ctx_slot(ch)?;
        let (spec, data) = (slot.spec, slot.external.is_none());
        check_classes(spec, values.len(), classes)?;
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
        // External channels code with fixed tables, so only data channels need counts.
        if data {
            ctx_symbols(values, classes, spec.stride, |table, symbol, _, _| {
                counts.count(spec, table, symbol);
            });
        }
        self.ctx_values.extend_from_slice(values);
        self.ctx_classes.extend_from_slice(classes);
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
        let coder = self.encode(true)?;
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
    /// ([`MixedDecoder::new_bare`]) cannot check that its layout is the encoder's; the caller
    /// vouches for that (e.g. a packet whose enclosing stream pinned the models). What
    /// remains is the symbol count and the ANS payload, with the unused high bytes of the
    /// last payload word dropped (see the crate docs, "Bare mixed streams"): an empty
    /// stream is 1 byte.
    ///
    /// Only layouts whose models and channels are all external qualify
    /// ([`MixedLayout::supports_bare`]); otherwise this fails with [`Error::BareLayout`] and
    /// appends nothing.
    pub fn finish_bare_into(self, out: &mut Vec<u8>) -> Result<()> {
        self.layout.check()?;
        self.layout.check_bare()?;
        let coder = if self.total == 0 {
            Ans::new()
        } else {
            self.encode(false)?
        };
        write_bare_payload(out, coder)
    }

    /// Codes the header and every item of a non-empty stream; `framed` streams carry the
    /// layout fingerprint when the layout has external models and code raw fields at 24-bit
    /// precision, bare ones code them exactly.
    fn encode(self, framed: bool) -> Result<Ans> {
        let raw = if framed { Raw::Scaled } else { Raw::Exact };
        let mut header = Fields::default();
        header.put_eg0(self.total);
        if framed && self.layout.has_external_models() {
            header.put(u64::from(self.layout.fingerprint()), 32);
        }
        let mut data_models: Vec<Option<CodingModel>> = Vec::with_capacity(self.counts.len());
        for (slot, counts) in self.layout.models.iter().zip(&self.counts) {
            data_models.push(match slot {
                Slot::External(_) => None,
                Slot::Data(_) => write_table(&mut header, counts)?,
            });
        }
        let mut channel_models = Vec::with_capacity(self.channels.len());
        for counts in &self.channels {
            let run = write_table(&mut header, &counts.run)?;
            let value = if run.is_some() {
                write_table(&mut header, &counts.value)?
            } else {
                None
            };
            channel_models.push((run, value));
        }
        let mut ctx_models = Vec::with_capacity(self.ctx.len());
        for (slot, counts) in self.layout.ctx.iter().zip(&self.ctx) {
            ctx_models.push(match &slot.external {
                Some(set) => CtxSource::External(set.clone()),
                None => {
                    CtxSource::Data(Box::new(write_ctx_tables(&mut header, slot.spec, counts)?))
                }
            });
        }

        let mut coder = Ans::new();
        // Context blocks are met last to first; `ctx_end` is the end of the current one.
        let mut ctx_end = self.ctx_values.len();
        let mut ctx_lens = self.ctx_lens.iter().rev();
        let mut block = Vec::new();
        let mut geometry = GeometryCache::default();
        // Reverse order, and within an item the extra bits before the token, so that the
        // decoder pops token, then extra bits, in push order.
        for item in self.items.iter().rev() {
            if item.table == Table::CtxBlock {
                let i = usize::from(item.id);
                let (slot, models) = self
                    .layout
                    .ctx
                    .get(i)
                    .zip(ctx_models.get(i))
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
                ctx_end = start;
                block.clear();
                // At least one symbol per value.
                block.reserve(values.len());
                let emit = |table, symbol, bits, extra| block.push((table, symbol, bits, extra));
                let walk = Positions::new(classes, slot.spec.stride);
                match geometry.lookup(classes, slot.spec.stride) {
                    Layout::Known(known) => ctx_symbols_at(values, known.iter().copied(), emit),
                    Layout::Record(rec) => {
                        ctx_symbols_at(values, walk.inspect(|p| rec.push(*p)), emit);
                    }
                    Layout::Walk => ctx_symbols_at(values, walk, emit),
                }
                let models = models.models();
                for &(table, symbol, bits, extra) in block.iter().rev() {
                    // Only magnitude tokens carry extra bits.
                    if bits > 0 {
                        raw.push(&mut coder, extra, bits)?;
                    }
                    models.encode(&mut coder, table, symbol)?;
                }
                continue;
            }
            raw.push(&mut coder, item.extra, u32::from(item.bits))?;
            let i = usize::from(item.id);
            let model = match item.table {
                Table::Model => match self.layout.models.get(i) {
                    Some(Slot::External(m)) => Some(m.coding()),
                    _ => data_models.get(i).and_then(Option::as_ref),
                },
                Table::Run => channel_models.get(i).and_then(|(r, _)| r.as_ref()),
                Table::Value => channel_models.get(i).and_then(|(_, v)| v.as_ref()),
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
}

/// Checks a block's classes against its context channel.
pub(crate) fn check_classes(spec: CtxSpec, values: usize, classes: &[u8]) -> Result<()> {
    if classes.len() != values {
        return Err(Error::LengthMismatch {
            values: values as u64,
            classes: classes.len() as u64,
        });
    }
    // The largest class, found without branches, says whether to look for the culprit.
    if classes.iter().fold(0u8, |m, &c| m.max(c)) >= spec.classes {
        if let Some(&class) = classes.iter().find(|&&c| c >= spec.classes) {
            return Err(Error::ClassOutOfRange {
                class,
                classes: spec.classes,
            });
        }
    }
    Ok(())
}

/// Calls `emit(table, symbol, extra_bits, extra)` for every symbol of a context-channel block
/// in decoding order: per position its significance flag, then for a nonzero value the
/// greater-than flags (stopping at the first 0), the magnitude token with its extra bits if
/// both flags are 1, and the sign.
pub(crate) fn ctx_symbols(
    values: &[i32],
    classes: &[u8],
    stride: u8,
    emit: impl FnMut(Table, u32, u32, u32),
) {
    ctx_symbols_at(values, Positions::new(classes, stride), emit);
}

/// [`ctx_symbols`] for a block whose positions have the given geometry (one per value).
fn ctx_symbols_at(
    values: &[i32],
    positions: impl Iterator<Item = Pos>,
    mut emit: impl FnMut(Table, u32, u32, u32),
) {
    let mut sums = StepSums::default();
    for (&v, p) in values.iter().zip(positions) {
        sums.enter(&p);
        // Context indices are below 128 and 9 (see `context`).
        emit(
            Table::Sig(sig_context(values, &p, &sums) as u8),
            u32::from(v != 0),
            0,
            0,
        );
        if v == 0 {
            continue;
        }
        let (mag, sign) = value_contexts(values, &p, &sums);
        sums.add(v);
        let a = v.unsigned_abs();
        let mut above = true;
        for k in 0..GT_FLAGS {
            above = a > k as u32 + 1;
            emit(gt_table(k, mag), u32::from(above), 0, 0);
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

/// The table of greater-than flag `k` in magnitude context `mag`.
fn gt_table(k: usize, mag: usize) -> Table {
    // Below GT_FLAGS * MAG_CONTEXTS = 16.
    Table::Gt((k * MAG_CONTEXTS + mag) as u8)
}

/// Writes the tables of one context channel: a used bit, then (if used) the significance
/// tables, the greater-than flag tables, the magnitude table and the sign tables, each group
/// in context order.
fn write_ctx_tables(header: &mut Fields, spec: CtxSpec, counts: &CtxCounts) -> Result<CtxModels> {
    if counts.sig.is_empty() {
        header.put(0, 1);
        return Ok(CtxModels::default());
    }
    header.put(1, 1);
    let sig_contexts = usize::from(spec.classes) * SIG_PER_CLASS;
    let (mut sig, mut gt) = (Vec::new(), Vec::new());
    for (out, counts, contexts) in [
        (&mut sig, &counts.sig, sig_contexts),
        (&mut gt, &counts.gt, GT_FLAGS * MAG_CONTEXTS),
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
fn read_ctx_tables(r: &mut FieldReader<'_>, spec: CtxSpec) -> Result<CtxModels> {
    if r.get(1)? == 0 {
        return Ok(CtxModels::default());
    }
    let sig_contexts = usize::from(spec.classes) * SIG_PER_CLASS;
    let mut sig = Vec::with_capacity(sig_contexts);
    for _ in 0..sig_contexts {
        sig.push(read_binary_table(r)?);
    }
    let mut gt = Vec::with_capacity(GT_FLAGS * MAG_CONTEXTS);
    for _ in 0..GT_FLAGS * MAG_CONTEXTS {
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
struct Fields {
    fields: Vec<(u32, u32)>,
    bits: u64,
}

impl Fields {
    /// A `bits`-wide field (`bits <= 64`), low 32 bits first.
    fn put(&mut self, value: u64, bits: u32) {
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
    fn put_eg0(&mut self, v: u64) {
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
struct FieldReader<'c> {
    coder: &'c mut Ans,
    raw: Raw,
}

impl FieldReader<'_> {
    fn get(&mut self, bits: u32) -> Result<u64> {
        let lo_bits = bits.min(32);
        let lo = u64::from(self.raw.pop(self.coder, lo_bits)?);
        if bits <= 32 {
            return Ok(lo);
        }
        let hi = u64::from(self.raw.pop(self.coder, bits - 32)?);
        Ok(lo | (hi << 32))
    }

    fn get_eg0(&mut self) -> Result<u64> {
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
fn write_table(header: &mut Fields, counts: &[u64]) -> Result<Option<CodingModel>> {
    let used: Vec<(usize, u64)> = counts
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, c)| c > 0)
        .collect();
    match used.as_slice() {
        [] => {
            header.put_eg0(0);
            return Ok(None);
        }
        &[(symbol, _)] => {
            header.put_eg0(1);
            header.put_eg0(symbol as u64);
            let mut one = vec![0u64; counts.len()];
            if let Some(c) = one.get_mut(symbol) {
                *c = 1;
            }
            return Ok(Some(CodingModel::from_counts(&one)?));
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
    let (_, fields, quantized) = best.ok_or(Error::Coder("no table candidate"))?;
    header.fields.extend_from_slice(&fields.fields);
    header.bits += fields.bits;
    Ok(Some(CodingModel::from_counts(&quantized)?))
}

/// Writes a two-symbol table in the compact binary form and returns its model (`None` for an
/// unused table): `0` unused; `10 s:1` only symbol `s`; `11 m:1 eg(16 - b) mb:3 mantissa`
/// both, where `m` is the less frequent symbol (ties: 1) and its fixed-point probability
/// `p <= 2^15` has bit length `b` and `min(mb, b - 1)` stored bits below the leading one
/// (the rest zero). The other symbol gets `2^16 - p`. The encoder rounds the exact
/// probability to `mb + 1` significant bits, choosing `mb` by estimated size.
fn write_binary_table(header: &mut Fields, counts: &[u64]) -> Result<Option<CodingModel>> {
    let n0 = counts.first().copied().unwrap_or(0);
    let n1 = counts.get(1).copied().unwrap_or(0);
    if n0 == 0 && n1 == 0 {
        header.put(0, 1);
        return Ok(None);
    }
    if n0 == 0 || n1 == 0 {
        header.put(1, 1);
        header.put(0, 1);
        header.put(u64::from(n0 == 0), 1);
        let single = if n0 == 0 { [0, 1] } else { [1, 0] };
        return CodingModel::from_counts(&single).map(Some);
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
    let (_, mb, p) = best.ok_or(Error::Coder("no table candidate"))?;
    let b = bit_length(p);
    header.put(1, 1);
    header.put(1, 1);
    header.put(u64::from(minority), 1);
    header.put_eg0(u64::from(PRECISION - b));
    header.put(u64::from(mb), MANTISSA_FIELD_BITS);
    let mbits = mb.min(b - 1);
    header.put((p >> (b - 1 - mbits)) & ((1u64 << mbits) - 1), mbits);
    binary_model(minority, p)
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
fn read_table(r: &mut FieldReader<'_>, alphabet: usize) -> Result<Option<CodingModel>> {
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

#[derive(Debug, Clone)]
enum DecodeSlot {
    External(Arc<CategoricalModel>),
    Data(Option<CodingModel>),
}

#[derive(Debug, Clone)]
struct ChannelModels {
    run: Option<CodingModel>,
    value: Option<CodingModel>,
}

/// Decoder for a mixed stream: call [`next`](Self::next) and
/// [`next_coeffs`](Self::next_coeffs) in exactly the encoder's push order.
#[derive(Debug, Clone)]
pub struct MixedDecoder<'a> {
    models: Vec<DecodeSlot>,
    channels: Vec<ChannelModels>,
    ctx: Vec<(CtxSpec, CtxSource)>,
    /// Geometry of the recent context-block layouts.
    geometry: GeometryCache,
    coder: Ans,
    raw: Raw,
    remaining: u64,
    total: u64,
    encoded_len: usize,
    input: PhantomData<&'a [u8]>,
}

impl<'a> MixedDecoder<'a> {
    /// Opens the mixed stream at the start of `bytes` (which may continue past it).
    ///
    /// `layout` must equal the encoder's: same external models, data-model alphabets,
    /// channel count and context channels (shapes and, for external ones, models), with
    /// models in the same id order. When the layout has external models or external context
    /// channels, a mismatch gives [`Error::ModelMismatch`] (fingerprints of the whole layout, see
    /// [`MixedLayout::fingerprint`]); an empty stream stores no fingerprint.
    pub fn new(bytes: &'a [u8], layout: &MixedLayout, limits: &Limits) -> Result<Self> {
        layout.check()?;
        let mut r = Reader::new(bytes);
        let version = r.u8("version byte")?;
        if version != FORMAT_VERSION {
            return Err(Error::UnsupportedVersion(version));
        }
        let kind = r.u8("stream kind")?;
        if kind != StreamKind::Mixed as u8 {
            return Err(Error::WrongStreamKind {
                found: kind,
                expected: StreamKind::Mixed as u8,
            });
        }
        let coder = read_payload(&mut r, limits)?;
        Self::open(coder, r.position(), layout, limits, true)
    }

    /// Opens a stream written by [`MixedEncoder::finish_bare_into`] at the start of `bytes`
    /// (which may continue past it).
    ///
    /// Bare streams store no layout fingerprint, so nothing detects a `layout` other than
    /// the encoder's: wrong models decode to wrong values (never out of bounds, and usually
    /// caught by [`finish`](Self::finish)). Fails with [`Error::BareLayout`] for a layout
    /// with data models or channels, which bare streams cannot carry.
    pub fn new_bare(bytes: &'a [u8], layout: &MixedLayout, limits: &Limits) -> Result<Self> {
        layout.check()?;
        layout.check_bare()?;
        let mut r = Reader::new(bytes);
        let coder = read_bare_payload(&mut r, limits)?;
        Self::open(coder, r.position(), layout, limits, false)
    }

    /// Reads the header inside the payload and sets up the models; `framed` streams carry
    /// the layout fingerprint when the layout has external models.
    fn open(
        mut coder: Ans,
        encoded_len: usize,
        layout: &MixedLayout,
        limits: &Limits,
        framed: bool,
    ) -> Result<Self> {
        let raw = if framed { Raw::Scaled } else { Raw::Exact };
        let limit = u64::from(limits.max_alphabet);
        for slot in &layout.models {
            if let &Slot::Data(k) = slot {
                if u64::from(k) > limit {
                    return Err(Error::LimitExceeded {
                        what: "alphabet size",
                        value: u64::from(k),
                        limit,
                    });
                }
            }
        }
        let empty = coder_exhausted(&coder);
        let mut total = 0;
        if !empty {
            let mut fr = FieldReader {
                coder: &mut coder,
                raw,
            };
            total = fr.get_eg0()?;
            if total == 0 {
                return Err(Error::Malformed("empty stream with a payload"));
            }
            if total > limits.max_symbols {
                return Err(Error::LimitExceeded {
                    what: "symbol count",
                    value: total,
                    limit: limits.max_symbols,
                });
            }
            if framed && layout.has_external_models() {
                let found = fr.get(32)? as u32;
                let expected = layout.fingerprint();
                if found != expected {
                    return Err(Error::ModelMismatch { found, expected });
                }
            }
        }
        let mut models = Vec::with_capacity(layout.models.len());
        for slot in &layout.models {
            models.push(match slot {
                Slot::External(m) => DecodeSlot::External(Arc::clone(m)),
                &Slot::Data(k) if !empty => DecodeSlot::Data(read_table(
                    &mut FieldReader {
                        coder: &mut coder,
                        raw,
                    },
                    k as usize,
                )?),
                Slot::Data(_) => DecodeSlot::Data(None),
            });
        }
        let mut channels = Vec::with_capacity(layout.channels);
        for _ in 0..layout.channels {
            let mut fr = FieldReader {
                coder: &mut coder,
                raw,
            };
            let run = if empty {
                None
            } else {
                read_table(&mut fr, RUN_TOKENS as usize)?
            };
            let value = if run.is_some() {
                read_table(&mut fr, VALUE_ALPHABET as usize)?
            } else {
                None
            };
            channels.push(ChannelModels { run, value });
        }
        let mut ctx = Vec::with_capacity(layout.ctx.len());
        for slot in &layout.ctx {
            let models = match &slot.external {
                Some(set) => CtxSource::External(set.clone()),
                None if empty => CtxSource::Data(Box::default()),
                None => CtxSource::Data(Box::new(read_ctx_tables(
                    &mut FieldReader {
                        coder: &mut coder,
                        raw,
                    },
                    slot.spec,
                )?)),
            };
            ctx.push((slot.spec, models));
        }
        Ok(Self {
            models,
            channels,
            ctx,
            geometry: GeometryCache::default(),
            coder,
            raw,
            remaining: total,
            total,
            encoded_len,
            input: PhantomData,
        })
    }

    /// Number of symbols plus coefficient values in the stream.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// True if the stream holds nothing.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Number of symbols plus coefficient values not yet decoded.
    pub fn remaining(&self) -> u64 {
        self.remaining
    }

    /// Number of bytes the stream occupies at the start of the input.
    pub fn encoded_len(&self) -> usize {
        self.encoded_len
    }

    fn check_available(&self, n: u64) -> Result<()> {
        if n > self.remaining {
            return Err(Error::EndOfStream {
                requested: n,
                remaining: self.remaining,
            });
        }
        Ok(())
    }

    /// Decodes the next symbol, which the encoder pushed under `model`.
    ///
    /// Fails with [`Error::EndOfStream`] once everything was read and [`Error::UnknownId`] for
    /// an id outside the layout.
    pub fn next(&mut self, model: ModelId) -> Result<u32> {
        let slot = self
            .models
            .get(usize::from(model.0))
            .ok_or(Error::UnknownId {
                what: "model",
                id: model.0,
            })?;
        self.check_available(1)?;
        let coding = match slot {
            DecodeSlot::External(m) => m.coding(),
            DecodeSlot::Data(Some(m)) => m,
            DecodeSlot::Data(None) => {
                return Err(Error::Malformed("model has no symbols in this stream"))
            }
        };
        let symbol = coding.decode(&mut self.coder)?;
        self.remaining -= 1;
        Ok(symbol)
    }

    /// Decodes a block of `n` coefficients pushed on `ch` and appends them to `out`.
    ///
    /// Fails with [`Error::EndOfStream`] (decoding nothing) if fewer than `n` symbols remain
    /// in the stream, which also bounds `n` by [`Limits::max_symbols`]. On a decoding error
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

    /// Decodes a block pushed on context channel `ch` with the given classes (those the
    /// encoder was given) and appends its `classes.len()` values to `out`.
    ///
    /// Fails with [`Error::ClassOutOfRange`] or [`Error::EndOfStream`] (decoding nothing) for
    /// a class outside the channel or a block longer than what remains. On a decoding error
    /// `out` may hold part of the block.
    pub fn next_coeffs_ctx(
        &mut self,
        ch: CtxChannel,
        classes: &[u8],
        out: &mut Vec<i32>,
    ) -> Result<()> {
        let (spec, source) = self.ctx.get(usize::from(ch.0)).ok_or(Error::UnknownId {
            what: "context channel",
            id: ch.0,
        })?;
        let n = classes.len();
        let n64 = n as u64;
        self.check_available(n64)?;
        check_classes(*spec, n, classes)?;
        if n == 0 {
            return Ok(());
        }
        let models = source.models();
        // Zeros, the most frequent value, need no store; one more zero past the block is
        // where missing neighbours point. On an error the block is cut back to the values
        // decoded before it.
        let start = out.len();
        out.resize(start.saturating_add(n).saturating_add(1), 0);
        let block = out.get_mut(start..).unwrap_or(&mut []);
        let (coder, raw) = (&mut self.coder, self.raw);
        let walk = Positions::new(classes, spec.stride);
        let decoded = match self.geometry.lookup(classes, spec.stride) {
            Layout::Known(known) => {
                decode_ctx_block(coder, raw, models, known.iter().copied(), block)
            }
            Layout::Record(rec) => {
                let positions = walk.inspect(|p| rec.push(*p));
                decode_ctx_block(coder, raw, models, positions, block)
            }
            Layout::Walk => decode_ctx_block(coder, raw, models, walk, block),
        };
        if let Err((done, e)) = decoded {
            out.truncate(start + done);
            return Err(e);
        }
        out.truncate(start + n);
        self.remaining -= n64;
        Ok(())
    }

    /// Checks that everything was read and the payload was consumed exactly (which catches
    /// many, not all, corruptions); returns [`encoded_len`](Self::encoded_len).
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

/// Decodes the values of a context-channel block with the given geometry (one position per
/// value) into `block`, which holds zeros (and one more past the positions); on an error,
/// returns how many positions were decoded before it.
fn decode_ctx_block(
    coder: &mut Ans,
    raw: Raw,
    models: &CtxModels,
    positions: impl Iterator<Item = Pos>,
    block: &mut [i32],
) -> core::result::Result<(), (usize, Error)> {
    let mut sums = StepSums::default();
    for (i, p) in positions.enumerate() {
        sums.enter(&p);
        let v = decode_ctx_value(coder, raw, models, block, &p, &sums).map_err(|e| (i, e))?;
        if v != 0 {
            sums.add(v);
            if let Some(slot) = block.get_mut(i) {
                *slot = v;
            }
        }
    }
    Ok(())
}

/// Decodes position `p` of a context-channel block whose earlier values are in `block`.
#[inline(always)]
fn decode_ctx_value(
    coder: &mut Ans,
    raw: Raw,
    models: &CtxModels,
    block: &[i32],
    p: &Pos,
    sums: &StepSums,
) -> Result<i32> {
    if models.decode_sig(coder, sig_context(block, p, sums))? == 0 {
        return Ok(0);
    }
    let (mag, sign) = value_contexts(block, p, sums);
    // `v` is the magnitude minus one.
    let mut v = 0u32;
    let mut above = true;
    for k in 0..GT_FLAGS {
        above = models.decode_gt(coder, k * MAG_CONTEXTS + mag)? == 1;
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

/// Appends `n` zeros; `n` never exceeds the block length the caller asked for.
fn push_zeros(out: &mut Vec<i32>, n: u64) {
    let n = usize::try_from(n).unwrap_or(usize::MAX);
    out.resize(out.len().saturating_add(n), 0);
}

#[cfg(test)]
mod tests {
    use super::*;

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
