//! Trained models of context channels: symbol counts gathered offline ([`CtxTrainer`]) and
//! the frozen coding tables built from them ([`CtxModelSet`]), with their serialized form
//! (see the crate docs, "Trained context models").

use core::fmt;
use std::sync::Arc;

use crate::bytes::Reader;
use crate::context::SIGN_CONTEXTS;
use crate::mixed::{check_classes, check_refs, ctx_symbols, CtxModels, CtxSpec, Table};
use crate::model::{normalize, CodingModel, TOTAL};
use crate::tokens::MAG_TOKENS;
use crate::{Error, Limits, Result};

/// Version byte at the start of a serialized [`CtxModelSet`].
pub const CTX_MODEL_FORMAT_VERSION: u8 = 1;

/// Magnitude tokens: `m - 3` for every magnitude `m >= 3` of an `i32`.
const MAG: usize = MAG_TOKENS as usize;

/// Number of `u16` table entries of a channel of shape `spec`: one per binary table
/// (significance, greater-than, sign) plus the magnitude table.
fn entry_count(spec: CtxSpec) -> usize {
    spec.sig_contexts() + spec.gt_contexts() + MAG + SIGN_CONTEXTS
}

/// Symbol counts of one context channel, gathered from training blocks, from which
/// [`build`](Self::build) makes the trained tables of an external context channel
/// ([`MixedLayout::add_external_ctx_channel`](crate::MixedLayout::add_external_ctx_channel)).
///
/// Observing a block counts exactly the symbols a context channel of the same class count
/// and stride would code for it, in the same contexts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CtxTrainer {
    spec: CtxSpec,
    /// Counts of symbols 0 and 1 per significance context.
    sig: Vec<[u64; 2]>,
    gt: Vec<[u64; 2]>,
    mag: [u64; MAG],
    sign: [[u64; 2]; SIGN_CONTEXTS],
    values: u64,
}

impl CtxTrainer {
    /// A trainer with no counts for a channel of `classes` classes (`1..=16`) and `stride`
    /// interleaved signals (`1..=16`), the bounds of
    /// [`MixedLayout::add_ctx_channel_strided`](crate::MixedLayout::add_ctx_channel_strided).
    ///
    /// Fails with [`Error::InvalidModel`] outside those bounds.
    pub fn new(classes: u8, stride: u8) -> Result<Self> {
        Self::with_refs(classes, stride, 1)
    }

    /// A trainer for a channel with `refs` (`1..=8`) reference states, the bounds of
    /// [`MixedLayout::add_ctx_channel_with_refs`](crate::MixedLayout::add_ctx_channel_with_refs);
    /// with `refs = 1`, [`new`](Self::new).
    ///
    /// Fails with [`Error::InvalidModel`] outside those bounds.
    pub fn with_refs(classes: u8, stride: u8, refs: u8) -> Result<Self> {
        let spec = CtxSpec::with_refs(classes, stride, refs)?;
        Ok(Self {
            spec,
            sig: vec![[0; 2]; spec.sig_contexts()],
            gt: vec![[0; 2]; spec.gt_contexts()],
            mag: [0; MAG],
            sign: [[0; 2]; SIGN_CONTEXTS],
            values: 0,
        })
    }

    /// Number of classes of the channel.
    pub fn classes(&self) -> u8 {
        self.spec.classes
    }

    /// Number of interleaved signals of the channel.
    pub fn stride(&self) -> u8 {
        self.spec.stride
    }

    /// Number of coefficient values observed so far (over all blocks and merges).
    pub fn observed_values(&self) -> u64 {
        self.values
    }

    /// Counts every symbol a context channel would code for the block `values` with the
    /// given classes (`classes.len() == values.len()`, each below the class count).
    ///
    /// Fails with [`Error::LengthMismatch`] or [`Error::ClassOutOfRange`] without counting
    /// anything.
    pub fn observe(&mut self, values: &[i32], classes: &[u8]) -> Result<()> {
        self.observe_refs(values, classes, &[])
    }

    /// [`observe`](Self::observe) for a block with reference states (`refs.len() ==
    /// values.len()`, each below the channel's states; empty: every state 0).
    ///
    /// Fails with [`Error::LengthMismatch`], [`Error::ClassOutOfRange`] or
    /// [`Error::RefOutOfRange`] without counting anything.
    pub fn observe_refs(&mut self, values: &[i32], classes: &[u8], refs: &[u8]) -> Result<()> {
        check_classes(self.spec, values.len(), classes)?;
        check_refs(self.spec, values.len(), refs)?;
        let spec = self.spec;
        let Self {
            sig, gt, mag, sign, ..
        } = self;
        ctx_symbols(values, classes, refs, spec, |table, symbol, _, _| {
            let s = symbol as usize;
            let slot = match table {
                Table::Sig(c) => sig.get_mut(usize::from(c)).and_then(|t| t.get_mut(s)),
                Table::Gt(c) => gt.get_mut(usize::from(c)).and_then(|t| t.get_mut(s)),
                Table::Mag => mag.get_mut(s),
                Table::Sign(c) => sign.get_mut(usize::from(c)).and_then(|t| t.get_mut(s)),
                Table::Model | Table::CtxBlock => None,
                #[cfg(feature = "reference-coders")]
                Table::Run | Table::Value => None,
            };
            if let Some(n) = slot {
                *n = n.saturating_add(1);
            }
        });
        self.values = self.values.saturating_add(values.len() as u64);
        Ok(())
    }

    /// Adds the counts of `other`, e.g. from training on several threads.
    ///
    /// Fails with [`Error::InvalidModel`] if the class counts or strides differ.
    pub fn merge(&mut self, other: &CtxTrainer) -> Result<()> {
        if self.spec != other.spec {
            return Err(Error::InvalidModel(
                "trainers of context channels with different classes or strides",
            ));
        }
        let pairs = self
            .sig
            .iter_mut()
            .chain(self.gt.iter_mut())
            .chain(self.sign.iter_mut())
            .zip(other.sig.iter().chain(&other.gt).chain(&other.sign));
        for (a, b) in pairs {
            for (x, &y) in a.iter_mut().zip(b) {
                *x = x.saturating_add(y);
            }
        }
        for (x, &y) in self.mag.iter_mut().zip(&other.mag) {
            *x = x.saturating_add(y);
        }
        self.values = self.values.saturating_add(other.values);
        Ok(())
    }

    /// Builds the coding tables of every context of the channel: each context's counts plus
    /// one for every symbol of its alphabet (add-one smoothing), normalized to
    /// `2^PRECISION` by the crate's integer procedure. Every symbol of every context thus
    /// has a nonzero probability, so the result encodes any block at all, including
    /// contexts and magnitudes that never occurred in training.
    pub fn build(&self) -> Result<CtxModelSet> {
        let mut entries = Vec::with_capacity(entry_count(self.spec));
        let binary = |entries: &mut Vec<u16>, tables: &[[u64; 2]]| -> Result<()> {
            for &[c0, c1] in tables {
                let probs = normalize(&[c0.saturating_add(1), c1.saturating_add(1)])?;
                entries.push(binary_entry(&probs)?);
            }
            Ok(())
        };
        binary(&mut entries, &self.sig)?;
        binary(&mut entries, &self.gt)?;
        let smoothed: Vec<u64> = self.mag.iter().map(|&c| c.saturating_add(1)).collect();
        for p in normalize(&smoothed)? {
            entries
                .push(u16::try_from(p).map_err(|_| Error::InvalidModel("magnitude table entry"))?);
        }
        binary(&mut entries, &self.sign)?;
        CtxModelSet::from_entries(self.spec, entries)
    }
}

/// The stored entry of a normalized two-symbol table: the probability of symbol 1, which
/// lies in `1..2^16` when both symbols are possible.
fn binary_entry(probs: &[u32]) -> Result<u16> {
    probs
        .get(1)
        .and_then(|&p| u16::try_from(p).ok())
        .filter(|&p| p > 0)
        .ok_or(Error::InvalidModel("two-symbol table without both symbols"))
}

/// Trained coding tables of one context channel, for
/// [`MixedLayout::add_external_ctx_channel`](crate::MixedLayout::add_external_ctx_channel):
/// a two-symbol table per significance, greater-than and sign context and one magnitude
/// table, every symbol with a nonzero probability.
///
/// Made by [`CtxTrainer::build`] or read back by [`read_from`](Self::read_from). Cloning is
/// cheap (the tables are shared).
#[derive(Clone)]
pub struct CtxModelSet {
    inner: Arc<Inner>,
}

struct Inner {
    spec: CtxSpec,
    /// The table entries in serialization order (see [`CtxModelSet::write_to`]).
    entries: Vec<u16>,
    models: CtxModels,
    fingerprint: u32,
}

impl fmt::Debug for CtxModelSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CtxModelSet")
            .field("classes", &self.classes())
            .field("stride", &self.stride())
            .field("fingerprint", &format_args!("{:#010x}", self.fingerprint()))
            .finish()
    }
}

impl PartialEq for CtxModelSet {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.inner, &other.inner)
            || (self.inner.spec == other.inner.spec && self.inner.entries == other.inner.entries)
    }
}

impl Eq for CtxModelSet {}

impl CtxModelSet {
    /// Validates the entries of a channel and builds its coding models: binary entries in
    /// `1..2^16`, magnitude entries nonzero and summing to `2^PRECISION`.
    fn from_entries(spec: CtxSpec, entries: Vec<u16>) -> Result<Self> {
        let sig_n = spec.sig_contexts();
        if entries.len() != entry_count(spec) {
            return Err(Error::InvalidModel("wrong number of context table entries"));
        }
        let (sig, rest) = entries.split_at(sig_n);
        let (gt, rest) = rest.split_at(spec.gt_contexts());
        let (mag, sign) = rest.split_at(MAG);
        let binary = |p: u16| -> Result<Option<CodingModel>> {
            if p == 0 {
                return Err(Error::InvalidModel(
                    "a trained two-symbol table gives a symbol zero probability",
                ));
            }
            let p = u64::from(p);
            CodingModel::from_counts(&[u64::from(TOTAL) - p, p]).map(Some)
        };
        if mag.contains(&0) {
            return Err(Error::InvalidModel(
                "a trained magnitude table gives a token zero probability",
            ));
        }
        if mag.iter().map(|&p| u32::from(p)).sum::<u32>() != TOTAL {
            return Err(Error::InvalidModel(
                "a trained magnitude table does not sum to 2^PRECISION",
            ));
        }
        let mag_counts: Vec<u64> = mag.iter().map(|&p| u64::from(p)).collect();
        let models = CtxModels::new(
            sig.iter().map(|&p| binary(p)).collect::<Result<_>>()?,
            gt.iter().map(|&p| binary(p)).collect::<Result<_>>()?,
            // Sums to 2^PRECISION, so normalization keeps the entries as they are.
            Some(CodingModel::from_counts(&mag_counts)?),
            sign.iter().map(|&p| binary(p)).collect::<Result<_>>()?,
        );
        let fingerprint = fingerprint(spec, &entries);
        Ok(Self {
            inner: Arc::new(Inner {
                spec,
                entries,
                models,
                fingerprint,
            }),
        })
    }

    /// Number of classes of the channel.
    pub fn classes(&self) -> u8 {
        self.inner.spec.classes
    }

    /// Number of interleaved signals of the channel.
    pub fn stride(&self) -> u8 {
        self.inner.spec.stride
    }

    /// Number of reference states of the channel (1: none).
    pub fn refs(&self) -> u8 {
        self.inner.spec.refs
    }

    pub(crate) fn spec(&self) -> CtxSpec {
        self.inner.spec
    }

    pub(crate) fn models(&self) -> &CtxModels {
        &self.inner.models
    }

    /// 32-bit FNV-1a over the class count byte, the stride byte and then every table entry
    /// as `u16le`, in the order of [`write_to`](Self::write_to): exactly the serialized
    /// bytes between the version byte and the trailing fingerprint. Layouts include it in
    /// their fingerprint, so a decoder with other models fails cleanly.
    pub fn fingerprint(&self) -> u32 {
        self.inner.fingerprint
    }

    /// Number of bytes [`write_to`](Self::write_to) appends: `2 * ((8 * classes + 16) * refs + 79) + 7`.
    pub fn serialized_len(&self) -> usize {
        3 + 2 * self.inner.entries.len() + 4
    }

    /// Appends the serialized tables (see the crate docs, "Trained context models"):
    /// version byte, class count, stride (with the reference states less one in bits 5 to
    /// 7), every table entry as `u16le`, and the
    /// [`fingerprint`](Self::fingerprint) as `u32le`, which also guards the bytes.
    pub fn write_to(&self, out: &mut Vec<u8>) {
        out.reserve(self.serialized_len());
        out.push(CTX_MODEL_FORMAT_VERSION);
        out.push(self.classes());
        out.push(self.inner.spec.shape_byte());
        for &e in &self.inner.entries {
            out.extend_from_slice(&e.to_le_bytes());
        }
        out.extend_from_slice(&self.fingerprint().to_le_bytes());
    }

    /// Parses tables written by [`write_to`](Self::write_to), returning them and the number
    /// of bytes consumed (`bytes` may continue past them).
    ///
    /// Nothing is allocated before the class count and shape are checked (at most 16
    /// classes and 8 reference states, which bounds the tables to 1231 entries). Fails with [`Error::UnsupportedVersion`], [`Error::Truncated`],
    /// [`Error::Malformed`] for a class count or stride out of range or a fingerprint that
    /// does not match the bytes, [`Error::InvalidModel`] for a table with a zero probability
    /// or a magnitude table not summing to `2^PRECISION`, and [`Error::LimitExceeded`] if
    /// `limits.max_alphabet` is below the 70 magnitude tokens.
    pub fn read_from(bytes: &[u8], limits: &Limits) -> Result<(Self, usize)> {
        let mut r = Reader::new(bytes);
        let version = r.u8("context model version")?;
        if version != CTX_MODEL_FORMAT_VERSION {
            return Err(Error::UnsupportedVersion(version));
        }
        let classes = r.u8("context model classes")?;
        let stride = r.u8("context model stride")?;
        let spec = CtxSpec::from_shape_byte(classes, stride)
            .map_err(|_| Error::Malformed("context model classes or stride out of range"))?;
        if limits.max_alphabet < MAG_TOKENS {
            return Err(Error::LimitExceeded {
                what: "alphabet size",
                value: u64::from(MAG_TOKENS),
                limit: u64::from(limits.max_alphabet),
            });
        }
        let n = entry_count(spec);
        let raw = r.bytes(2 * n, "context model tables")?;
        let entries: Vec<u16> = raw
            .chunks_exact(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]))
            .collect();
        let stored = r.u32_le("context model fingerprint")?;
        if stored != fingerprint(spec, &entries) {
            return Err(Error::Malformed(
                "context model fingerprint does not match its tables",
            ));
        }
        let set = Self::from_entries(spec, entries)?;
        Ok((set, r.position()))
    }
}

/// See [`CtxModelSet::fingerprint`].
fn fingerprint(spec: CtxSpec, entries: &[u16]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    let mut feed = |b: u8| {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    };
    feed(spec.classes);
    feed(spec.shape_byte());
    for e in entries {
        e.to_le_bytes().into_iter().for_each(&mut feed);
    }
    h
}
