//! Bit-exact determinism: the same clip and settings give the same bytes on
//! every run and on every thread, decoding gives the same tracks every time,
//! and the encoder's own copy of the decoded tracks is exactly what the
//! decoder produces.

mod common;

use common::{db, Loaded};
use mocap_codec::primitives::Database;
use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::tracks::Tracks;

/// Bit patterns of every number in the tracks, so `-0.0` vs `0.0` and NaN
/// payloads would count as differences.
fn track_bits(t: &Tracks) -> Vec<u64> {
    let mut v = vec![t.frames as u64, t.fps.to_bits()];
    for r in &t.rotations {
        for q in r {
            v.extend([q.x, q.y, q.z, q.w].map(f64::to_bits));
        }
        v.push(u64::MAX); // track separator
    }
    for tr in &t.translations {
        for p in tr {
            v.extend([p.x, p.y, p.z].map(f64::to_bits));
        }
        v.push(u64::MAX);
    }
    v
}

/// Clips to test: the fixtures always, plus shared clips when present
/// (trimmed to keep the test fast; trimming keeps every property).
fn clips() -> Vec<(Loaded, bool)> {
    let mut out = vec![(common::tiny_amc(), false), (common::tiny_bvh(), false)];
    if let Some(data) = common::data() {
        let mut a = common::shared_amc(&data, "02", "02_02");
        a.motion.values.truncate(a.motion.channels * 200);
        out.push((a.clone(), true));
        out.push((a, false));
        let mut b = common::shared_bvh(&data, "cmu/bvh/cgspeed-mb/05_20.bvh");
        b.motion.values.truncate(b.motion.channels * 200);
        out.push((b, false));
        let mut j = common::shared_bvh(&data, "other-bvh/brekel/Jackson.bvh");
        j.motion.values.truncate(j.motion.channels * 120);
        out.push((j, false));
    }
    out
}

fn encode(c: &Loaded, db: Option<&Database>, s: &Settings) -> mocap_codec::Encoded {
    Encoder::new(db, s.clone())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
}

fn pick_db(with_db: bool) -> Option<&'static Database> {
    with_db.then(db)
}

#[test]
fn same_input_same_bytes() {
    for (c, with_db) in clips() {
        for s in [
            Settings::default().with_t_l(0.01),
            Settings::default().with_t_l(0.0025).with_s_m(16),
        ] {
            let a = encode(&c, pick_db(with_db), &s);
            let b = encode(&c, pick_db(with_db), &s);
            assert_eq!(a.bytes, b.bytes, "{} (db {with_db}): bytes differ", c.name);
            assert_eq!(a.report, b.report, "{}: reports differ", c.name);
            assert_eq!(track_bits(&a.decoded), track_bits(&b.decoded), "{}", c.name);
        }
    }
}

#[test]
fn database_changes_the_stream_only_through_its_use() {
    // With `use_database: false` a given database must not matter at all.
    for (c, _) in clips() {
        let s = Settings::default().with_database(false);
        let a = encode(&c, Some(db()), &s);
        let b = encode(&c, None, &s);
        assert_eq!(a.bytes, b.bytes, "{}", c.name);
    }
}

#[test]
fn threads_do_not_change_the_bytes() {
    let clips = clips();
    let s = Settings::default();
    let single: Vec<Vec<u8>> = clips
        .iter()
        .map(|(c, d)| encode(c, pick_db(*d), &s).bytes)
        .collect();
    // Two threads encoding the same clips at the same time, in opposite
    // orders, so different clips overlap.
    let (fwd, rev) = std::thread::scope(|sc| {
        let h1 = sc.spawn(|| {
            clips
                .iter()
                .map(|(c, d)| encode(c, pick_db(*d), &s).bytes)
                .collect::<Vec<_>>()
        });
        let h2 = sc.spawn(|| {
            let mut v: Vec<Vec<u8>> = clips
                .iter()
                .rev()
                .map(|(c, d)| encode(c, pick_db(*d), &s).bytes)
                .collect();
            v.reverse();
            v
        });
        (h1.join().expect("thread 1"), h2.join().expect("thread 2"))
    });
    for (i, (c, _)) in clips.iter().enumerate() {
        assert_eq!(fwd[i], single[i], "{}: thread 1 differs", c.name);
        assert_eq!(rev[i], single[i], "{}: thread 2 differs", c.name);
    }
}

#[test]
fn pool_size_does_not_change_the_bytes() {
    // The joints of a clip are coded on the caller's rayon pool: one thread,
    // two, or more threads than joints give the same container and the same
    // encoder-side decoded tracks.
    let s = Settings::default();
    for (c, with_db) in clips() {
        let db = pick_db(with_db);
        let on = |n: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool");
            pool.install(|| encode(&c, db, &s))
        };
        let one = on(1);
        for n in [2, 3, 64] {
            let e = on(n);
            assert_eq!(e.bytes, one.bytes, "{}: {n} threads", c.name);
            assert_eq!(
                track_bits(&e.decoded),
                track_bits(&one.decoded),
                "{}: {n} threads",
                c.name
            );
            assert_eq!(e.report, one.report, "{}: {n} threads", c.name);
        }
    }
}

#[test]
fn pool_size_does_not_change_compensated_bytes() {
    // Compensated joints are coded parents first, each depth of the tree on
    // the pool.
    let s = Settings::default().with_compensation(0.5);
    let mut c = common::bundled_02_02();
    c.motion.values.truncate(c.motion.channels * 150);
    let on = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool");
        pool.install(|| encode(&c, Some(db()), &s))
    };
    let one = on(1);
    assert_ne!(
        one.bytes,
        encode(&c, Some(db()), &Settings::default()).bytes,
        "compensation changed nothing"
    );
    for n in [2, 3, 64] {
        let e = on(n);
        assert_eq!(e.bytes, one.bytes, "{n} threads");
        assert_eq!(
            track_bits(&e.decoded),
            track_bits(&one.decoded),
            "{n} threads"
        );
    }
}

#[test]
fn pool_size_does_not_change_the_stream() {
    // The stream encoder codes a period's joints on the caller's pool too.
    let s = Settings::default().with_intra_period(1);
    let config = mocap_codec::stream::StreamConfig {
        joints_per_packet: 8,
        ..Default::default()
    };
    for (c, _) in clips() {
        let on = |n: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("pool");
            let packets = pool.install(|| common::stream_packets(&c, &s, config));
            packets
                .into_iter()
                .flat_map(|p| p.bytes)
                .collect::<Vec<u8>>()
        };
        let one = on(1);
        for n in [2, 64] {
            assert!(on(n) == one, "{}: {n} threads", c.name);
        }
    }
}

#[test]
fn decoding_is_deterministic_and_matches_the_encoder() {
    for (c, with_db) in clips() {
        for t_l in [0.0025, 0.025] {
            let enc = encode(&c, pick_db(with_db), &Settings::default().with_t_l(t_l));
            let dec = Decoder::new(pick_db(with_db));
            let a = dec.decode(&enc.bytes, None).expect("decode");
            let b = dec.decode(&enc.bytes, None).expect("decode again");
            assert_eq!(track_bits(&a.tracks), track_bits(&b.tracks), "{}", c.name);
            assert_eq!(a.motion, b.motion, "{}", c.name);
            assert_eq!(a.header, b.header, "{}", c.name);
            assert_eq!(
                track_bits(&a.tracks),
                track_bits(&enc.decoded),
                "{} at t_L {t_l}: Encoded::decoded is not what the decoder produces",
                c.name
            );
            // Decoding on another thread gives the same tracks too.
            let other = std::thread::scope(|sc| {
                sc.spawn(|| dec.decode(&enc.bytes, None).expect("decode on a thread"))
                    .join()
                    .expect("thread")
            });
            assert_eq!(
                track_bits(&other.tracks),
                track_bits(&a.tracks),
                "{}",
                c.name
            );
        }
    }
}

#[test]
fn decoded_motion_re_encodes_deterministically() {
    // A second generation (encode the decoded motion) is as deterministic as
    // the first, and still decodes to its own `decoded`.
    for (c, with_db) in clips() {
        let s = Settings::default();
        let first = encode(&c, pick_db(with_db), &s);
        let dec = Decoder::new(pick_db(with_db))
            .decode(&first.bytes, None)
            .expect("decode");
        let again = Loaded {
            name: format!("{} (2nd generation)", c.name),
            skeleton: dec.skeleton.clone(),
            motion: dec.motion.clone(),
            amc: c.amc,
        };
        let a = encode(&again, pick_db(with_db), &s);
        let b = encode(&again, pick_db(with_db), &s);
        assert_eq!(a.bytes, b.bytes, "{}", again.name);
        let d = Decoder::new(pick_db(with_db))
            .decode(&a.bytes, None)
            .expect("decode 2nd generation");
        assert_eq!(
            track_bits(&d.tracks),
            track_bits(&a.decoded),
            "{}",
            again.name
        );
    }
}
