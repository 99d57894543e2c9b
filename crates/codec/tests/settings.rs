//! Settings and edge cases: other segment lengths, the paper's residual
//! rule, invalid settings, constant motion, joints without DOFs, and very
//! short clips.

mod common;

use common::{check_guarantee, db, Loaded};
use mocap_codec::primitives::Database;
use mocap_codec::{Decoder, Encoded, Encoder, Error, ResidualMode, Settings};
use mocap_io::{bvh, Limits};

fn encode(c: &Loaded, db: Option<&Database>, s: &Settings) -> Encoded {
    Encoder::new(db, s.clone())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
}

/// Encodes, decodes, and checks the guarantee and the encoder's copy.
fn round_trip(c: &Loaded, db: Option<&Database>, s: &Settings) -> Encoded {
    let enc = encode(c, db, s);
    let dec = Decoder::new(db)
        .decode(&enc.bytes, None)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name));
    assert_eq!(dec.tracks, enc.decoded, "{}", c.name);
    assert_eq!(dec.skeleton, c.skeleton, "{}", c.name);
    check_guarantee(&c.name, &c.skeleton, &c.motion, &dec.motion, s);
    enc
}

/// The first `n` frames of a clip.
fn first_frames(c: &Loaded, n: usize) -> Loaded {
    let mut m = c.clone();
    m.motion.values.truncate(m.motion.channels * n);
    m.name = format!("{} (first {n} frames)", c.name);
    m
}

/// Clips for the settings tests: the fixtures, and a shared clip of each
/// format when present, with the database for ASF/AMC.
fn clips() -> Vec<(Loaded, Option<&'static Database>)> {
    let mut v = vec![(common::tiny_amc(), None), (common::tiny_bvh(), None)];
    if let Some(data) = common::data() {
        v.push((common::shared_amc(&data, "02", "02_02"), Some(db())));
        let b = common::shared_bvh(&data, "cmu/bvh/cgspeed-max/131_01.bvh");
        v.push((first_frames(&b, 400), None));
    }
    v
}

#[test]
fn segment_lengths_16_32_64() {
    for (c, db) in clips() {
        for s_m in [16, 32, 64] {
            let s = Settings::default().with_s_m(s_m);
            let enc = round_trip(&c, db, &s);
            let frames = c.motion.frame_count();
            // No segment is longer than S_M (the delay bound).
            for j in &enc.report.joints {
                if j.segments > 0 {
                    assert!(
                        j.segments >= frames.div_ceil(s_m),
                        "{} S_M {s_m}: joint {} has {} segments for {frames} frames",
                        c.name,
                        j.name,
                        j.segments
                    );
                }
            }
            let h = Decoder::new(db)
                .decode(&enc.bytes, None)
                .expect("decode")
                .header;
            assert_eq!(
                (h.s_m, h.s_min),
                (s.segments.s_m, s.segments.s_min()),
                "{}",
                c.name
            );
            println!(
                "{} S_M {s_m}: {} bytes (payload {})",
                c.name, enc.report.total_bytes, enc.report.payload_bytes
            );
        }
    }
}

#[test]
fn thresholds_are_respected_across_the_range() {
    // A coarser and a finer t_L than the paper's, and another t_U ratio.
    for (c, db) in clips() {
        for s in [
            Settings::default().with_t_l(0.001),
            Settings::default().with_t_l(0.05),
            Settings::default().with_t_l(1.0),
            Settings::default().with_t_u_ratio(1.0).with_t_pos_cm(0.5),
        ] {
            round_trip(&c, db, &s);
        }
    }
}

#[test]
fn paper_residual_rule_decodes() {
    for (c, db) in clips() {
        let s = Settings::default().with_residual(ResidualMode::Paper);
        let enc = encode(&c, db, &s);
        let dec = Decoder::new(db)
            .decode(&enc.bytes, None)
            .unwrap_or_else(|e| panic!("{}: {e}", c.name));
        assert_eq!(dec.header.residual, ResidualMode::Paper);
        assert_eq!(
            dec.motion.frame_count(),
            c.motion.frame_count(),
            "{}",
            c.name
        );
        assert_eq!(dec.tracks, enc.decoded, "{}", c.name);
        let again = encode(&c, db, &s);
        assert_eq!(again.bytes, enc.bytes, "{}: not deterministic", c.name);
    }
}

#[test]
fn invalid_settings_are_rejected() {
    let d = Settings::default();
    let bad = [
        Settings::default().with_t_l(0.0),
        Settings::default().with_t_l(-0.01),
        Settings::default().with_t_l(f64::NAN),
        Settings::default().with_t_l(f64::INFINITY),
        Settings::default().with_t_l(1.5),
        d.clone().with_t_u_ratio(0.0),
        d.clone().with_t_u_ratio(f64::NAN),
        d.clone().with_t_u_ratio(1000.0),
        d.clone().with_t_pos_cm(0.0),
        d.clone().with_t_pos_cm(-1.0),
        d.clone().with_t_pos_cm(f64::NAN),
        d.clone().with_cm_per_unit(Some(0.0)),
        d.clone().with_cm_per_unit(Some(f64::INFINITY)),
        d.clone().with_s_m(1).with_s_min(1),
        d.clone().with_s_m(1025),
        d.clone().with_s_min(0),
        d.clone().with_s_m(32).with_s_min(17),
        d.clone().with_s_m(16).with_s_min(16),
        d.clone().with_compensation(-0.1),
        d.clone()
            .with_compensation(mocap_codec::MAX_COMPENSATION + 0.01),
        d.clone().with_compensation(f64::NAN),
        // The paper's rule checks no bound to compensate within.
        d.clone()
            .with_compensation(0.5)
            .with_residual(ResidualMode::Paper),
    ];
    for s in bad {
        match Encoder::new(Some(db()), s.clone()) {
            Err(Error::InvalidSettings(_)) => {}
            r => panic!("{s:?} accepted: {:?}", r.map(|_| ())),
        }
    }
    // The edges of the valid ranges are accepted.
    for s in [
        Settings::default().with_t_l(1.0),
        d.clone().with_s_m(2).with_s_min(1),
        Settings::default().with_s_m(1024),
        d.clone().with_s_min(1),
        d.clone().with_compensation(mocap_codec::MAX_COMPENSATION),
    ] {
        Encoder::new(None, s.clone()).unwrap_or_else(|e| panic!("{s:?}: {e}"));
    }
    // Streams code a period's joints without each other's decoded output.
    let tiny = common::tiny_amc();
    let stream = mocap_codec::StreamEncoder::new(
        Some(db()),
        Settings::stream().with_compensation(0.5),
        &tiny.skeleton,
        mocap_codec::stream::StreamInfo::of(&tiny.motion),
    );
    match stream {
        Err(Error::InvalidSettings(m)) => assert!(m.contains("compensation"), "{m}"),
        r => panic!("stream with compensation accepted: {:?}", r.map(|_| ())),
    }
    // No training clips is a caller error too.
    assert!(matches!(
        mocap_codec::train_database(&[], &d, &mocap_codec::primitives::TrainConfig::default()),
        Err(Error::InvalidSettings(_))
    ));
}

#[test]
fn extreme_segment_lengths_round_trip() {
    let c = common::tiny_amc();
    for s in [
        Settings::default().with_s_m(2).with_s_min(1),
        Settings::default().with_s_m(1024),
    ] {
        round_trip(&c, None, &s);
    }
}

/// A clip whose every frame equals its first.
fn constant(c: &Loaded, frames: usize) -> Loaded {
    let mut m = c.clone();
    let first: Vec<f64> = c.motion.frame(0).expect("a frame").to_vec();
    m.motion.values = first.repeat(frames);
    m.name = format!("{} (frame 0 x {frames})", c.name);
    m
}

#[test]
fn constant_motion_costs_little() {
    let mut sources = vec![(common::tiny_amc(), None), (common::tiny_bvh(), None)];
    if let Some(data) = common::data() {
        sources.push((common::shared_amc(&data, "02", "02_02"), Some(db())));
        sources.push((
            common::shared_bvh(&data, "other-bvh/brekel/Jackson.bvh"),
            None,
        ));
    }
    for (src, db) in sources {
        let frames = 1200;
        let c = constant(&src, frames);
        let enc = round_trip(&c, db, &Settings::default());
        let joints = c
            .skeleton
            .joints
            .iter()
            .filter(|j| !j.channels.is_empty())
            .count();
        let bits = enc.report.payload_bytes * 8;
        println!(
            "{}: {joints} joints with DOFs, payload {} bytes",
            c.name, enc.report.payload_bytes
        );
        // Below one bit per joint and frame.
        assert!(
            bits < joints * frames,
            "{}: {bits} payload bits for {joints} joints x {frames} frames",
            c.name
        );
        // Doubling the length costs next to nothing more (the entropy stream
        // ends on a 32-bit word, so allow one).
        let longer = round_trip(&constant(&src, 2 * frames), db, &Settings::default());
        assert!(
            longer.report.payload_bytes * 8 <= bits + joints * 4 + 32,
            "{}: {} -> {} payload bytes when doubled",
            c.name,
            enc.report.payload_bytes,
            longer.report.payload_bytes
        );
    }
}

fn parse_bvh(name: &str, text: &str) -> Loaded {
    let b = bvh::parse_str(text, &Limits::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    Loaded {
        name: name.into(),
        skeleton: b.skeleton,
        motion: b.motion,
        amc: false,
    }
}

/// A BVH with `frames` frames of values given by `f(frame, channel)`.
fn synthetic_bvh(hierarchy: &str, channels: usize, frames: usize) -> String {
    let mut t = format!("HIERARCHY\n{hierarchy}MOTION\nFrames: {frames}\nFrame Time: 0.01\n");
    for f in 0..frames {
        let row: Vec<String> = (0..channels)
            .map(|c| {
                format!(
                    "{}",
                    ((f * 7 + c * 13) % 29) as f64 * 0.5 + (f as f64 * 0.03).sin()
                )
            })
            .collect();
        t.push_str(&row.join(" "));
        t.push('\n');
    }
    t
}

#[test]
fn joints_without_dofs() {
    // A 0-channel joint between rotating ones.
    let mid = "ROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition \
               Zrotation Xrotation Yrotation\nJOINT Fixed\n{\nOFFSET 0 1 0\nCHANNELS 0\n\
               JOINT Arm\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
               End Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n";
    // Translation only: no rotation anywhere.
    let trans = "ROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n\
                 JOINT Fixed\n{\nOFFSET 0 1 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n";
    // One and two rotation DOFs, no translation.
    let few = "ROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\nJOINT Knee\n{\nOFFSET 0 -1 0\n\
               CHANNELS 2 Xrotation Zrotation\nEnd Site\n{\nOFFSET 0 -1 0\n}\n}\n}\n";
    for (name, h, ch) in [
        ("mid", mid, 9),
        ("translation only", trans, 3),
        ("1-2 DOF", few, 3),
    ] {
        for frames in [1, 2, 100] {
            let c = parse_bvh(name, &synthetic_bvh(h, ch, frames));
            assert_eq!(c.motion.frame_count(), frames);
            for t_l in [0.0025, 0.025] {
                let enc = round_trip(&c, None, &Settings::default().with_t_l(t_l));
                for (j, joint) in enc.report.joints.iter().zip(&c.skeleton.joints) {
                    if joint.rotation_dofs() == 0 {
                        assert_eq!(j.segments, 0, "{name}: {} has no rotation", j.name);
                        assert_eq!(j.max_distance, 0.0, "{name}");
                    }
                }
            }
        }
    }
    // The ASF fixture's `hip` has no DOFs; the database does not know it.
    let c = common::tiny_amc();
    round_trip(&c, Some(db()), &Settings::default());
}

#[test]
fn motion_without_any_channel() {
    // A skeleton without channels has no values, hence no frames.
    let c = parse_bvh(
        "no channels",
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n\
         MOTION\nFrames: 0\nFrame Time: 0.01\n",
    );
    assert_eq!(c.skeleton.channel_count(), 0);
    // A zero-frame motion of a skeleton with channels.
    let mut empty = common::tiny_amc();
    empty.motion.values.clear();
    for c in [c, empty] {
        let enc = encode(&c, None, &Settings::default());
        assert_eq!(enc.report.frames, 0, "{}", c.name);
        let dec = Decoder::new(None)
            .decode(&enc.bytes, None)
            .unwrap_or_else(|e| panic!("{}: {e}", c.name));
        assert_eq!(dec.motion.frame_count(), 0, "{}", c.name);
        assert_eq!(dec.skeleton, c.skeleton, "{}", c.name);
        assert_eq!(dec.tracks, enc.decoded, "{}", c.name);
    }
}

#[test]
fn one_and_two_frame_clips() {
    for (c, db) in clips() {
        for n in [1, 2] {
            let short = first_frames(&c, n);
            assert_eq!(short.motion.frame_count(), n);
            for t_l in [0.0025, 0.01, 0.025] {
                let enc = round_trip(&short, db, &Settings::default().with_t_l(t_l));
                assert_eq!(enc.report.frames, n);
            }
        }
    }
}

#[test]
fn other_units_bound_translation_in_centimetres() {
    // With an explicit cm_per_unit the translation bound is in that unit.
    let c = common::tiny_bvh();
    for cm in [0.1, 2.54, 100.0] {
        let s = Settings::default().with_cm_per_unit(Some(cm));
        let enc = round_trip(&c, None, &s);
        assert!(enc.report.max_translation_cm <= s.thresholds.t_pos_cm);
    }
}

#[test]
fn body_map_overrides_set_the_thresholds() {
    let c = common::tiny_amc();
    let mut s = Settings::default().with_t_l(0.0025);
    s.thresholds
        .body_map
        .overrides
        .insert("spine".into(), mocap_codec::BodyGroup::Lower);
    s.thresholds
        .body_map
        .overrides
        .insert("thigh".into(), mocap_codec::BodyGroup::Upper);
    // `check_guarantee` reads the groups from the same settings.
    let enc = round_trip(&c, None, &s);
    let by_name = |n: &str| {
        enc.report
            .joints
            .iter()
            .find(|j| j.name == n)
            .expect("joint")
            .threshold
    };
    assert_eq!(by_name("spine"), s.thresholds.t_l);
    assert_eq!(by_name("thigh"), s.thresholds.t_l * s.thresholds.t_u_ratio);
    // The decoder takes the groups from the stream, not from its settings.
    let dec = Decoder::new(None).decode(&enc.bytes, None).expect("decode");
    let spine = c.skeleton.joint_index("spine").expect("spine");
    assert_eq!(dec.header.groups[spine], mocap_codec::BodyGroup::Lower);
}

/// Every stream the encoder returns must decode; inputs it cannot store are
/// the caller's error, not a malformed stream.
#[test]
fn encoder_output_always_decodes() {
    let base = common::tiny_amc();
    let mut cases: Vec<(String, Loaded)> = Vec::new();
    for ft in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut c = base.clone();
        c.motion.frame_time = ft;
        cases.push((format!("frame_time {ft}"), c));
    }
    let mut c = base.clone();
    c.motion.amc_header = (0..5000).map(|i| format!("# {i}")).collect();
    cases.push(("5000 AMC header lines".into(), c));
    let mut c = base.clone();
    c.motion.amc_header = vec![format!("#{}", "x".repeat(70_000))];
    cases.push(("70001-byte AMC header line".into(), c));
    for (what, c) in cases {
        for embed in [false, true] {
            let s = Settings::default().with_embedded_skeleton(embed);
            let r = Encoder::new(None, s)
                .expect("settings")
                .encode(&c.skeleton, &c.motion);
            match r {
                Ok(enc) => {
                    let d = Decoder::new(None).decode(&enc.bytes, Some(&c.skeleton));
                    assert!(
                        d.is_ok(),
                        "{what} (embed {embed}): encoder returned a stream the decoder rejects: {:?}",
                        d.err()
                    );
                }
                Err(e) => assert!(
                    !matches!(
                        e,
                        Error::Malformed { .. } | Error::Truncated(_) | Error::Checksum { .. }
                    ),
                    "{what} (embed {embed}): caller input reported as a stream error: {e}"
                ),
            }
        }
    }
}
