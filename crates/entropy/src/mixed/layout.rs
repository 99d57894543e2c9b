//! The models and channels of a mixed stream, registered identically on both sides.

use std::sync::Arc;

use crate::categorical::check_alphabet;
use crate::context::{MAX_CLASSES, MAX_REFS, MAX_STRIDE};
use crate::{CategoricalModel, CtxModelSet, Error, Result};

use super::{CtxChannel, ModelId};

/// Ids are `u16`, so a layout holds at most this many models and as many channels.
pub(super) const MAX_IDS: usize = 1 << 16;

/// Shape of a context channel: how many classes positions fall into, how many signals
/// are interleaved in a block, and how many reference states a caller may give a position.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct CtxSpec {
    pub(crate) classes: u8,
    pub(crate) stride: u8,
    pub(crate) refs: u8,
}

impl CtxSpec {
    /// Checks the bounds shared by every way of defining a context channel: `classes` and
    /// `stride` in `1..=16`, `refs` reference states in `1..=8`.
    pub(crate) fn with_refs(classes: u8, stride: u8, refs: u8) -> Result<Self> {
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
        if refs == 0 || refs > MAX_REFS {
            return Err(Error::InvalidModel(
                "a context channel needs 1 to 8 reference states",
            ));
        }
        Ok(Self {
            classes,
            stride,
            refs,
        })
    }

    /// The stride byte of fingerprints and serialized models: the stride (at most 16) with
    /// the reference states less one in bits 5 to 7, so a channel without references has
    /// the byte it always had.
    pub(crate) fn shape_byte(&self) -> u8 {
        self.stride | ((self.refs - 1) << 5)
    }

    /// The spec of a class count and a [`shape_byte`](Self::shape_byte).
    pub(crate) fn from_shape_byte(classes: u8, shape: u8) -> Result<Self> {
        Self::with_refs(classes, shape & 0x1F, (shape >> 5) + 1)
    }

    /// Significance contexts of one reference state: [`SIG_PER_CLASS`](crate::context::SIG_PER_CLASS)
    /// per class.
    pub(crate) fn class_contexts(&self) -> usize {
        usize::from(self.classes) * crate::context::SIG_PER_CLASS
    }

    /// Significance contexts of the channel: [`class_contexts`](Self::class_contexts) per
    /// reference state.
    pub(crate) fn sig_contexts(&self) -> usize {
        self.class_contexts() * usize::from(self.refs)
    }

    /// Greater-than flag contexts of the channel: `GT_FLAGS * MAG_CONTEXTS` per reference
    /// state.
    pub(crate) fn gt_contexts(&self) -> usize {
        crate::context::GT_FLAGS * crate::context::MAG_CONTEXTS * usize::from(self.refs)
    }
}

/// A context channel of a layout: its shape and, for an external channel, its trained
/// models (a data channel's models are built from the pushed blocks).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct CtxSlot {
    pub(super) spec: CtxSpec,
    pub(super) external: Option<CtxModelSet>,
    /// With `external`: the stream may replace any of its tables by one of its own (see
    /// [`MixedLayout::add_trained_ctx_channel`]).
    pub(super) escape: bool,
}

impl CtxSlot {
    /// Whether the stream's header holds tables of this channel (all or some of them), so
    /// the encoder counts its symbols.
    pub(super) fn has_tables(&self) -> bool {
        self.external.is_none() || self.escape
    }
}

/// A categorical model of a layout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Slot {
    /// Known to both sides; only the layout fingerprint is stored.
    External(Arc<CategoricalModel>),
    /// Built from the data over `0..alphabet`; its table is stored in the header.
    Data(u32),
    /// Trained and known to both sides; one header bit says whether the stream codes with
    /// it or with a table of its own over the same alphabet (stored after the bit).
    Trained(Arc<CategoricalModel>),
}

impl Slot {
    /// The alphabet size, and whether the encoder counts the symbols (for a table).
    pub(super) fn alphabet(&self) -> (u32, bool) {
        match self {
            Slot::External(m) => (m.alphabet_size(), false),
            &Slot::Data(k) => (k, true),
            Slot::Trained(m) => (m.alphabet_size(), true),
        }
    }
}

/// The models and channels of a mixed stream, shared by encoder and decoder.
///
/// Build it with the same sequence of `add_*` calls as the encoder (or take the encoder's
/// [`MixedEncoder::layout`](crate::MixedEncoder::layout)); the ids returned are those the encoder returns. Externals and data
/// models are numbered together ([`ModelId`]), channels separately ([`CtxChannel`], `CoeffChannel`); where
/// channel registrations fall between model registrations does not matter.
///
/// A layout holds at most `2^16` categorical models and `2^16` channels. Registering more
/// external models or channels (which cannot report an error) marks the layout as overfull:
/// every later push, `finish` and decoder construction then fails with
/// [`Error::LimitExceeded`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MixedLayout {
    pub(super) models: Vec<Slot>,
    pub(super) channels: usize,
    pub(super) ctx: Vec<CtxSlot>,
    pub(super) overfull: bool,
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

    /// Registers a trained model known to both sides, which a stream may replace by a table
    /// of its own: the encoder compares, from the symbols pushed under it, their cost under
    /// the trained model with a table's (its header bits included) and the header says in
    /// one bit which codes them. A clip unlike the training data thus costs at most that bit
    /// more than with a data model, and one like it saves the table.
    pub fn add_trained_model(&mut self, model: CategoricalModel) -> ModelId {
        self.add_slot(Slot::Trained(Arc::new(model)))
            .unwrap_or(ModelId(u16::MAX))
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
        self.add_ctx_channel_with_refs(classes, stride, 1)
    }

    /// Registers a context channel like
    /// [`add_ctx_channel_strided`](Self::add_ctx_channel_strided) whose positions also take
    /// one of `refs` (`1..=8`) reference states from the caller, e.g. what a related block
    /// coded before holds at the same position: each state has its own significance
    /// contexts, and each its own greater-than flag contexts. Blocks are pushed with
    /// [`MixedEncoder::push_coeffs_ctx_refs`](crate::MixedEncoder::push_coeffs_ctx_refs) and
    /// decoded with [`MixedDecoder::next_coeffs_ctx_refs`](crate::MixedDecoder::next_coeffs_ctx_refs),
    /// with the same states on both sides. With `refs = 1` this is
    /// `add_ctx_channel_strided`.
    ///
    /// Fails like `add_ctx_channel_strided`, and with [`Error::InvalidModel`] for 0 or more
    /// than 8 reference states.
    pub fn add_ctx_channel_with_refs(
        &mut self,
        classes: u8,
        stride: u8,
        refs: u8,
    ) -> Result<CtxChannel> {
        let spec = CtxSpec::with_refs(classes, stride, refs)?;
        self.add_ctx_slot(CtxSlot {
            spec,
            external: None,
            escape: false,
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
            escape: false,
        })
    }

    /// Registers a context-coded coefficient channel coded with trained `models` where they
    /// serve the stream, and with tables of its own where they do not: the header says in
    /// one bit whether every table is the trained one, and if not, per table (each
    /// significance, greater-than and sign context and the magnitude table) in one bit,
    /// followed by the table where it is the stream's own. The encoder chooses each by
    /// cost, as for [`add_trained_model`](Self::add_trained_model).
    ///
    /// Fails with [`Error::LimitExceeded`] beyond `2^16` context channels.
    pub fn add_trained_ctx_channel(&mut self, models: CtxModelSet) -> Result<CtxChannel> {
        self.add_ctx_slot(CtxSlot {
            spec: models.spec(),
            external: Some(models),
            escape: true,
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
            if matches!(slot, Slot::External(_) | Slot::Trained(_)) {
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

    /// Number of context-coded coefficient channels.
    pub fn num_ctx_channels(&self) -> usize {
        self.ctx.len()
    }

    /// True if at least one external categorical model or external context channel is
    /// registered (then framed streams carry the layout fingerprint).
    pub fn has_external_models(&self) -> bool {
        self.models
            .iter()
            .any(|s| matches!(s, Slot::External(_) | Slot::Trained(_)))
            || self.ctx.iter().any(|c| c.external.is_some())
    }

    /// True if every model and channel is external (no data model, no run/value channel,
    /// no data context channel), so that streams hold no tables and may use the bare framing
    /// ([`MixedEncoder::finish_bare_into`](crate::MixedEncoder::finish_bare_into), [`MixedDecoder::new_bare`](crate::MixedDecoder::new_bare)).
    pub fn supports_bare(&self) -> bool {
        self.check_bare().is_ok()
    }

    /// 32-bit FNV-1a over the categorical models in id order (per model: tag byte 0 and the
    /// external model's [`fingerprint`](CategoricalModel::fingerprint), tag byte 1 and the
    /// data model's alphabet size, or tag byte 4 and the trained model's fingerprint, as
    /// `u32le`), then tag byte 2 and the channel count as `u32le`, then, only if context
    /// channels exist, tag byte 3 and per context channel in [`CtxChannel`] order: for a
    /// data channel its class count and stride bytes; for an external one its class count
    /// plus `0x80` (`0xC0` for a trained one that may replace its tables), its stride, and
    /// the [`CtxModelSet::fingerprint`] as `u32le`. (Class counts are at most 16, so the
    /// kinds cannot be confused.) A channel with reference states has them less one in
    /// bits 5 to 7 of its stride byte.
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
                Slot::Trained(m) => {
                    feed(&[4]);
                    feed(&m.fingerprint().to_le_bytes());
                }
            }
        }
        feed(&[2]);
        feed(&(self.channels as u32).to_le_bytes());
        if !self.ctx.is_empty() {
            feed(&[3]);
            for slot in &self.ctx {
                match &slot.external {
                    None => feed(&[slot.spec.classes, slot.spec.shape_byte()]),
                    Some(models) => {
                        let tag = if slot.escape { 0xC0 } else { 0x80 };
                        feed(&[slot.spec.classes | tag, slot.spec.shape_byte()]);
                        feed(&models.fingerprint().to_le_bytes());
                    }
                }
            }
        }
        h
    }

    pub(super) fn check(&self) -> Result<()> {
        if self.overfull {
            return Err(too_many_ids());
        }
        Ok(())
    }

    pub(super) fn slot(&self, id: ModelId) -> Result<&Slot> {
        self.models.get(usize::from(id.0)).ok_or(Error::UnknownId {
            what: "model",
            id: id.0,
        })
    }

    /// Fails with [`Error::BareLayout`] unless every model and channel is external.
    pub(super) fn check_bare(&self) -> Result<()> {
        if self
            .models
            .iter()
            .any(|s| matches!(s, Slot::Data(_) | Slot::Trained(_)))
        {
            return Err(Error::BareLayout("the layout has a data or trained model"));
        }
        if self.channels > 0 {
            return Err(Error::BareLayout(
                "the layout has a run/value coefficient channel",
            ));
        }
        if self.ctx.iter().any(CtxSlot::has_tables) {
            return Err(Error::BareLayout(
                "the layout has a data or trained context channel",
            ));
        }
        Ok(())
    }

    pub(super) fn ctx_slot(&self, ch: CtxChannel) -> Result<&CtxSlot> {
        self.ctx.get(usize::from(ch.0)).ok_or(Error::UnknownId {
            what: "context channel",
            id: ch.0,
        })
    }
}

pub(super) fn too_many_ids() -> Error {
    Error::LimitExceeded {
        what: "models or channels in a layout",
        value: MAX_IDS as u64 + 1,
        limit: MAX_IDS as u64,
    }
}
