//! ASF/AMC reading and writing: hand-written fixtures, error locations, the
//! shared CMU files (skipped when absent) and property tests.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use mocap_io::{amc, asf, AngleUnit, Axis, Channel, Convention, Error, Limits, Motion, Skeleton};
use proptest::prelude::*;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture(name: &str) -> PathBuf {
    workspace().join("fixtures/asf-amc").join(name)
}

fn tiny() -> Skeleton {
    asf::read(&fixture("tiny.asf"), &Limits::default()).expect("tiny.asf parses")
}

fn quat_close(a: DQuat, b: DQuat, tol: f64) -> bool {
    // q and -q are the same rotation.
    (a - b).length() < tol || (a + b).length() < tol
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

// ---------------------------------------------------------------- fixtures

#[test]
fn tiny_asf_structure() {
    let s = tiny();
    assert_eq!(s.convention, Convention::Acclaim);
    assert_eq!(s.name.as_deref(), Some("tiny test"));
    assert_eq!(s.units.angle, AngleUnit::Degrees);
    assert_eq!(s.units.length, Some(0.45));
    assert_eq!(s.units.mass, Some(1.0));
    let info = s.asf.as_ref().unwrap();
    assert_eq!(info.version.as_deref(), Some("1.10"));
    assert_eq!(
        info.documentation,
        [
            "Hand-written fixture, not motion-capture data.",
            "Second documentation line."
        ]
    );
    assert_eq!(info.root_axis_order, Some([Axis::X, Axis::Y, Axis::Z]));
    assert_eq!(info.root_position, DVec3::new(0.0, 1.5, 0.0));
    assert_eq!(info.root_orientation, [0.0, 90.0, 0.0]);

    // Depth-first order of the hierarchy, not the bonedata order.
    let names: Vec<&str> = s.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["root", "hip", "thigh", "shin", "foot", "spine"]);
    let parents: Vec<Option<usize>> = s.joints.iter().map(|j| j.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(1), Some(2), Some(3), Some(0)]);
    assert_eq!(s.channel_count(), 14);
    assert_eq!(s.channel_offsets(), [0, 6, 6, 9, 10, 12]);

    let root = &s.joints[0];
    assert_eq!(root.offset, DVec3::new(0.0, 1.5, 0.0));
    assert!(quat_close(
        root.axis,
        DQuat::from_rotation_y(90f64.to_radians()),
        1e-12
    ));
    assert_eq!(
        root.channels,
        [
            Channel::Translation(Axis::X),
            Channel::Translation(Axis::Y),
            Channel::Translation(Axis::Z),
            Channel::Rotation(Axis::X),
            Channel::Rotation(Axis::Y),
            Channel::Rotation(Axis::Z),
        ]
    );
    assert!(root.tip.is_none() && root.asf.is_none());

    let hip = &s.joints[1];
    assert!(hip.channels.is_empty());
    assert_eq!(hip.offset, DVec3::ZERO);
    assert_eq!(hip.tip, Some(DVec3::new(0.6, -0.8, 0.0) * 2.5));

    let thigh = &s.joints[2];
    // Offset: the parent bone's direction * length.
    assert_eq!(thigh.offset, DVec3::new(0.6, -0.8, 0.0) * 2.5);
    assert_eq!(thigh.tip, Some(DVec3::new(0.0, -4.5, 0.0)));
    assert!(quat_close(
        thigh.axis,
        DQuat::from_rotation_z(20f64.to_radians()),
        1e-12
    ));
    let tb = thigh.asf.as_ref().unwrap();
    assert_eq!(tb.id.as_deref(), Some("2"));
    assert_eq!(
        tb.limits,
        [
            (-160.0, 20.0),
            (-70.0, 70.0),
            (f64::NEG_INFINITY, f64::INFINITY)
        ]
    );

    let shin = &s.joints[3];
    assert_eq!(shin.channels, [Channel::Rotation(Axis::X)]);
    assert_eq!(shin.offset, DVec3::new(0.0, -4.5, 0.0));

    let foot = &s.joints[4];
    assert_eq!(
        foot.channels,
        [Channel::Rotation(Axis::X), Channel::Rotation(Axis::Z)]
    );
    let fb = foot.asf.as_ref().unwrap();
    assert_eq!(fb.limits, [(-45.0, 90.0), (-70.0, 20.0)]);
    assert_eq!((fb.bodymass, fb.cofmass), (Some(0.5), Some(0.25)));
    assert_eq!(fb.axis_angles, [-90.0, 7.62852e-16, 20.0]);
    // Listed order is the order of application: C = Rz(c) Ry(b) Rx(a).
    let expected = DQuat::from_rotation_z(20f64.to_radians())
        * DQuat::from_rotation_y(7.62852e-16f64.to_radians())
        * DQuat::from_rotation_x(-90f64.to_radians());
    assert!(quat_close(foot.axis, expected, 1e-12));

    let spine = &s.joints[5];
    assert_eq!(spine.parent, Some(0));
    assert_eq!(spine.offset, DVec3::ZERO);
    assert_eq!(
        spine.asf.as_ref().unwrap().axis_order,
        [Axis::Z, Axis::Y, Axis::X]
    );
    assert!(spine.asf.as_ref().unwrap().limits.is_empty());
    // `axis 10 0 0 ZYX`: 10 degrees about Z (first listed), then Y, then X.
    assert!(quat_close(
        spine.axis,
        DQuat::from_rotation_z(10f64.to_radians()),
        1e-12
    ));
}

#[test]
fn radians_fixture_gives_the_same_rotations() {
    let deg = tiny();
    let rad = asf::read(&fixture("tiny_rad.asf"), &Limits::default()).unwrap();
    assert_eq!(rad.units.angle, AngleUnit::Radians);
    assert_eq!(deg.joints.len(), rad.joints.len());
    for (a, b) in deg.joints.iter().zip(&rad.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.offset, b.offset);
        assert!(
            quat_close(a.axis, b.axis, 1e-9),
            "{}: {} vs {}",
            a.name,
            a.axis,
            b.axis
        );
    }
    // The angles themselves stay verbatim, in the file's unit.
    assert_eq!(
        rad.joints[2].asf.as_ref().unwrap().axis_angles,
        [0.0, 0.0, 0.3490658503988659]
    );
}

#[test]
fn tiny_amc_values_in_skeleton_order() {
    let s = tiny();
    let m = amc::read(&fixture("tiny.amc"), &s, 120.0, &Limits::default()).unwrap();
    assert_eq!(m.frame_count(), 3);
    assert_eq!(m.channels, 14);
    assert_eq!(m.first_frame_number, 1);
    assert_eq!(m.angle, AngleUnit::Degrees);
    assert_eq!((m.fps, m.frame_time), (120.0, 1.0 / 120.0));
    assert_eq!(
        m.amc_header,
        [
            "#!OML:ASF tiny.asf",
            "# Three hand-written frames for tiny.asf.",
            ":FULLY-SPECIFIED"
        ]
    );
    // root(6) thigh(3) shin(1) foot(2) spine(2), whatever the line order.
    assert_eq!(
        m.frame(0).unwrap(),
        [0.5, 17.25, -3.0, 1.5, -90.0, 0.25, 10.0, -5.0, 3.0, 20.0, -10.0, 5.0, 1.0, 2.0]
    );
    assert_eq!(
        m.frame(1).unwrap(),
        [0.75, 17.5, -3.25, 1.75, -89.5, 0.5, 11.0, -5.5, 3.5, 21.0, -11.0, 5.5, 1.5, 2.5]
    );
    assert_eq!(m.frame(2).unwrap()[12..], [2.0, 3.0]);

    let r = asf::read(&fixture("tiny_rad.asf"), &Limits::default()).unwrap();
    let mr = amc::read(&fixture("tiny_rad.amc"), &r, 60.0, &Limits::default()).unwrap();
    assert_eq!(mr.angle, AngleUnit::Radians);
    assert_eq!(mr.first_frame_number, 10);
    assert_eq!(mr.frame_count(), 3);
    assert_eq!(mr.frame(2).unwrap()[9], 0.384);
}

#[test]
fn fixtures_round_trip_and_write_deterministically() {
    for (a, m) in [("tiny.asf", "tiny.amc"), ("tiny_rad.asf", "tiny_rad.amc")] {
        let s = asf::read(&fixture(a), &Limits::default()).unwrap();
        let text = asf::write(&s).unwrap();
        assert_eq!(asf::write(&s).unwrap(), text);
        assert_eq!(asf::parse_str(&text, &Limits::default()).unwrap(), s);

        let mo = amc::read(&fixture(m), &s, 120.0, &Limits::default()).unwrap();
        let mt = amc::write(&s, &mo).unwrap();
        assert_eq!(amc::write(&s, &mo).unwrap(), mt);
        let back = amc::parse_str(&mt, &s, 120.0, &Limits::default()).unwrap();
        assert_eq!(back, mo);
        assert_eq!(bits(&back.values), bits(&mo.values));
    }
}

#[test]
fn amc_angle_unit_defaults_to_degrees() {
    let s = parse_mini();
    let m = amc::parse_str(
        "0\nroot 1 2 3 4 5 6\na 1 2\nb 3\n",
        &s,
        30.0,
        &Limits::default(),
    )
    .unwrap();
    assert_eq!(m.angle, AngleUnit::Degrees);
    assert!(m.amc_header.is_empty());
    assert_eq!(m.first_frame_number, 0);
    assert_eq!(m.frame_count(), 1);
    // A header-only file is an empty motion.
    let e = amc::parse_str("# nothing\n:RADIANS\n", &s, 30.0, &Limits::default()).unwrap();
    assert_eq!((e.frame_count(), e.angle), (0, AngleUnit::Radians));
}

#[test]
fn asf_writer_rejects_unrepresentable_skeletons() {
    let s = parse_mini();
    let mut moved = s.clone();
    moved.joints[2].offset = DVec3::new(5.0, 0.0, 0.0);
    assert!(matches!(asf::write(&moved), Err(Error::Mismatch(_))));
    let mut renamed = s.clone();
    renamed.joints[1].name = "#a".into();
    assert!(matches!(
        asf::write(&renamed),
        Err(Error::InvalidArgument(_))
    ));
    let mut bvh = s.clone();
    bvh.convention = Convention::Bvh;
    assert!(matches!(asf::write(&bvh), Err(Error::InvalidArgument(_))));
    let mut no_asf = s;
    no_asf.asf = None;
    assert!(matches!(
        asf::write(&no_asf),
        Err(Error::InvalidArgument(_))
    ));
}

#[test]
fn amc_writer_rejects_bad_motions() {
    let s = parse_mini();
    let mut m = Motion::new(9, 30.0, AngleUnit::Degrees);
    m.values = vec![0.0; 9];
    assert!(amc::write(&s, &m).is_ok());
    let mut nan = m.clone();
    nan.values[4] = f64::NAN;
    assert!(matches!(
        amc::write(&s, &nan),
        Err(Error::InvalidArgument(_))
    ));
    let mut header = m.clone();
    header.amc_header = vec![":DEGREES".into()];
    assert!(matches!(
        amc::write(&s, &header),
        Err(Error::InvalidArgument(_))
    ));
    let mut header = m.clone();
    header.amc_header = vec!["root 1 2 3".into()];
    assert!(matches!(
        amc::write(&s, &header),
        Err(Error::InvalidArgument(_))
    ));
    let mut wide = m.clone();
    wide.channels = 10;
    assert!(matches!(amc::write(&s, &wide), Err(Error::Mismatch(_))));
    let mut empty = Motion::new(9, 30.0, AngleUnit::Degrees);
    empty.first_frame_number = 5;
    assert!(matches!(
        amc::write(&s, &empty),
        Err(Error::InvalidArgument(_))
    ));
    let mut last = m;
    last.first_frame_number = u64::MAX;
    last.values = vec![0.0; 18];
    assert!(matches!(
        amc::write(&s, &last),
        Err(Error::InvalidArgument(_))
    ));
}

#[test]
fn read_reports_paths_and_byte_limit() {
    let missing = fixture("does-not-exist.asf");
    match asf::read(&missing, &Limits::default()) {
        Err(Error::Io { path, .. }) => assert_eq!(path.as_deref(), Some(missing.as_path())),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    let small = Limits {
        max_bytes: 100,
        ..Limits::default()
    };
    assert!(matches!(
        asf::read(&fixture("tiny.asf"), &small),
        Err(Error::LimitExceeded {
            what: "input bytes",
            ..
        })
    ));
    let dir = std::env::temp_dir().join(format!("mocap-io-asf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.asf");
    std::fs::write(&bad, MINI_ASF.replace("length 2\n", "length 2q\n")).unwrap();
    let e = asf::read(&bad, &Limits::default()).unwrap_err();
    let p = e.parse_error().expect("parse error");
    assert_eq!(p.path.as_deref(), Some(bad.as_path()));
    assert_eq!((p.line, p.column), (12, 13));
    std::fs::write(&bad, b":root\n\xff\n").unwrap();
    let e = asf::read(&bad, &Limits::default()).unwrap_err();
    let p = e.parse_error().expect("parse error");
    assert_eq!((p.line, p.column), (2, 1));
    std::fs::remove_dir_all(&dir).unwrap();
}

// ------------------------------------------------------------ error tests

/// Line numbers: 1 `:units` ... 8 `:bonedata`, 9-17 bone `a`, 18-24 bone
/// `b`, 25 `:hierarchy`, 26 `begin`, 27 `root a`, 28 `a b`, 29 `end`.
const MINI_ASF: &str = "\
:units
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     name a
     direction 0 1 0
     length 2
     axis 0 0 0 XYZ
     dof rx ry
     limits (-10 10)
            (-20 20)
  end
  begin
     name b
     direction 1 0 0
     length 1
     axis 0 0 0 XYZ
     dof rz
  end
:hierarchy
  begin
    root a
    a b
  end
";

/// Frames 1 (lines 3-6) and 2 (lines 7-10).
const MINI_AMC: &str = "\
:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
a 1 2
b 3
2
root 0 0 0 0 0 0
a 1 2
b 3
";

fn parse_mini() -> Skeleton {
    asf::parse_str(MINI_ASF, &Limits::default()).unwrap()
}

fn edit(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "`{from}` not in base text");
    base.replacen(from, to, 1)
}

/// Asserts a parse error at `line`:`column` whose message contains `msg`.
fn assert_at(r: Result<impl std::fmt::Debug, Error>, line: usize, column: usize, msg: &str) {
    let e = r.expect_err("expected a parse error");
    let p = e
        .parse_error()
        .unwrap_or_else(|| panic!("expected a parse error, got {e:?}"));
    assert_eq!((p.line, p.column), (line, column), "{p}");
    assert!(
        p.message.contains(msg),
        "message `{}` lacks `{msg}`",
        p.message
    );
}

fn asf_err(text: &str, line: usize, column: usize, msg: &str) {
    assert_at(asf::parse_str(text, &Limits::default()), line, column, msg);
}

fn amc_err(text: &str, line: usize, column: usize, msg: &str) {
    let s = parse_mini();
    assert_at(
        amc::parse_str(text, &s, 120.0, &Limits::default()),
        line,
        column,
        msg,
    );
}

#[test]
fn mini_files_parse() {
    let s = parse_mini();
    assert_eq!(s.channel_count(), 9);
    let m = amc::parse_str(MINI_AMC, &s, 120.0, &Limits::default()).unwrap();
    assert_eq!(m.frame_count(), 2);
    // CRLF and tabs give the same result.
    let crlf = MINI_ASF.replace('\n', "\r\n").replace("     ", "\t ");
    assert_eq!(asf::parse_str(&crlf, &Limits::default()).unwrap(), s);
}

#[test]
fn asf_bad_number() {
    asf_err(
        &edit(MINI_ASF, "length 2\n", "length 2.x\n"),
        12,
        13,
        "expected a number",
    );
    asf_err(
        &edit(MINI_ASF, "direction 1 0 0", "direction 1 nan 0"),
        20,
        18,
        "non-finite",
    );
    asf_err(
        &edit(MINI_ASF, "(-20 20)", "(-20 nan)"),
        16,
        18,
        "limit bound",
    );
}

#[test]
fn asf_unknown_keywords() {
    asf_err(
        &edit(MINI_ASF, "     length 1\n", "     lenght 1\n"),
        21,
        6,
        "unknown bone field",
    );
    asf_err(
        &edit(MINI_ASF, ":bonedata", ":bonedatum"),
        8,
        1,
        "unknown section",
    );
    asf_err(
        &edit(MINI_ASF, "  angle deg", "  angel deg"),
        2,
        3,
        "unknown `:units` field",
    );
    asf_err(
        &edit(MINI_ASF, "  angle deg", "  angle grad"),
        2,
        9,
        "`deg` or `rad`",
    );
    asf_err(
        &edit(MINI_ASF, "   axis XYZ", "   axes XYZ"),
        5,
        4,
        "unknown `:root` field",
    );
    asf_err(
        &edit(MINI_ASF, "   axis XYZ", "   axis XYY"),
        5,
        9,
        "axis order",
    );
    asf_err(&edit(MINI_ASF, ":units", "units"), 1, 1, "section keyword");
}

#[test]
fn asf_wrong_counts_and_duplicates() {
    asf_err(
        &edit(MINI_ASF, "direction 0 1 0", "direction 0 1"),
        11,
        19,
        "takes 3",
    );
    asf_err(
        &edit(MINI_ASF, "direction 0 1 0", "direction 0 1 0 4"),
        11,
        22,
        "takes 3",
    );
    asf_err(
        &edit(MINI_ASF, "dof rx ry", "dof rx rx"),
        14,
        13,
        "listed twice",
    );
    asf_err(
        &edit(
            MINI_ASF,
            "     length 1\n",
            "     length 1\n     length 1\n",
        ),
        22,
        6,
        "twice",
    );
    asf_err(
        &edit(MINI_ASF, "name b", "name a"),
        19,
        11,
        "duplicate bone name",
    );
    asf_err(
        &edit(MINI_ASF, "name b", "name root"),
        19,
        11,
        "duplicate bone name",
    );
    asf_err(
        &edit(MINI_ASF, "name b", "name #b"),
        19,
        11,
        "may not start",
    );
    // One limits pair for two DOFs: found at the `end` that follows.
    asf_err(
        &edit(MINI_ASF, "            (-20 20)\n", ""),
        16,
        3,
        "1 pair(s)",
    );
    asf_err(
        &edit(MINI_ASF, "(-20 20)", "(-20 20) (1 2)"),
        16,
        22,
        "more `limits` pairs",
    );
    asf_err(
        &edit(MINI_ASF, "     dof rz\n", "     limits (1 2)\n"),
        23,
        6,
        "without",
    );
    asf_err(
        &edit(MINI_ASF, "     axis 0 0 0 XYZ\n     dof rz", "     dof rz"),
        23,
        3,
        "no `axis`",
    );
}

#[test]
fn asf_missing_section_and_truncation() {
    let no_hier = &MINI_ASF[..MINI_ASF.find(":hierarchy").unwrap()];
    // Reported at the end of the last line, `  end` (line 24).
    asf_err(no_hier, 24, 6, "missing `:hierarchy`");
    let no_root = edit(
        MINI_ASF,
        ":root\n   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n",
        "",
    );
    asf_err(&no_root, 24, 6, "missing `:root`");
    let cut = &MINI_ASF[..MINI_ASF.find("     length 1").unwrap()];
    asf_err(cut, 20, 21, "no `end`");
    let cut = &MINI_ASF[..MINI_ASF.find("  end\n").unwrap()];
    asf_err(cut, 16, 21, "no `end`");
    let cut = MINI_ASF.trim_end().strip_suffix("end").unwrap();
    asf_err(cut, 28, 8, "no `end`");
    asf_err("", 1, 1, "missing `:root`");
}

#[test]
fn asf_hierarchy_errors() {
    asf_err(
        &edit(MINI_ASF, "    a b\n", "    a c\n"),
        28,
        7,
        "unknown bone `c`",
    );
    asf_err(
        &edit(MINI_ASF, "    root a\n", "    rot a\n"),
        27,
        5,
        "unknown bone `rot`",
    );
    // `b` is declared but not connected: reported at its name.
    asf_err(&edit(MINI_ASF, "    a b\n", ""), 19, 11, "not connected");
    asf_err(
        &edit(MINI_ASF, "    root a\n", "    root a b\n"),
        28,
        7,
        "already has parent",
    );
    asf_err(
        &edit(MINI_ASF, "    a b\n", "    a root\n"),
        28,
        7,
        "root cannot be a child",
    );
    // A cycle away from the root is unreachable.
    asf_err(
        &edit(MINI_ASF, "    root a\n    a b\n", "    a b\n    b a\n"),
        10,
        11,
        "not connected",
    );
    asf_err(
        &edit(MINI_ASF, ":hierarchy\n  begin\n", ":hierarchy\n"),
        26,
        5,
        "expected `begin`",
    );
}

#[test]
fn asf_length_dof_is_unsupported() {
    let r = asf::parse_str(&edit(MINI_ASF, "dof rz", "dof rz l"), &Limits::default());
    match r {
        Err(Error::Unsupported { message, .. }) => {
            assert!(message.contains("line 23"), "{message}")
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn asf_limits_are_checked() {
    let l = Limits {
        max_joints: 2,
        ..Limits::default()
    };
    assert!(matches!(
        asf::parse_str(MINI_ASF, &l),
        Err(Error::LimitExceeded {
            what: "joints",
            found: 3,
            ..
        })
    ));
    let l = Limits {
        max_channels: 8,
        ..Limits::default()
    };
    assert!(matches!(
        asf::parse_str(MINI_ASF, &l),
        Err(Error::LimitExceeded {
            what: "channels",
            found: 9,
            ..
        })
    ));
    let exact = Limits {
        max_joints: 3,
        max_channels: 9,
        ..Limits::default()
    };
    assert!(asf::parse_str(MINI_ASF, &exact).is_ok());
}

#[test]
fn amc_bad_number_and_unknown_bone() {
    amc_err(
        &edit(
            MINI_AMC,
            "2\nroot 0 0 0 0 0 0\na 1 2",
            "2\nroot 0 0 0 0 0 0\na 1 x2",
        ),
        9,
        5,
        "expected a number",
    );
    amc_err(
        &edit(MINI_AMC, "a 1 2\nb 3\n2", "a 1 2\nb 1e999\n2"),
        6,
        3,
        "non-finite",
    );
    amc_err(
        &edit(
            MINI_AMC,
            "2\nroot 0 0 0 0 0 0\na 1 2\nb 3",
            "2\nroot 0 0 0 0 0 0\na 1 2\nc 3",
        ),
        10,
        1,
        "unknown bone `c`",
    );
}

#[test]
fn amc_wrong_value_count() {
    amc_err(&edit(MINI_AMC, "b 3\n", "b 3 4\n"), 6, 5, "extra value");
    amc_err(&edit(MINI_AMC, "a 1 2\n", "a 1\n"), 5, 4, "found 1");
    amc_err(&edit(MINI_AMC, "a 1 2\n", "a 1   \n"), 5, 4, "found 1");
    amc_err(
        &edit(MINI_AMC, "root 0 0 0 0 0 0\n", "root\n"),
        4,
        5,
        "found 0",
    );
}

#[test]
fn amc_frame_numbers_must_be_consecutive() {
    amc_err(&edit(MINI_AMC, "\n2\n", "\n3\n"), 7, 1, "does not follow");
    amc_err(&edit(MINI_AMC, "\n2\n", "\n1\n"), 7, 1, "does not follow");
    amc_err(
        &edit(MINI_AMC, "\n1\n", "\n99999999999999999999\n"),
        3,
        1,
        "too large",
    );
}

#[test]
fn amc_missing_duplicate_and_misplaced_bones() {
    amc_err(
        &edit(MINI_AMC, "a 1 2\n", "a 1 2\na 1 2\n"),
        6,
        1,
        "listed twice",
    );
    // A frame without `b`: reported at that frame's number.
    amc_err(
        &edit(MINI_AMC, "b 3\n2\n", "2\n"),
        3,
        1,
        "no values for bone `b`",
    );
    // Truncated file: the last frame lacks bones.
    let cut = &MINI_AMC[..MINI_AMC.rfind("a 1 2").unwrap()];
    amc_err(cut, 7, 1, "frame 2 has no values for bone `a`");
    amc_err(
        &edit(MINI_AMC, ":DEGREES\n", ":DEGREES\nroot 1 2 3 4 5 6\n"),
        3,
        1,
        "before bone data",
    );
    amc_err(
        &edit(MINI_AMC, ":DEGREES\n", ":DEGREES\n:radians\n"),
        3,
        1,
        "already given",
    );
    amc_err(
        &edit(MINI_AMC, ":DEGREES\n", ":DEGREES now\n"),
        2,
        10,
        "unexpected",
    );
}

#[test]
fn amc_zero_dof_bone_may_appear_without_values() {
    let s = tiny();
    // `hip` has no DOFs: listed bare it is accepted, with values it is not.
    let text = std::fs::read_to_string(fixture("tiny.amc")).unwrap();
    assert!(text.contains("\r\nhip\r\n"));
    let bad = text.replacen("\r\nhip\r\n", "\r\nhip 0\r\n", 1);
    assert_at(
        amc::parse_str(&bad, &s, 120.0, &Limits::default()),
        15,
        5,
        "takes 0",
    );
}

#[test]
fn amc_arguments_and_limits() {
    let s = parse_mini();
    for fps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            amc::parse_str(MINI_AMC, &s, fps, &Limits::default()),
            Err(Error::InvalidArgument(_))
        ));
    }
    let one = Limits {
        max_frames: 1,
        ..Limits::default()
    };
    assert!(matches!(
        amc::parse_str(MINI_AMC, &s, 120.0, &one),
        Err(Error::LimitExceeded {
            what: "frames",
            found: 2,
            ..
        })
    ));
    let nine = Limits {
        max_values: 9,
        ..Limits::default()
    };
    assert!(matches!(
        amc::parse_str(MINI_AMC, &s, 120.0, &nine),
        Err(Error::LimitExceeded {
            what: "channel values",
            found: 18,
            ..
        })
    ));
    let exact = Limits {
        max_frames: 2,
        max_values: 18,
        ..Limits::default()
    };
    assert!(amc::parse_str(MINI_AMC, &s, 120.0, &exact).is_ok());
}

// ---------------------------------------------------------- shared data

/// (subject, clip, frames) as listed in the data provenance notes.
const CLIPS: [(&str, &str, usize); 8] = [
    ("01", "01_01", 2751),
    ("02", "02_02", 298),
    ("05", "05_20", 1095),
    ("131", "131_04", 1086),
    ("135", "135_04", 1316),
    ("61", "61_04", 1871),
    ("61", "61_06", 1772),
    ("91", "91_04", 2162),
];

fn cmu_fps(subject: &str) -> f64 {
    match subject {
        "60" | "61" | "79" | "88" => 60.0,
        _ => 120.0,
    }
}

#[test]
fn shared_asf_files_parse_and_round_trip() {
    let Some(data) = mocap_test_support::for_tests(workspace().as_path()) else {
        return;
    };
    let dir = data.join("cmu/asf-amc");
    let mut subjects: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    subjects.sort();
    let mut count = 0;
    for sub in subjects {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&sub)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "asf"))
            .collect();
        files.sort();
        for f in files {
            let s = asf::read(&f, &Limits::default()).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.joints.len(), 31, "{}", f.display());
            assert_eq!(s.channel_count(), 62, "{}", f.display());
            for hip in ["lhipjoint", "rhipjoint"] {
                let j = &s.joints[s.joint_index(hip).unwrap()];
                assert!(j.channels.is_empty() && j.parent == Some(0));
            }
            let femur = s.joint_index("lfemur").unwrap();
            let tibia = &s.joints[s.joint_index("ltibia").unwrap()];
            assert_eq!(tibia.parent, Some(femur));
            assert_eq!(Some(tibia.offset), s.joints[femur].tip);
            assert!(quat_close(
                s.joints[femur].axis,
                DQuat::from_rotation_z(20f64.to_radians()),
                1e-12
            ));
            let text = asf::write(&s).unwrap();
            assert_eq!(asf::parse_str(&text, &Limits::default()).unwrap(), s);
            count += 1;
        }
    }
    assert_eq!(count, 7);
}

#[test]
fn shared_amc_files_parse_and_round_trip() {
    let Some(data) = mocap_test_support::for_tests(workspace().as_path()) else {
        return;
    };
    let dir = data.join("cmu/asf-amc");
    for (subject, clip, frames) in CLIPS {
        let s = asf::read(
            &dir.join(subject).join(format!("{subject}.asf")),
            &Limits::default(),
        )
        .unwrap();
        let fps = cmu_fps(subject);
        let path = dir.join(subject).join(format!("{clip}.amc"));
        let m = amc::read(&path, &s, fps, &Limits::default()).unwrap_or_else(|e| panic!("{e}"));
        eprintln!("{clip}.amc: {} frames at {fps} fps", m.frame_count());
        assert_eq!(m.frame_count(), frames, "{clip}");
        assert_eq!(m.channels, 62);
        assert_eq!(m.values.len(), frames * 62);
        assert_eq!(m.first_frame_number, 1);
        assert_eq!(m.angle, AngleUnit::Degrees);
        assert_eq!(m.amc_header.len(), 2, "{clip}: {:?}", m.amc_header);
        assert!(m.amc_header[0].starts_with("#!OML:ASF "));
        assert_eq!(m.amc_header[1], ":FULLY-SPECIFIED");
        let text = amc::write(&s, &m).unwrap();
        let back = amc::parse_str(&text, &s, fps, &Limits::default()).unwrap();
        assert_eq!(back, m, "{clip}");
        assert_eq!(bits(&back.values), bits(&m.values), "{clip}");
    }
}

#[test]
fn shared_first_frame_values() {
    let Some(data) = mocap_test_support::for_tests(workspace().as_path()) else {
        return;
    };
    let dir = data.join("cmu/asf-amc/02");
    let s = asf::read(&dir.join("02.asf"), &Limits::default()).unwrap();
    let m = amc::read(&dir.join("02_02.amc"), &s, 120.0, &Limits::default()).unwrap();
    let text = std::fs::read_to_string(dir.join("02_02.amc")).unwrap();
    // Check the root line and one 2-DOF bone of frame 1 against the text.
    let first: Vec<&str> = text
        .lines()
        .skip_while(|l| l.trim() != "1")
        .take(30)
        .collect();
    let offsets = s.channel_offsets();
    for bone in ["root", "lfoot", "rradius"] {
        let line = first
            .iter()
            .find(|l| l.split_whitespace().next() == Some(bone))
            .unwrap();
        let vals: Vec<f64> = line
            .split_whitespace()
            .skip(1)
            .map(|v| v.parse().unwrap())
            .collect();
        let j = s.joint_index(bone).unwrap();
        let o = offsets[j];
        assert_eq!(
            &m.frame(0).unwrap()[o..o + vals.len()],
            vals.as_slice(),
            "{bone}"
        );
    }
}

// -------------------------------------------------------- property tests

#[derive(Debug, Clone)]
struct BoneSpec {
    parent: usize,
    direction: [f64; 3],
    length: f64,
    axis: [f64; 3],
    order: [Axis; 3],
    dofs: Vec<Channel>,
    limits: Vec<(f64, f64)>,
    id: Option<u32>,
    bodymass: Option<f64>,
    cofmass: Option<f64>,
}

#[derive(Debug, Clone)]
struct SkelSpec {
    name: Option<String>,
    version: Option<String>,
    doc: Vec<String>,
    radians: bool,
    mass: Option<f64>,
    length: Option<f64>,
    root_order: Vec<Channel>,
    root_axis: Option<[Axis; 3]>,
    position: [f64; 3],
    orientation: [f64; 3],
    bones: Vec<BoneSpec>,
    crlf: bool,
    limits_one_line: bool,
}

/// Finite values with the awkward ones over-represented.
fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1000.0..1000.0f64,
        2 => any::<f64>().prop_filter("finite", |v| v.is_finite()),
        1 => Just(-0.0),
        1 => Just(0.0),
        1 => Just(5e-324),
        1 => Just(-1e-300),
        1 => Just(f64::MAX),
        1 => Just(-2.2250738585072014e-308),
        1 => Just(7.62852e-16),
    ]
}

fn bound() -> impl Strategy<Value = f64> {
    prop_oneof![4 => num(), 1 => Just(f64::INFINITY), 1 => Just(f64::NEG_INFINITY)]
}

fn all_channels() -> Vec<Channel> {
    let mut v = Vec::new();
    for a in [Axis::X, Axis::Y, Axis::Z] {
        v.push(Channel::Rotation(a));
        v.push(Channel::Translation(a));
    }
    v
}

fn channel_set(max: usize) -> impl Strategy<Value = Vec<Channel>> {
    (0..=max, Just(all_channels()).prop_shuffle()).prop_map(|(k, v)| v[..k].to_vec())
}

fn axis_perm() -> impl Strategy<Value = [Axis; 3]> {
    Just(vec![Axis::X, Axis::Y, Axis::Z])
        .prop_shuffle()
        .prop_map(|v| [v[0], v[1], v[2]])
}

fn bone(i: usize) -> impl Strategy<Value = BoneSpec> {
    (
        0..=i,
        [num(), num(), num()],
        num(),
        [num(), num(), num()],
        axis_perm(),
        channel_set(6),
        any::<bool>(),
        proptest::collection::vec((bound(), bound()), 6),
        proptest::option::of(0u32..100),
        proptest::option::of(num()),
        proptest::option::of(num()),
    )
        .prop_map(
            |(parent, direction, length, axis, order, dofs, lim, pairs, id, bodymass, cofmass)| {
                let limits = if lim {
                    pairs[..dofs.len()].to_vec()
                } else {
                    Vec::new()
                };
                BoneSpec {
                    parent,
                    direction,
                    length,
                    axis,
                    order,
                    dofs,
                    limits,
                    id,
                    bodymass,
                    cofmass,
                }
            },
        )
}

fn skel_spec() -> impl Strategy<Value = SkelSpec> {
    let bones = (0usize..7).prop_flat_map(|n| (0..n).map(bone).collect::<Vec<_>>());
    (
        (
            proptest::option::of(prop_oneof![
                Just("VICON".to_string()),
                Just("two words".to_string()),
                Just(String::new())
            ]),
            proptest::option::of(Just("1.10".to_string())),
            proptest::collection::vec("[a-z]{1,5}( [a-z.]{1,6}){0,3}", 0..3),
            any::<bool>(),
            proptest::option::of(num()),
            proptest::option::of(num()),
        ),
        (
            channel_set(6),
            proptest::option::of(axis_perm()),
            [num(), num(), num()],
            [num(), num(), num()],
        ),
        bones,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(
                (name, version, doc, radians, mass, length),
                (root_order, root_axis, position, orientation),
                bones,
                crlf,
                limits_one_line,
            )| SkelSpec {
                name,
                version,
                doc,
                radians,
                mass,
                length,
                root_order,
                root_axis,
                position,
                orientation,
                bones,
                crlf,
                limits_one_line,
            },
        )
}

fn ch(c: &Channel) -> String {
    match c {
        Channel::Rotation(a) => format!("r{}", a.letter()),
        Channel::Translation(a) => format!("T{}", a.letter()),
    }
}

/// Renders a spec with formatting unlike the writer's (Debug floats,
/// tabs, trailing blanks, comments, bonedata in reverse order).
fn render(s: &SkelSpec) -> String {
    let n = |v: f64| format!("{v:?}");
    let ord = |o: &[Axis; 3]| o.iter().map(|a| a.letter()).collect::<String>();
    let mut t = String::from("# generated\n");
    if let Some(v) = &s.version {
        t += &format!(":version {v}\n");
    }
    if let Some(v) = &s.name {
        t += &format!(":name\t{v}  \n");
    }
    // Hierarchy before bonedata: sections may come in any order.
    t += ":hierarchy\n begin\n";
    for (i, _) in s.bones.iter().enumerate() {
        let kids: Vec<String> = s
            .bones
            .iter()
            .enumerate()
            .filter(|(_, b)| b.parent == i + 1)
            .map(|(k, _)| format!("b{k}"))
            .collect();
        if !kids.is_empty() {
            t += &format!("  b{i} {}\n", kids.join(" "));
        }
    }
    let root_kids: Vec<String> = s
        .bones
        .iter()
        .enumerate()
        .filter(|(_, b)| b.parent == 0)
        .map(|(k, _)| format!("b{k}"))
        .collect();
    for k in root_kids {
        // One line per child: children of one parent append.
        t += &format!("  root {k}\n");
    }
    t += " end\n:units\n";
    if let Some(m) = s.mass {
        t += &format!("  mass {}\n", n(m));
    }
    if let Some(l) = s.length {
        t += &format!("  length {l:e}\n");
    }
    t += if s.radians {
        "  angle rad\n"
    } else {
        "  angle deg\n"
    };
    if !s.doc.is_empty() {
        t += ":documentation\n";
        for d in &s.doc {
            t += &format!("\t{d} \n");
        }
    }
    t += ":root\n";
    let order: Vec<String> = s.root_order.iter().map(ch).collect();
    t += &format!("  order {}\n", order.join(" "));
    if let Some(a) = &s.root_axis {
        t += &format!("  axis {}\n", ord(a).to_lowercase());
    }
    t += &format!(
        "  position {} {} {}\n",
        n(s.position[0]),
        n(s.position[1]),
        n(s.position[2])
    );
    t += &format!(
        "  orientation {} {} {}\n",
        n(s.orientation[0]),
        n(s.orientation[1]),
        n(s.orientation[2])
    );
    t += ":bonedata\n";
    for (i, b) in s.bones.iter().enumerate().rev() {
        t += "  begin\n";
        if let Some(id) = b.id {
            t += &format!("    id {id}\n");
        }
        t += &format!("    name b{i}\n");
        t += &format!(
            "    direction {} {} {}\n",
            n(b.direction[0]),
            n(b.direction[1]),
            n(b.direction[2])
        );
        t += &format!("    length {:e}\n", b.length);
        t += &format!(
            "    axis {} {} {} {}\n",
            n(b.axis[0]),
            n(b.axis[1]),
            n(b.axis[2]),
            ord(&b.order)
        );
        if !b.dofs.is_empty() {
            let d: Vec<String> = b.dofs.iter().map(ch).collect();
            t += &format!("    dof {}\n", d.join(" "));
        }
        if !b.limits.is_empty() {
            t += "    limits";
            for (k, (lo, hi)) in b.limits.iter().enumerate() {
                if k > 0 && !s.limits_one_line {
                    t += "\n          ";
                }
                t += &format!(" ( {} {})", n(*lo), n(*hi));
            }
            t += "\n";
        }
        if let Some(m) = b.bodymass {
            t += &format!("    bodymass {}\n", n(m));
        }
        if let Some(m) = b.cofmass {
            t += &format!("    cofmass {}\n", n(m));
        }
        t += "  end\n";
    }
    if s.crlf {
        t = t.replace('\n', "\r\n");
    }
    t
}

fn check_against_spec(s: &Skeleton, spec: &SkelSpec) {
    assert_eq!(s.joints.len(), spec.bones.len() + 1);
    assert_eq!(s.name, spec.name);
    assert_eq!(s.units.mass.map(f64::to_bits), spec.mass.map(f64::to_bits));
    assert_eq!(
        s.units.length.map(f64::to_bits),
        spec.length.map(f64::to_bits)
    );
    let info = s.asf.as_ref().unwrap();
    assert_eq!(info.documentation, spec.doc);
    assert_eq!(info.root_axis_order, spec.root_axis);
    assert_eq!(bits(&info.root_orientation), bits(&spec.orientation));
    assert_eq!(s.joints[0].channels, spec.root_order);
    for (i, b) in spec.bones.iter().enumerate() {
        let j = &s.joints[s.joint_index(&format!("b{i}")).unwrap()];
        let a = j.asf.as_ref().unwrap();
        assert_eq!(bits(&a.direction.to_array()), bits(&b.direction));
        assert_eq!(a.length.to_bits(), b.length.to_bits());
        assert_eq!(bits(&a.axis_angles), bits(&b.axis));
        assert_eq!(a.axis_order, b.order);
        assert_eq!(j.channels, b.dofs);
        assert_eq!(a.limits, b.limits);
        assert_eq!(a.id, b.id.map(|v| v.to_string()));
        assert_eq!(a.bodymass.map(f64::to_bits), b.bodymass.map(f64::to_bits));
        assert_eq!(a.cofmass.map(f64::to_bits), b.cofmass.map(f64::to_bits));
        let parent = &s.joints[j.parent.unwrap()];
        if b.parent == 0 {
            assert_eq!(parent.name, "root");
            assert_eq!(j.offset, DVec3::ZERO);
        } else {
            let p = &spec.bones[b.parent - 1];
            assert_eq!(parent.name, format!("b{}", b.parent - 1));
            assert_eq!(j.offset, DVec3::from_array(p.direction) * p.length);
        }
    }
}

fn motion_for(s: &Skeleton) -> impl Strategy<Value = Motion> {
    let channels = s.channel_count();
    (
        0usize..4,
        prop_oneof![Just(0u64), Just(1u64), 2u64..1_000_000_000_000],
        any::<bool>(),
        proptest::collection::vec(
            prop_oneof![
                Just("#!OML:ASF x.asf".to_string()),
                Just(":FULLY-SPECIFIED".to_string()),
                Just(String::new()),
                Just(" # indented".to_string())
            ],
            0..3,
        ),
    )
        .prop_flat_map(move |(frames, first, radians, header)| {
            proptest::collection::vec(num(), frames * channels).prop_map(move |values| {
                let angle = if radians {
                    AngleUnit::Radians
                } else {
                    AngleUnit::Degrees
                };
                let mut m = Motion::new(channels, 120.0, angle);
                m.values = values;
                // A motion without values keeps the default first frame number.
                m.first_frame_number = if m.values.is_empty() { 1 } else { first };
                m.amc_header = header.clone();
                m
            })
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn random_skeletons_round_trip(spec in skel_spec()) {
        let text = render(&spec);
        let s = asf::parse_str(&text, &Limits::default()).unwrap();
        check_against_spec(&s, &spec);
        let written = asf::write(&s).unwrap();
        let back = asf::parse_str(&written, &Limits::default()).unwrap();
        prop_assert_eq!(&back, &s);
        prop_assert_eq!(asf::write(&back).unwrap(), written);
    }

    #[test]
    fn random_motions_round_trip((s, m) in skel_spec().prop_flat_map(|spec| {
        let s = asf::parse_str(&render(&spec), &Limits::default()).unwrap();
        (Just(s.clone()), motion_for(&s))
    })) {
        let text = amc::write(&s, &m).unwrap();
        let back = amc::parse_str(&text, &s, 120.0, &Limits::default()).unwrap();
        prop_assert_eq!(bits(&back.values), bits(&m.values));
        prop_assert_eq!(&back, &m);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = asf::parse_str(&text, &Limits::default());
        let s = parse_mini();
        let _ = amc::parse_str(&text, &s, 120.0, &Limits::default());
    }

    #[test]
    fn mutated_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..3, prop_oneof![
            Just("\n"), Just(" "), Just("("), Just(")"), Just(":"), Just("#"), Just("end"),
            Just("begin"), Just("inf"), Just("-"), Just("1"), Just("root"), Just("\r"), Just("é"),
        ]), 1..6)
    ) {
        let s = parse_mini();
        for base in [MINI_ASF, MINI_AMC] {
            let mut t: Vec<char> = base.chars().collect();
            for (at, op, piece) in &edits {
                let i = at.index(t.len() + 1);
                match op {
                    0 => { t.splice(i..i, piece.chars()); }
                    1 if i < t.len() => { t.remove(i); }
                    _ => { t.truncate(i); }
                }
            }
            let text: String = t.into_iter().collect();
            if let Ok(sk) = asf::parse_str(&text, &Limits::default()) {
                // Whatever parses must also write back.
                let w = asf::write(&sk).unwrap();
                prop_assert_eq!(asf::parse_str(&w, &Limits::default()).unwrap(), sk);
            }
            if let Ok(m) = amc::parse_str(&text, &s, 120.0, &Limits::default()) {
                let w = amc::write(&s, &m).unwrap();
                prop_assert_eq!(amc::parse_str(&w, &s, 120.0, &Limits::default()).unwrap(), m);
            }
        }
    }
}
