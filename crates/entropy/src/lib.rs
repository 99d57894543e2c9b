//! Run-length coding of zero runs and ANS entropy coding with portable fixed-point models.
//!
//! The codec codes every symbol of a clip into one mixed stream ([`MixedEncoder`] /
//! [`MixedDecoder`]); what follows describes the stream types, the determinism rules and the
//! byte layout, which is part of the format.
//!
#![doc = include_str!("../docs/format.md")]

mod bytes;
mod categorical;
mod context;
mod error;
mod mixed;
mod model;
#[cfg(feature = "reference-coders")]
mod reference;
mod tokens;
mod trained;

pub use categorical::CategoricalModel;
pub use error::{Error, Result};
#[cfg(feature = "reference-coders")]
pub use mixed::CoeffChannel;
pub use mixed::{CtxChannel, MixedDecoder, MixedEncoder, MixedLayout, ModelId};
#[cfg(feature = "reference-coders")]
pub use reference::{
    CategoricalDecoder, CategoricalEncoder, CoefficientDecoder, CoefficientEncoder,
};
pub use trained::{CtxModelSet, CtxTrainer, CTX_MODEL_FORMAT_VERSION};

use bytes::Reader;

/// Version byte written at the start of every stream.
pub const FORMAT_VERSION: u8 = 1;

/// Fixed-point precision of all categorical models: probabilities are integers summing to
/// `2^PRECISION`, so the rarest symbol costs at most `PRECISION` bits.
pub const PRECISION: u32 = 16;

/// Largest categorical alphabet the format supports.
pub const MAX_ALPHABET: u32 = 1 << 12;

/// Caller-chosen bounds that decoders enforce before allocating anything sized by the input.
///
/// Encoders do not consult limits: a decoder's limits must admit the streams it is meant to
/// read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest symbol count a stream header may declare. Decoding all of a stream into memory
    /// takes up to this many elements, so pick it to fit the application.
    pub max_symbols: u64,
    /// Largest categorical alphabet accepted (further capped by [`MAX_ALPHABET`]).
    pub max_alphabet: u32,
    /// Largest ANS payload, in bytes, accepted (payloads are also bounded by the input length).
    pub max_payload_bytes: u64,
}

impl Default for Limits {
    /// `max_symbols = 2^28`, `max_alphabet = MAX_ALPHABET`, `max_payload_bytes = 2^30`.
    fn default() -> Self {
        Self {
            max_symbols: 1 << 28,
            max_alphabet: MAX_ALPHABET,
            max_payload_bytes: 1 << 30,
        }
    }
}

/// The kind of a stream, as recorded in its second byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
#[repr(u8)]
pub enum StreamKind {
    /// Categorical stream with its model embedded (kind byte 1; reference coders).
    #[cfg(feature = "reference-coders")]
    Categorical = 1,
    /// Categorical stream coded with an external model (kind byte 2; reference coders).
    #[cfg(feature = "reference-coders")]
    CategoricalExternal = 2,
    /// Coefficient stream (kind byte 3; reference coders).
    #[cfg(feature = "reference-coders")]
    Coefficients = 3,
    /// Mixed stream of several models and coefficient channels (kind byte 4).
    Mixed = 4,
}

impl StreamKind {
    fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            #[cfg(feature = "reference-coders")]
            1 => Some(Self::Categorical),
            #[cfg(feature = "reference-coders")]
            2 => Some(Self::CategoricalExternal),
            #[cfg(feature = "reference-coders")]
            3 => Some(Self::Coefficients),
            4 => Some(Self::Mixed),
            _ => None,
        }
    }
}

/// Reads the version and kind bytes of the stream at the start of `bytes`.
///
/// Lets a container dispatch to the right decoder without parsing the rest.
pub fn stream_kind(bytes: &[u8]) -> Result<StreamKind> {
    let mut r = Reader::new(bytes);
    let version = r.u8("version byte")?;
    if version != FORMAT_VERSION {
        return Err(Error::UnsupportedVersion(version));
    }
    let kind = r.u8("stream kind")?;
    StreamKind::from_byte(kind).ok_or(Error::Malformed("unknown stream kind"))
}
