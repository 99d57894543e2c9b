//! Errors of the codec facade.

/// Every error the encoder and decoder return. Variants say whose fault it
/// is: the input stream (`Malformed`, `Truncated`, `Unsupported`,
/// `LimitExceeded`, `Checksum`), the caller's data (`InvalidSettings`,
/// `Mismatch`, `DatabaseMismatch`, `SkeletonRequired`), the caller's use of
/// the API (`Misuse`), a stage, or this crate (`Internal`, a bug).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The stream is not a valid container or packet sequence: `what` names
    /// the rule it breaks, `detail` the values found (may be empty).
    #[error("malformed stream: {what}{}", if detail.is_empty() { String::new() } else { format!(" ({detail})") })]
    Malformed {
        /// Which rule the input breaks.
        what: &'static str,
        /// The offending values.
        detail: String,
    },
    /// The stream ends early.
    #[error("truncated stream: {0}")]
    Truncated(String),
    /// The stream uses a version or feature this decoder does not know.
    #[error("unsupported stream: {0}")]
    Unsupported(String),
    /// A header field exceeds the decoder's [`Limits`](crate::Limits).
    #[error("limit exceeded: {what} is {found}, limit {limit}")]
    LimitExceeded {
        /// Which quantity.
        what: &'static str,
        /// The configured maximum.
        limit: u64,
        /// The value in the stream.
        found: u64,
    },
    /// The CRC32 of the stream does not match its contents.
    #[error("checksum mismatch: stream says {stored:08x}, contents give {computed:08x}")]
    Checksum {
        /// CRC stored in the stream.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// The stream was encoded with another primitive database.
    #[error("database mismatch: stream needs database {expected:016x}, decoder has {found}")]
    DatabaseMismatch {
        /// Fingerprint recorded in the stream.
        expected: u64,
        /// What the decoder was given.
        found: String,
    },
    /// The stream refers to its skeleton by fingerprint and none (or another) was given.
    #[error("skeleton required: stream refers to skeleton {0:016x} which was not supplied")]
    SkeletonRequired(u64),
    /// Settings are out of range.
    #[error("invalid settings: {0}")]
    InvalidSettings(String),
    /// Skeleton, motion or database do not fit together.
    #[error("mismatch: {0}")]
    Mismatch(String),
    /// A method was called out of order (e.g. a frame pushed after
    /// `finish`).
    #[error("API misuse: {0}")]
    Misuse(&'static str),
    /// A frame at or past the end of the clip was asked for.
    #[error("frame {frame} is outside the clip ({frames} frames)")]
    FrameOutOfRange {
        /// The frame asked for.
        frame: usize,
        /// Frames in the clip.
        frames: usize,
    },
    /// An invariant of this crate did not hold: a bug, never expected
    /// (debug builds panic instead).
    #[error("internal error: {0}")]
    Internal(&'static str),
    /// The error bound could not be met (only with extreme settings).
    #[error("bound not met: {0}")]
    BoundNotMet(String),
    /// From the I/O stage.
    #[error(transparent)]
    Io(#[from] mocap_io::Error),
    /// From the segmentation stage.
    #[error(transparent)]
    Segment(#[from] mocap_segment::Error),
    /// From the primitive database.
    #[error(transparent)]
    Primitives(#[from] mocap_primitives::Error),
    /// From the residual stage.
    #[error(transparent)]
    Residual(#[from] mocap_residual::Error),
    /// From the entropy stage.
    #[error(transparent)]
    Entropy(#[from] mocap_entropy::Error),
}

impl Error {
    /// An [`Error::Malformed`] without detail.
    pub(crate) fn malformed(what: &'static str) -> Self {
        Error::Malformed {
            what,
            detail: String::new(),
        }
    }

    /// An [`Error::Malformed`] with the values found.
    pub(crate) fn malformed_at(what: &'static str, detail: impl Into<String>) -> Self {
        Error::Malformed {
            what,
            detail: detail.into(),
        }
    }

    /// An [`Error::Internal`]; panics in debug builds, where a broken
    /// invariant should stop the tests.
    pub(crate) fn internal(what: &'static str) -> Self {
        debug_assert!(false, "internal error: {what}");
        Error::Internal(what)
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
