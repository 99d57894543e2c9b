//! Mixed streams: every symbol of a clip (categorical symbols under several models and
//! coefficient blocks on several channels, interleaved arbitrarily) in one ANS payload, with
//! one final coder state and bit-packed model headers.
//!
//! The byte layout and the header coding are described in the crate docs.
//!
//! [`layout`] holds what both sides register; [`encoder`] and [`decoder`] the two ends;
//! [`header`] the bit-packed model tables at the start of the payload; [`ctx`] the models
//! and symbol order of context channels; `run_value` the run/value coefficient channels
//! (reference code, feature `reference-coders`).

mod ctx;
mod decoder;
mod encoder;
mod header;
mod layout;
#[cfg(feature = "reference-coders")]
mod run_value;

pub use decoder::MixedDecoder;
pub use encoder::MixedEncoder;
pub use layout::MixedLayout;
#[cfg(feature = "reference-coders")]
pub use run_value::CoeffChannel;

pub(crate) use ctx::{check_classes, check_refs, ctx_symbols, CtxModels};
pub(crate) use layout::CtxSpec;

/// Identifies a categorical model (external or data) of a mixed stream.
///
/// External and data models share one numbering: the `n`-th categorical model registered
/// (by `add_external_model` or `add_data_model`, counting from 0) has id `ModelId(n)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModelId(pub u16);

/// Identifies a context-coded coefficient channel of a mixed stream: the `n`-th one registered
/// (counting from 0, numbered separately from models and run/value channels) is
/// `CtxChannel(n)`.
///
/// Such a channel codes every position of a block with a significance flag whose model
/// depends on the caller's class of the position and on already coded neighbours, then the
/// magnitude and sign of nonzero values (see the crate docs, "Context channels").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CtxChannel(pub u16);

/// What a buffered item is coded with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Table {
    /// A symbol of a categorical model.
    Model,
    /// A run token of a run/value channel.
    #[cfg(feature = "reference-coders")]
    Run,
    /// A value token of a run/value channel.
    #[cfg(feature = "reference-coders")]
    Value,
    /// Significance flag of a context channel, in the given context.
    Sig(u16),
    /// "Magnitude above `k + 1`" flag of a context channel, in context `k * MAG_CONTEXTS + c`.
    Gt(u8),
    /// Magnitude token of a context channel (one model per channel).
    Mag,
    /// Sign of a context channel value, in the given context.
    Sign(u8),
    /// A whole block of a context channel, kept as values and classes until `finish`.
    CtxBlock,
}
