//! The decoder of a mixed stream: reads the header, then hands back items in push order.

use core::marker::PhantomData;
use std::sync::Arc;

use crate::bytes::Reader;
use crate::context::{GeometryCache, Layout, Positions};
use crate::model::{
    coder_exhausted, read_bare_payload, read_bare_words, read_payload, Ans, CodingModel, Raw,
};
use crate::{CategoricalModel, Error, Limits, Result, StreamKind, FORMAT_VERSION};

use super::ctx::{check_classes, check_refs, decode_ctx_block, CtxSource};
use super::header::{
    read_ctx_tables, read_table, read_trained_ctx_tables, read_trained_table, FieldReader,
};
use super::layout::{MixedLayout, Slot};
#[cfg(feature = "reference-coders")]
use super::run_value::{read_channel_tables, ChannelModels};
use super::{CtxChannel, CtxSpec, ModelId};

/// A categorical model on the decoder's side.
#[derive(Debug, Clone)]
enum DecodeSlot {
    External(Arc<CategoricalModel>),
    Data(Option<CodingModel>),
}

/// Decoder for a mixed stream: call [`next`](Self::next) and
/// [`next_coeffs_ctx`](Self::next_coeffs_ctx) (and `next_coeffs` for run/value channels) in
/// exactly the encoder's push order.
#[derive(Debug, Clone)]
pub struct MixedDecoder<'a> {
    models: Vec<DecodeSlot>,
    /// Models per run/value channel.
    #[cfg(feature = "reference-coders")]
    pub(super) channels: Vec<ChannelModels>,
    ctx: Vec<(CtxSpec, CtxSource)>,
    /// Geometry of the recent context-block layouts.
    geometry: GeometryCache,
    pub(super) coder: Ans,
    pub(super) raw: Raw,
    pub(super) remaining: u64,
    /// The stated count; for an uncounted stream, the limit it is read within.
    total: u64,
    /// Whether the stream states its symbol count.
    counted: bool,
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
        Self::open(coder, r.position(), layout, limits, true, true)
    }

    /// Opens a stream written by [`MixedEncoder::finish_bare_into`](crate::MixedEncoder::finish_bare_into) at the start of `bytes`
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
        Self::open(coder, r.position(), layout, limits, false, true)
    }

    /// Opens a stream written by
    /// [`MixedEncoder::finish_bare_unsized_into`](crate::MixedEncoder::finish_bare_unsized_into):
    /// all of `bytes`, whose length the caller's framing gives. Otherwise as
    /// [`new_bare`](Self::new_bare), except that the stream states no symbol count: the
    /// caller reads what it knows is there, at most `limits.max_symbols`, and
    /// [`finish`](Self::finish) checks only that the payload was consumed exactly.
    pub fn new_bare_unsized(
        bytes: &'a [u8],
        layout: &MixedLayout,
        limits: &Limits,
    ) -> Result<Self> {
        layout.check()?;
        layout.check_bare()?;
        let coder = read_bare_words(bytes, limits)?;
        Self::open(coder, bytes.len(), layout, limits, false, false)
    }

    /// Reads the header inside the payload and sets up the models; `framed` streams carry
    /// the layout fingerprint when the layout has external models, `counted` ones their
    /// symbol count.
    fn open(
        mut coder: Ans,
        encoded_len: usize,
        layout: &MixedLayout,
        limits: &Limits,
        framed: bool,
        counted: bool,
    ) -> Result<Self> {
        let raw = if framed { Raw::Scaled } else { Raw::Exact };
        let empty = coder_exhausted(&coder);
        let total = read_total(&mut coder, raw, empty, layout, limits, framed, counted)?;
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
                Slot::Trained(m) if !empty => {
                    let mut fr = FieldReader {
                        coder: &mut coder,
                        raw,
                    };
                    DecodeSlot::Data(read_trained_table(&mut fr, m.coding())?)
                }
                Slot::Trained(m) => DecodeSlot::External(Arc::clone(m)),
            });
        }
        #[cfg(feature = "reference-coders")]
        let mut channels = Vec::with_capacity(layout.channels);
        #[cfg(feature = "reference-coders")]
        for _ in 0..layout.channels {
            let mut fr = FieldReader {
                coder: &mut coder,
                raw,
            };
            channels.push(read_channel_tables(&mut fr, empty)?);
        }
        let mut ctx = Vec::with_capacity(layout.ctx.len());
        for slot in &layout.ctx {
            let models = match &slot.external {
                Some(set) if slot.escape && !empty => {
                    let mut fr = FieldReader {
                        coder: &mut coder,
                        raw,
                    };
                    match read_trained_ctx_tables(&mut fr, slot.spec, set.models())? {
                        None => CtxSource::External(set.clone()),
                        Some(m) => CtxSource::Data(Box::new(m)),
                    }
                }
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
            #[cfg(feature = "reference-coders")]
            channels,
            ctx,
            geometry: GeometryCache::default(),
            coder,
            raw,
            remaining: total,
            total,
            counted,
            encoded_len,
            input: PhantomData,
        })
    }

    /// Number of symbols plus coefficient values in the stream (of a stream that states no
    /// count, [`new_bare_unsized`](Self::new_bare_unsized), those decoded so far).
    pub fn len(&self) -> u64 {
        if self.counted {
            self.total
        } else {
            self.total - self.remaining
        }
    }

    /// True if the stream holds nothing (of a stream that states no count: if nothing was
    /// decoded from it yet).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of symbols plus coefficient values not yet decoded (of a stream that states
    /// no count, how many more the limits allow).
    pub fn remaining(&self) -> u64 {
        self.remaining
    }

    /// Number of bytes the stream occupies at the start of the input.
    pub fn encoded_len(&self) -> usize {
        self.encoded_len
    }

    pub(super) fn check_available(&self, n: u64) -> Result<()> {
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
        self.next_coeffs_ctx_refs(ch, classes, &[], out)
    }

    /// [`next_coeffs_ctx`](Self::next_coeffs_ctx) of a block pushed with reference states
    /// `refs` ([`MixedEncoder::push_coeffs_ctx_refs`](crate::MixedEncoder::push_coeffs_ctx_refs);
    /// empty: every state 0).
    ///
    /// Fails like `next_coeffs_ctx`, and with [`Error::LengthMismatch`] or
    /// [`Error::RefOutOfRange`] (decoding nothing) for states that do not fit.
    pub fn next_coeffs_ctx_refs(
        &mut self,
        ch: CtxChannel,
        classes: &[u8],
        refs: &[u8],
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
        check_refs(*spec, n, refs)?;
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
        let per_state = spec.class_contexts();
        let decoded = match self.geometry.lookup(classes, spec.stride) {
            Layout::Known(known) => {
                let positions = known.iter().copied();
                decode_ctx_block(coder, raw, models, refs, per_state, positions, block)
            }
            Layout::Record(rec) => {
                let positions = walk.inspect(|p| rec.push(*p));
                decode_ctx_block(coder, raw, models, refs, per_state, positions, block)
            }
            Layout::Walk => decode_ctx_block(coder, raw, models, refs, per_state, walk, block),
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
        if self.counted && self.remaining > 0 {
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

/// Checks the layout's data-model alphabets against `limits`, then reads the symbol count
/// and, where the stream carries one, checks the layout fingerprint (an `empty` payload holds
/// neither: its count is 0). A stream that is not `counted` is read within
/// `limits.max_symbols`.
fn read_total(
    coder: &mut Ans,
    raw: Raw,
    empty: bool,
    layout: &MixedLayout,
    limits: &Limits,
    framed: bool,
    counted: bool,
) -> Result<u64> {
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
    // An uncounted payload may be empty and still hold symbols (those of
    // cumulative frequency 0 leave an empty coder empty).
    if !counted {
        return Ok(limits.max_symbols);
    }
    if empty {
        return Ok(0);
    }
    let mut fr = FieldReader { coder, raw };
    let total = fr.get_eg0()?;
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
    Ok(total)
}
