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

#[cfg(test)]
mod tests {
    use super::*;

    /// One test for every case, since they all set the same process-wide
    /// variable.
    #[test]
    fn policy() {
        let saved = std::env::var_os("MOCAP_DATA");
        let root = std::env::temp_dir().join(format!("mocap-test-support-{}", std::process::id()));
        let ws = root.join("ws");
        std::fs::create_dir_all(ws.join("clips")).unwrap();

        std::env::remove_var("MOCAP_DATA");
        assert!(matches!(locate(&ws), Ok(DataDir::Absent(_))));
        assert_eq!(for_tests(&ws), None);
        std::env::set_var("MOCAP_DATA", "");
        assert!(matches!(locate(&ws), Ok(DataDir::Absent(_))));

        std::fs::create_dir_all(root.join("shared/mocap")).unwrap();
        std::env::remove_var("MOCAP_DATA");
        assert_eq!(locate(&ws), Ok(DataDir::Found(ws.join("../shared/mocap"))));

        std::env::set_var("MOCAP_DATA", "clips-of-a-unique-name-here-none");
        assert!(locate(&ws).is_err());
        // Relative: the current directory first, then the workspace root.
        std::env::set_var("MOCAP_DATA", "clips");
        assert_eq!(locate(&ws), Ok(DataDir::Found(ws.join("clips"))));
        std::env::set_var("MOCAP_DATA", root.join("missing"));
        assert!(locate(&ws).is_err());
        std::env::set_var("MOCAP_DATA", root.join("ws/clips"));
        assert_eq!(locate(&ws), Ok(DataDir::Found(root.join("ws/clips"))));

        match saved {
            Some(v) => std::env::set_var("MOCAP_DATA", v),
            None => std::env::remove_var("MOCAP_DATA"),
        }
        std::fs::remove_dir_all(&root).unwrap();
    }
}
