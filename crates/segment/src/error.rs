//! The error type of this crate.

/// Every error this crate returns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A [`SegmentConfig`](crate::SegmentConfig) violates its documented bounds.
    #[error("invalid segment configuration: {0}")]
    InvalidConfig(&'static str),
    /// A quaternion has a NaN or infinite component.
    #[error("quaternion {index} is not finite")]
    NonFinite {
        /// Position of the quaternion in its input (frame number for tracks).
        index: usize,
    },
    /// A quaternion's norm differs from 1 by more than [`NORM_TOLERANCE`](crate::NORM_TOLERANCE).
    #[error("quaternion {index} has norm {norm}, not 1")]
    NotUnit {
        /// Position of the quaternion in its input (frame number for tracks).
        index: usize,
        /// Its Euclidean norm in R^4.
        norm: f64,
    },
    /// An argument is out of range (for example an empty segment to resample
    /// to a non-zero length, or a run length of zero).
    #[error("invalid argument: {0}")]
    InvalidArgument(&'static str),
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
