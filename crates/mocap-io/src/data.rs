//! Locating the shared real motion-capture data used by tests and tools.
//!
//! Policy: when the `MOCAP_DATA` environment variable is set, the directory
//! must exist (a missing one is an error, so a misconfigured CI fails loudly);
//! relative values are resolved against the current directory first, then
//! against the workspace root given by the caller. When it is unset,
//! `<workspace>/../shared/mocap` is used if present; otherwise the data is
//! absent and data tests skip.

use std::path::{Path, PathBuf};

/// Outcome of looking for the data directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DataDir {
    /// The data directory was found.
    Found(PathBuf),
    /// No data is configured or present; the string says why.
    Absent(String),
}

/// Locates the data directory; `Err` when `MOCAP_DATA` names a missing directory.
pub fn locate(workspace_root: &Path) -> Result<DataDir, String> {
    match std::env::var_os("MOCAP_DATA") {
        Some(v) if !v.is_empty() => {
            let p = PathBuf::from(&v);
            let candidates = if p.is_absolute() {
                vec![p.clone()]
            } else {
                vec![p.clone(), workspace_root.join(&p)]
            };
            candidates
                .into_iter()
                .find(|c| c.is_dir())
                .map(DataDir::Found)
                .ok_or_else(|| format!("MOCAP_DATA={} is set but is not a directory", p.display()))
        }
        _ => {
            let d = workspace_root.join("../shared/mocap");
            if d.is_dir() {
                Ok(DataDir::Found(d))
            } else {
                Ok(DataDir::Absent(
                    "MOCAP_DATA is unset and ../shared/mocap is absent".to_string(),
                ))
            }
        }
    }
}

/// For tests: the data directory, or `None` after printing why the test is
/// skipped. Panics (failing the test) when `MOCAP_DATA` is set but missing.
pub fn for_tests(workspace_root: &Path) -> Option<PathBuf> {
    match locate(workspace_root) {
        Ok(DataDir::Found(p)) => Some(p),
        Ok(DataDir::Absent(why)) => {
            eprintln!("skipping data test: {why}");
            None
        }
        Err(e) => panic!("{e}"),
    }
}
