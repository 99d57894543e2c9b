//! Shared by the tests that run the npm tools: where they are, the clips to
//! write, and skipping (with the reason printed) where node or the packages
//! are absent, except under CI, where they must run.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use mocap_io::{clip, Limits};

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The directory of the committed package.json.
pub fn web() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/web")
}

/// Where the tests write their files.
pub fn artifacts() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mocap-gltf");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// Skips a test with a printed reason, or fails it under CI.
pub fn skip(why: &str) {
    assert!(!in_ci(), "CI=true but {why}");
    eprintln!("skipping: {why}");
}

/// `node` with the npm packages installed (`npm ci` in tests/web), or
/// `None` after [`skip`].
pub fn node_with_packages() -> Option<PathBuf> {
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => {
            skip("`node` is not on PATH");
            return None;
        }
    }
    for p in ["gltf-validator", "three"] {
        if !web().join("node_modules").join(p).is_dir() {
            skip(&format!(
                "npm package {p} is not installed (npm ci --prefix crates/gltf/tests/web)"
            ));
            return None;
        }
    }
    Some(PathBuf::from("node"))
}

/// The files with extension `ext` below `dir`, sorted, appended to `out`;
/// with `one_per_dir` only the first of each folder.
pub fn walk(dir: &Path, ext: &str, one_per_dir: bool, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut es: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
    es.sort();
    let mut taken = false;
    for e in es {
        if e.is_dir() {
            walk(&e, ext, one_per_dir, out);
        } else if e.extension().is_some_and(|x| x == ext) && !(one_per_dir && taken) {
            out.push(e);
            taken = true;
        }
    }
}

/// The bundled clip and every shared AMC and BVH clip (the shared ones
/// only when the data is present).
pub fn clips() -> Vec<PathBuf> {
    let mut v = vec![workspace().join("fixtures/cmu/02_02.amc")];
    if let Some(d) = mocap_test_support::for_tests(&workspace()) {
        walk(&d.join("cmu/asf-amc"), "amc", false, &mut v);
        walk(&d.join("cmu/bvh"), "bvh", false, &mut v);
        walk(&d.join("other-bvh"), "bvh", false, &mut v);
    }
    v
}

pub fn load(p: &Path) -> clip::Clip {
    clip::load(p, None, None, &Limits::default()).unwrap()
}
