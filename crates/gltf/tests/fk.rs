//! Written `.glb` files read back with the joint world positions of the
//! original's forward kinematics, within 1e-3 cm on every frame, on every
//! shared AMC and BVH clip (skipped with a
//! printed reason when the data is absent).

use std::path::{Path, PathBuf};

use mocap_gltf::{read_glb, write_glb, ReadOptions, WriteOptions};
use mocap_io::fk;
use mocap_io::{clip, Limits, Motion, Skeleton};

mod support;

use support::{walk as files, workspace};

const TOL_CM: f64 = 1e-3;

fn data() -> Option<PathBuf> {
    mocap_test_support::for_tests(&workspace())
}

/// Largest distance (cm) between the joint origins and end points of `a`
/// (`cm_a` centimetres per unit) and the same-named joints of `b` (in cm),
/// over all frames.
fn max_deviation(a: &Skeleton, ma: &Motion, cm_a: f64, b: &Skeleton, mb: &Motion) -> f64 {
    assert_eq!(ma.frame_count(), mb.frame_count(), "frame count");
    // Key times are f32 and a rate near an integer is read as that integer;
    // one key has no rate.
    assert!(
        ma.frame_count() < 2 || (ma.fps - mb.fps).abs() < 1e-4 * ma.fps,
        "fps {} vs {}",
        ma.fps,
        mb.fps
    );
    let pa = fk::poses(a, ma).unwrap();
    let pb = fk::poses(b, mb).unwrap();
    let map: Vec<usize> = a
        .joints
        .iter()
        .map(|j| {
            b.joint_index(&j.name)
                .unwrap_or_else(|| panic!("joint {} missing", j.name))
        })
        .collect();
    let children = a.children();
    let mut worst: f64 = 0.0;
    for (x, y) in pa.iter().zip(&pb) {
        for (ja, &jb) in map.iter().enumerate() {
            worst = worst.max((x.origins[ja] * cm_a).distance(y.origins[jb]));
            if let Some(ta) = x.tips[ja] {
                let tb = y.tips[jb].unwrap_or_else(|| {
                    // A tip that a child starts at was not written separately.
                    let c = children[ja]
                        .iter()
                        .find(|c| a.joints[**c].offset == a.joints[ja].tip.unwrap())
                        .unwrap_or_else(|| panic!("tip of {} lost", a.joints[ja].name));
                    y.origins[map[*c]]
                });
                worst = worst.max((ta * cm_a).distance(tb));
            }
        }
    }
    worst
}

fn check_clip(path: &Path) -> f64 {
    let c = clip::load(path, None, None, &Limits::default()).unwrap();
    let cm = c.skeleton.units.cm_per_unit().unwrap_or(1.0);
    let glb = write_glb(&c.skeleton, &c.motion, &WriteOptions::default()).unwrap();
    assert_eq!(
        glb,
        write_glb(&c.skeleton, &c.motion, &WriteOptions::default()).unwrap(),
        "deterministic bytes"
    );
    let r = read_glb(&glb, &ReadOptions::default()).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let d = max_deviation(&c.skeleton, &c.motion, cm, &r.skeleton, &r.motion);
    // And once more through glTF: glb -> motion -> glb -> motion.
    let glb2 = write_glb(&r.skeleton, &r.motion, &WriteOptions::default()).unwrap();
    let r2 = read_glb(&glb2, &ReadOptions::default()).unwrap();
    let d2 = max_deviation(&c.skeleton, &c.motion, cm, &r2.skeleton, &r2.motion);
    println!(
        "{}: {} frames, {} joints, {} B glb; max FK deviation {:.2e} cm, after a second round trip {:.2e} cm",
        path.display(),
        c.motion.frame_count(),
        c.skeleton.joints.len(),
        glb.len(),
        d,
        d2
    );
    assert!(d <= TOL_CM, "{}: {d} cm", path.display());
    assert!(d2 <= TOL_CM, "{}: round trip {d2} cm", path.display());
    d
}

#[test]
fn fixture_clip_agrees_with_fk() {
    check_clip(&workspace().join("fixtures/cmu/02_02.amc"));
}

#[test]
fn shared_amc_clips_agree_with_fk() {
    let Some(d) = data() else { return };
    let mut v = Vec::new();
    files(&d.join("cmu/asf-amc"), "amc", false, &mut v);
    assert!(!v.is_empty(), "no AMC clips under {}", d.display());
    for p in v {
        check_clip(&p);
    }
}

#[test]
fn shared_bvh_clips_agree_with_fk() {
    let Some(d) = data() else { return };
    let mut v = Vec::new();
    files(&d.join("cmu/bvh"), "bvh", false, &mut v);
    files(&d.join("other-bvh"), "bvh", false, &mut v);
    assert!(!v.is_empty(), "no BVH clips under {}", d.display());
    for p in v {
        check_clip(&p);
    }
}
