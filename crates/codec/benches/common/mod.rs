//! The benchmark clip, shared by the benchmark files.

use std::path::{Path, PathBuf};

use mocap_io::{amc, asf, clip, Limits, Motion, Skeleton};

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// CMU 61_04 from the shared data (`MOCAP_DATA`, else `../shared/mocap`), or
/// the bundled fixture without it: (description, skeleton, motion).
pub fn load() -> (String, Skeleton, Motion) {
    if let Ok(mocap_test_support::DataDir::Found(d)) = mocap_test_support::locate(&workspace()) {
        let p = d.join("cmu/asf-amc/61/61_04.amc");
        if let Ok(c) = clip::load(&p, None, Some(60.0), &Limits::default()) {
            return (
                "CMU 61_04 (1871 frames, 60 fps)".into(),
                c.skeleton,
                c.motion,
            );
        }
    }
    let dir = workspace().join("fixtures/asf-amc");
    let skel = asf::read(&dir.join("tiny.asf"), &Limits::default()).expect("fixture skeleton");
    let motion =
        amc::read(&dir.join("tiny.amc"), &skel, 30.0, &Limits::default()).expect("fixture motion");
    (
        "fixture tiny.amc (no shared data found)".into(),
        skel,
        motion,
    )
}
