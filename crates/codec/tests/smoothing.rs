//! The in-loop filter of rotation frames (`Settings::smoothing`): the
//! header says whether a container uses it, the guarantee holds on the
//! filtered frames, and it makes the decoded motion smoother at a small
//! cost, measured on shared clips. Data tests skip when the shared data is
//! absent.

mod common;

use common::{check_guarantee, cm_per_unit, data, db, Loaded};
use mocap_codec::{Decoder, Encoder, Search, Settings};
use mocap_io::smoothness::{measure, points_of_tracks, Smoothness};
use mocap_io::tracks::Tracks;

fn encode(c: &Loaded, s: &Settings) -> mocap_codec::Encoded {
    Encoder::new(Some(db()), s.clone())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .expect("encode")
}

#[test]
fn the_header_says_whether_frames_are_filtered() {
    // Flags at byte 5, bit 5.
    let c = common::tiny_amc();
    for (on, want) in [(true, 32), (false, 0)] {
        let s = Settings::default().with_smoothing(on);
        let enc = encode(&c, &s);
        assert_eq!(enc.bytes[5] & 32, want, "smoothing {on}");
        let d = Decoder::new(Some(db()))
            .decode(&enc.bytes, None)
            .expect("decode");
        assert_eq!(d.header.smoothing, on);
        assert_eq!(d.tracks, enc.decoded, "smoothing {on}");
    }
    // Nor with the paper's rule, which checks no bound.
    let paper = Settings::default().with_residual(mocap_codec::ResidualMode::Paper);
    assert_eq!(encode(&c, &paper).bytes[5] & 32, 0);
}

/// The same header fields and payload bytes: the stored container is of
/// format version 1, today's coder without cross-joint contexts writes
/// version 2 (a compact header).
fn assert_same_content(now: &[u8], old: &[u8], what: &str) {
    let limits = mocap_codec::Limits::default();
    let a = mocap_codec::container::read(now, None, &limits).expect("read new");
    let b = mocap_codec::container::read(old, None, &limits).expect("read old");
    assert_eq!((old[4], now[4]), (1, 2));
    assert_eq!(a.header, b.header, "{what}: header");
    assert!(a.payload == b.payload, "{what} changed its payload");
}

#[test]
fn containers_without_the_flag_decode_as_before() {
    // Written by the codec before the filter existed (fixtures/compat).
    let old = common::compat_fixture("02_02-v1-unfiltered.mcz");
    let c = common::bundled_02_02();
    // Its own tables only, as every container had then.
    let now = encode(
        &c,
        &common::earlier_defaults()
            .with_smoothing(false)
            .with_trained_tables(false)
            .with_joint_contexts(false)
            .with_search(Search::EARLIER),
    );
    assert_same_content(&now.bytes, &old, "the unfiltered coder");
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert!(!d.header.smoothing);
    assert_eq!(d.tracks, now.decoded);
    // The filtered container of the same clip differs and decodes to its own.
    let on = encode(&c, &Settings::default());
    assert_ne!(on.bytes, old);
}

#[test]
fn containers_without_blended_intra_seams_decode_as_before() {
    // Written at intra period 1 by the codec before intra seams were
    // blended (fixtures/compat).
    let old = common::compat_fixture("02_02-v1-intra1.mcz");
    let c = common::bundled_02_02();
    let s = common::earlier_defaults().with_intra_period(1);
    let now = encode(
        &c,
        &s.clone()
            .with_intra_blend(false)
            .with_trained_tables(false)
            .with_joint_contexts(false)
            .with_search(Search::EARLIER),
    );
    assert_same_content(&now.bytes, &old, "the unblended intra coder");
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert!(!d.header.intra_blend);
    assert_eq!(d.tracks, now.decoded);
    let blended = encode(&c, &s);
    assert_ne!(blended.bytes, old);
    let d = Decoder::new(Some(db()))
        .decode(&blended.bytes, None)
        .expect("decode");
    assert!(d.header.intra_blend);
    assert_eq!(d.tracks, blended.decoded);
}

/// Encodes `c` with `s`, checks that it decodes to what the encoder
/// reconstructed within the guarantee, and measures its smoothness against
/// `original`.
fn measured(c: &Loaded, original: &Tracks, s: &Settings) -> (mocap_codec::Encoded, Smoothness) {
    let enc = encode(c, s);
    let d = Decoder::new(Some(db()))
        .decode(&enc.bytes, None)
        .expect("decode");
    assert_eq!(d.tracks, enc.decoded, "{}: {s:?}", c.name);
    check_guarantee(&c.name, &c.skeleton, &c.motion, &d.motion, s);
    let cm = cm_per_unit(s, &c.skeleton);
    let po = points_of_tracks(&c.skeleton, original, cm).expect("points");
    let pd = points_of_tracks(&c.skeleton, &d.tracks, cm).expect("points");
    let m = measure(&po, &pd, s.segments.s_m).expect("smoothness");
    (enc, m)
}

/// [`measured`] with a setting on and off (`make(on)`), on a 60 fps clip
/// and a 120 fps one: per clip, its name and (on, off).
fn on_and_off(
    data: &std::path::Path,
    make: impl Fn(bool) -> Settings,
) -> Vec<(String, [(mocap_codec::Encoded, Smoothness); 2])> {
    [("61", "61_04"), ("91", "91_04")]
        .into_iter()
        .map(|(subject, name)| {
            let c = common::shared_amc(data, subject, name);
            let original = Tracks::from_motion(&c.skeleton, &c.motion).expect("tracks");
            let on = measured(&c, &original, &make(true));
            let off = measured(&c, &original, &make(false));
            (name.to_string(), [on, off])
        })
        .collect()
}

#[test]
fn filtered_clips_are_smoother_within_the_bound() {
    let Some(data) = data() else { return };
    // A 60 fps clip and a 120 fps one, the second of a subject the
    // database was not trained on.
    for (name, [(e_on, m_on), (e_off, m_off)]) in
        on_and_off(&data, |on| Settings::default().with_smoothing(on))
    {
        let (b_on, a_on, j_on) = (
            e_on.report.payload_bytes,
            m_on.accel.all.ratio(),
            m_on.jump.all.p99,
        );
        let (b_off, a_off, j_off) = (
            e_off.report.payload_bytes,
            m_off.accel.all.ratio(),
            m_off.jump.all.p99,
        );
        println!(
            "{name}: payload {b_on} / {b_off} B, accel p99 ratio {a_on:.3} / {a_off:.3}, \
             jump p99 {j_on:.3} / {j_off:.3} cm (filtered / not)"
        );
        assert!(a_on < 0.8 * a_off, "{name}: accel {a_on} against {a_off}");
        assert!(j_on < j_off, "{name}: jump {j_on} against {j_off}");
        assert!(
            (b_on as f64) < 1.03 * b_off as f64,
            "{name}: {b_on} B against {b_off} B"
        );
    }
}

#[test]
fn blended_intra_seams_are_smoother_within_the_bound() {
    let Some(data) = data() else { return };
    // Intra period 1 (every segment intra, as streams are), unfiltered (as
    // streams are).
    for (name, [(e_on, m_on), (e_off, m_off)]) in on_and_off(&data, |on| {
        Settings::default()
            .with_intra_period(1)
            .with_smoothing(false)
            .with_intra_blend(on)
    }) {
        assert_eq!(e_on.bytes[5] & 64, 64, "{name}: the header says so");
        assert_eq!(e_off.bytes[5] & 64, 0, "{name}: the header says so");
        let (b_on, a_on, s_on) = (
            e_on.report.payload_bytes,
            m_on.accel.all.ratio(),
            m_on.seam_inside_ratio(),
        );
        let (b_off, a_off, s_off) = (
            e_off.report.payload_bytes,
            m_off.accel.all.ratio(),
            m_off.seam_inside_ratio(),
        );
        println!(
            "{name}: payload {b_on} / {b_off} B, accel p99 ratio {a_on:.3} / {a_off:.3}, \
             seam/inside {s_on:.2} / {s_off:.2} (intra seams blended / not)"
        );
        assert!(a_on < 0.8 * a_off, "{name}: accel {a_on} against {a_off}");
        assert!(
            s_on < 0.5 * s_off,
            "{name}: seam/inside {s_on} against {s_off}"
        );
        assert!(
            (b_on as f64) < 1.01 * b_off as f64,
            "{name}: {b_on} B against {b_off} B"
        );
    }
}

#[test]
fn parent_compensation_keeps_the_bound_and_smooths() {
    // The bundled clip (02_02, 120 fps) always; a 60 fps clip and a 120 fps
    // one of a subject outside the database's training set when present.
    let mut clips = vec![("02_02".to_string(), common::bundled_02_02())];
    if let Some(data) = data() {
        for (subject, name) in [("61", "61_04"), ("91", "91_04")] {
            clips.push((name.to_string(), common::shared_amc(&data, subject, name)));
        }
    }
    for (name, c) in clips {
        let original = Tracks::from_motion(&c.skeleton, &c.motion).expect("tracks");
        let (e_on, m_on) = measured(&c, &original, &Settings::default().with_compensation(0.5));
        let (e_off, m_off) = measured(&c, &original, &Settings::default());
        let (a_on, a_off) = (m_on.accel.all.ratio(), m_off.accel.all.ratio());
        let (j_on, j_off) = (m_on.jump.all.p99, m_off.jump.all.p99);
        let (b_on, b_off) = (e_on.report.payload_bytes, e_off.report.payload_bytes);
        println!(
            "{name}: payload {b_on} / {b_off} B, accel p99 ratio {a_on:.3} / {a_off:.3}, \
             jump p99 {j_on:.3} / {j_off:.3} cm (compensated / not)"
        );
        // Measured: accel 0.95 / 2.14, 1.06 / 1.20 and 1.06 / 1.13; jump
        // 0.53 / 1.10, 0.65 / 1.28 and 0.56 / 0.84 cm.
        assert!(a_on < 0.96 * a_off, "{name}: accel {a_on} against {a_off}");
        assert!(j_on < 0.8 * j_off, "{name}: jump {j_on} against {j_off}");
        // It buys that with bytes (1.5 times the payload).
        assert!(b_on > b_off, "{name}: {b_on} B against {b_off} B");
        assert!(
            (b_on as f64) < 2.0 * b_off as f64,
            "{name}: {b_on} B against {b_off} B"
        );
    }
}
