//! Error type of the crate.

/// Errors returned by this crate.
///
/// Every fallible function returns one of these instead of panicking. The enum is
/// `#[non_exhaustive]`: match with a wildcard arm.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A transform was asked to run on zero samples (transforms need at least one).
    #[error("empty input: a transform needs at least one sample")]
    EmptyInput,

    /// An input value is NaN or infinite.
    #[error("non-finite value at index {index}")]
    NonFinite {
        /// Position of the first offending value in the input slice.
        index: usize,
    },

    /// Two sizes that must agree do not (buffer lengths, frames x channels, ...).
    #[error("length mismatch: expected {expected}, got {actual}")]
    LengthMismatch {
        /// Length required by the other arguments.
        expected: usize,
        /// Length actually supplied.
        actual: usize,
    },

    /// A numeric parameter is outside its documented domain.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Index of the first non-finite value, as an error.
pub(crate) fn check_finite(values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { index }),
        None => Ok(()),
    }
}
