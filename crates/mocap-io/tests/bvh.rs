//! BVH reader/writer tests: hand-written fixtures, error positions, limits,
//! round trips (fixed and property-based) and every shared BVH data file.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::{DQuat, DVec3};
use mocap_io::bvh::{self, Bvh};
use mocap_io::{
    AngleUnit, Axis, Channel, Convention, Error, Format, Joint, Limits, Motion, Skeleton, Units,
};
use proptest::prelude::*;

const T: fn(Axis) -> Channel = Channel::Translation;
const R: fn(Axis) -> Channel = Channel::Rotation;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture(name: &str) -> PathBuf {
    workspace().join("fixtures/bvh").join(name)
}

fn parse(text: &str) -> mocap_io::Result<Bvh> {
    bvh::parse_str(text, &Limits::default())
}

/// Asserts a parse error at `line`:`column` whose message contains `needle`.
#[track_caller]
fn assert_parse_err(text: &str, line: usize, column: usize, needle: &str) {
    match parse(text) {
        Err(Error::Parse(p)) => {
            assert_eq!((p.line, p.column), (line, column), "{p}");
            assert_eq!(p.format, Format::Bvh);
            assert!(
                p.message.contains(needle),
                "message `{}` lacks `{needle}`",
                p.message
            );
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

/// Parses, writes and parses again; the model must be identical.
#[track_caller]
fn assert_round_trip(b: &Bvh) {
    let text = bvh::write(&b.skeleton, &b.motion).expect("write");
    let again = parse(&text).expect("re-parse");
    assert_eq!(again.skeleton, b.skeleton);
    assert_eq!(again.motion, b.motion);
    assert!(again.warnings.is_empty(), "{:?}", again.warnings);
    // Bit-exact values, not only `==` (which equates 0.0 and -0.0).
    let bits = |m: &Motion| m.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&again.motion), bits(&b.motion));
}

const TINY_HEAD: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 1 Zrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\n";

fn with_motion(motion: &str) -> String {
    format!("{TINY_HEAD}{motion}")
}

// ---------------------------------------------------------------------------
// Fixtures

#[test]
fn tiny_fixture_maps_to_model() {
    let b = bvh::read(fixture("tiny.bvh"), &Limits::default()).unwrap();
    assert!(b.warnings.is_empty());
    let s = &b.skeleton;
    assert_eq!(s.convention, Convention::Bvh);
    assert_eq!(s.units, Units::default());
    assert_eq!(s.name, None);
    assert!(s.asf.is_none());
    s.validate().unwrap();
    let names: Vec<&str> = s.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["Hips", "Spine", "mixamorig:Left Leg"]);
    let parents: Vec<Option<usize>> = s.joints.iter().map(|j| j.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(0)]);
    assert_eq!(s.joints[1].offset, DVec3::new(0.0, 10.5, 0.0));
    assert_eq!(s.joints[2].offset, DVec3::new(4.0, -2.0, 0.25));
    assert_eq!(
        s.joints[0].channels,
        [
            T(Axis::X),
            T(Axis::Y),
            T(Axis::Z),
            R(Axis::Z),
            R(Axis::Y),
            R(Axis::X)
        ]
    );
    assert_eq!(s.joints[1].channels, [R(Axis::Z), R(Axis::X), R(Axis::Y)]);
    assert_eq!(s.joints[2].channels, [R(Axis::X), R(Axis::Y), R(Axis::Z)]);
    assert_eq!(s.joints[0].tip, None);
    assert_eq!(s.joints[1].tip, Some(DVec3::new(0.0, 8.0, 0.0)));
    assert_eq!(s.joints[2].tip, Some(DVec3::new(0.0, -40.0, 0.0)));
    assert!(s
        .joints
        .iter()
        .all(|j| j.axis == DQuat::IDENTITY && j.asf.is_none()));

    let m = &b.motion;
    assert_eq!(m.channels, 12);
    assert_eq!(m.frame_count(), 3);
    assert_eq!(m.frame_time, 0.0333333);
    assert_eq!(m.fps, 1.0 / 0.0333333);
    assert_eq!(m.angle, AngleUnit::Degrees);
    assert_eq!(
        m.frame(1).unwrap(),
        [1.5, 90.25, -2.0, 10.0, -20.0, 30.0, 5.0, 6.0, 7.0, -8.0, 9.0, 1e-5]
    );
    assert_eq!(m.frame(2).unwrap()[11].to_bits(), (-0.0f64).to_bits());
    assert_round_trip(&b);
}

#[test]
fn crlf_tabs_trailing_blanks_fixture() {
    let path = fixture("crlf_tabs.bvh");
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        bytes.windows(2).any(|w| w == b"\r\n"),
        "fixture lost its CRLF line ends"
    );
    let b = bvh::read(&path, &Limits::default()).unwrap();
    assert!(b.warnings.is_empty());
    let s = &b.skeleton;
    assert_eq!(s.joints.len(), 2);
    assert_eq!(s.joints[0].name, "Body Root");
    assert_eq!(s.joints[0].offset, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.joints[1].name, "Arm");
    assert_eq!(s.joints[1].offset, DVec3::new(0.5, 0.0, -0.25));
    assert_eq!(s.joints[1].channels, [R(Axis::Z), R(Axis::X)]);
    assert_eq!(s.joints[1].tip, Some(DVec3::new(0.0, 1.0, 0.0)));
    assert_eq!(b.motion.frame_time, 0.0083333);
    assert_eq!(
        b.motion.values,
        [0.0, 0.0, 0.0, 10.0, 20.0, 1.0, 2.0, 3.0, -10.0, -20.0]
    );

    // The same content in a plain LF layout gives the same model.
    let plain = "HIERARCHY\nROOT Body Root\n{\nOFFSET 1 2 3\nCHANNELS 3 Xposition Yposition Zposition\n\
                 JOINT Arm\n{\nOFFSET 0.5 0 -0.25\nCHANNELS 2 Zrotation Xrotation\nEnd Site\n{\n\
                 OFFSET 0 1 0\n}\n}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0083333\n0 0 0 10 20\n1 2 3 -10 -20\n";
    let p = parse(plain).unwrap();
    assert_eq!(p, b);
    assert_round_trip(&b);
}

#[test]
fn wrong_value_count_fixture_reports_path_line_column() {
    let path = fixture("wrong_value_count.bvh");
    let e = bvh::read(&path, &Limits::default()).unwrap_err();
    let p = e.parse_error().expect("parse error");
    assert_eq!(p.path.as_deref(), Some(path.as_path()));
    // Line 29 holds 11 of 12 values; the error points just past its end.
    assert_eq!((p.line, p.column), (29, 34));
    assert!(
        p.message.contains("frame 2 has 11 values, expected 12"),
        "{}",
        p.message
    );
    assert!(e.to_string().contains("wrong_value_count.bvh:29:34"), "{e}");
}

#[test]
fn writer_layout_is_standard() {
    let b = bvh::read(fixture("tiny.bvh"), &Limits::default()).unwrap();
    let text = bvh::write(&b.skeleton, &b.motion).unwrap();
    let expected = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\
        \tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n\
        \tJOINT Spine\n\t{\n\t\tOFFSET 0 10.5 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\
        \t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 8 0\n\t\t}\n\t}\n\
        \tJOINT mixamorig:Left Leg\n\t{\n\t\tOFFSET 4 -2 0.25\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n\
        \t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -40 0\n\t\t}\n\t}\n}\n\
        MOTION\nFrames: 3\nFrame Time: 0.0333333\n\
        0 90 0 0 0 0 0 0 0 0 0 0\n1.5 90.25 -2 10 -20 30 5 6 7 -8 9 1e-5\n\
        3 91 -4 20 -40 60 10 12 14 -16 18 -0\n";
    assert_eq!(text, expected);
    // Deterministic output.
    assert_eq!(bvh::write(&b.skeleton, &b.motion).unwrap(), text);
}

// ---------------------------------------------------------------------------
// Tolerated syntax and policies

#[test]
fn tolerant_syntax() {
    let text =
        "\u{feff}hierarchy\r\nroot  Root Joint {\n  offset 1 2 3 channels 2 xrotation YROTATION\n\
                joint a:b { channels 0 offset 0 0 1\n  end site { offset 0 0 2 } }\n}\r\n\n\
                motion\nFrames:2\nframe time:.5\n\t1  2\t\n\n3 4   \n\n";
    let b = parse(text).unwrap();
    assert!(b.warnings.is_empty());
    let s = &b.skeleton;
    assert_eq!(s.joints[0].name, "Root Joint");
    assert_eq!(s.joints[0].channels, [R(Axis::X), R(Axis::Y)]);
    assert_eq!(s.joints[1].name, "a:b");
    assert!(s.joints[1].channels.is_empty());
    assert_eq!(s.joints[1].tip, Some(DVec3::new(0.0, 0.0, 2.0)));
    assert_eq!(b.motion.frame_time, 0.5);
    assert_eq!(b.motion.fps, 2.0);
    assert_eq!(b.motion.values, [1.0, 2.0, 3.0, 4.0]);
    assert_round_trip(&b);
}

#[test]
fn zero_frames_is_a_skeleton_only_motion() {
    let b = parse(&with_motion("MOTION\nFrames: 0\nFrame Time: 0.01\n")).unwrap();
    assert_eq!(b.motion.frame_count(), 0);
    assert_eq!(b.motion.channels, 4);
    assert!(b.motion.values.is_empty());
    assert!(b.warnings.is_empty());
    assert_round_trip(&b);
}

#[test]
fn surplus_data_lines_are_ignored_with_a_warning() {
    let b = parse(&with_motion(
        "MOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3 4\n5 6 7 8\n\n9 10 11 12\n",
    ))
    .unwrap();
    assert_eq!(b.motion.values, [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(b.warnings.len(), 1);
    let w = &b.warnings[0];
    assert_eq!((w.format, w.line), (Format::Bvh, 20));
    assert!(w.message.contains("2 data line(s)"), "{}", w.message);
    // Surplus lines are still checked.
    assert_parse_err(
        &with_motion("MOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3 4\n5 6 x 8\n"),
        20,
        5,
        "expected a number",
    );
}

#[test]
fn end_site_policies() {
    // Two End Sites: the first is kept.
    let two =
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 1 0 0\n}\n\
               End Site\n{\nOFFSET 2 0 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n5\n";
    let b = parse(two).unwrap();
    assert_eq!(b.skeleton.joints[0].tip, Some(DVec3::new(1.0, 0.0, 0.0)));
    assert_eq!(b.warnings.len(), 1);
    assert_eq!(b.warnings[0].line, 10);
    assert!(b.warnings[0].message.contains("more than one End Site"));
    assert_round_trip(&b);

    // An End Site beside a child joint is dropped.
    let mixed =
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 1 0 0\n}\n\
                 JOINT c\n{\nOFFSET 0 1 0\nCHANNELS 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n5\n";
    let b = parse(mixed).unwrap();
    assert_eq!(b.skeleton.joints[0].tip, None);
    assert_eq!(b.skeleton.joints[1].tip, None);
    assert_eq!(b.warnings.len(), 1);
    assert_eq!(b.warnings[0].line, 6);
    assert!(b.warnings[0].message.contains("dropped"));
    assert_round_trip(&b);
}

#[test]
fn deep_chain_parses_and_writes_without_recursion() {
    let n = 4000;
    let mut text = String::from("HIERARCHY\n");
    for i in 0..n {
        let kw = if i == 0 { "ROOT" } else { "JOINT" };
        text.push_str(&format!(
            "{kw} j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n"
        ));
    }
    text.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    for _ in 0..n {
        text.push_str("}\n");
    }
    text.push_str("MOTION\nFrames: 1\nFrame Time: 0.01\n");
    text.push_str(&vec!["1"; n].join(" "));
    text.push('\n');
    let b = parse(&text).unwrap();
    assert_eq!(b.skeleton.joints.len(), n);
    assert_eq!(b.skeleton.joints[n - 1].parent, Some(n - 2));
    assert_eq!(b.skeleton.joints[n - 1].tip, Some(DVec3::Y));
    assert_round_trip(&b);
}

#[test]
fn second_root_is_unsupported() {
    let text = format!("{TINY_HEAD}ROOT Other\n{{\nOFFSET 0 0 0\nCHANNELS 0\n}}\nMOTION\nFrames: 0\nFrame Time: 1\n");
    match parse(&text) {
        Err(Error::Unsupported { format, message }) => {
            assert_eq!(format, Format::Bvh);
            assert!(message.contains("line 16"), "{message}");
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn frames_without_channels_are_unsupported() {
    let text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 3\nFrame Time: 1\n\n\n\n";
    assert!(matches!(parse(text), Err(Error::Unsupported { .. })));
    let ok =
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 0\nFrame Time: 1\n";
    let b = parse(ok).unwrap();
    assert_round_trip(&b);
}

// ---------------------------------------------------------------------------
// Errors with positions

#[test]
fn errors_have_line_and_column() {
    // Empty input and a wrong first keyword.
    assert_parse_err("", 1, 1, "expected `HIERARCHY`");
    assert_parse_err("\n  \n", 3, 1, "expected `HIERARCHY`");
    assert_parse_err("  HIERARCHI\n", 1, 3, "expected `HIERARCHY`");
    // Bad number in an OFFSET.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\n  OFFSET 0 1x 0\n",
        4,
        12,
        "expected a number, found `1x`",
    );
    // Non-finite numbers are rejected.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 inf 0\n",
        4,
        10,
        "non-finite",
    );
    // Missing `{` after a joint name.
    assert_parse_err(
        "HIERARCHY\nROOT Hips\n  OFFSET 0 0 0\n",
        3,
        3,
        "expected `{`",
    );
    // Missing `}`: MOTION while a joint is open.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\nJOINT c\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\n",
        11,
        1,
        "in joint `r` (line 2), found `MOTION`",
    );
    // Hierarchy cut short: error at the end of the file.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n",
        5,
        1,
        "joint `r` (line 2) is not closed",
    );
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0",
        4,
        11,
        "expected an OFFSET value",
    );
    // Bad channel name, repeated channel, bad channel count.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation Xrot\n",
        5,
        22,
        "expected a channel name",
    );
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation xrotation\n",
        5,
        32,
        "repeated channel",
    );
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 7 Xrotation\n",
        5,
        10,
        "channel count from 0 to 6",
    );
    // Missing OFFSET before a child; duplicate names; nameless joint.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nCHANNELS 0\n JOINT c\n",
        5,
        2,
        "has no OFFSET",
    );
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\nJOINT   r\n",
        6,
        9,
        "duplicate joint name `r`",
    );
    assert_parse_err("HIERARCHY\nROOT {\n", 2, 1, "without a joint name");
    // End Site must be spelled out.
    assert_parse_err(
        "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\nEnd Point\n",
        6,
        5,
        "expected `Site`",
    );
    // Junk after the hierarchy.
    assert_parse_err(&format!("{TINY_HEAD}}}\n"), 16, 1, "expected `MOTION`");
    assert_parse_err(&format!("{TINY_HEAD}MOTION 3\n"), 16, 8, "after `MOTION`");
}

#[test]
fn motion_header_errors() {
    assert_parse_err(&with_motion("MOTION\n"), 17, 1, "expected `Frames:`");
    assert_parse_err(
        &with_motion("MOTION\nFrame: 3\n"),
        17,
        1,
        "expected `Frames: <count>`",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: -3\n"),
        17,
        9,
        "non-negative frame count",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames:  2.5\n"),
        17,
        10,
        "non-negative frame count",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames:x\n"),
        17,
        8,
        "non-negative frame count",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2 3\n"),
        17,
        11,
        "after the frame count",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2\n"),
        18,
        1,
        "expected `Frame Time:`",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2\nFrame Time: 0\n"),
        18,
        13,
        "must be positive",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2\nFrame Time: -0.5\n"),
        18,
        13,
        "must be positive",
    );
    // So small that 1/t overflows.
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2\nFrame Time: 1e-320\n"),
        18,
        13,
        "must be positive",
    );
    assert_parse_err(
        &with_motion("MOTION\nFrames: 2\nFrame Time: abc\n"),
        18,
        13,
        "expected a number",
    );
}

#[test]
fn frame_line_errors() {
    let head = "MOTION\nFrames: 2\nFrame Time: 0.01\n";
    // Bad number.
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4\n1 2 3,5 4\n")),
        20,
        5,
        "`3,5`",
    );
    // Too many values: points at the first extra one.
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4 5 6\n")),
        19,
        9,
        "frame 1 has 6 values, expected 4",
    );
    // Too few values: points past the end of the line (trailing blanks ignored).
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4\n 1 2 3  \t\n")),
        20,
        7,
        "frame 2 has 3 values, expected 4",
    );
    // Truncated: the error is at the end of the file.
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4\n")),
        20,
        1,
        "1 of 2 declared frames",
    );
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4")),
        19,
        8,
        "1 of 2 declared frames",
    );
    assert_parse_err(&with_motion(head), 19, 1, "0 of 2 declared frames");
    // A second hierarchy glued after the frames.
    assert_parse_err(
        &with_motion(&format!("{head}1 2 3 4\n1 2 3 4\nHIERARCHY\n")),
        21,
        1,
        "expected a number, found `HIERARCHY`",
    );
}

#[test]
fn hostile_counts_hit_limits_before_allocating() {
    let huge = with_motion("MOTION\nFrames: 99999999999\nFrame Time: 0.01\n");
    match parse(&huge) {
        Err(Error::LimitExceeded { what, limit, found }) => {
            assert_eq!(what, "frames");
            assert_eq!(limit, Limits::default().max_frames as u64);
            assert_eq!(found, 99_999_999_999);
        }
        other => panic!("expected LimitExceeded, got {other:?}"),
    }
    let beyond_u64 = with_motion("MOTION\nFrames: 999999999999999999999999\nFrame Time: 0.01\n");
    assert!(matches!(
        parse(&beyond_u64),
        Err(Error::LimitExceeded {
            what: "frames",
            found: u64::MAX,
            ..
        })
    ));
    // Within max_frames but over max_values.
    let limits = Limits {
        max_values: 1000,
        ..Limits::default()
    };
    let text = with_motion("MOTION\nFrames: 251\nFrame Time: 0.01\n");
    assert!(matches!(
        bvh::parse_str(&text, &limits),
        Err(Error::LimitExceeded {
            what: "values",
            limit: 1000,
            found: 1004
        })
    ));
    // Within every limit but far more frames than the text holds: a cheap
    // truncation error (the reservation is bounded by the text length).
    let text = with_motion("MOTION\nFrames: 9000000\nFrame Time: 0.01\n1 2 3 4\n");
    assert_parse_err(&text, 20, 1, "1 of 9000000 declared frames");
}

#[test]
fn hierarchy_limits() {
    let text = std::fs::read_to_string(fixture("tiny.bvh")).unwrap();
    let joints = Limits {
        max_joints: 2,
        ..Limits::default()
    };
    assert!(matches!(
        bvh::parse_str(&text, &joints),
        Err(Error::LimitExceeded {
            what: "joints",
            limit: 2,
            found: 3
        })
    ));
    let channels = Limits {
        max_channels: 11,
        ..Limits::default()
    };
    assert!(matches!(
        bvh::parse_str(&text, &channels),
        Err(Error::LimitExceeded {
            what: "channels",
            limit: 11,
            found: 12
        })
    ));
    let exact = Limits {
        max_joints: 3,
        max_channels: 12,
        max_frames: 3,
        max_values: 36,
        max_bytes: text.len() as u64,
    };
    assert!(bvh::parse_str(&text, &exact).is_ok());
    assert!(bvh::read(fixture("tiny.bvh"), &exact).is_ok());
    let small = Limits {
        max_bytes: text.len() as u64 - 1,
        ..exact
    };
    assert!(matches!(
        bvh::read(fixture("tiny.bvh"), &small),
        Err(Error::LimitExceeded {
            what: "input bytes",
            ..
        })
    ));
}

#[test]
fn read_errors_carry_the_path() {
    let missing = fixture("does-not-exist.bvh");
    match bvh::read(&missing, &Limits::default()) {
        Err(Error::Io { path, .. }) => assert_eq!(path.as_deref(), Some(missing.as_path())),
        other => panic!("expected Io, got {other:?}"),
    }
    let dir = std::env::temp_dir().join(format!("mocap-io-bvh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad-utf8.bvh");
    std::fs::write(&bad, b"HIERARCHY\nROOT \xff\n").unwrap();
    let e = bvh::read(&bad, &Limits::default()).unwrap_err();
    let p = e.parse_error().expect("parse error");
    assert_eq!((p.line, p.column), (2, 6));
    assert_eq!(p.path.as_deref(), Some(bad.as_path()));
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------
// Writer

fn joint(name: &str, parent: Option<usize>, offset: [f64; 3], channels: &[Channel]) -> Joint {
    let mut j = Joint::new(name, parent, DVec3::from_array(offset));
    j.channels = channels.to_vec();
    j
}

fn skeleton(joints: Vec<Joint>) -> Skeleton {
    Skeleton {
        name: None,
        convention: Convention::Bvh,
        units: Units::default(),
        joints,
        asf: None,
    }
}

#[test]
fn writer_reorders_to_depth_first() {
    // Index order root, a, b, a1 is parent-before-child but not pre-order.
    let mut j = vec![
        joint("root", None, [0.0, 0.0, 0.0], &[T(Axis::X), R(Axis::Y)]),
        joint("a", Some(0), [1.0, 0.0, 0.0], &[R(Axis::Z)]),
        joint("b", Some(0), [0.0, 1.0, 0.0], &[R(Axis::X), R(Axis::Y)]),
        joint("a1", Some(1), [0.0, 0.0, 1.0], &[R(Axis::Y)]),
    ];
    j[2].tip = Some(DVec3::new(0.0, 2.0, 0.0));
    j[3].tip = Some(DVec3::new(0.0, 0.0, 3.0));
    j[1].tip = Some(DVec3::new(9.0, 9.0, 9.0)); // has a child: dropped
    let s = skeleton(j);
    let mut m = Motion::new(6, 100.0, AngleUnit::Degrees);
    // Values tagged by joint: root 1x, a 2x, b 3x, a1 4x.
    m.push_frame(&[10.0, 11.0, 20.0, 30.0, 31.0, 40.0]).unwrap();
    m.push_frame(&[12.0, 13.0, 21.0, 32.0, 33.0, 41.0]).unwrap();
    let text = bvh::write(&s, &m).unwrap();
    let b = parse(&text).unwrap();
    let names: Vec<&str> = b.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["root", "a", "a1", "b"]);
    let parents: Vec<Option<usize>> = b.skeleton.joints.iter().map(|j| j.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(1), Some(0)]);
    assert_eq!(b.skeleton.joints[1].tip, None);
    assert_eq!(b.skeleton.joints[2].tip, Some(DVec3::new(0.0, 0.0, 3.0)));
    assert_eq!(b.skeleton.joints[3].tip, Some(DVec3::new(0.0, 2.0, 0.0)));
    assert_eq!(
        b.motion.values,
        [10.0, 11.0, 20.0, 40.0, 30.0, 31.0, 12.0, 13.0, 21.0, 41.0, 32.0, 33.0]
    );
    assert_eq!(b.motion.frame_time, 0.01);
}

#[test]
fn writer_rejects_what_bvh_cannot_hold() {
    let base = parse(&with_motion(
        "MOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3 4\n",
    ))
    .unwrap();
    let (s, m) = (&base.skeleton, &base.motion);
    assert!(bvh::write(s, m).is_ok());

    let mut acclaim = s.clone();
    acclaim.convention = Convention::Acclaim;
    assert!(matches!(
        bvh::write(&acclaim, m),
        Err(Error::InvalidArgument(_))
    ));

    for bad in ["", " x", "x ", "a\nb", "a { b", "{"] {
        let mut t = s.clone();
        t.joints[1].name = bad.to_string();
        assert!(
            matches!(bvh::write(&t, m), Err(Error::InvalidArgument(_))),
            "name {bad:?} accepted"
        );
    }
    // Names the reader takes back verbatim are fine.
    for good in ["a b", "x:y", "}", "a{b", "End Site"] {
        let mut t = s.clone();
        t.joints[1].name = good.to_string();
        let again = parse(&bvh::write(&t, m).unwrap()).unwrap();
        assert_eq!(again.skeleton, t, "name {good:?}");
    }

    let mut axis = s.clone();
    axis.joints[1].axis = DQuat::from_rotation_x(0.5);
    assert!(matches!(
        bvh::write(&axis, m),
        Err(Error::InvalidArgument(_))
    ));

    let mut nan_offset = s.clone();
    nan_offset.joints[1].offset.y = f64::NAN;
    assert!(matches!(
        bvh::write(&nan_offset, m),
        Err(Error::InvalidArgument(_))
    ));

    let mut repeated = s.clone();
    repeated.joints[0].channels[1] = T(Axis::X);
    assert!(matches!(bvh::write(&repeated, m), Err(Error::Mismatch(_))));

    let mut orphan = s.clone();
    orphan.joints[1].parent = None;
    assert!(matches!(bvh::write(&orphan, m), Err(Error::Mismatch(_))));

    let mut short = m.clone();
    short.channels = 3;
    assert!(matches!(bvh::write(s, &short), Err(Error::Mismatch(_))));
    let mut ragged = m.clone();
    ragged.values.push(1.0);
    assert!(matches!(bvh::write(s, &ragged), Err(Error::Mismatch(_))));

    for ft in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-320] {
        let mut t = m.clone();
        t.frame_time = ft;
        assert!(
            matches!(bvh::write(s, &t), Err(Error::InvalidArgument(_))),
            "{ft}"
        );
    }
    let mut inf = m.clone();
    inf.values[2] = f64::INFINITY;
    assert!(matches!(
        bvh::write(s, &inf),
        Err(Error::InvalidArgument(_))
    ));
}

// ---------------------------------------------------------------------------
// Shared data files

struct Expect {
    path: &'static str,
    joints: usize,
    end_sites: usize,
    channels: usize,
    frames: usize,
    layout: &'static str,
    warnings: usize,
}

const fn e(
    path: &'static str,
    joints: usize,
    end_sites: usize,
    channels: usize,
    frames: usize,
    layout: &'static str,
) -> Expect {
    Expect {
        path,
        joints,
        end_sites,
        channels,
        frames,
        layout,
        warnings: 0,
    }
}

const MAX: &str = "6ch:ZYX x1, 3ch:ZYX x18, 3ch:ZXY x12";
const MB: &str = "6ch:ZYX x1, 3ch:ZYX x30";
const DAZ: &str = "6ch:ZYX x1, 3ch:ZXY x42";
const DAZ165: &str = "6ch:ZYX x1, 3ch:ZXY x164";
const R30: &str = "6ch:ZXY x1, 3ch:ZXY x18";
const PERFUME: &str = "6ch:YXZ x1, 3ch:YXZ x22";

/// Joint, End Site, channel and frame counts and channel layouts as stated in
/// the data's PROVENANCE.md.
const EXPECTED: &[Expect] = &[
    e("cmu/bvh/cgspeed-max/94_01.bvh", 31, 7, 96, 3602, MAX),
    e("cmu/bvh/cgspeed-max/131_01.bvh", 31, 7, 96, 994, MAX),
    e("cmu/bvh/cgspeed-max/131_02.bvh", 31, 7, 96, 1247, MAX),
    e("cmu/bvh/cgspeed-max/131_03.bvh", 31, 7, 96, 1102, MAX),
    e(
        "cmu/bvh/cgspeed-max-scaled-metres/scaled_131_03.bvh",
        31,
        7,
        96,
        1248,
        MAX,
    ),
    e("cmu/bvh/cgspeed-mb/05_20.bvh", 31, 7, 96, 1096, MB),
    e("cmu/bvh/cgspeed-daz/05_20.bvh", 43, 14, 132, 1096, DAZ),
    e("cmu/bvh/cgspeed-mb/01_01.bvh", 31, 7, 96, 2752, MB),
    e("cmu/bvh/cgspeed-mb/01_03.bvh", 31, 7, 96, 4511, MB),
    e(
        "cmu/bvh/iclone-cc-rig/002_02.bvh",
        101,
        41,
        306,
        148,
        "6ch:ZYX x1, 3ch:ZYX x100",
    ),
    e("cmu/bvh/resampled-30fps/12_04.bvh", 19, 5, 60, 4451, R30),
    e("cmu/bvh/resampled-30fps/16_02.bvh", 19, 5, 60, 118, R30),
    e("cmu/bvh/resampled-30fps/37_01.bvh", 19, 5, 60, 129, R30),
    e(
        "cmu/bvh/daz-extended-mocapnet/02_03.bvh",
        165,
        47,
        498,
        174,
        DAZ165,
    ),
    e(
        "cmu/bvh/daz-extended-mocapnet/49_04.bvh",
        165,
        47,
        498,
        252,
        DAZ165,
    ),
    e(
        "cmu/bvh/daz-extended-mocapnet/05_01.bvh",
        165,
        47,
        498,
        599,
        DAZ165,
    ),
    e("cmu/bvh/cgspeed-daz-cc/102_01cc.bvh", 31, 7, 96, 278, MB),
    Expect {
        warnings: 1,
        ..e(
            "other-bvh/assimp/Boxing_Toes.bvh",
            21,
            5,
            66,
            3069,
            "6ch:ZXY x1, 3ch:ZXY x20",
        )
    },
    e("other-bvh/perfume/A_test.bvh", 23, 5, 72, 1300, PERFUME),
    e("other-bvh/perfume/B_test.bvh", 23, 5, 72, 1300, PERFUME),
    e("other-bvh/perfume/C_test.bvh", 23, 5, 72, 1300, PERFUME),
    e(
        "other-bvh/brekel/Brekel_03_11_2016_15_47_42_body1.bvh",
        49,
        13,
        294,
        120,
        "6ch:ZXY x49",
    ),
    e(
        "other-bvh/brekel/Jackson.bvh",
        49,
        13,
        294,
        513,
        "6ch:ZXY x49",
    ),
    e(
        "other-bvh/creativeinquiry/walk-cycle.bvh",
        19,
        5,
        114,
        42,
        "6ch:ZXY x19",
    ),
    e(
        "other-bvh/creativeinquiry/walk-cycle43.bvh",
        19,
        5,
        114,
        43,
        "6ch:ZXY x19",
    ),
    e(
        "other-bvh/threejs-example/pirouette.bvh",
        43,
        14,
        132,
        592,
        DAZ,
    ),
    e(
        "other-bvh/bvh-python/test_freebvh.bvh",
        55,
        15,
        168,
        69,
        "6ch:ZYX x1, 3ch:ZYX x54",
    ),
    e(
        "other-bvh/bvh-python/test_mocapbank.bvh",
        19,
        5,
        60,
        455,
        R30,
    ),
    e("other-bvh/bvh_anim/test_mocapbank.bvh", 19, 5, 60, 455, R30),
    e(
        "other-bvh/bvh_anim/test_simple.bvh",
        2,
        1,
        9,
        2,
        "6ch:ZXY x1, 3ch:ZXY x1",
    ),
    e(
        "other-bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh",
        23,
        7,
        72,
        1064,
        "6ch:XYZ x1, 3ch:XYZ x22",
    ),
    e(
        "other-bvh/rgbdacquisition/example.bvh",
        18,
        5,
        57,
        2,
        "6ch:ZXY x1, 3ch:ZXY x17",
    ),
    e(
        "other-bvh/rgbdacquisition/makehuman.bvh",
        163,
        49,
        978,
        1,
        "6ch:XYZ x163",
    ),
    e(
        "other-bvh/rgbdacquisition/DAZFriendlyCMUPlusHeadAndHandsAndFeet.bvh",
        165,
        47,
        498,
        1,
        DAZ165,
    ),
];

/// Channel layout in PROVENANCE.md's notation: `<n>ch:<rotation order> x<joints>`
/// groups in order of first appearance.
fn layout(s: &Skeleton) -> String {
    let mut groups: Vec<(String, usize)> = Vec::new();
    for j in &s.joints {
        let order: String = j.rotation_axes().iter().map(|a| a.letter()).collect();
        let key = format!("{}ch:{order}", j.channels.len());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some(g) => g.1 += 1,
            None => groups.push((key, 1)),
        }
    }
    groups
        .iter()
        .map(|(k, n)| format!("{k} x{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn collect_bvh(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in rd.flatten() {
        let p = entry.path();
        if p.is_dir() {
            collect_bvh(&p, out);
        } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
            out.push(p);
        }
    }
}

/// A shared file's path relative to the data directory, and its parse result.
type Outcome = (String, mocap_io::Result<Bvh>);

/// Every shared BVH file, parsed once per test run: (path relative to the
/// data directory, outcome).
fn shared() -> Option<&'static [Outcome]> {
    static ALL: OnceLock<Option<Vec<Outcome>>> = OnceLock::new();
    ALL.get_or_init(|| {
        let data = mocap_test_support::for_tests(workspace().as_path())?;
        let mut files = Vec::new();
        collect_bvh(&data.join("cmu/bvh"), &mut files);
        collect_bvh(&data.join("other-bvh"), &mut files);
        files.sort();
        Some(
            files
                .iter()
                .map(|p| {
                    let rel = p.strip_prefix(&data).unwrap_or(p);
                    let rel = rel.to_string_lossy().replace('\\', "/");
                    (rel, bvh::read(p, &Limits::default()))
                })
                .collect(),
        )
    })
    .as_deref()
}

fn shared_file(rel: &str) -> &'static Bvh {
    let all = shared().expect("data present");
    match all.iter().find(|(p, _)| p == rel) {
        Some((_, Ok(b))) => b,
        Some((_, Err(e))) => panic!("{rel}: {e}"),
        None => panic!("{rel} missing from the shared data"),
    }
}

#[test]
fn shared_files_match_provenance() {
    let Some(all) = shared() else {
        return;
    };
    for (rel, outcome) in all {
        let b = outcome.as_ref().unwrap_or_else(|e| panic!("{rel}: {e}"));
        b.skeleton
            .validate()
            .unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(b.motion.channels, b.skeleton.channel_count(), "{rel}");
        b.motion.check_fits(&b.skeleton).unwrap();
        assert_eq!(
            b.motion.values.len(),
            b.motion.frame_count() * b.motion.channels
        );
        if !EXPECTED.iter().any(|x| x.path == rel) {
            eprintln!("note: {rel} has no expectations listed");
        }
    }
    for x in EXPECTED {
        let b = shared_file(x.path);
        let s = &b.skeleton;
        let tips = s.joints.iter().filter(|j| j.tip.is_some()).count();
        let got = (
            s.joints.len(),
            tips,
            s.channel_count(),
            b.motion.frame_count(),
            layout(s),
        );
        let want = (
            x.joints,
            x.end_sites,
            x.channels,
            x.frames,
            x.layout.to_string(),
        );
        assert_eq!(got, want, "{}", x.path);
        assert_eq!(b.warnings.len(), x.warnings, "{}: {:?}", x.path, b.warnings);
    }
}

#[test]
fn shared_files_round_trip() {
    let Some(all) = shared() else {
        return;
    };
    for (rel, outcome) in all {
        let b = outcome.as_ref().unwrap_or_else(|e| panic!("{rel}: {e}"));
        let text = bvh::write(&b.skeleton, &b.motion).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let again = parse(&text).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!(again.skeleton == b.skeleton, "{rel}: skeleton differs");
        assert!(again.motion == b.motion, "{rel}: motion differs");
        assert!(again.warnings.is_empty(), "{rel}");
    }
}

#[test]
fn shared_file_details() {
    if shared().is_none() {
        return;
    }
    // Boxing_Toes: 3069 declared, one surplus line (MOTION is line 127, so
    // data starts at 130 and the 3070th data line is 3199).
    let boxing = shared_file("other-bvh/assimp/Boxing_Toes.bvh");
    assert_eq!(boxing.warnings[0].line, 3199);
    assert!(boxing.warnings[0]
        .message
        .contains("1 data line(s) after the 3069 declared frames"));
    assert_eq!(boxing.motion.frame_time, 0.01);

    // scaled_131_03: 1248 frames, the last 146 copies of frame 1102.
    let scaled = shared_file("cmu/bvh/cgspeed-max-scaled-metres/scaled_131_03.bvh");
    let last_real = scaled.motion.frame(1101).unwrap();
    for f in 1102..1248 {
        assert_eq!(scaled.motion.frame(f).unwrap(), last_real, "frame {f}");
    }
    assert_ne!(scaled.motion.frame(1100).unwrap(), last_real);
    assert_eq!(scaled.motion.frame_time, 0.008333);

    // Frame times as written, including the `.0083333` form.
    assert_eq!(
        shared_file("cmu/bvh/cgspeed-max/131_01.bvh")
            .motion
            .frame_time,
        0.0083333
    );
    assert_eq!(
        shared_file("other-bvh/brekel/Jackson.bvh")
            .motion
            .frame_time,
        0.034483
    );
    assert_eq!(shared_file("other-bvh/perfume/A_test.bvh").motion.fps, 40.0);
    assert_eq!(
        shared_file("cmu/bvh/iclone-cc-rig/002_02.bvh")
            .motion
            .frame_time,
        0.016667
    );

    // Root channels of a Max-friendly file, and a ZXY joint among ZYX ones.
    let max = shared_file("cmu/bvh/cgspeed-max/94_01.bvh");
    assert_eq!(
        max.skeleton.joints[0].channels,
        [
            T(Axis::X),
            T(Axis::Y),
            T(Axis::Z),
            R(Axis::Z),
            R(Axis::Y),
            R(Axis::X)
        ]
    );
    // 6 channels on every joint (Brekel).
    let brekel = shared_file("other-bvh/brekel/Jackson.bvh");
    assert!(brekel
        .skeleton
        .joints
        .iter()
        .all(|j| j.channels.len() == 6 && j.has_translation()));

    // Mixamo names keep their `:`.
    let free = shared_file("other-bvh/bvh-python/test_freebvh.bvh");
    assert!(
        free.skeleton.joints[0].name.starts_with("mixamorig:"),
        "{}",
        free.skeleton.joints[0].name
    );

    // test_simple: exact content.
    let simple = shared_file("other-bvh/bvh_anim/test_simple.bvh");
    assert_eq!(simple.skeleton.joints[1].name, "End");
    assert_eq!(simple.skeleton.joints[1].offset, DVec3::new(0.0, 0.0, 15.0));
    assert_eq!(
        simple.skeleton.joints[1].tip,
        Some(DVec3::new(0.0, 0.0, 30.0))
    );
    assert_eq!(simple.motion.frame_time, 0.033333333);
    assert_eq!(simple.motion.frame(0).unwrap(), [0.0; 9]);
    assert_eq!(simple.motion.frame(1).unwrap(), [1.0; 9]);
}

#[test]
fn mocapbank_copies_are_identical_models() {
    if shared().is_none() {
        return;
    }
    let crlf = shared_file("other-bvh/bvh-python/test_mocapbank.bvh");
    let lf = shared_file("other-bvh/bvh_anim/test_mocapbank.bvh");
    assert_eq!(crlf, lf);
}

// ---------------------------------------------------------------------------
// Properties

/// Pre-order of `s` visiting children in index order.
fn dfs_order(s: &Skeleton) -> Vec<usize> {
    fn visit(kids: &[Vec<usize>], j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for &c in &kids[j] {
            visit(kids, c, out);
        }
    }
    let kids = s.children();
    let mut out = Vec::new();
    visit(&kids, 0, &mut out);
    out
}

/// What writing then reading gives: joints in pre-order, tips only on
/// joints without children, values permuted to match.
fn expected_after_write(s: &Skeleton, m: &Motion) -> (Skeleton, Motion) {
    let order = dfs_order(s);
    let kids = s.children();
    let mut new_index = vec![0; s.joints.len()];
    for (n, &o) in order.iter().enumerate() {
        new_index[o] = n;
    }
    let joints = order
        .iter()
        .map(|&o| {
            let mut j = s.joints[o].clone();
            j.parent = j.parent.map(|p| new_index[p]);
            if !kids[o].is_empty() {
                j.tip = None;
            }
            j
        })
        .collect();
    let offsets = s.channel_offsets();
    let mut out = m.clone();
    out.values.clear();
    for f in 0..m.frame_count() {
        let frame = m.frame(f).unwrap();
        for &o in &order {
            let st = offsets[o];
            out.values
                .extend_from_slice(&frame[st..st + s.joints[o].channels.len()]);
        }
    }
    out.fps = 1.0 / m.frame_time;
    (skeleton(joints), out)
}

fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![
        4 => -1000.0..1000.0f64,
        1 => (-5i32..5).prop_map(f64::from),
        1 => POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO,
    ]
}

fn channels_strategy() -> impl Strategy<Value = Vec<Channel>> {
    let all = vec![
        T(Axis::X),
        T(Axis::Y),
        T(Axis::Z),
        R(Axis::X),
        R(Axis::Y),
        R(Axis::Z),
    ];
    (proptest::sample::subsequence(all, 0..=6), any::<u64>()).prop_map(|(mut v, seed)| {
        // Deterministic shuffle from the seed.
        let mut x = seed | 1;
        for i in (1..v.len()).rev() {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            v.swap(i, (x % (i as u64 + 1)) as usize);
        }
        v
    })
}

prop_compose! {
    fn joint_strategy()(
        name in "[A-Za-z_:][A-Za-z0-9_: .-]{0,6}[A-Za-z0-9]",
        parent_seed in any::<usize>(),
        offset in [finite(), finite(), finite()],
        channels in channels_strategy(),
        tip in proptest::option::of([finite(), finite(), finite()]),
    ) -> (String, usize, [f64; 3], Vec<Channel>, Option<[f64; 3]>) {
        (name, parent_seed, offset, channels, tip)
    }
}

prop_compose! {
    fn bvh_strategy()(
        parts in proptest::collection::vec(joint_strategy(), 1..7),
        frames in 0usize..4,
        frame_time in prop_oneof![Just(0.0083333), Just(1.0 / 30.0), 1e-6..10.0f64],
        seed_values in proptest::collection::vec(finite(), 0..200),
    ) -> (Skeleton, Motion) {
        let joints: Vec<Joint> = parts
            .into_iter()
            .enumerate()
            .map(|(i, (name, ps, offset, channels, tip))| {
                let parent = if i == 0 { None } else { Some(ps % i) };
                let mut j = joint(&format!("{name}{i}"), parent, offset, &channels);
                j.tip = tip.map(DVec3::from_array);
                j
            })
            .collect();
        let s = skeleton(joints);
        let c = s.channel_count();
        let mut m = Motion::new(c, 1.0, AngleUnit::Degrees);
        m.frame_time = frame_time;
        m.fps = 1.0 / frame_time;
        if c > 0 {
            for k in 0..frames * c {
                m.values.push(seed_values.get(k).copied().unwrap_or(k as f64 * 0.5 - 3.0));
            }
        }
        (s, m)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn write_then_parse_gives_the_depth_first_model((s, m) in bvh_strategy()) {
        let text = bvh::write(&s, &m).unwrap();
        let b = parse(&text).unwrap();
        let (want_s, want_m) = expected_after_write(&s, &m);
        prop_assert_eq!(&b.skeleton, &want_s);
        prop_assert_eq!(&b.motion, &want_m);
        prop_assert!(b.warnings.is_empty());
        // A skeleton already in pre-order comes back exactly, and writing
        // the parsed model again gives the same bytes.
        if dfs_order(&s) == (0..s.joints.len()).collect::<Vec<_>>()
            && want_s.joints.iter().zip(&s.joints).all(|(a, b)| a.tip == b.tip)
        {
            prop_assert_eq!(&b.skeleton, &s);
        }
        prop_assert_eq!(bvh::write(&b.skeleton, &b.motion).unwrap(), text);
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,300}") {
        let _ = parse(&text);
    }

    #[test]
    fn bvh_like_text_never_panics(
        words in proptest::collection::vec(
            prop_oneof![
                Just("HIERARCHY"), Just("ROOT"), Just("JOINT"), Just("End"), Just("Site"),
                Just("{"), Just("}"), Just("OFFSET"), Just("CHANNELS"), Just("3"), Just("6"),
                Just("Xrotation"), Just("Zposition"), Just("MOTION"), Just("Frames:"),
                Just("Frame"), Just("Time:"), Just("0.5"), Just("-1"), Just("a"), Just("\n"),
                Just("\r\n"), Just("\t"), Just(" "), Just("1e999"), Just("99999999999999"),
            ],
            0..80,
        )
    ) {
        let text: String = words.join(" ");
        let _ = parse(&text);
    }

    #[test]
    fn mutated_fixture_never_panics(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), 0u8..3), 1..6)
    ) {
        let mut bytes = std::fs::read(fixture("tiny.bvh")).unwrap();
        for (pos, byte, kind) in edits {
            if bytes.is_empty() {
                break;
            }
            let p = pos % bytes.len();
            match kind {
                0 => bytes[p] = byte,
                1 => { bytes.remove(p); }
                _ => bytes.insert(p, byte),
            }
        }
        if let Ok(text) = std::str::from_utf8(&bytes) {
            if let Ok(b) = parse(text) {
                // Anything accepted must also write and read back.
                let again = parse(&bvh::write(&b.skeleton, &b.motion).unwrap()).unwrap();
                prop_assert_eq!(again.skeleton, b.skeleton);
                prop_assert_eq!(again.motion, b.motion);
            }
        }
    }
}
