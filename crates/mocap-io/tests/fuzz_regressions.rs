//! Inputs found by the `asf`, `amc` and `bvh` fuzz targets (`fuzz/`), kept as
//! ordinary tests. Each reached a rarely exercised path of a parser; the
//! parsers must keep answering them with a typed error, or keep accepting them
//! and writing them back unchanged.

use mocap_io::{amc, asf, bvh, text, Error, Format, Limits, Skeleton};

const TINY_ASF: &str = include_str!("../../../fixtures/asf-amc/tiny.asf");

fn tiny() -> Skeleton {
    asf::parse_str(TINY_ASF, &Limits::default()).expect("tiny.asf parses")
}

fn is_parse_error(r: &Result<impl std::fmt::Debug, Error>) -> bool {
    matches!(r, Err(Error::Parse(_)))
}

/// `7e326` overflows `f64` to infinity; the number parser must reject it
/// rather than let an infinite root orientation through.
#[test]
fn asf_number_overflowing_to_infinity() {
    let input = "#\n:units\nmass 0\nangle rad\n:documentation\n:root\norder RZ\naxis XYZ\n\
                 position 5 5 0\norientation 0 7e326 0";
    let r = asf::parse_str(input, &Limits::default());
    assert!(is_parse_error(&r), "{r:?}");
}

/// A root `order` naming the length DOF (`l`) at the very end of the input.
#[test]
fn asf_length_dof_at_end_of_input() {
    let input = "#\n:units\nangle rad\n:documentation\n:root\norder l";
    let r = asf::parse_str(input, &Limits::default());
    assert!(
        matches!(
            r,
            Err(Error::Unsupported {
                format: Format::Asf,
                ..
            })
        ),
        "{r:?}"
    );
}

/// A shrunken skeleton the parser accepts: an empty `:version`, bones without
/// `id`, infinite and inverted limits. It must write back to itself.
#[test]
fn asf_minimal_accepted_skeleton_rewrites_to_itself() {
    let input = ":version \n:units\nmass 1\nlength 5\nangle deg\n:documentation\n:root\n\
order TY RX RZ\naxis XYZ\nposition 0 5 0\norientation 0 0 0\n:bonedata\n\
begin\nname hip\ndirection 0 8 0\nlength 5\naxis 0 0 0 XYZ\nend\n\
begin\nid 2\nname thigh\ndirection 0 1 0\nlength 5\naxis 0 0 0 XYZ\ndof rx ry rz\n\
limits (0 0)(0 0)(inf inf)\nend\n\
begin\nid 3\nname shin\ndirection 0 1 0\nlength 4\naxis 0 0 0 XYZ\ndof rx\nlimits (0 0)\nend\n\
begin\nname foot\ndirection 0 0 1\nlength 1\naxis 0 7 0 XYZ\ndof rx rz\nlimits (5 0)(0 0)\n\
bodymass 0\ncofmass 5\nend\n\
begin\nname spine\ndirection 0 1 0\nlength 3\naxis 0 0 0 ZYX\ndof rz\nend\n\
:hierarchy\nbegin\nroot hip spine\nhip thigh\nthigh shin\nshin foot\nend\n";
    let limits = Limits::default();
    let skel = asf::parse_str(input, &limits).expect("accepted");
    assert_eq!(skel.joints.len(), 6);
    assert_eq!(skel.channel_count(), 3 + 3 + 1 + 2 + 1);
    let again = asf::parse_str(&asf::write(&skel).expect("writable"), &limits).expect("reparses");
    assert_eq!(again, skel);
}

/// Frame 3 directly after frame 1, behind a header line that is a bare `:`.
#[test]
fn amc_frame_number_out_of_sequence() {
    let input = ":\n1\nroot 2 4 2 7 6 9\nthigh 4 3 0\nshin 4\nfoot 8 5\nspine 5 1\n3\n";
    let r = amc::parse_str(input, &tiny(), 120.0, &Limits::default());
    assert!(is_parse_error(&r), "{r:?}");
}

/// A frame number beyond `u64`.
#[test]
fn amc_frame_number_too_large() {
    let r = amc::parse_str("44444444444444444444", &tiny(), 120.0, &Limits::default());
    assert!(is_parse_error(&r), "{r:?}");
}

/// Header lines full of control characters (NUL, CR inside a line, vertical
/// tabs) and an unrecognised `:\0DEG`: accepted as header text, no frames,
/// and kept verbatim through the writer.
#[test]
fn amc_control_characters_in_header_lines_survive_rewrite() {
    let input: &[u8] =
        b":\x05\x00\x00\x01\n\n:}\r:\n:\r:\x00DEG\x00::\n\x0b\x0b\r\x0b::\n\x0b\x0b:\x0b\x02\x0b:";
    let skel = tiny();
    let limits = Limits::default();
    let text = text::decode_utf8(input, Format::Amc).expect("UTF-8");
    let motion = amc::parse_str(text, &skel, 120.0, &limits).expect("accepted");
    assert_eq!(motion.frame_count(), 0);
    assert!(!motion.amc_header.is_empty());
    let out = amc::write(&skel, &motion).expect("writable");
    let again = amc::parse_str(&out, &skel, 120.0, &limits).expect("reparses");
    assert_eq!(again, motion);
}

/// An `OFFSET` value overflowing to infinity at the end of the input.
#[test]
fn bvh_offset_overflowing_to_infinity() {
    let r = bvh::parse_str("HIERARCHY\nROOT s\n{\tOFFSET 1e966\t", &Limits::default());
    assert!(is_parse_error(&r), "{r:?}");
}

/// A second `CHANNELS` keyword in a joint, cut off before its count.
#[test]
fn bvh_second_channels_keyword_at_end_of_input() {
    let input = "HIERARCHY\nROOT t\n{\tOFFSET 0 0 0\tCHANNELS 6 Xposition Yposition Zposition \
                 Xrotation Yrotation Zrotation\tJOINT p\t{\tOFFSET 0 7 0\tCHANNELS 6 Xposition \
                 Yposition Zposition Xrotation Yrotation Zrotation\tCHANNELS";
    let r = bvh::parse_str(input, &Limits::default());
    assert!(is_parse_error(&r), "{r:?}");
}

/// Bare CR line ends, tabs, `Frames:2` and `Frame Time:3` without blanks, a
/// one-line `End Site` and no final newline: accepted, and written back to
/// the same skeleton and motion.
#[test]
fn bvh_compact_layout_with_bare_cr_rewrites_to_itself() {
    let input = "HIERARCHY\nROOT\tt {\rOFFSET\t1\t2\t3\tCHANNELS 3 Xposition Yposition Zposition\r\
                 JOINT m\r{\tOFFSET 5 0 5\nCHANNELS 2 Zrotation Xrotation\tEnd Site { OFFSET 0 1 0 }\t}\n\
                 }\nMOTION\nFrames:2\nFrame Time:3\n0\t0\t0\t0\t0\n1 2 3 0 2";
    let limits = Limits::default();
    let parsed = bvh::parse_str(input, &limits).expect("accepted");
    assert_eq!(parsed.skeleton.joints.len(), 2);
    assert_eq!(parsed.motion.frame_count(), 2);
    assert_eq!(parsed.motion.frame_time, 3.0);
    assert_eq!(parsed.motion.frame(1), Some(&[1.0, 2.0, 3.0, 0.0, 2.0][..]));
    let out = bvh::write(&parsed.skeleton, &parsed.motion).expect("writable");
    let again = bvh::parse_str(&out, &limits).expect("reparses");
    assert_eq!(again.skeleton, parsed.skeleton);
    assert_eq!(again.motion, parsed.motion);
}
