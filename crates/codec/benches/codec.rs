//! Encode and decode per frame on a real clip, and the encoder's stages one by
//! one: `cargo bench -p mocap-codec --bench codec`.
//!
//! The clip is CMU 61_04 (salsa, 1871 frames, the paper's Table 1 clip) from
//! the shared data (`MOCAP_DATA`, else `../shared/mocap`); without it the
//! bundled 3-frame fixture is used so the benchmarks still run. Every
//! benchmark but `random_pose` (which counts poses) counts frames, so
//! divan's throughput column is frames per second (per-frame time = 1 /
//! throughput).
//!
//! The stage benchmarks rebuild each stage's input from the public stage
//! crates the way the encoder drives them, and stop short of the encoder's
//! candidate choice:
//! - `segmentation`: the zero-crossing segmenter (`mocap_segment::segment`)
//!   on every joint's rotation track;
//! - `matching`: SLERP normalisation to 16 frames plus `Database::best_match`
//!   for every segment (as the settings cut them) of every joint the
//!   database covers;
//! - `residual_search`: the encoder's bounded step search and refinement
//!   (`ResidualCoder::code` and `refine` as the codec configures them, with the
//!   decoded-rotation check) of every segment's residual against the hold
//!   prediction (the previous frame); the encoder runs it for several
//!   candidate predictors per segment;
//! - `entropy`: the mixed ANS stream of those segments (lengths, modes,
//!   steps, coefficients).

use std::sync::LazyLock;

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use glam::{DQuat, DVec3};
use mocap_codec::database_map;
use mocap_codec::kernels::{
    exp, grid_for, log, residual_coder, Dofs, Predictor, CLASSES, GRID_LEN, MODES, PRIMITIVE_FRAMES,
};
use mocap_codec::{Decoder, Encoder, PrimitiveCache, Segmentation, Settings};
use mocap_entropy::MixedEncoder;
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::Workspace;
use mocap_segment::{Segment, SegmentConfig};

mod common;
use common::load;

fn main() {
    eprintln!("benchmark clip: {}", FIXTURE.name);
    divan::main();
}

/// One segment's residual-stage output, fed to the entropy benchmark.
struct Coded {
    joint: usize,
    len: u32,
    step: u32,
    q: Vec<i32>,
}

struct Fixture {
    name: String,
    skel: Skeleton,
    motion: Motion,
    tracks: Tracks,
    db: Database,
    settings: Settings,
    segments: Vec<Vec<Segment>>,
    coded: Vec<Coded>,
    bytes: Vec<u8>,
    /// The clip coded with intra period 1 (random access).
    intra: Vec<u8>,
    /// Resampled primitives shared by the cached and random-access benchmarks.
    cache: PrimitiveCache,
}

impl Fixture {
    fn frames(&self) -> ItemsCount {
        ItemsCount::new(self.motion.frame_count())
    }
}

/// The residual stage on every segment: hold prediction, then the encoder's
/// bounded step search and refinement (`ResidualCoder::code`,
/// `ResidualCoder::refine`) with the decoded-rotation check.
fn residuals(
    skel: &Skeleton,
    tracks: &Tracks,
    segments: &[Vec<Segment>],
    settings: &Settings,
) -> Vec<Coded> {
    let mut out = Vec::new();
    let mut res = Vec::new();
    let mut ws = Workspace::new();
    let coder = residual_coder();
    for (j, joint) in skel.joints.iter().enumerate() {
        let track = &tracks.rotations[j];
        if track.is_empty() {
            continue;
        }
        let threshold = settings.threshold(settings.thresholds.body_map.group(j, &joint.name));
        let bound = threshold - 1e-9;
        let grid = grid_for(threshold).expect("grid");
        let dofs = Dofs::new(joint.rotation_axes(), skel.convention);
        for s in &segments[j] {
            let prev = if s.start == 0 {
                DQuat::IDENTITY
            } else {
                track[s.start - 1]
            };
            let seg = &track[s.range()];
            res.clear();
            for q in seg {
                let r = log(prev.inverse() * *q);
                res.extend_from_slice(&[r.x, r.y, r.z]);
            }
            let check_frame = |f: usize, r: &[f64]| {
                let r = DVec3::new(r[0], r[1], r[2]);
                distance(dofs.project(prev * exp(r)), seg[f]) <= bound
            };
            let coded = coder
                .code(&res, seg.len(), &grid, None, &mut ws, check_frame)
                .expect("residual");
            if let Some(choice) = coded {
                let step = choice.index;
                let mut q = choice.quantized;
                let s = grid.step(step).expect("step");
                coder
                    .refine(&mut q, seg.len(), s, check_frame)
                    .expect("refine");
                out.push(Coded {
                    joint: j,
                    len: seg.len() as u32,
                    step,
                    q,
                });
            }
        }
    }
    out
}

/// Every joint's segments as the encoder cuts them (`settings.segmentation`).
fn segment_all(tracks: &Tracks, settings: &Settings) -> Vec<Vec<Segment>> {
    tracks
        .rotations
        .iter()
        .map(|t| match settings.segments.rule {
            Segmentation::Fixed => mocap_segment::fixed(t.len(), settings.segments.s_m)
                .expect("runs")
                .collect(),
            Segmentation::ZeroCrossing => {
                mocap_segment::segment(t, &zero_crossing(settings)).expect("segment")
            }
        })
        .collect()
}

fn zero_crossing(settings: &Settings) -> SegmentConfig {
    SegmentConfig {
        s_min: settings.segments.s_min(),
        s_max: settings.segments.s_m,
        ..SegmentConfig::default()
    }
}

static FIXTURE: LazyLock<Fixture> = LazyLock::new(|| {
    let (name, skel, motion) = load();
    let tracks = Tracks::from_motion(&skel, &motion).expect("tracks");
    let db = mocap_codec::default_database().expect("default database");
    let settings = Settings::default();
    let segments = segment_all(&tracks, &settings);
    let coded = residuals(&skel, &tracks, &segments, &settings);
    let bytes = Encoder::new(Some(&db), settings.clone())
        .expect("encoder")
        .encode(&skel, &motion)
        .expect("encode")
        .bytes;
    let intra = Encoder::new(Some(&db), settings.clone().with_intra_period(1))
        .expect("encoder")
        .encode(&skel, &motion)
        .expect("encode")
        .bytes;
    let cache = PrimitiveCache::new(&db, settings.segments.s_m);
    Fixture {
        name,
        skel,
        motion,
        tracks,
        db,
        settings,
        segments,
        coded,
        bytes,
        intra,
        cache,
    }
});

/// The whole encoder at t_L = 0.01 with the default database, its joints
/// on a rayon pool of `threads` threads (the same bytes on any).
#[divan::bench(sample_count = 10, sample_size = 1, args = [1, 2])]
fn encode(b: Bencher, threads: usize) {
    let f = &*FIXTURE;
    let enc = Encoder::new(Some(&f.db), f.settings.clone()).expect("encoder");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    b.counter(f.frames())
        .bench(|| pool.install(|| black_box(enc.encode(&f.skel, &f.motion).expect("encode"))));
}

/// The whole decoder: container to tracks and the AMC channel values
/// (`Decoder::decode`).
#[divan::bench(sample_count = 20)]
fn decode_to_channels(b: Bencher) {
    let f = &*FIXTURE;
    let dec = Decoder::new(Some(&f.db));
    b.counter(f.frames())
        .bench(|| black_box(dec.decode(&f.bytes, None).expect("decode")));
}

/// The decoder to quaternion tracks only (`Decoder::decode_tracks`), as a
/// renderer needs them: no Euler channel values. Each call resamples the
/// primitives it uses, as a first decode does.
#[divan::bench(sample_count = 20)]
fn decode_to_quaternions(b: Bencher) {
    let f = &*FIXTURE;
    let dec = Decoder::new(Some(&f.db));
    b.counter(f.frames())
        .bench(|| black_box(dec.decode_tracks(&f.bytes, None).expect("decode")));
}

/// The same with the primitives' resampling shared across calls
/// (`Decoder::with_cache`), as a player decoding many clips has it.
#[divan::bench(sample_count = 20)]
fn decode_to_quaternions_cached(b: Bencher) {
    let f = &*FIXTURE;
    let dec = Decoder::new(Some(&f.db)).with_cache(&f.cache);
    b.counter(f.frames())
        .bench(|| black_box(dec.decode_tracks(&f.bytes, None).expect("decode")));
}

/// Random access: one pose (every joint) at a pseudo-random frame of the
/// clip coded at intra period 1 (`Sampler::sample_into`), the primitives'
/// resampling shared. The counter is poses, so per-item time is per pose.
#[divan::bench(sample_count = 50, sample_size = 20)]
fn random_pose(b: Bencher) {
    let f = &*FIXTURE;
    let dec = Decoder::new(Some(&f.db)).with_cache(&f.cache);
    let mut sampler = dec.sampler(&f.intra, None).expect("sampler");
    let frames = sampler.frames() as u64;
    let mut pose = mocap_codec::SampledPose::default();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    b.counter(ItemsCount::new(1usize)).bench_local(|| {
        // xorshift: a new frame each call, far from the last one.
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let frame = (state % frames) as usize;
        sampler.sample_into(frame, &mut pose).expect("sample");
        black_box(&pose);
    });
}

/// Opening the intra-period-1 container for random access
/// (`Decoder::sampler`: every symbol read once, nothing reconstructed).
#[divan::bench(sample_count = 20)]
fn sampler_open(b: Bencher) {
    let f = &*FIXTURE;
    let dec = Decoder::new(Some(&f.db)).with_cache(&f.cache);
    b.counter(f.frames())
        .bench(|| black_box(dec.sampler(&f.intra, None).expect("sampler")));
}

/// Stage: the paper's zero-crossing segmenter on every joint's rotation
/// track (the default fixed runs cost next to nothing).
#[divan::bench(sample_count = 20)]
fn segmentation(b: Bencher) {
    let f = &*FIXTURE;
    let cfg = zero_crossing(&f.settings);
    b.counter(f.frames()).bench(|| {
        for t in f.tracks.rotations.iter().filter(|t| !t.is_empty()) {
            black_box(mocap_segment::segment(t, &cfg).expect("segment"));
        }
    });
}

/// Stage: normalisation and nearest-primitive search of every segment.
#[divan::bench(sample_count = 20)]
fn matching(b: Bencher) {
    let f = &*FIXTURE;
    let map = database_map(&f.skel, Some(&f.db));
    b.counter(f.frames()).bench(|| {
        let mut norm = Vec::with_capacity(PRIMITIVE_FRAMES);
        let mut sum = 0usize;
        for (j, segs) in f.segments.iter().enumerate() {
            let Some(k) = map[j] else { continue };
            let track = &f.tracks.rotations[j];
            for s in segs {
                mocap_segment::resample(&track[s.range()], PRIMITIVE_FRAMES, &mut norm)
                    .expect("resample");
                sum += f.db.best_match(k, &norm).expect("match").0;
            }
        }
        black_box(sum)
    });
}

/// Stage: the bounded residual step search of every segment.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn residual_search(b: Bencher) {
    let f = &*FIXTURE;
    b.counter(f.frames())
        .bench(|| black_box(residuals(&f.skel, &f.tracks, &f.segments, &f.settings)));
}

/// Stage: the entropy coder over the residual stage's symbols: one data
/// model for lengths, a mode and a step model per joint, one context channel
/// for the coefficients (subband classes, 3 interleaved signals), as the
/// codec lays out its stream.
#[divan::bench(sample_count = 20)]
fn entropy(b: Bencher) {
    let f = &*FIXTURE;
    let joints = f.skel.joints.len();
    b.counter(f.frames()).bench(|| {
        let mut enc = MixedEncoder::new();
        let len = enc
            .add_data_model(f.settings.segments.s_m as u32 + 1)
            .expect("model");
        let mut mode = Vec::with_capacity(joints);
        let mut step = Vec::with_capacity(joints);
        for _ in 0..joints {
            mode.push(enc.add_data_model(MODES).expect("model"));
            step.push(enc.add_data_model(GRID_LEN).expect("model"));
        }
        let rot = enc.add_ctx_channel_strided(CLASSES, 3).expect("channel");
        let mut classes = Vec::new();
        let coder = residual_coder();
        for c in &f.coded {
            enc.push(len, c.len).expect("length");
            enc.push(mode[c.joint], Predictor::Hold.mode(true))
                .expect("mode");
            enc.push(step[c.joint], c.step).expect("step");
            coder.classes(c.len as usize, &mut classes);
            enc.push_coeffs_ctx(rot, &c.q, &classes)
                .expect("coefficients");
        }
        black_box(enc.finish().expect("finish"))
    });
}

/// Part of `decode`: decoded tracks back to every joint's Euler channels
/// (what `decode` spends beyond the quaternion tracks).
#[divan::bench(sample_count = 20)]
fn tracks_to_channels(b: Bencher) {
    let f = &*FIXTURE;
    b.counter(f.frames()).bench(|| {
        black_box(
            f.tracks
                .to_motion(&f.skel, f.motion.angle, None)
                .expect("to_motion"),
        )
    });
}

/// After decoding: the world pose (global quaternions and joint positions)
/// of every frame from the quaternion tracks, as a renderer needs it.
#[divan::bench(sample_count = 20)]
fn pose_from_tracks(b: Bencher) {
    let f = &*FIXTURE;
    b.counter(f.frames()).bench(|| {
        let mut pose = mocap_io::fk::Pose::default();
        for i in 0..f.tracks.frames {
            mocap_io::fk::pose_from_tracks(&f.skel, &f.tracks, i, &mut pose).expect("pose");
        }
        black_box(pose)
    });
}
