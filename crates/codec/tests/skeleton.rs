//! The compact skeleton form: exact round trips and sizes on the bundled
//! fixtures and, when present, every shared CMU ASF and shared BVH file; and
//! robustness of its decoder against truncations and bit flips.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use mocap_codec::container::{fnv1a, skeleton_text};
use mocap_codec::skeleton::{cmu_template, decode, encode};
use mocap_codec::Limits;
use mocap_io::Skeleton;

/// Bytes the text form takes in a container (raw length and deflated text).
fn text_bytes(s: &Skeleton) -> usize {
    let (_, text) = skeleton_text(s).expect("text");
    let z = miniz_oxide::deflate::compress_to_vec(text.as_bytes(), 10);
    let varint = |n: usize| (usize::BITS - n.max(1).leading_zeros()).div_ceil(7) as usize;
    varint(text.len()) + varint(z.len()) + z.len()
}

/// Encodes, checks the exact round trip and the fingerprint; returns the
/// compact size.
fn round_trip(name: &str, s: &Skeleton) -> usize {
    let (kind, bytes) = encode(s).unwrap_or_else(|| panic!("{name}: no compact form"));
    let (back, fp) = decode(kind, &bytes, &Limits::default()).expect("decode");
    assert_eq!(&back, s, "{name}");
    let (_, text) = skeleton_text(s).unwrap();
    assert_eq!(fp, fnv1a(text.as_bytes()), "{name}: fingerprint");
    // Every bit of every number survives a write and re-read as text.
    let (_, back_text) = skeleton_text(&back).unwrap();
    assert_eq!(back_text, text, "{name}: text");
    bytes.len()
}

#[test]
fn fixtures_round_trip_smaller() {
    for c in [common::tiny_amc(), common::tiny_bvh()] {
        let n = round_trip(&c.name, &c.skeleton);
        assert!(n < text_bytes(&c.skeleton), "{}: {n} B", c.name);
    }
}

#[test]
fn template_round_trips() {
    let (t, _) = cmu_template().expect("template");
    let n = round_trip("template", t);
    assert!(n < 40, "{n} B");
}

#[test]
fn shared_skeletons_round_trip_small() {
    let Some(data) = common::data() else { return };
    let mut asfs: Vec<_> = std::fs::read_dir(data.join("cmu/asf-amc"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    asfs.sort();
    for dir in asfs {
        let Some(subject) = dir.file_name().and_then(|s| s.to_str()) else {
            continue;
        };
        let path = dir.join(format!("{subject}.asf"));
        let Ok(s) = mocap_io::asf::read(&path, &mocap_io::Limits::default()) else {
            continue;
        };
        let (n, t) = (round_trip(subject, &s), text_bytes(&s));
        println!("ASF {subject}: text {t} B, compact {n} B");
        assert!(n <= 400, "{subject}: {n} B");
    }
    for rel in common::all_shared_bvh(&data) {
        let c = common::shared_bvh(&data, &rel);
        let (n, t) = (round_trip(&rel, &c.skeleton), text_bytes(&c.skeleton));
        println!("BVH {rel}: text {t} B, compact {n} B");
        assert!(n < t, "{rel}: compact {n} B, text {t} B");
        // The CMU conversions' own rigs (31 joints, MotionBuilder names).
        if rel.starts_with("cmu/bvh/cgspeed-max/") || rel.starts_with("cmu/bvh/cgspeed-mb/") {
            assert!(n <= 400, "{rel}: {n} B");
        }
    }
}

/// Decoding a damaged compact skeleton returns (any) error or a skeleton,
/// never panics.
fn must_not_panic(what: &str, kind: u8, bytes: &[u8]) {
    let limits = Limits {
        max_skeleton_bytes: 1 << 16,
        max_joints: 256,
        ..Limits::default()
    };
    catch_unwind(AssertUnwindSafe(|| {
        let _ = decode(kind, bytes, &limits);
    }))
    .unwrap_or_else(|_| panic!("compact skeleton decoder panicked on {what}"));
}

#[test]
fn damaged_compact_skeletons_never_panic() {
    let mut skels = vec![common::tiny_amc().skeleton, common::tiny_bvh().skeleton];
    skels.push(cmu_template().expect("template").0.clone());
    for s in &skels {
        let (kind, bytes) = encode(s).expect("compact");
        for k in 0..=4 {
            must_not_panic("another kind", k, &bytes);
        }
        for n in 0..bytes.len() {
            must_not_panic("a truncation", kind, &bytes[..n]);
            assert!(decode(kind, &bytes[..n], &Limits::default()).is_err());
        }
        for i in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[i / 8] ^= 1 << (i % 8);
            must_not_panic("a bit flip", kind, &b);
        }
        // The stored (not deflated) body, damaged where its fields are.
        let stored = stored_form(&bytes);
        for n in 0..stored.len() {
            must_not_panic("a stored truncation", kind, &stored[..n]);
        }
        for i in 0..stored.len() * 8 {
            let mut b = stored.clone();
            b[i / 8] ^= 1 << (i % 8);
            must_not_panic("a stored bit flip", kind, &b);
        }
    }
}

/// The same compact skeleton with its body stored rather than deflated.
fn stored_form(bytes: &[u8]) -> Vec<u8> {
    if bytes[0] == 0 {
        return bytes.to_vec();
    }
    let varint = |pos: &mut usize| {
        let mut v = 0usize;
        let mut shift = 0;
        loop {
            let b = bytes[*pos];
            *pos += 1;
            v |= usize::from(b & 0x7f) << shift;
            shift += 7;
            if b & 0x80 == 0 {
                return v;
            }
        }
    };
    let mut pos = 1;
    varint(&mut pos);
    if bytes[0] == 2 {
        let mut out = vec![0u8];
        out.extend(miniz_oxide::inflate::decompress_to_vec(&bytes[pos..]).expect("inflate"));
        return out;
    }
    let zlen = varint(&mut pos);
    let head = miniz_oxide::inflate::decompress_to_vec(&bytes[pos..pos + zlen]).expect("inflate");
    let mut out = vec![0u8];
    out.extend_from_slice(&head);
    out.extend_from_slice(&bytes[pos + zlen..]);
    out
}

#[test]
fn hostile_counts_are_bounded() {
    // A stored BVH body claiming the most joints it may, with nothing behind.
    let limits = Limits::default();
    let mut b = vec![0u8, 2, 0x80, 0x01, 0, 0];
    assert!(decode(3, &b, &limits).is_err());
    // A reference fingerprint no template has.
    b = vec![0u8, 9, 1, 2, 3, 4, 5, 6, 7, 8, 0, 0, 0];
    assert!(matches!(
        decode(2, &b, &limits),
        Err(mocap_codec::Error::Unsupported(_))
    ));
}

/// A container of today's form rewritten with the skeleton as deflated text
/// (the form containers had before the compact one) decodes to the same
/// skeleton, header and motion.
#[test]
fn text_form_containers_still_read() {
    use mocap_codec::{Decoder, Encoder, Settings};
    for c in [common::tiny_amc(), common::tiny_bvh()] {
        let enc = Encoder::new(None, Settings::default())
            .expect("settings")
            .encode(&c.skeleton, &c.motion)
            .expect("encode");
        let (kind, compact) = encode(&c.skeleton).expect("compact");
        // Kind, length prefix and compact bytes, as the container holds them.
        let mut compact_part = vec![kind];
        let mut len = compact.len();
        while len >= 0x80 {
            compact_part.push(len as u8 | 0x80);
            len >>= 7;
        }
        compact_part.push(len as u8);
        compact_part.extend_from_slice(&compact);
        let at = enc
            .bytes
            .windows(compact_part.len())
            .position(|w| w == compact_part)
            .expect("compact skeleton in the container");
        let (text_kind, text) = skeleton_text(&c.skeleton).unwrap();
        let z = miniz_oxide::deflate::compress_to_vec(text.as_bytes(), 10);
        let mut text_part = vec![text_kind];
        for n in [text.len(), z.len()] {
            let mut n = n;
            while n >= 0x80 {
                text_part.push(n as u8 | 0x80);
                n >>= 7;
            }
            text_part.push(n as u8);
        }
        text_part.extend_from_slice(&z);
        let mut old = enc.bytes[..at].to_vec();
        old.extend_from_slice(&text_part);
        old.extend_from_slice(&enc.bytes[at + compact_part.len()..]);
        let n = old.len();
        let crc = crc32fast::hash(&old[..n - 4]);
        old[n - 4..].copy_from_slice(&crc.to_le_bytes());
        let dec = Decoder::new(None);
        let new = dec.decode(&enc.bytes, None).expect("new form");
        let back = dec.decode(&old, None).expect("text form");
        assert_eq!(back.skeleton, new.skeleton, "{}", c.name);
        assert_eq!(back.motion, new.motion, "{}", c.name);
        assert_eq!(
            back.header.skeleton_fingerprint, new.header.skeleton_fingerprint,
            "{}",
            c.name
        );
        assert!(back.header.skeleton_bytes > new.header.skeleton_bytes);
    }
}

/// A container whose BVH skeleton is in the compact form before zero tags
/// and mirrored names (kind 3; fixtures/compat) decodes to the skeleton and
/// motion it did, and today's container of the clip is smaller.
#[test]
fn kind_3_bvh_skeletons_still_read() {
    use mocap_codec::{Decoder, Encoder, Settings};
    let old = common::compat_fixture("tiny-bvh-kind3.mcz");
    let c = common::tiny_bvh();
    let now = Encoder::new(Some(common::db()), Settings::default())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .expect("encode");
    let dec = Decoder::new(Some(common::db()));
    let (a, b) = (
        dec.decode(&old, None)
            .expect("decode the earlier container"),
        dec.decode(&now.bytes, None).expect("decode"),
    );
    assert_eq!(a.skeleton, c.skeleton);
    assert_eq!(a.tracks, b.tracks);
    assert_eq!(a.motion.channels, b.motion.channels);
    assert!(
        now.bytes.len() < old.len(),
        "{} vs {}",
        now.bytes.len(),
        old.len()
    );
}
