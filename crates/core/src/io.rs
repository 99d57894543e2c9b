//! Reading whole files under a size limit, so that a huge or endless input
//! fails cleanly instead of exhausting memory.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Why [`read_limited`] failed.
#[derive(Debug)]
pub enum ReadLimitedError {
    /// Opening or reading the file failed.
    Io(std::io::Error),
    /// The file holds more than `limit` bytes.
    TooLarge {
        /// The limit given.
        limit: u64,
        /// The file's size, or the bytes read before stopping (`limit + 1`)
        /// when it grew after its size was checked.
        found: u64,
    },
}

impl fmt::Display for ReadLimitedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadLimitedError::Io(e) => e.fmt(f),
            ReadLimitedError::TooLarge { limit, found } => {
                write!(f, "file has {found} bytes, more than the limit of {limit}")
            }
        }
    }
}

impl std::error::Error for ReadLimitedError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReadLimitedError::Io(e) => Some(e),
            ReadLimitedError::TooLarge { .. } => None,
        }
    }
}

impl From<std::io::Error> for ReadLimitedError {
    fn from(e: std::io::Error) -> Self {
        ReadLimitedError::Io(e)
    }
}

/// Reads the whole file at `path`, refusing files larger than `max_bytes`.
///
/// The size is checked before reading (when the file system reports one), and
/// the read itself stops after `max_bytes + 1` bytes, since the file may grow
/// in between.
pub fn read_limited(path: &Path, max_bytes: u64) -> Result<Vec<u8>, ReadLimitedError> {
    let file = std::fs::File::open(path)?;
    let mut buf = Vec::new();
    if let Ok(meta) = file.metadata() {
        if meta.len() > max_bytes {
            return Err(ReadLimitedError::TooLarge {
                limit: max_bytes,
                found: meta.len(),
            });
        }
        buf.reserve(usize::try_from(meta.len()).unwrap_or(0));
    }
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut buf)?;
    let len = buf.len() as u64;
    if len > max_bytes {
        return Err(ReadLimitedError::TooLarge {
            limit: max_bytes,
            found: len,
        });
    }
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file in the system temporary directory, removed on drop.
    struct TempFile(std::path::PathBuf);

    impl TempFile {
        fn new(name: &str, bytes: &[u8]) -> Self {
            let p = std::env::temp_dir().join(format!("mocap-core-{}-{name}", std::process::id()));
            std::fs::write(&p, bytes).unwrap();
            TempFile(p)
        }
    }

    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    #[test]
    fn reads_up_to_the_limit() {
        let f = TempFile::new("small", b"hello");
        assert_eq!(read_limited(&f.0, 5).unwrap(), b"hello");
        assert_eq!(read_limited(&f.0, u64::MAX).unwrap(), b"hello");
        let empty = TempFile::new("empty", b"");
        assert!(read_limited(&empty.0, 0).unwrap().is_empty());
    }

    #[test]
    fn refuses_larger_files() {
        let f = TempFile::new("large", b"hello");
        match read_limited(&f.0, 4) {
            Err(ReadLimitedError::TooLarge { limit: 4, found: 5 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let p = std::env::temp_dir().join(format!("mocap-core-{}-missing", std::process::id()));
        match read_limited(&p, 10) {
            Err(ReadLimitedError::Io(e)) => assert_eq!(e.kind(), std::io::ErrorKind::NotFound),
            other => panic!("{other:?}"),
        }
    }
}
