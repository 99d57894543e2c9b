//! Helpers shared by the codec's integration tests: locating fixtures and
//! the shared data, loading clips, scratch directories, and the guarantee
//! check on a decoded clip.

#![allow(dead_code)] // each test file uses a different subset

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use mocap_codec::primitives::Database;
use mocap_codec::{BodyGroup, Settings};
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;
use mocap_io::{amc, asf, bvh, clip, Limits, Motion, Skeleton};

/// The default settings of the releases before containers took 64-frame
/// windows (the paper's `S_M`, 32): the compat fixtures are reproduced from
/// them.
pub fn earlier_defaults() -> Settings {
    Settings::default().with_s_m(mocap_codec::PAPER_S_M)
}

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shared data directory, or `None` (the test then returns early).
pub fn data() -> Option<PathBuf> {
    mocap_test_support::for_tests(&workspace())
}

/// The embedded default database, parsed once.
pub fn db() -> &'static Database {
    static DB: OnceLock<Database> = OnceLock::new();
    DB.get_or_init(|| mocap_codec::default_database().expect("embedded database parses"))
}

/// A loaded clip with where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// Short name for messages.
    pub name: String,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// The motion.
    pub motion: Motion,
    /// Whether it came from ASF/AMC (else BVH).
    pub amc: bool,
}

/// The bundled ASF/AMC fixture (3 frames at 30 fps).
pub fn tiny_amc() -> Loaded {
    let dir = workspace().join("fixtures/asf-amc");
    let skeleton = asf::read(&dir.join("tiny.asf"), &Limits::default()).expect("tiny.asf");
    let motion =
        amc::read(&dir.join("tiny.amc"), &skeleton, 30.0, &Limits::default()).expect("tiny.amc");
    Loaded {
        name: "tiny.amc".into(),
        skeleton,
        motion,
        amc: true,
    }
}

/// The bundled BVH fixture (3 frames).
pub fn tiny_bvh() -> Loaded {
    let b = bvh::read(
        workspace().join("fixtures/bvh/tiny.bvh"),
        &Limits::default(),
    )
    .expect("tiny.bvh");
    Loaded {
        name: "tiny.bvh".into(),
        skeleton: b.skeleton,
        motion: b.motion,
        amc: false,
    }
}

/// A shared AMC clip `cmu/asf-amc/<subject>/<name>.amc` with its subject's
/// ASF at the CMU frame rate.
pub fn shared_amc(data: &Path, subject: &str, name: &str) -> Loaded {
    let dir = data.join("cmu/asf-amc").join(subject);
    load_amc_file(
        &dir.join(format!("{name}.amc")),
        &dir.join(format!("{subject}.asf")),
    )
}

/// The bytes of `fixtures/compat/<name>`, written by an earlier release.
pub fn compat_fixture(name: &str) -> Vec<u8> {
    let path = workspace().join("fixtures/compat").join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The bundled clip, `fixtures/cmu/02_02.amc` (the compat fixtures are of it).
pub fn bundled_02_02() -> Loaded {
    let root = workspace();
    load_amc_file(
        &root.join("fixtures/cmu/02_02.amc"),
        &root.join("fixtures/cmu/02.asf"),
    )
}

/// An AMC file with the given ASF at [`clip::default_amc_fps`].
pub fn load_amc_file(amc_path: &Path, asf_path: &Path) -> Loaded {
    let fps = clip::default_amc_fps(amc_path);
    let c = clip::load(amc_path, Some(asf_path), Some(fps), &Limits::default())
        .unwrap_or_else(|e| panic!("{}: {e}", amc_path.display()));
    Loaded {
        name: amc_path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("?")
            .to_string(),
        skeleton: c.skeleton,
        motion: c.motion,
        amc: true,
    }
}

/// A shared BVH file by its path under the data directory.
pub fn shared_bvh(data: &Path, rel: &str) -> Loaded {
    let path = data.join(rel);
    let c = clip::load(&path, None, None, &Limits::default())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Loaded {
        name: rel.to_string(),
        skeleton: c.skeleton,
        motion: c.motion,
        amc: false,
    }
}

/// Every shared BVH file, as paths relative to the data directory, sorted.
pub fn all_shared_bvh(data: &Path) -> Vec<String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for p in entries.filter_map(|e| e.ok().map(|e| e.path())) {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().and_then(|e| e.to_str()) == Some("bvh") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(data, &mut files);
    files.sort();
    files
        .iter()
        .filter_map(|p| p.strip_prefix(data).ok())
        .map(|p| p.to_string_lossy().into_owned())
        .collect()
}

/// Every shared AMC clip `cmu/asf-amc/*/*.amc` with its subject ASF, sorted.
pub fn all_shared_amc(data: &Path) -> Vec<(PathBuf, PathBuf)> {
    let mut out = Vec::new();
    let Ok(subjects) = std::fs::read_dir(data.join("cmu/asf-amc")) else {
        return out;
    };
    let mut subjects: Vec<PathBuf> = subjects.filter_map(|e| e.ok().map(|e| e.path())).collect();
    subjects.sort();
    for dir in subjects {
        let Some(subject) = dir.file_name().and_then(|s| s.to_str()).map(str::to_string) else {
            continue;
        };
        let asf_path = dir.join(format!("{subject}.asf"));
        let Ok(files) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut amcs: Vec<PathBuf> = files
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("amc"))
            .collect();
        amcs.sort();
        for a in amcs {
            out.push((a, asf_path.clone()));
        }
    }
    out
}

/// A fresh, empty scratch directory under the target's test tmpdir.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let safe: String = tag
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("codec-{}-{safe}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Worst errors of a decoded clip against the original.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Worst {
    /// Largest lower-body quaternion distance.
    pub lower: f64,
    /// Largest upper-body quaternion distance.
    pub upper: f64,
    /// Largest translation error in centimetres.
    pub translation_cm: f64,
}

/// Centimetres per skeleton unit as the encoder assumes them.
pub fn cm_per_unit(settings: &Settings, skel: &Skeleton) -> f64 {
    settings
        .thresholds
        .cm_per_unit
        .or_else(|| skel.units.cm_per_unit())
        .unwrap_or(1.0)
}

/// Checks the codec's guarantee of `got` (motion on the same skeleton)
/// against `orig` on every joint and frame, panicking with the first
/// violation; returns the worst errors.
pub fn check_guarantee(
    what: &str,
    skel: &Skeleton,
    orig: &Motion,
    got: &Motion,
    settings: &Settings,
) -> Worst {
    assert_eq!(
        got.frame_count(),
        orig.frame_count(),
        "{what}: frame count changed"
    );
    let a = Tracks::from_motion(skel, orig).expect("original tracks");
    let b = Tracks::from_motion(skel, got).expect("decoded tracks");
    let cm = cm_per_unit(settings, skel);
    let mut w = Worst::default();
    for (j, joint) in skel.joints.iter().enumerate() {
        let group = settings.thresholds.body_map.group(j, &joint.name);
        let t = settings.threshold(group);
        assert_eq!(
            a.rotations[j].len(),
            b.rotations[j].len(),
            "{what}: {}",
            joint.name
        );
        for (f, (qa, qb)) in a.rotations[j].iter().zip(&b.rotations[j]).enumerate() {
            let d = distance(*qa, *qb);
            assert!(
                d <= t,
                "{what}: joint `{}` ({group:?}) frame {f}: distance {d:e} > t_j {t:e}",
                joint.name
            );
            match group {
                BodyGroup::Lower => w.lower = w.lower.max(d),
                BodyGroup::Upper => w.upper = w.upper.max(d),
            }
        }
        assert_eq!(
            a.translations[j].len(),
            b.translations[j].len(),
            "{what}: {}",
            joint.name
        );
        for (f, (pa, pb)) in a.translations[j].iter().zip(&b.translations[j]).enumerate() {
            let e = (*pa - *pb).length() * cm;
            assert!(
                e <= settings.thresholds.t_pos_cm,
                "{what}: joint `{}` frame {f}: translation error {e:e} cm > {} cm",
                joint.name,
                settings.thresholds.t_pos_cm
            );
            w.translation_cm = w.translation_cm.max(e);
        }
    }
    w
}

/// Small deterministic xorshift generator (loss patterns, arrival orders).
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 bits.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The stream of clip `c` under `settings` and `config`, as packets, with
/// the default database and stream models.
pub fn stream_packets(
    c: &Loaded,
    settings: &Settings,
    config: mocap_codec::stream::StreamConfig,
) -> Vec<mocap_codec::stream::Packet> {
    use mocap_codec::stream::{StreamEncoder, StreamInfo};
    let models = mocap_codec::stream::default_stream_models().expect("models");
    StreamEncoder::with_options(
        Some(db()),
        settings.clone(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        config,
        &models,
    )
    .expect("stream encoder")
    .encode_motion(&c.motion)
    .expect("stream encode")
}

/// `packets` decoded as one packet file.
pub fn stream_decode(
    packets: &[&mocap_codec::stream::Packet],
) -> mocap_codec::stream::StreamDecoded {
    let bytes: Vec<u8> = packets.iter().flat_map(|p| p.bytes.clone()).collect();
    mocap_codec::stream::StreamDecoder::new(Some(db()))
        .expect("decoder")
        .decode_all(&bytes)
        .expect("decode")
}

/// Clip `c` batch-encoded and decoded, checked equal to the encoder's own
/// copy of the decoded tracks.
/// The batch decoding a stream under `settings` must equal: the same
/// settings without the in-loop filter, which streams do not use.
pub fn batch_tracks(c: &Loaded, settings: &Settings) -> Tracks {
    let settings = settings.clone().with_smoothing(false);
    let enc = mocap_codec::Encoder::new(Some(db()), settings)
        .expect("encoder")
        .encode(&c.skeleton, &c.motion)
        .expect("encode");
    let dec = mocap_codec::Decoder::new(Some(db()))
        .decode(&enc.bytes, None)
        .expect("decode");
    assert_eq!(dec.tracks, enc.decoded);
    dec.tracks
}
