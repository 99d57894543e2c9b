//! The codec's guarantee on real data: every shared ASF/AMC clip (with the
//! default database) and BVH clips of several skeletons (without one) are
//! encoded, decoded, written to disk with the ordinary writers, parsed back,
//! and compared with the original on every joint and frame: quaternion
//! distance within `t_j`, translation within `t_pos_cm`, same frame count,
//! same skeleton. Skipped when the shared data is absent.

mod common;

use std::path::Path;
use std::time::Instant;

use common::{check_guarantee, db, Loaded};
use mocap_codec::primitives::Database;
use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::{clip, Format, Limits};

/// BVH clips of different skeletons: CMU conversions by two tools, Perfume,
/// Brekel (6 channels on every joint), a 2-frame and a 1-frame file.
const BVH_CLIPS: [&str; 6] = [
    "cmu/bvh/cgspeed-mb/05_20.bvh",
    "cmu/bvh/cgspeed-max/131_01.bvh",
    "other-bvh/perfume/A_test.bvh",
    "other-bvh/brekel/Jackson.bvh",
    "other-bvh/bvh_anim/test_simple.bvh",
    "other-bvh/rgbdacquisition/makehuman.bvh",
];

/// Encodes, decodes, writes, re-parses and checks one clip; returns the
/// summary line.
fn round_trip(c: &Loaded, t_l: f64, db: Option<&Database>) -> String {
    round_trip_with(c, &Settings::default().with_t_l(t_l), db)
}

/// [`round_trip`] with any settings.
fn round_trip_with(c: &Loaded, settings: &Settings, db: Option<&Database>) -> String {
    let (t_l, kappa) = (settings.thresholds.t_l, settings.search.compensation);
    let what = if kappa > 0.0 {
        format!("{} at t_L {t_l}, compensation {kappa}", c.name)
    } else {
        format!("{} at t_L {t_l}", c.name)
    };
    let settings = settings.clone();
    let started = Instant::now();
    let enc = Encoder::new(db, settings.clone())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{what}: encode: {e}"));
    let dec = Decoder::new(db)
        .decode(&enc.bytes, None)
        .unwrap_or_else(|e| panic!("{what}: decode: {e}"));
    assert_eq!(
        dec.tracks, enc.decoded,
        "{what}: decoder disagrees with encoder"
    );
    assert_eq!(
        dec.skeleton, c.skeleton,
        "{what}: embedded skeleton differs"
    );

    let dir = common::scratch_dir(&what);
    let reparsed = if c.amc {
        let amc_path = dir.join("clip.amc");
        let asf_path = dir.join("clip.asf");
        clip::save(&amc_path, &dec.skeleton, &dec.motion, Some(&asf_path))
            .unwrap_or_else(|e| panic!("{what}: save: {e}"));
        clip::load(
            &amc_path,
            Some(&asf_path),
            Some(c.motion.fps),
            &Limits::default(),
        )
        .unwrap_or_else(|e| panic!("{what}: re-parse: {e}"))
    } else {
        let path = dir.join("clip.bvh");
        clip::save(&path, &dec.skeleton, &dec.motion, None)
            .unwrap_or_else(|e| panic!("{what}: save: {e}"));
        clip::load(&path, None, None, &Limits::default())
            .unwrap_or_else(|e| panic!("{what}: re-parse: {e}"))
    };
    let _ = std::fs::remove_dir_all(&dir);
    let want = if c.amc { Format::Amc } else { Format::Bvh };
    assert_eq!(reparsed.format, want, "{what}");
    assert_eq!(
        reparsed.skeleton, c.skeleton,
        "{what}: skeleton not preserved"
    );
    assert_eq!(
        reparsed.motion.frame_count(),
        c.motion.frame_count(),
        "{what}: frame count"
    );
    assert_eq!(reparsed.motion.channels, c.motion.channels, "{what}");
    if !c.amc {
        assert_eq!(
            reparsed.motion.frame_time, c.motion.frame_time,
            "{what}: frame time"
        );
    }
    let w = check_guarantee(&what, &c.skeleton, &c.motion, &reparsed.motion, &settings);

    // The report measures the same errors before the text round trip.
    let r = &enc.report;
    assert_eq!(r.frames, c.motion.frame_count(), "{what}");
    assert_eq!(r.total_bytes, enc.bytes.len(), "{what}");
    assert_eq!(r.raw_bytes, c.motion.raw_bytes(), "{what}");
    for (ours, theirs, label) in [
        (w.lower, r.max_distance_lower, "lower"),
        (w.upper, r.max_distance_upper, "upper"),
        (w.translation_cm, r.max_translation_cm, "translation"),
    ] {
        assert!(
            (ours - theirs).abs() <= 1e-9,
            "{what}: report says max {label} {theirs:e}, measured {ours:e}"
        );
    }
    format!(
        "{what}: {} frames, raw {} B, total {} B (payload {} B, skeleton {} B), \
         ratio raw/total {:.2}, max d lower {:.5} upper {:.5}, max translation {:.4} cm, {:.2} s",
        r.frames,
        r.raw_bytes,
        r.total_bytes,
        r.payload_bytes,
        r.skeleton_bytes,
        r.total_ratio(),
        w.lower,
        w.upper,
        w.translation_cm,
        started.elapsed().as_secs_f64()
    )
}

fn amc_clips(data: &Path) -> Vec<Loaded> {
    let clips: Vec<Loaded> = common::all_shared_amc(data)
        .iter()
        .map(|(a, s)| common::load_amc_file(a, s))
        .collect();
    assert!(!clips.is_empty(), "no AMC clips under {}", data.display());
    clips
}

fn run_amc(t_l: f64) {
    let Some(data) = common::data() else { return };
    for c in amc_clips(&data) {
        println!("{}", round_trip(&c, t_l, Some(db())));
    }
}

fn run_bvh(t_l: f64) {
    let Some(data) = common::data() else { return };
    for rel in BVH_CLIPS {
        let c = common::shared_bvh(&data, rel);
        println!("{}", round_trip(&c, t_l, None));
    }
}

#[test]
fn amc_clips_t_l_0_0025() {
    run_amc(0.0025);
}

#[test]
fn amc_clips_t_l_0_01() {
    run_amc(0.01);
}

#[test]
fn amc_clips_t_l_0_025() {
    run_amc(0.025);
}

#[test]
fn bvh_clips_t_l_0_0025() {
    run_bvh(0.0025);
}

#[test]
fn bvh_clips_t_l_0_01() {
    run_bvh(0.01);
}

#[test]
fn bvh_clips_t_l_0_025() {
    run_bvh(0.025);
}

#[test]
fn compensated_clips_keep_the_guarantee() {
    // Parent compensation codes each joint towards a target within its
    // bound less the target's distance: the guarantee against the input
    // holds on the written files, at the default and the largest setting.
    let Some(data) = common::data() else { return };
    for kappa in [0.5, mocap_codec::MAX_COMPENSATION] {
        let s = Settings::default().with_compensation(kappa);
        for c in amc_clips(&data) {
            println!("{}", round_trip_with(&c, &s, Some(db())));
        }
        for rel in BVH_CLIPS {
            let c = common::shared_bvh(&data, rel);
            println!("{}", round_trip_with(&c, &s, None));
        }
    }
}

#[test]
fn bundled_fixtures_round_trip() {
    // Runs without the shared data.
    for c in [common::tiny_amc(), common::tiny_bvh()] {
        for t_l in [0.0025, 0.01, 0.025] {
            println!("{}", round_trip(&c, t_l, None));
        }
    }
}
