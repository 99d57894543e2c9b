//! Database file format: round trip, size, fingerprint, and rejection of bad input.

mod common;

use std::collections::BTreeSet;

use common::Rng;
use glam::DQuat;
use mocap_primitives::format::{fingerprint, FORMAT_VERSION, HEADER_LEN, MAGIC};
use mocap_primitives::{
    train, Database, Error, JointParts, JointSpec, Limits, TrainConfig, TrainParams, TrainingSet,
};
use proptest::prelude::*;
use serde::Serialize;

fn params(frames: usize, clips: &[&str]) -> TrainParams {
    TrainParams {
        frames,
        k_min: 5,
        k_max: 25,
        err_threshold: 0.01,
        seed: 7,
        max_iterations: 50,
        min_segments: 1,
        clip_names: clips.iter().map(|s| s.to_string()).collect(),
    }
}

/// `joints` joints (the last one without DOFs) with `k` random primitives of `frames`.
fn synthetic_db(seed: u64, joints: usize, k: usize, frames: usize) -> Database {
    let mut rng = Rng(seed);
    let parts = (0..joints)
        .map(|j| {
            if j + 1 == joints {
                return JointParts {
                    spec: JointSpec::new(format!("end{j}"), 0),
                    primitives: vec![],
                    usage: vec![],
                    training_error: None,
                };
            }
            JointParts {
                spec: JointSpec::new(format!("joint{j:02}"), 3),
                primitives: (0..k).map(|_| rng.smooth_segment(frames)).collect(),
                usage: (0..k).map(|_| 1 + rng.below(300) as u32).collect(),
                training_error: Some(0.004),
            }
        })
        .collect();
    Database::from_parts(params(frames, &["61_04", "94_01", "02_02"]), parts).unwrap()
}

fn small_db() -> Database {
    synthetic_db(1, 3, 3, 4)
}

/// Frames `body` with a correct header and fingerprint.
fn framed(body: &[u8]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&fingerprint(FORMAT_VERSION, body).to_le_bytes());
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(body);
    out
}

fn body_of(bytes: &[u8]) -> &[u8] {
    &bytes[HEADER_LEN..]
}

fn parse(bytes: &[u8]) -> Result<Database, Error> {
    Database::from_bytes(bytes, &Limits::default())
}

// Mirrors of the body's layout (postcard ignores field names), for forging input.
#[derive(Serialize, Clone)]
struct Hdr {
    frames: u32,
    k_min: u32,
    k_max: u32,
    err: f64,
    seed: u64,
    iters: u32,
    min_seg: u32,
    clips: u32,
    joints: u32,
}

#[derive(Serialize)]
struct Jh<'a> {
    name: &'a str,
    dof: u8,
    count: u32,
    err: Option<f64>,
}

fn hdr(frames: u32, clips: u32, joints: u32) -> Hdr {
    Hdr {
        frames,
        k_min: 5,
        k_max: 25,
        err: 0.01,
        seed: 0,
        iters: 50,
        min_seg: 1,
        clips,
        joints,
    }
}

fn enc<T: Serialize + ?Sized>(out: &mut Vec<u8>, v: &T) {
    out.extend(postcard::to_allocvec(v).unwrap());
}

/// One joint with `count` identity primitives of `frames`, usage 1 each.
fn joint_bytes(out: &mut Vec<u8>, name: &str, frames: u32, count: u32, quat: [f32; 4]) {
    enc(
        out,
        &Jh {
            name,
            dof: 3,
            count,
            err: (count > 0).then_some(0.0),
        },
    );
    for _ in 0..count * frames {
        enc(out, &quat);
    }
    for _ in 0..count {
        enc(out, &1u32);
    }
}

#[test]
fn round_trip_is_bit_exact() {
    let mut rng = Rng(3);
    let mut set = TrainingSet::new(
        vec![
            JointSpec::new("root", 3),
            JointSpec::new("lhand", 2),
            JointSpec::new("toe", 0),
        ],
        16,
    )
    .unwrap();
    set.add_clip("61_04").unwrap();
    for j in 0..2 {
        for _ in 0..70 {
            set.add_segment(j, &rng.smooth_segment(16)).unwrap();
        }
    }
    for db in [
        train(&set, &TrainConfig::default()).unwrap(),
        small_db(),
        synthetic_db(2, 1, 0, 1),
    ] {
        let bytes = db.to_bytes();
        assert_eq!(bytes.len(), db.encoded_len());
        let back = parse(&bytes).unwrap();
        assert_eq!(back, db);
        assert_eq!(back.fingerprint(), db.fingerprint());
        assert_eq!(back.to_bytes(), bytes);
        // Primitive values survive exactly.
        for (a, b) in db.joints().iter().zip(back.joints()) {
            for (p, q) in a.primitives().zip(b.primitives()) {
                for (x, y) in p.iter().zip(q) {
                    assert_eq!(
                        x.to_array().map(f64::to_bits),
                        y.to_array().map(f64::to_bits)
                    );
                }
            }
        }
    }
}

#[test]
fn size_of_paper_sized_database() {
    // 30 joints x 25 primitives x 16 frames, as in the paper (all joints with primitives).
    let mut rng = Rng(4);
    let names = [
        "root",
        "lhipjoint",
        "lfemur",
        "ltibia",
        "lfoot",
        "ltoes",
        "rhipjoint",
        "rfemur",
        "rtibia",
        "rfoot",
        "rtoes",
        "lowerback",
        "upperback",
        "thorax",
        "lowerneck",
        "upperneck",
        "head",
        "lclavicle",
        "lhumerus",
        "lradius",
        "lwrist",
        "lhand",
        "lfingers",
        "lthumb",
        "rclavicle",
        "rhumerus",
        "rradius",
        "rwrist",
        "rhand",
        "rfingers",
    ];
    let parts: Vec<JointParts> = names
        .iter()
        .map(|&name| JointParts {
            spec: JointSpec::new(name, 3),
            primitives: (0..25).map(|_| rng.smooth_segment(16)).collect(),
            usage: (0..25).map(|_| 1 + rng.below(400) as u32).collect(),
            training_error: Some(0.01),
        })
        .collect();
    let db = Database::from_parts(params(16, &["61_04", "94_01", "02_02"]), parts).unwrap();
    let f32_size = db.to_bytes().len();
    let quats = 30 * 25 * 16;
    let per_quat_f32 = postcard::to_allocvec(&[0.5f32; 4]).unwrap().len();
    let per_quat_f64 = postcard::to_allocvec(&[0.5f64; 4]).unwrap().len();
    let f64_size = f32_size + quats * (per_quat_f64 - per_quat_f32);
    println!("DB 30x25x16: f32 storage {f32_size} bytes, f64 storage {f64_size} bytes");
    assert_eq!(per_quat_f32, 16);
    // Quaternions dominate; the rest (names, counts, errors) is under 2 KB.
    assert!(
        f32_size > quats * 16 && f32_size < quats * 16 + 2048,
        "{f32_size}"
    );
    assert_eq!(f32_size, 193_884);
    assert_eq!(f64_size, 385_884);
}

#[test]
fn fingerprint_changes_when_any_primitive_changes() {
    let db = small_db();
    let parts: Vec<JointParts> = db.joints().iter().map(|j| j.to_parts()).collect();
    let mut seen = BTreeSet::from([db.fingerprint()]);
    let mut variants = 0;
    for (j, jp) in parts.iter().enumerate() {
        for p in 0..jp.primitives.len() {
            for f in 0..jp.primitives[p].len() {
                for c in 0..4 {
                    let mut changed = parts.clone();
                    let q = &mut changed[j].primitives[p][f];
                    let mut a = q.to_array();
                    // One f32 ulp: the smallest change the file can represent.
                    let x = a[c] as f32;
                    a[c] = f64::from(f32::from_bits(x.to_bits() + 1));
                    *q = DQuat::from_array(a);
                    let other = Database::from_parts(db.params().clone(), changed).unwrap();
                    assert!(
                        seen.insert(other.fingerprint()),
                        "joint {j} prim {p} frame {f} comp {c}"
                    );
                    variants += 1;
                }
            }
        }
    }
    assert_eq!(variants, 2 * 3 * 4 * 4);
    // Usage counts, names, DOFs and parameters are covered as well.
    let mut changed = parts.clone();
    changed[0].usage[1] += 1;
    assert!(seen.insert(
        Database::from_parts(db.params().clone(), changed)
            .unwrap()
            .fingerprint()
    ));
    let mut changed = parts.clone();
    changed[1].spec.name.push('x');
    assert!(seen.insert(
        Database::from_parts(db.params().clone(), changed)
            .unwrap()
            .fingerprint()
    ));
    let mut changed = parts.clone();
    changed[1].spec.dof = 2;
    assert!(seen.insert(
        Database::from_parts(db.params().clone(), changed)
            .unwrap()
            .fingerprint()
    ));
    let mut p = db.params().clone();
    p.seed += 1;
    assert!(seen.insert(
        Database::from_parts(p, parts.clone())
            .unwrap()
            .fingerprint()
    ));
    let mut p = db.params().clone();
    p.clip_names.pop();
    assert!(seen.insert(Database::from_parts(p, parts).unwrap().fingerprint()));
}

#[test]
fn header_errors() {
    let bytes = small_db().to_bytes();
    assert_eq!(parse(&[]), Err(Error::Truncated { what: "header" }));
    assert_eq!(parse(b"MCPDA\0xxxxxxxxxxxxxxxxxxx"), Err(Error::BadMagic));
    assert_eq!(parse(b"nope"), Err(Error::BadMagic));

    let mut v = bytes.clone();
    v[6] = 2;
    assert_eq!(
        parse(&v),
        Err(Error::UnsupportedVersion {
            found: 2,
            supported: FORMAT_VERSION
        })
    );

    // Every proper prefix is reported as truncated.
    for len in 0..bytes.len() {
        let e = parse(&bytes[..len]).unwrap_err();
        assert!(matches!(e, Error::Truncated { .. }), "len {len}: {e:?}");
    }

    let mut v = bytes.clone();
    v.push(0);
    assert!(matches!(
        parse(&v),
        Err(Error::Malformed { what: "file", .. })
    ));

    let mut v = bytes.clone();
    let last = v.len() - 1;
    v[last] ^= 0x40;
    assert!(matches!(parse(&v), Err(Error::FingerprintMismatch { .. })));
    let mut v = bytes.clone();
    v[9] ^= 1;
    assert!(matches!(parse(&v), Err(Error::FingerprintMismatch { .. })));

    let tight = Limits {
        max_bytes: bytes.len() - 1,
        ..Limits::default()
    };
    assert!(matches!(
        Database::from_bytes(&bytes, &tight),
        Err(Error::LimitExceeded {
            what: "input bytes",
            ..
        })
    ));
}

#[test]
fn forged_bodies_with_valid_fingerprints() {
    let id = [0.0f32, 0.0, 0.0, 1.0];
    let case = |body: Vec<u8>| parse(&framed(&body));

    // The mirror layout is right: a hand-built body decodes.
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 1, 1));
    enc(&mut b, "clip");
    joint_bytes(&mut b, "j", 2, 3, id);
    let db = case(b.clone()).unwrap();
    assert_eq!(db.joint(0).unwrap().primitive_count(), 3);
    assert_eq!(db.to_bytes(), framed(&b));

    // Trailing bytes inside the body.
    let mut t = b.clone();
    t.push(0);
    assert_eq!(case(t), Err(Error::NonCanonical));

    let limit = |what: &'static str| move |e: Error| matches!(e, Error::LimitExceeded { what: w, .. } if w == what);
    let truncated = |e: Error| matches!(e, Error::Truncated { .. });
    let malformed = |e: Error| matches!(e, Error::Malformed { .. });

    // Absurd counts: refused before any allocation.
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 0, u32::MAX));
    assert!(limit("joint count")(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 0, 4000));
    assert!(truncated(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, u32::MAX, 0));
    assert!(limit("clip count")(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 60_000, 0));
    assert!(truncated(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(u32::MAX, 0, 0));
    assert!(limit("frames per primitive")(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(0, 0, 0));
    assert!(malformed(case(b).unwrap_err()));

    for (count, want_limit) in [
        (u32::MAX, true),
        (1 << 20, true),
        (65_536, false),
        (2, false),
    ] {
        let mut b = Vec::new();
        enc(&mut b, &hdr(16, 0, 1));
        enc(
            &mut b,
            &Jh {
                name: "j",
                dof: 3,
                count,
                err: Some(0.0),
            },
        );
        enc(&mut b, &id);
        let e = case(b).unwrap_err();
        if want_limit {
            assert!(limit("primitives per joint")(e.clone()), "{count}: {e:?}");
        } else {
            assert!(truncated(e.clone()), "{count}: {e:?}");
        }
    }

    // A string length prefix far beyond the input.
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 1, 0));
    b.extend([0xFF, 0xFF, 0xFF, 0xFF, 0x07]);
    b.extend(b"abc");
    assert!(truncated(case(b).unwrap_err()));

    // A name beyond max_name_len.
    let long = "x".repeat(2000);
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 1, 0));
    enc(&mut b, long.as_str());
    assert!(limit("clip name")(case(b).unwrap_err()));

    // Invalid UTF-8 in a name.
    let mut b = Vec::new();
    enc(&mut b, &hdr(16, 1, 0));
    b.extend([2, 0xC3, 0x28]);
    assert!(malformed(case(b).unwrap_err()));

    // Bad values: NaN, non-unit, too many DOFs, duplicate names, inconsistent error field.
    for quat in [[f32::NAN, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.5], [0.0; 4]] {
        let mut b = Vec::new();
        enc(&mut b, &hdr(2, 0, 1));
        joint_bytes(&mut b, "j", 2, 1, quat);
        assert!(malformed(case(b).unwrap_err()), "{quat:?}");
    }
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 0, 1));
    enc(
        &mut b,
        &Jh {
            name: "j",
            dof: 9,
            count: 0,
            err: None,
        },
    );
    assert!(malformed(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 0, 1));
    enc(
        &mut b,
        &Jh {
            name: "j",
            dof: 0,
            count: 1,
            err: Some(0.0),
        },
    );
    enc(&mut b, &id);
    enc(&mut b, &id);
    enc(&mut b, &1u32);
    assert!(malformed(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 0, 2));
    joint_bytes(&mut b, "j", 2, 1, id);
    joint_bytes(&mut b, "j", 2, 1, id);
    assert!(malformed(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 0, 1));
    enc(
        &mut b,
        &Jh {
            name: "j",
            dof: 3,
            count: 0,
            err: Some(0.1),
        },
    );
    assert!(malformed(case(b).unwrap_err()));
    let mut b = Vec::new();
    enc(&mut b, &hdr(2, 0, 1));
    enc(
        &mut b,
        &Jh {
            name: "j",
            dof: 3,
            count: 0,
            err: None,
        },
    );
    b.pop();
    b.push(2); // Option tag 2
    assert!(malformed(case(b).unwrap_err()));
    let mut h = hdr(2, 0, 0);
    h.k_min = 30;
    let mut b = Vec::new();
    enc(&mut b, &h);
    assert!(malformed(case(b).unwrap_err()));

    // An over-long varint (k_min = 5 as two bytes) is not the canonical encoding.
    let mut b = vec![2, 0x85, 0x00];
    let mut rest = Vec::new();
    enc(&mut rest, &hdr(2, 0, 0));
    b.extend(&rest[2..]);
    assert!(case(b).is_err());
}

fn valid_bytes() -> Vec<u8> {
    small_db().to_bytes()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        prop_assert!(parse(&bytes).is_err());
        // Behind a valid header the body parser itself sees the bytes.
        let r = parse(&framed(&bytes));
        if let Ok(db) = r {
            prop_assert_eq!(db.to_bytes(), framed(&bytes));
        }
    }

    #[test]
    fn mutations_are_rejected_or_canonical(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4),
        cut in proptest::option::of(any::<prop::sample::Index>()),
    ) {
        let orig = valid_bytes();
        let mut bytes = orig.clone();
        for (i, v) in &edits {
            let i = i.index(bytes.len());
            bytes[i] = *v;
        }
        if let Some(c) = cut {
            bytes.truncate(c.index(bytes.len()));
        }
        match parse(&bytes) {
            Ok(db) => prop_assert_eq!(db.to_bytes(), orig.clone()),
            Err(_) => prop_assert_ne!(&bytes, &orig),
        }
        // Same edits applied to the body with the fingerprint repaired: whatever decodes
        // must be exactly what re-encodes.
        let mut body = body_of(&orig).to_vec();
        for (i, v) in &edits {
            let i = i.index(body.len());
            body[i] = *v;
        }
        if let Some(c) = cut {
            body.truncate(c.index(body.len()));
        }
        let forged = framed(&body);
        if let Ok(db) = parse(&forged) {
            prop_assert_eq!(db.to_bytes(), forged);
        }
    }
}
