//! Error type, `Result` alias and decoding limits.

/// Every error this crate returns.
///
/// Variants say whose fault it is: the caller (`InvalidArgument`, `UnknownJoint`,
/// `SegmentLength`, `NonFinite`, `NotUnit`, `NoPrimitives`) or a database file
/// (`BadMagic` to `NonCanonical`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An argument given by the caller is out of range or inconsistent.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// A joint index beyond the skeleton.
    #[error("joint {joint} out of range ({joints} joints)")]
    UnknownJoint {
        /// The index asked for.
        joint: usize,
        /// How many joints there are.
        joints: usize,
    },
    /// A segment does not have the database's frame count.
    #[error("segment has {found} frames, expected {expected}")]
    SegmentLength {
        /// Frames per segment in the database or training set.
        expected: usize,
        /// Frames in the segment given.
        found: usize,
    },
    /// A quaternion component is NaN or infinite.
    #[error("non-finite quaternion at frame {frame}")]
    NonFinite {
        /// Frame index inside the segment.
        frame: usize,
    },
    /// A quaternion that must be unit length is not (beyond a small tolerance).
    #[error("quaternion at frame {frame} has norm {norm}, expected 1")]
    NotUnit {
        /// Frame index inside the segment.
        frame: usize,
        /// Its Euclidean norm.
        norm: f64,
    },
    /// The joint has no primitives (no rotational DOFs or too few training segments), so it
    /// cannot be matched; see the crate docs for how an encoder treats such joints.
    #[error("joint {joint} has no primitives")]
    NoPrimitives {
        /// The joint index.
        joint: usize,
    },
    /// The bytes do not start with the database magic.
    #[error("not a primitive database (bad magic)")]
    BadMagic,
    /// The file's format version is not one this crate reads.
    #[error("unsupported database format version {found} (supported: {supported})")]
    UnsupportedVersion {
        /// Version found in the file.
        found: u16,
        /// The version this crate reads and writes.
        supported: u16,
    },
    /// The stored fingerprint does not match the body: the file is corrupt or was edited.
    #[error("fingerprint mismatch: stored {stored:016x}, computed {computed:016x}")]
    FingerprintMismatch {
        /// Fingerprint in the header.
        stored: u64,
        /// Fingerprint of the body as read.
        computed: u64,
    },
    /// The input ended before a complete value.
    #[error("truncated database: input ended inside {what}")]
    Truncated {
        /// What was being read.
        what: &'static str,
    },
    /// A count or size exceeds a configured [`Limits`] bound.
    #[error("limit exceeded: {what} is {found}, limit {limit}")]
    LimitExceeded {
        /// Which quantity.
        what: &'static str,
        /// Its configured maximum.
        limit: u64,
        /// The value found in the input.
        found: u64,
    },
    /// The bytes are structurally invalid (bad encoding or an inconsistent value).
    #[error("malformed database: {what}: {detail}")]
    Malformed {
        /// What was being read or checked.
        what: &'static str,
        /// What is wrong with it.
        detail: String,
    },
    /// The body decodes but is not in canonical form (it would not re-encode to the same
    /// bytes), e.g. over-long varints or bytes after the last joint.
    #[error("database body is not canonical")]
    NonCanonical,
    /// Encoding a value failed.
    #[error("encoding failed: {0}")]
    Encode(String),
    /// A training worker thread panicked.
    #[error("training worker thread panicked")]
    WorkerPanicked,
}

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Bounds checked while decoding a database, before anything is allocated from a count
/// found in the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Maximum total input size in bytes.
    pub max_bytes: usize,
    /// Maximum number of joints.
    pub max_joints: usize,
    /// Maximum number of primitives per joint.
    pub max_primitives: usize,
    /// Maximum frames per primitive (N).
    pub max_frames_per_primitive: usize,
    /// Maximum number of training clip names.
    pub max_clips: usize,
    /// Maximum length in bytes of a joint or clip name.
    pub max_name_len: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 256 << 20,
            max_joints: 4096,
            max_primitives: 65_536,
            max_frames_per_primitive: 4096,
            max_clips: 65_536,
            max_name_len: 1024,
        }
    }
}

impl Limits {
    /// Returns [`Error::LimitExceeded`] when `found > limit`.
    pub(crate) fn check(what: &'static str, found: u64, limit: usize) -> Result<()> {
        if found > limit as u64 {
            Err(Error::LimitExceeded {
                what,
                limit: limit as u64,
                found,
            })
        } else {
            Ok(())
        }
    }
}
