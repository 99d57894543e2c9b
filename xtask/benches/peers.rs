//! Decode time of the error-bounded peers against ours on CMU 61_04 (the
//! paper's Table 1 clip) at t_L = 0.01: `cargo bench -p xtask --bench peers`.
//!
//! The peers' bounds are searched once at start-up exactly as the ratio
//! table searches them (`xtask::peers::search`), so every decoder here meets
//! the same guarantee; each peer uses the layout the table found smaller for
//! this clip. Counters are frames, so divan's throughput column is frames per
//! second. Needs the shared data (`MOCAP_DATA`, else `../shared/mocap`);
//! without it nothing runs.

use std::sync::LazyLock;

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use mocap_codec::{Decoder, Encoder, Settings};
use xtask::manifest::{self, Manifest};
use xtask::measure::Loaded;
use xtask::peers::{self, Group, Layout, Packed, Peer};

struct Fixture {
    clip: Loaded,
    groups: Vec<Group>,
    ours: Vec<u8>,
    /// Per peer: the smaller layout and its streams at the searched bounds.
    peers: Vec<(Peer, Layout, Packed)>,
}

static FIXTURE: LazyLock<Option<Fixture>> = LazyLock::new(|| {
    let data = mocap_test_support::for_tests(&xtask::workspace_root())?;
    let m = Manifest::load(&manifest::default_path()).expect("manifest");
    let entry = m.clips.iter().find(|c| c.name == "61_04").expect("61_04");
    let clip = Loaded::load(entry, &data).expect("load")?;
    let settings = Settings::default().with_t_l(0.01);
    let groups = peers::channel_groups(&clip.skeleton, &settings.thresholds.body_map);
    let start = peers::a_priori(&settings, clip.cm_per_unit(), clip.motion.angle);
    let db = mocap_codec::default_database().expect("database");
    let ours = Encoder::new(Some(&db), settings.clone())
        .expect("settings")
        .encode(&clip.skeleton, &clip.motion)
        .expect("encode")
        .bytes;
    let peers = Peer::ALL
        .into_iter()
        .map(|peer| {
            Layout::all(peer)
                .into_iter()
                .map(|layout| {
                    let f = peers::search(&clip, &settings, peer, layout, &groups, &start)
                        .expect("search");
                    let p = peers::encode(peer, layout, &clip.motion, &groups, &f.bounds)
                        .expect("encode");
                    (peer, layout, p)
                })
                .min_by_key(|(_, _, p)| p.bytes())
                .expect("a layout")
        })
        .collect();
    Some(Fixture {
        clip,
        groups,
        ours,
        peers,
    })
});

fn main() {
    match FIXTURE.as_ref() {
        Some(f) => {
            for (peer, layout, p) in &f.peers {
                eprintln!(
                    "{} ({}): {} B; ours: {} B; raw {} B",
                    peer.label(),
                    layout.label(*peer),
                    p.bytes(),
                    f.ours.len(),
                    f.clip.raw_bytes()
                );
            }
            divan::main();
        }
        None => eprintln!("no shared data: peer benchmarks skipped"),
    }
}

fn frames(f: &Fixture) -> ItemsCount {
    ItemsCount::new(f.clip.frames())
}

/// Ours to the AMC channel values (and the tracks), what the peers decode to.
#[divan::bench]
fn decode_ours(b: Bencher) {
    let Some(f) = FIXTURE.as_ref() else { return };
    let db = mocap_codec::default_database().expect("database");
    let dec = Decoder::new(Some(&db));
    b.counter(frames(f))
        .bench(|| dec.decode(black_box(&f.ours), None).expect("decode"));
}

/// Ours to quaternion tracks only (what a renderer needs; no Euler values).
#[divan::bench]
fn decode_ours_tracks(b: Bencher) {
    let Some(f) = FIXTURE.as_ref() else { return };
    let db = mocap_codec::default_database().expect("database");
    let dec = Decoder::new(Some(&db));
    b.counter(frames(f))
        .bench(|| dec.decode_tracks(black_box(&f.ours), None).expect("decode"));
}

fn decode_peer(b: Bencher, which: Peer) {
    let Some(f) = FIXTURE.as_ref() else { return };
    let Some((peer, layout, p)) = f.peers.iter().find(|(x, _, _)| *x == which) else {
        return;
    };
    b.counter(frames(f)).bench(|| {
        peers::decode(*peer, *layout, black_box(p), &f.clip.motion, &f.groups).expect("decode")
    });
}

#[divan::bench]
fn decode_sz3(b: Bencher) {
    decode_peer(b, Peer::Sz3);
}

#[divan::bench]
fn decode_pco(b: Bencher) {
    decode_peer(b, Peer::Pco);
}
