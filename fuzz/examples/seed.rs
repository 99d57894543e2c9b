//! Writes the seed corpora of every fuzz target into `fuzz/corpus/<target>/`.
//!
//! Sources: the repository's fixtures, inputs built from them (encoded
//! containers, written AMC, trained databases, entropy scripts), and, when the
//! shared data directory exists, a few real clips cut to a handful of frames
//! so executions stay fast. Nothing of the shared data is copied into the
//! repository: the corpus directory is ignored by git.
//!
//! Usage: `cargo run --release --example seed [-- SHARED_MOCAP_DIR]`
//! (default `../shared/mocap` beside the repository).

use std::fs;
use std::path::{Path, PathBuf};

use mocap_codec::stream::{Packet, PacketKind, StreamConfig, StreamEncoder, StreamInfo};
use mocap_codec::{Encoder, Segmentation, Settings};
use mocap_fuzz::{
    check_packet_stream, check_stream_roundtrip, decode_script, default_db, encode_script,
    parse_script, stream_case, stream_models, synthetic_motion, tiny_db, tiny_skeleton,
    DROP_MASK_BYTES,
};
use mocap_io::{amc, asf, bvh, clip, Limits, Motion, Skeleton};

/// Frames kept of a real clip.
const CLIP_FRAMES: usize = 48;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

struct Corpus {
    root: PathBuf,
    counts: Vec<(String, usize)>,
    /// Seeds of the `packets` target, checked against it before exiting.
    packets: Vec<Vec<u8>>,
}

impl Corpus {
    fn put(&mut self, target: &str, name: &str, bytes: &[u8]) {
        let dir = self.root.join(target);
        fs::create_dir_all(&dir).expect("create corpus dir");
        fs::write(dir.join(name), bytes).expect("write seed");
        if target == "packets" {
            self.packets.push(bytes.to_vec());
        }
        match self.counts.iter_mut().find(|(t, _)| t == target) {
            Some((_, n)) => *n += 1,
            None => self.counts.push((target.to_string(), 1)),
        }
    }
}

fn truncated(m: &Motion, frames: usize) -> Motion {
    let mut out = m.clone();
    out.values
        .truncate(frames.min(m.frame_count()) * m.channels);
    out
}

/// A BVH text cut to its hierarchy and its first `frames` frame lines, with
/// the frame count corrected; the original formatting is kept.
fn bvh_prefix(text: &str, frames: usize) -> Option<String> {
    let at = text.find("MOTION")?;
    let mut out = text[..at].to_string();
    let mut lines = text[at..].lines();
    lines.next()?;
    let mut rest: Vec<&str> = Vec::new();
    let mut frame_time = "Frame Time: 0.0333333";
    for l in lines.by_ref() {
        if l.trim_start().starts_with("Frame Time") {
            frame_time = l;
            break;
        }
    }
    rest.extend(lines.take(frames));
    out.push_str(&format!("MOTION\nFrames: {}\n{frame_time}\n", rest.len()));
    for l in rest {
        out.push_str(l);
        out.push('\n');
    }
    Some(out)
}

fn encode(skel: &Skeleton, m: &Motion, settings: Settings, with_default_db: bool) -> Vec<u8> {
    let db = with_default_db.then(default_db);
    Encoder::new(db, settings)
        .expect("settings")
        .encode(skel, m)
        .expect("encode seed clip")
        .bytes
}

fn container_variants(c: &mut Corpus, tag: &str, skel: &Skeleton, m: &Motion, db: bool) {
    for (i, t_l) in [0.0025, 0.01, 0.025].into_iter().enumerate() {
        c.put(
            "container",
            &format!("{tag}-t{i}"),
            &encode(skel, m, Settings::default().with_t_l(t_l), db),
        );
    }
    let mut zc = Settings::default().with_t_l(0.01).with_s_m(16);
    zc.segments.rule = Segmentation::ZeroCrossing;
    c.put("container", &format!("{tag}-zc"), &encode(skel, m, zc, db));
    let mut paper = Settings::default().with_t_l(0.01);
    paper.residual = mocap_codec::ResidualMode::Paper;
    c.put(
        "container",
        &format!("{tag}-paper"),
        &encode(skel, m, paper, db),
    );
}

fn stream(skel: &Skeleton, m: &Motion, settings: Settings, config: StreamConfig) -> Vec<Packet> {
    StreamEncoder::with_options(
        Some(default_db()),
        settings,
        skel,
        StreamInfo::of(m),
        config,
        stream_models(),
    )
    .expect("stream settings")
    .encode_motion(m)
    .expect("stream-encode seed clip")
}

/// A decode-mode input of the `packets` target: mode byte 0, then packets.
fn decode_input<'a>(packets: impl IntoIterator<Item = &'a Packet>) -> Vec<u8> {
    let mut v = vec![0u8];
    for p in packets {
        v.extend_from_slice(&p.bytes);
    }
    v
}

/// Decode-mode seeds of one clip: a few packet layouts, plus losses, a
/// damaged byte, a late join and a second stream in the same bytes.
fn packet_variants(c: &mut Corpus, tag: &str, skel: &Skeleton, m: &Motion, s_m: usize) {
    let intra = Settings::default().with_s_m(s_m).with_intra_period(1);
    let layouts = [
        ("i1", intra.clone(), StreamConfig::default()),
        (
            "i1-j2-h2",
            intra.clone(),
            StreamConfig {
                joints_per_packet: 2,
                header_interval: 2,
                ..StreamConfig::default()
            },
        ),
        (
            "i0",
            Settings::default().with_s_m(s_m).with_intra_period(0),
            StreamConfig::default(),
        ),
        (
            "i2-t025",
            Settings::default()
                .with_t_l(0.025)
                .with_s_m(s_m)
                .with_intra_period(2),
            StreamConfig {
                joints_per_packet: 3,
                ..StreamConfig::default()
            },
        ),
    ];
    for (name, settings, config) in layouts {
        let packets = stream(skel, m, settings, config);
        c.put("packets", &format!("{tag}-{name}"), &decode_input(&packets));
    }
    let config = StreamConfig {
        joints_per_packet: 2,
        header_interval: 2,
        skeleton_interval: 2,
        stream_id: 3,
        redundancy: 0,
        ..StreamConfig::default()
    };
    let packets = stream(skel, m, intra.clone(), config);
    let segments: Vec<usize> = (0..packets.len())
        .filter(|&i| packets[i].kind == PacketKind::Segment)
        .collect();
    // Every third segment packet lost.
    let lossy = packets
        .iter()
        .enumerate()
        .filter(|(i, _)| !segments.iter().step_by(3).any(|s| s == i))
        .map(|(_, p)| p);
    c.put("packets", &format!("{tag}-lossy"), &decode_input(lossy));
    // One byte flipped in the middle of a segment packet.
    if let Some(&i) = segments.get(segments.len() / 2) {
        let mut damaged = packets.clone();
        let b = &mut damaged[i].bytes;
        let mid = b.len() / 2;
        b[mid] ^= 0x5a;
        c.put(
            "packets",
            &format!("{tag}-damaged"),
            &decode_input(&damaged),
        );
    }
    // Joining at the second header.
    if let Some(h) = (1..packets.len()).find(|&i| packets[i].kind == PacketKind::Header) {
        c.put(
            "packets",
            &format!("{tag}-late"),
            &decode_input(&packets[h..]),
        );
    }
    // A second stream (another id, other settings) interleaved.
    let other = stream(
        skel,
        m,
        Settings::default().with_t_l(0.005).with_s_m(s_m),
        StreamConfig::default(),
    );
    let mut mixed = Vec::new();
    for i in 0..packets.len().max(other.len()) {
        mixed.extend(packets.get(i));
        mixed.extend(other.get(i));
    }
    c.put("packets", &format!("{tag}-two"), &decode_input(mixed));
}

fn main() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let repo = manifest.parent().expect("fuzz/ has a parent");
    let fixtures = repo.join("fixtures");
    let shared = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| repo.join("../shared/mocap"));
    let mut c = Corpus {
        root: manifest.join("corpus"),
        counts: Vec::new(),
        packets: Vec::new(),
    };
    let limits = Limits::default();

    // Text parsers: the fixtures verbatim.
    for (dir, ext, target) in [
        ("asf-amc", "asf", "asf"),
        ("asf-amc", "amc", "amc"),
        ("bvh", "bvh", "bvh"),
    ] {
        let mut files: Vec<PathBuf> = fs::read_dir(fixtures.join(dir))
            .expect("fixtures dir")
            .map(|e| e.expect("dir entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .collect();
        files.sort();
        for p in files {
            let name = p.file_name().and_then(|n| n.to_str()).expect("file name");
            c.put(target, name, &fs::read(&p).expect("read fixture"));
        }
    }

    // AMC for the fixed skeleton, written by the project's writer.
    let skel = tiny_skeleton();
    for (frames, seed) in [(1, 0), (5, 1), (24, 2)] {
        let m = synthetic_motion(skel, frames, seed);
        let text = amc::write(skel, &m).expect("write AMC");
        c.put("amc", &format!("synthetic-{frames}.amc"), text.as_bytes());
    }
    c.put(
        "asf",
        "tiny-rewritten.asf",
        asf::write(skel).expect("write ASF").as_bytes(),
    );

    // Containers of the fixtures (no database matches their joints).
    let tiny_amc = clip::load(
        &fixtures.join("asf-amc/tiny.amc"),
        None,
        Some(30.0),
        &limits,
    )
    .expect("tiny.amc");
    container_variants(
        &mut c,
        "tiny-amc",
        &tiny_amc.skeleton,
        &tiny_amc.motion,
        false,
    );
    let tiny_bvh =
        clip::load(&fixtures.join("bvh/tiny.bvh"), None, None, &limits).expect("tiny.bvh");
    container_variants(
        &mut c,
        "tiny-bvh",
        &tiny_bvh.skeleton,
        &tiny_bvh.motion,
        false,
    );
    let syn = synthetic_motion(skel, 70, 3);
    container_variants(&mut c, "synthetic", skel, &syn, false);
    let mut bare = Settings::default().with_t_l(0.01);
    bare.embed_skeleton = false;
    c.put(
        "container",
        "synthetic-bare",
        &encode(skel, &syn, bare, false),
    );

    // Stream packets of the fixtures (decode mode).
    packet_variants(&mut c, "tiny-amc", &tiny_amc.skeleton, &tiny_amc.motion, 4);
    packet_variants(&mut c, "tiny-bvh", &tiny_bvh.skeleton, &tiny_bvh.motion, 2);
    packet_variants(&mut c, "synthetic", skel, &syn, 16);
    let mut bare = Settings::default().with_s_m(16).with_intra_period(1);
    bare.embed_skeleton = false;
    c.put(
        "packets",
        "synthetic-bare",
        &decode_input(&stream(skel, &syn, bare, StreamConfig::default())),
    );

    // Databases.
    c.put("db", "default.mcdb", mocap_codec::DEFAULT_DATABASE_BYTES);
    c.put("db", "tiny.mcdb", &tiny_db().to_bytes());

    // Shared clips, cut short.
    let mut shared_used = 0;
    if shared.is_dir() {
        for subject in ["61", "02", "135"] {
            let dir = shared.join("cmu/asf-amc").join(subject);
            let asf_path = dir.join(format!("{subject}.asf"));
            let Ok(text) = fs::read(&asf_path) else {
                continue;
            };
            c.put("asf", &format!("cmu-{subject}.asf"), &text);
            shared_used += 1;
            let mut amcs: Vec<PathBuf> = fs::read_dir(&dir)
                .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
                .unwrap_or_default();
            amcs.retain(|p| p.extension().is_some_and(|e| e == "amc"));
            amcs.sort();
            let Some(amc_path) = amcs.first() else {
                continue;
            };
            let Ok(clip) = clip::load(amc_path, Some(&asf_path), Some(120.0), &limits) else {
                continue;
            };
            shared_used += 1;
            let m = truncated(&clip.motion, CLIP_FRAMES);
            let tag = format!("cmu-{subject}");
            container_variants(&mut c, &tag, &clip.skeleton, &m, true);
            let m = truncated(&clip.motion, CLIP_FRAMES / 2);
            packet_variants(&mut c, &tag, &clip.skeleton, &m, 8);
        }
        for rel in [
            "other-bvh/bvh_anim/test_simple.bvh",
            "other-bvh/rgbdacquisition/makehuman.bvh",
            "other-bvh/creativeinquiry/walk-cycle.bvh",
            "cmu/bvh/resampled-30fps/16_02.bvh",
            "other-bvh/bvh-python/test_freebvh.bvh",
        ] {
            let path = shared.join(rel);
            let Ok(text) = fs::read_to_string(&path) else {
                continue;
            };
            shared_used += 1;
            let tag = rel
                .rsplit('/')
                .next()
                .unwrap_or(rel)
                .trim_end_matches(".bvh");
            if let Some(p) = bvh_prefix(&text, 3) {
                c.put("bvh", &format!("{tag}-prefix.bvh"), p.as_bytes());
            }
            let Ok(parsed) = bvh::parse_str(&text, &limits) else {
                continue;
            };
            let m = truncated(&parsed.motion, 3);
            if let Ok(w) = bvh::write(&parsed.skeleton, &m) {
                c.put("bvh", &format!("{tag}-rewritten.bvh"), w.as_bytes());
            }
            let m = truncated(&parsed.motion, CLIP_FRAMES);
            c.put(
                "container",
                &format!("{tag}-t1"),
                &encode(
                    &parsed.skeleton,
                    &m,
                    Settings::default().with_t_l(0.01),
                    false,
                ),
            );
        }
    }

    // Mixed-stream scripts: encode-mode inputs (values to code) and
    // decode-mode inputs (a script and a real stream for it).
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut made = 0;
    while made < 48 {
        let n = (rng.next() % 12 + 1) as u8;
        let mut script = vec![n];
        for _ in 0..n {
            let a = rng.next() as u8;
            let b = (rng.next() % 40) as u8;
            script.extend_from_slice(&[a, b]);
        }
        let len = (rng.next() % 400) as usize;
        let values = rng.bytes(len);
        let (_, ops, _) = parse_script(&script);
        let Ok((stream, pushed)) = encode_script(&ops, &values) else {
            continue;
        };
        // The seeds must be right: check the round trip here.
        assert_eq!(decode_script(&ops, &stream).expect("seed decodes"), pushed);
        let mut enc_mode = script.clone();
        enc_mode[0] |= 0x80;
        enc_mode.extend_from_slice(&values);
        c.put("entropy_mixed", &format!("enc-{made:02}"), &enc_mode);
        let mut dec_mode = script;
        dec_mode.extend_from_slice(&stream);
        c.put("entropy_mixed", &format!("dec-{made:02}"), &dec_mode);
        made += 1;
    }

    // Roundtrip: every flag combination once, random frames.
    let channels = skel.channel_count();
    for b1 in (0u8..16).map(|f| f | ((f * 5) << 4)) {
        let frames = 1 + (rng.next() % 40) as usize;
        let mut input = vec![(rng.next() % 256) as u8, b1];
        input.extend(rng.bytes(frames * channels));
        c.put("roundtrip", &format!("flags-{b1:02x}"), &input);
    }

    // Packets, round-trip mode: every packet layout byte's joints-per-packet
    // and header-interval choice, no loss, some loss, loss of any packet,
    // duplicates; random frames.
    for k in 0u8..24 {
        let layout = (k % 8) | ((k * 3 % 8) << 3) | if k >= 16 { 0x40 | (k & 1) << 7 } else { 0 };
        let mut input = vec![1u8, layout];
        let mask = match k / 8 {
            0 => 0u64,
            1 => rng.next() & rng.next(),
            _ => rng.next(),
        };
        input.extend_from_slice(&mask.to_le_bytes()[..DROP_MASK_BYTES]);
        let frames = 1 + (rng.next() % 40) as usize;
        let b1 = (((rng.next() % 16) as u8) << 4) | (k & 0xe);
        input.extend_from_slice(&[(rng.next() % 256) as u8, b1]);
        input.extend(rng.bytes(frames * channels));
        c.put("packets", &format!("rt-{k:02}"), &input);
    }

    // The seeds must pass their own target.
    for data in &c.packets {
        match data.split_first() {
            Some((m, rest)) if m & 1 == 0 => {
                check_packet_stream(rest);
            }
            Some((_, rest)) => {
                check_stream_roundtrip(&stream_case(rest));
            }
            None => {}
        }
    }

    for (target, n) in &c.counts {
        println!("{target}: {n} seeds");
    }
    println!("shared files used: {shared_used}");
}
