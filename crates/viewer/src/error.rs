//! The crate's error type.

use std::path::PathBuf;

/// Every error this crate returns.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Loading, validating or posing a clip failed.
    #[error(transparent)]
    Io(#[from] mocap_io::Error),
    /// Encoding or decoding a study level failed.
    #[error(transparent)]
    Codec(#[from] mocap_codec::Error),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An argument or option is out of range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Two clips cannot be compared (different skeletons).
    #[error("clips do not match: {0}")]
    Mismatch(String),
    /// An input exceeds a configured [`Limits`](crate::Limits) bound.
    #[error("limit exceeded: {what} is {found}, limit {limit}")]
    LimitExceeded {
        /// Which quantity.
        what: &'static str,
        /// The configured maximum.
        limit: u64,
        /// The value found.
        found: u64,
    },
    /// A study results file is malformed or inconsistent.
    #[error("invalid study results: {0}")]
    Results(String),
    /// JSON (de)serialization failed.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing a plot failed.
    #[error("plot: {0}")]
    Plot(String),
    /// A fit could not be computed from the data given.
    #[error("fit: {0}")]
    Fit(String),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Reads a whole text file, refusing files larger than `limit` bytes.
pub(crate) fn read_bounded(path: &std::path::Path, limit: u64) -> Result<String> {
    use mocap_core::io::ReadLimitedError;
    let file_err = |source| Error::File {
        path: path.to_path_buf(),
        source,
    };
    let bytes = mocap_core::io::read_limited(path, limit).map_err(|e| match e {
        ReadLimitedError::Io(source) => file_err(source),
        ReadLimitedError::TooLarge { limit, found } => Error::LimitExceeded {
            what: "file size",
            limit,
            found,
        },
    })?;
    // The error `std::fs::read_to_string` gives for the same input.
    String::from_utf8(bytes).map_err(|_| {
        file_err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        ))
    })
}

/// Writes a whole file.
pub(crate) fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| Error::File {
        path: path.to_path_buf(),
        source,
    })
}
