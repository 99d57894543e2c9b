//! Container robustness: truncations, bit flips, mutations behind a
//! recomputed CRC, arbitrary bytes, and the caller-side errors (wrong or
//! missing database, missing skeleton, limits). Runs on the bundled fixtures
//! and, when present, on a shared clip.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use common::{db, Loaded};
use mocap_codec::container::{MAGIC, VERSION};
use mocap_codec::primitives::{Database, TrainConfig};
use mocap_codec::{
    train_database, Decoded, Decoder, Encoder, Error, Limits, Settings, TrainingClip,
};
use mocap_io::Skeleton;
use proptest::prelude::*;

fn encode(c: &Loaded, db: Option<&Database>, s: Settings) -> Vec<u8> {
    Encoder::new(db, s)
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
        .bytes
}

/// Decodes, turning a panic into a test failure that names the input.
fn decode(
    what: &str,
    dec: &Decoder<'_>,
    bytes: &[u8],
    skel: Option<&Skeleton>,
) -> Result<Decoded, Error> {
    catch_unwind(AssertUnwindSafe(|| dec.decode(bytes, skel)))
        .unwrap_or_else(|_| panic!("decoder panicked on {what} ({} bytes)", bytes.len()))
}

/// Replaces the trailing CRC32 with the CRC of everything before it.
fn re_crc(bytes: &mut [u8]) {
    let n = bytes.len();
    let crc = crc32fast::hash(&bytes[..n - 4]);
    bytes[n - 4..].copy_from_slice(&crc.to_le_bytes());
}

/// A decode that succeeded must still be self-consistent.
fn check_consistent(what: &str, d: &Decoded) {
    assert_eq!(d.tracks.frames, d.header.frames, "{what}");
    assert_eq!(d.motion.frame_count(), d.header.frames, "{what}");
    d.tracks
        .check_fits(&d.skeleton)
        .unwrap_or_else(|e| panic!("{what}: decoded tracks do not fit: {e}"));
    d.motion
        .check_fits(&d.skeleton)
        .unwrap_or_else(|e| panic!("{what}: decoded motion does not fit: {e}"));
}

/// Streams to attack: (name, bytes, database used).
fn fixture_streams() -> Vec<(String, Vec<u8>, Option<&'static Database>)> {
    let a = common::tiny_amc();
    let b = common::tiny_bvh();
    vec![
        (
            "tiny.amc".into(),
            encode(&a, None, Settings::default()),
            None,
        ),
        (
            "tiny.amc with default db".into(),
            encode(&a, Some(db()), Settings::default()),
            Some(db()),
        ),
        (
            "tiny.bvh".into(),
            encode(&b, None, Settings::default()),
            None,
        ),
    ]
}

/// A shared clip's stream, trimmed to keep the exhaustive loops cheap.
fn shared_stream() -> Option<(String, Vec<u8>, Option<&'static Database>)> {
    let data = common::data()?;
    let mut c = common::shared_amc(&data, "02", "02_02");
    c.motion.values.truncate(c.motion.channels * 150);
    Some((
        "02_02 (150 frames)".into(),
        encode(&c, Some(db()), Settings::default()),
        Some(db()),
    ))
}

/// Every index for short streams; for long ones the first and last 256 and
/// an even sample of about `n` in between.
fn sample_positions(len: usize, n: usize) -> Vec<usize> {
    if len <= 512 + n {
        return (0..len).collect();
    }
    let mut v: Vec<usize> = (0..256).chain(len - 256..len).collect();
    let step = (len - 512) / n;
    v.extend((0..n).map(|i| 256 + i * step));
    v.sort_unstable();
    v.dedup();
    v
}

#[test]
fn fixture_streams_decode() {
    // The attacked streams are valid to begin with.
    for (name, bytes, db) in fixture_streams().into_iter().chain(shared_stream()) {
        let d = decode(&name, &Decoder::new(db), &bytes, None).expect("valid stream decodes");
        check_consistent(&name, &d);
    }
}

#[test]
fn seam_blend_in_the_header() {
    // Flags at byte 5; with the defaults (no intra period) the seam blend
    // varint follows t_l, t_u_ratio, t_pos, s_m and s_min: the first byte
    // after the flags where the two containers differ.
    let a = common::tiny_amc();
    let dec = Decoder::new(None);
    let off = encode(
        &a,
        None,
        Settings {
            seam_blend: 0,
            ..Settings::default()
        },
    );
    assert_eq!(off[5] & 16, 0, "no blend, no flag: containers as before");
    let on = encode(&a, None, Settings::default());
    assert_eq!(on[5] & 16, 16);
    let at = (6..on.len().min(off.len()))
        .find(|&i| on[i] != off[i])
        .expect("the containers differ after the flags");
    assert_eq!(usize::from(on[at]), Settings::default().seam_blend);
    for (what, bytes, want) in [
        ("off", &off, 0),
        ("on", &on, Settings::default().seam_blend),
    ] {
        let d = decode(what, &dec, bytes, None).expect("valid stream decodes");
        assert_eq!(d.header.seam_blend, want, "{what}");
    }
    let mut zero = on.clone();
    zero[at] = 0;
    re_crc(&mut zero);
    let r = decode("blend flag with 0 frames", &dec, &zero, None);
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
    // Intra seams blended (bit 6) only with an intra period and a blend.
    let intra = encode(&a, None, Settings::default().with_intra_period(1));
    assert_eq!(intra[5] & (64 | 16 | 8), 64 | 16 | 8);
    let plain = encode(
        &a,
        None,
        Settings::default()
            .with_intra_period(1)
            .with_intra_blend(false),
    );
    assert_eq!(
        plain[5] & (64 | 16),
        0,
        "intra period 1 unblended: as before"
    );
    let mut stray = on.clone();
    stray[5] |= 64;
    re_crc(&mut stray);
    let r = decode(
        "intra blend flag without an intra period",
        &dec,
        &stray,
        None,
    );
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
    // The payload-models flag without its field reads the next field as
    // one: an error, not a panic.
    let own = encode(&a, None, Settings::default().with_trained_tables(false));
    assert_eq!(own[5] & 128, 0);
    let mut stray = own.clone();
    stray[5] |= 128;
    re_crc(&mut stray);
    assert!(decode("payload models flag without the field", &dec, &stray, None).is_err());
}

#[test]
fn payload_models_in_the_header() {
    // Flag bit 7, then a tag byte after the database's: bit 0 pooled, the
    // rest 0 (fingerprint follows), 1 (the first built-in models) or 2
    // (today's).
    let a = common::tiny_amc();
    let dec = Decoder::new(None);
    let mut seen = Vec::new();
    for on in [false, true] {
        let bytes = encode(&a, None, Settings::default().with_trained_tables(on));
        let p = mocap_codec::container::read(&bytes, None, &mocap_codec::Limits::default())
            .expect("read");
        assert_eq!(bytes[5] & 128 != 0, p.header.payload_models.is_some());
        if let Some(m) = p.header.payload_models {
            assert_eq!(
                m.fingerprint,
                mocap_codec::container::BUILTIN_PAYLOAD_MODELS
            );
            seen.push(m.pooled);
        }
        decode("payload models", &dec, &bytes, None).expect("decodes");
    }
    assert!(
        !seen.is_empty(),
        "the trained models code the tiny clip smaller"
    );
    let bytes = encode(&a, None, Settings::default());
    // The same header up to the tag, which the other container lacks.
    let own = encode(&a, None, Settings::default().with_trained_tables(false));
    let at = (6..bytes.len())
        .find(|&i| bytes[i] != own[i])
        .expect("the containers differ");
    assert_eq!(bytes[at] >> 1, 4, "the built-in models' tag");
    for (tag, want_unsupported) in [(0xfeu8, false), (0u8, true)] {
        let mut b = bytes.clone();
        b[at] = tag;
        if tag == 0 {
            // A fingerprint no build has.
            for x in 0..8 {
                b.insert(at + 1, 0x5a ^ x);
            }
        }
        re_crc(&mut b);
        let r = decode("payload models tag", &dec, &b, None);
        if want_unsupported {
            assert!(matches!(r, Err(Error::Unsupported(_))), "{r:?}");
        } else {
            assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
        }
    }
}

#[test]
fn every_truncation_is_an_error() {
    for (name, bytes, db) in fixture_streams() {
        let dec = Decoder::new(db);
        for len in 0..bytes.len() {
            let what = format!("{name} truncated to {len}");
            assert!(
                decode(&what, &dec, &bytes[..len], None).is_err(),
                "{what}: decoded"
            );
        }
    }
    if let Some((name, bytes, db)) = shared_stream() {
        let dec = Decoder::new(db);
        for len in sample_positions(bytes.len(), 256) {
            let what = format!("{name} truncated to {len}");
            assert!(
                decode(&what, &dec, &bytes[..len], None).is_err(),
                "{what}: decoded"
            );
        }
    }
}

#[test]
fn appended_bytes_are_an_error() {
    for (name, bytes, db) in fixture_streams() {
        let dec = Decoder::new(db);
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(
            decode(&name, &dec, &longer, None).is_err(),
            "{name} + 1 byte"
        );
        // Even with the CRC recomputed, bytes after the payload are rejected.
        re_crc(&mut longer);
        assert!(
            matches!(
                decode(&name, &dec, &longer, None),
                Err(Error::Malformed { .. } | Error::Truncated(_))
            ),
            "{name} + 1 byte, CRC fixed"
        );
    }
}

#[test]
fn every_single_bit_flip_is_an_error() {
    let mut streams = fixture_streams();
    streams.extend(shared_stream());
    for (name, bytes, db) in streams {
        let dec = Decoder::new(db);
        for i in sample_positions(bytes.len(), 512) {
            for bit in 0..8 {
                let mut m = bytes.clone();
                m[i] ^= 1 << bit;
                let what = format!("{name} with bit {bit} of byte {i} flipped");
                let r = decode(&what, &dec, &m, None);
                // The magic and version are checked before the CRC; every
                // later byte, the CRC itself included, is covered by it.
                match i {
                    0..=3 => assert!(matches!(r, Err(Error::Malformed { .. })), "{what}: {r:?}"),
                    // Another version this build reads meets the CRC.
                    4 if (1..=mocap_codec::container::VERSION).contains(&m[4]) => {
                        assert!(matches!(r, Err(Error::Checksum { .. })), "{what}: {r:?}")
                    }
                    4 => assert!(matches!(r, Err(Error::Unsupported(_))), "{what}: {r:?}"),
                    _ => assert!(matches!(r, Err(Error::Checksum { .. })), "{what}: {r:?}"),
                }
            }
        }
    }
}

#[test]
fn mutations_behind_a_valid_crc_never_panic() {
    let mut streams = fixture_streams();
    streams.extend(shared_stream());
    for (name, bytes, db) in streams {
        let dec = Decoder::new(db);
        let body = bytes.len() - 4;
        let (mut ok, mut err) = (0usize, 0usize);
        for i in sample_positions(body, 384) {
            if i < MAGIC.len() + 1 {
                continue; // magic and version: covered above
            }
            let values = [bytes[i] ^ 0x01, bytes[i] ^ 0x80, bytes[i] ^ 0xff, 0, 0x7f];
            for v in values {
                let mut m = bytes.clone();
                m[i] = v;
                re_crc(&mut m);
                let what = format!("{name} with byte {i} set to {v:#04x}, CRC fixed");
                match decode(&what, &dec, &m, None) {
                    Ok(d) => {
                        check_consistent(&what, &d);
                        ok += 1;
                    }
                    Err(_) => err += 1,
                }
            }
        }
        println!("{name}: re-CRC'd mutations: {ok} decoded, {err} rejected");
        assert!(err > 0, "{name}: no mutation was rejected");
    }
}

#[test]
fn database_mismatch() {
    let c = common::tiny_amc();
    let with_db = encode(&c, Some(db()), Settings::default());
    // Another database: trained on the fixture itself.
    let other = train_database(
        &[TrainingClip {
            name: "tiny",
            skeleton: &c.skeleton,
            motion: &c.motion,
        }],
        &Settings::default(),
        &TrainConfig::default(),
    )
    .expect("train on the fixture");
    assert_ne!(other.fingerprint(), db().fingerprint());
    match Decoder::new(Some(&other)).decode(&with_db, None) {
        Err(Error::DatabaseMismatch { expected, .. }) => assert_eq!(expected, db().fingerprint()),
        r => panic!("other database: {r:?}"),
    }
    match Decoder::new(None).decode(&with_db, None) {
        Err(Error::DatabaseMismatch { expected, found }) => {
            assert_eq!(expected, db().fingerprint());
            assert_eq!(found, "none");
        }
        r => panic!("no database: {r:?}"),
    }
    Decoder::new(Some(db()))
        .decode(&with_db, None)
        .expect("right database");
    // A stream coded without a database decodes whatever database is given.
    let without = encode(&c, None, Settings::default());
    for d in [None, Some(db()), Some(&other)] {
        Decoder::new(d)
            .decode(&without, None)
            .expect("no database needed");
    }
    // On a shared clip, where the database is really used.
    if let Some(data) = common::data() {
        let mut c = common::shared_amc(&data, "61", "61_04");
        c.motion.values.truncate(c.motion.channels * 200);
        let enc = Encoder::new(Some(db()), Settings::default())
            .expect("settings")
            .encode(&c.skeleton, &c.motion)
            .expect("encode");
        let used: usize = enc.report.joints.iter().map(|j| j.primitive_segments).sum();
        println!("61_04 (200 frames): {used} primitive segments");
        assert!(matches!(
            Decoder::new(Some(&other)).decode(&enc.bytes, None),
            Err(Error::DatabaseMismatch { .. })
        ));
        assert!(matches!(
            Decoder::new(None).decode(&enc.bytes, None),
            Err(Error::DatabaseMismatch { .. })
        ));
        let d = Decoder::new(Some(db()))
            .decode(&enc.bytes, None)
            .expect("right database");
        assert_eq!(d.tracks, enc.decoded);
    }
}

#[test]
fn skeleton_not_embedded() {
    for c in [common::tiny_amc(), common::tiny_bvh()] {
        let s = Settings::default().with_embedded_skeleton(false);
        let enc = Encoder::new(None, s)
            .expect("settings")
            .encode(&c.skeleton, &c.motion)
            .expect("encode");
        let embedded = encode(&c, None, Settings::default());
        assert!(
            enc.bytes.len() < embedded.len(),
            "{}: a fingerprint should be smaller than the skeleton",
            c.name
        );
        assert_eq!(enc.report.skeleton_bytes, 0, "{}", c.name);
        let dec = Decoder::new(None);
        assert!(
            matches!(
                dec.decode(&enc.bytes, None),
                Err(Error::SkeletonRequired(_))
            ),
            "{}: no skeleton",
            c.name
        );
        // A renamed joint changes the canonical text (an ASF offset would
        // not: it is derived from the parent bone, which the text carries).
        let mut wrong = c.skeleton.clone();
        wrong.joints[1].name.push_str("_x");
        assert!(
            matches!(
                dec.decode(&enc.bytes, Some(&wrong)),
                Err(Error::SkeletonRequired(_))
            ),
            "{}: wrong skeleton",
            c.name
        );
        let d = dec
            .decode(&enc.bytes, Some(&c.skeleton))
            .expect("right skeleton");
        assert_eq!(d.skeleton, c.skeleton, "{}", c.name);
        assert_eq!(d.tracks, enc.decoded, "{}", c.name);
        assert!(!d.header.skeleton_embedded);
        // An embedded skeleton wins over a supplied one.
        let d = dec
            .decode(&embedded, Some(&wrong))
            .expect("embedded stream");
        assert_eq!(d.skeleton, c.skeleton, "{}", c.name);
    }
}

#[test]
fn limits_are_enforced() {
    let c = common::tiny_amc(); // 3 frames, 14 channels, S_M 64
    let bytes = encode(&c, None, Settings::default());
    let lim = |f: fn(&mut Limits)| {
        let mut l = Limits::default();
        f(&mut l);
        Decoder::new(None).with_limits(l).decode(&bytes, None)
    };
    let exceeded = |r: Result<Decoded, Error>, want: &str| match r {
        Err(Error::LimitExceeded { what, .. }) => assert!(what.contains(want), "{what}"),
        r => panic!("expected a {want} limit error, got {r:?}"),
    };
    exceeded(lim(|l| l.max_frames = 2), "frames");
    exceeded(lim(|l| l.max_values = 3 * 14 - 1), "channels");
    exceeded(lim(|l| l.max_stream_bytes = 16), "stream");
    exceeded(lim(|l| l.max_segment = 16), "s_m");
    exceeded(lim(|l| l.max_skeleton_bytes = 8), "skeleton");
    assert!(lim(|l| l.max_joints = 2).is_err(), "6 joints, limit 2");
    // At the limits exactly, it decodes.
    lim(|l| {
        l.max_frames = 3;
        l.max_values = 3 * 14;
        l.max_segment = mocap_codec::DEFAULT_S_M;
    })
    .expect("limits just met");
}

/// Tight limits for the property tests: hostile headers cannot make the
/// decoder reserve much.
fn tight() -> Limits {
    Limits {
        max_frames: 100_000,
        max_values: 1_000_000,
        ..Limits::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = Decoder::new(None).decode(&bytes, None);
        let _ = Decoder::new(Some(db())).decode(&bytes, None);
    }

    #[test]
    fn framed_bytes_never_panic(
        flags in 0u8..4,
        body in proptest::collection::vec(any::<u8>(), 0..600),
    ) {
        let mut m = MAGIC.to_vec();
        m.push(VERSION);
        m.push(flags);
        m.extend_from_slice(&body);
        m.extend_from_slice(&[0; 4]);
        re_crc(&mut m);
        let tiny = common::tiny_amc().skeleton;
        for skel in [None, Some(&tiny)] {
            if let Ok(d) = Decoder::new(Some(db())).with_limits(tight()).decode(&m, skel) {
                check_consistent("framed bytes", &d);
            }
        }
    }

    #[test]
    fn edited_streams_never_panic(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let (name, mut m, db) = fixture_streams().swap_remove(which);
        let body = m.len() - 4;
        for (at, v) in edits {
            // Keep magic and version so the edit reaches the inner decoders.
            let i = 5 + at.index(body - 5);
            m[i] = v;
        }
        re_crc(&mut m);
        if let Ok(d) = Decoder::new(db).with_limits(tight()).decode(&m, None) {
            check_consistent(&name, &d);
        }
    }
}
