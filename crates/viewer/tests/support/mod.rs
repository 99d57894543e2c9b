//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::clip::{self, Clip};

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The crate's JS assets.
pub fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// Where tests leave pages and screenshots (under `target/`).
pub fn artifacts() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mocap-viewer");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `node`, or `None` after printing why the test is skipped.
pub fn node() -> Option<PathBuf> {
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => Some(PathBuf::from("node")),
        _ => {
            eprintln!("skipping: `node` is not on PATH");
            None
        }
    }
}

/// The tiny ASF/AMC fixture.
pub fn tiny() -> Clip {
    let d = workspace().join("fixtures/asf-amc");
    clip::load(
        &d.join("tiny.amc"),
        Some(&d.join("tiny.asf")),
        Some(30.0),
        &mocap_io::Limits::default(),
    )
    .unwrap()
}

/// A shared CMU clip, or `None` (skipped) without the data.
pub fn cmu(subject: &str, trial: &str) -> Option<Clip> {
    let data = mocap_test_support::for_tests(&workspace())?;
    let p = data.join(format!("cmu/asf-amc/{subject}/{subject}_{trial}.amc"));
    Some(clip::load(&p, None, None, &mocap_io::Limits::default()).unwrap())
}

/// A clip encoded and decoded at `t_l` with the default database.
pub fn roundtrip(a: &Clip, t_l: f64) -> Clip {
    let db = mocap_codec::default_database().unwrap();
    let enc = Encoder::new(Some(&db), Settings::default().with_t_l(t_l))
        .unwrap()
        .encode(&a.skeleton, &a.motion)
        .unwrap();
    let dec = Decoder::new(Some(&db))
        .decode(&enc.bytes, Some(&a.skeleton))
        .unwrap();
    Clip {
        motion: dec.motion,
        ..a.clone()
    }
}

/// The first `seconds` of a clip.
pub fn head(c: &Clip, seconds: f64) -> Clip {
    let n = (seconds * c.motion.fps).round() as usize;
    Clip {
        motion: mocap_viewer::scene::excerpt(&c.motion, 0, n),
        ..c.clone()
    }
}
