//! Error type shared by every encoder, decoder and model constructor.

/// Errors returned by this crate.
///
/// Decoders never panic on untrusted bytes: every problem surfaces as one of these variants.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input ended before a complete field could be read.
    #[error("truncated input while reading {0}")]
    Truncated(&'static str),
    /// The input is structurally invalid (bad field value, inconsistent sizes, ...).
    #[error("malformed stream: {0}")]
    Malformed(&'static str),
    /// A header field asks for more than the caller's [`Limits`](crate::Limits) or the format
    /// allows.
    #[error("{what} is {value}, which exceeds the limit {limit}")]
    LimitExceeded {
        /// Which quantity was too large.
        what: &'static str,
        /// The requested value.
        value: u64,
        /// The limit in force.
        limit: u64,
    },
    /// The stream's version byte is not one this crate can decode.
    #[error("unsupported stream format version {0}")]
    UnsupportedVersion(u8),
    /// The stream's kind byte does not match the decoder it was given to.
    #[error("stream kind {found:#04x} does not match the expected kind {expected:#04x}")]
    WrongStreamKind {
        /// Kind byte found in the stream.
        found: u8,
        /// Kind byte the decoder expected.
        expected: u8,
    },
    /// A symbol handed to an encoder lies outside the alphabet.
    #[error("symbol {symbol} is outside the alphabet 0..{alphabet_size}")]
    SymbolOutOfRange {
        /// The offending symbol.
        symbol: u32,
        /// Size of the alphabet.
        alphabet_size: u32,
    },
    /// A symbol handed to an encoder has zero frequency in an externally supplied model.
    #[error("symbol {0} has zero frequency in the model")]
    SymbolNotInModel(u32),
    /// Frequencies passed to a model constructor cannot form a model.
    #[error("invalid model: {0}")]
    InvalidModel(&'static str),
    /// The stream was encoded with a different external model than the one supplied.
    #[error("the stream was encoded with a different model (fingerprint {found:#010x}, model has {expected:#010x})")]
    ModelMismatch {
        /// Fingerprint stored in the stream.
        found: u32,
        /// Fingerprint of the model given to the decoder.
        expected: u32,
    },
    /// More symbols were requested from a decoder than the stream holds.
    #[error("requested {requested} symbols but only {remaining} remain in the stream")]
    EndOfStream {
        /// Number of symbols requested.
        requested: u64,
        /// Number of symbols left.
        remaining: u64,
    },
    /// A model id or coefficient channel that the mixed-stream layout does not define.
    #[error("{what} {id} is not defined in the layout")]
    UnknownId {
        /// `"model"`, `"coefficient channel"` or `"context channel"`.
        what: &'static str,
        /// The offending id.
        id: u16,
    },
    /// A coefficient block and its classes differ in length.
    #[error("a block of {values} values was given {classes} classes")]
    LengthMismatch {
        /// Number of values.
        values: u64,
        /// Number of classes.
        classes: u64,
    },
    /// A position's class is not below the context channel's class count.
    #[error("class {class} is outside the channel's classes 0..{classes}")]
    ClassOutOfRange {
        /// The offending class.
        class: u8,
        /// The channel's class count.
        classes: u8,
    },
    /// A position's reference state is not below the context channel's state count.
    #[error("reference state {state} is outside the channel's states 0..{states}")]
    RefOutOfRange {
        /// The offending state.
        state: u8,
        /// The channel's reference state count.
        states: u8,
    },
    /// The bare framing was asked for with a layout that has data models or channels,
    /// whose tables a bare stream cannot carry.
    #[error("a bare stream needs a layout of external models only: {0}")]
    BareLayout(&'static str),
    /// `finish` was called on a decoder before all symbols were read.
    #[error("{remaining} symbols were not decoded")]
    Incomplete {
        /// Number of symbols left unread.
        remaining: u64,
    },
    /// The ANS coder rejected an operation; indicates an internal inconsistency.
    #[error("entropy coder failure: {0}")]
    Coder(&'static str),
}

/// Result alias used throughout this crate.
pub type Result<T> = core::result::Result<T, Error>;
