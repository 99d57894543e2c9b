//! Streaming throughput: `cargo bench -p mocap-codec --bench stream`.
//!
//! The clip is CMU 61_04 (1871 frames at 60 fps) from the shared data
//! (`MOCAP_DATA`, else `../shared/mocap`), or the bundled 3-frame fixture
//! without it. Settings: defaults with `intra_period = 1` (every packet
//! decodes on its own), S_M = 32, one packet per period. Counters are
//! frames, so divan's throughput column is frames per second (summed over
//! all streams in the many-streams benchmarks). Per-frame latency
//! percentiles (median / p99 / max of single `push_frame` calls) are what
//! `mocap stream-bench` prints; divan reports medians of whole runs. All
//! streams share one `PrimitiveCache` (stretched primitives), as a process
//! serving many characters would.

use std::sync::LazyLock;

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use mocap_codec::stream::{Frame, Packet, StreamDecoder, StreamEncoder, StreamInfo};
use mocap_codec::{PrimitiveCache, Settings};
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;

mod common;
use common::load;

fn main() {
    eprintln!("benchmark clip: {}", FIXTURE.name);
    divan::main();
}

/// Streams of the many-streams benchmarks.
const STREAMS: usize = 100;
/// Frames of each of those streams (10 periods).
const MANY_FRAMES: usize = 320;

struct Fixture {
    name: String,
    skel: Skeleton,
    motion: Motion,
    short: Motion,
    db: Database,
    cache: PrimitiveCache,
    settings: Settings,
    packets: Vec<Packet>,
    short_packets: Vec<Packet>,
}

fn encode(db: &Database, settings: &Settings, skel: &Skeleton, m: &Motion) -> Vec<Packet> {
    StreamEncoder::new(Some(db), settings.clone(), skel, StreamInfo::of(m))
        .expect("stream encoder")
        .encode_motion(m)
        .expect("stream encode")
}

static FIXTURE: LazyLock<Fixture> = LazyLock::new(|| {
    let (name, skel, motion) = load();
    let db = mocap_codec::default_database().expect("database");
    let settings = Settings::stream();
    let mut short = motion.clone();
    short
        .values
        .truncate(MANY_FRAMES.min(motion.frame_count()) * motion.channels);
    let packets = encode(&db, &settings, &skel, &motion);
    let short_packets = encode(&db, &settings, &skel, &short);
    let cache = PrimitiveCache::new(&db, settings.segments.s_m);
    Fixture {
        name,
        skel,
        motion,
        short,
        cache,
        db,
        settings,
        packets,
        short_packets,
    }
});

/// One stream, frame by frame.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn encode_one_stream(b: Bencher) {
    let f = &*FIXTURE;
    b.counter(ItemsCount::new(f.motion.frame_count()))
        .bench(|| black_box(encode(&f.db, &f.settings, &f.skel, &f.motion)).len());
}

/// One stream, packet by packet, pulling every frame.
#[divan::bench(sample_count = 20)]
fn decode_one_stream(b: Bencher) {
    let f = &*FIXTURE;
    b.counter(ItemsCount::new(f.motion.frame_count()))
        .bench(|| {
            let mut dec = StreamDecoder::new(Some(&f.db))
                .expect("decoder")
                .with_primitive_cache(&f.cache);
            let mut frame = Frame {
                index: 0,
                rotations: Vec::new(),
                translations: Vec::new(),
                status: Vec::new(),
            };
            let mut n = 0;
            for p in &f.packets {
                dec.push_packet(&p.bytes).expect("packet");
                while dec.next_frame_into(&mut frame) {
                    n += 1;
                }
            }
            dec.finish().expect("finish");
            while dec.next_frame_into(&mut frame) {
                n += 1;
            }
            black_box(n)
        });
}

/// 100 encoders on one thread, fed frame by frame in turn.
#[divan::bench(sample_count = 3, sample_size = 1)]
fn encode_many_streams(b: Bencher) {
    let f = &*FIXTURE;
    let frames = f.short.frame_count();
    b.counter(ItemsCount::new(frames * STREAMS)).bench(|| {
        let mut encs: Vec<StreamEncoder<'_>> = (0..STREAMS)
            .map(|_| {
                StreamEncoder::new(
                    Some(&f.db),
                    f.settings.clone(),
                    &f.skel,
                    StreamInfo::of(&f.short),
                )
                .expect("stream encoder")
                .with_primitive_cache(&f.cache)
            })
            .collect();
        let mut bytes = 0;
        for k in 0..frames {
            let fr = f.short.frame(k).unwrap_or(&[]);
            for e in &mut encs {
                bytes += e
                    .push_frame(fr)
                    .expect("push")
                    .map(|p| p.bytes.len())
                    .sum::<usize>();
            }
        }
        black_box(bytes)
    });
}

/// 100 decoders on one thread, fed packet by packet in turn.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn decode_many_streams(b: Bencher) {
    let f = &*FIXTURE;
    let frames = f.short.frame_count();
    b.counter(ItemsCount::new(frames * STREAMS)).bench(|| {
        let mut decs: Vec<StreamDecoder<'_>> = (0..STREAMS)
            .map(|_| {
                StreamDecoder::new(Some(&f.db))
                    .expect("decoder")
                    .with_primitive_cache(&f.cache)
            })
            .collect();
        let mut n = 0;
        for p in &f.short_packets {
            for d in &mut decs {
                d.push_packet(&p.bytes).expect("packet");
                while d.next_frame().is_some() {
                    n += 1;
                }
            }
        }
        black_box(n)
    });
}
