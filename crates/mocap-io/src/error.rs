//! Error types shared by every parser, writer and conversion in this crate.

use std::fmt;
use std::path::PathBuf;

/// The file format an error or a value belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Format {
    /// Acclaim skeleton file (`.asf`).
    Asf,
    /// Acclaim motion file (`.amc`).
    Amc,
    /// Biovision hierarchy (`.bvh`).
    Bvh,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Asf => "ASF",
            Format::Amc => "AMC",
            Format::Bvh => "BVH",
        })
    }
}

/// Where in a text file a parse error was found, and what was wrong there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// Format being parsed.
    pub format: Format,
    /// File the text came from, when known.
    pub path: Option<PathBuf>,
    /// 1-based line number.
    pub line: usize,
    /// 1-based column (in characters) of the offending token.
    pub column: usize,
    /// What was expected or found.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(
                f,
                "{}:{}:{}: {} parse error: {}",
                p.display(),
                self.line,
                self.column,
                self.format,
                self.message
            ),
            None => write!(
                f,
                "{}:{}: {} parse error: {}",
                self.line, self.column, self.format, self.message
            ),
        }
    }
}

/// Every error this crate returns. Variants say whose fault it is: the input
/// (`Parse`, `Unsupported`, `LimitExceeded`), the caller (`InvalidArgument`,
/// `Mismatch`) or the environment (`Io`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input text is malformed.
    #[error("{0}")]
    Parse(Box<ParseError>),
    /// The input is well formed but uses a feature this crate does not handle.
    #[error("{format} unsupported: {message}")]
    Unsupported {
        /// Format of the input.
        format: Format,
        /// What is unsupported.
        message: String,
    },
    /// The input exceeds a configured [`Limits`] bound.
    #[error("limit exceeded: {what} is {found}, limit {limit}")]
    LimitExceeded {
        /// Which quantity.
        what: &'static str,
        /// Its configured maximum.
        limit: u64,
        /// The value found (or requested) in the input.
        found: u64,
    },
    /// Motion and skeleton (or two skeletons) do not fit together.
    #[error("mismatch: {0}")]
    Mismatch(String),
    /// An argument given by the caller is out of range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Reading or writing failed.
    #[error("I/O error on {}: {source}", path.as_ref().map_or_else(|| "<stream>".to_string(), |p| p.display().to_string()))]
    Io {
        /// The file involved, when known.
        path: Option<PathBuf>,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Attaches a file path to a parse or I/O error that has none yet.
    #[must_use]
    pub fn with_path(self, path: impl Into<PathBuf>) -> Self {
        match self {
            Error::Parse(mut p) if p.path.is_none() => {
                p.path = Some(path.into());
                Error::Parse(p)
            }
            Error::Io { path: None, source } => Error::Io {
                path: Some(path.into()),
                source,
            },
            other => other,
        }
    }

    /// The parse location, when this is a parse error.
    pub fn parse_error(&self) -> Option<&ParseError> {
        match self {
            Error::Parse(p) => Some(p),
            _ => None,
        }
    }
}

/// A non-fatal oddity a parser accepted (see each parser's policy).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// Format being parsed.
    pub format: Format,
    /// 1-based line the warning refers to.
    pub line: usize,
    /// What was odd and what the parser did about it.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} line {}: {}", self.format, self.line, self.message)
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Bounds checked before any allocation sized by input data, so hostile
/// files cannot make a parser allocate without bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Maximum number of joints (ASF bones incl. root, BVH joints incl. root).
    pub max_joints: usize,
    /// Maximum number of channels (DOF values per frame).
    pub max_channels: usize,
    /// Maximum number of frames.
    pub max_frames: usize,
    /// Maximum total number of channel values (frames x channels).
    pub max_values: usize,
    /// Maximum input size in bytes when reading from a file or reader.
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_joints: 4096,
            max_channels: 4096 * 6,
            max_frames: 10_000_000,
            max_values: 500_000_000,
            max_bytes: 4 << 30,
        }
    }
}

impl Limits {
    /// Returns an error when `found > limit`.
    pub fn check(what: &'static str, found: usize, limit: usize) -> Result<()> {
        if found > limit {
            Err(Error::LimitExceeded {
                what,
                limit: limit as u64,
                found: found as u64,
            })
        } else {
            Ok(())
        }
    }
}
