//! Encoding one clip under one setup and measuring the result: sizes from
//! the codec, errors from the decoded motion written to disk as ASF/AMC and
//! read back, times as medians of repeated runs.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, ensure, Context, Result};
use glam::DVec3;
use mocap_codec::{
    BodyGroup, BodyMap, Decoder, Encoded, Encoder, ResidualMode, Search, Segmentation, Settings,
};
use mocap_io::smoothness::{self, Smoothness};
use mocap_io::tracks::Tracks;
use mocap_io::{clip, rotation, Limits, Motion, Skeleton};
use mocap_primitives::Database;
use mocap_segment::{Segment, SegmentConfig};

use crate::manifest::ClipEntry;

/// A clip loaded from disk with what every measurement compares against.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// Manifest entry.
    pub entry: ClipEntry,
    /// The AMC file.
    pub path: PathBuf,
    /// Its skeleton.
    pub skeleton: Skeleton,
    /// Its motion.
    pub motion: Motion,
    /// Size of the AMC text file.
    pub amc_bytes: u64,
    /// Rotation/translation tracks of the original.
    pub tracks: Tracks,
    /// World positions of every joint origin and tip, per frame, in cm.
    pub points_cm: Vec<Vec<DVec3>>,
}

impl Loaded {
    /// Loads the clip of `entry` from `data`; `Ok(None)` when its file is absent.
    pub fn load(entry: &ClipEntry, data: &Path) -> Result<Option<Loaded>> {
        let path = entry.path(data);
        if !path.is_file() {
            return Ok(None);
        }
        let c = clip::load(&path, None, Some(entry.fps), &Limits::default())
            .with_context(|| format!("loading {}", path.display()))?;
        let amc_bytes = std::fs::metadata(&path)?.len();
        let tracks = Tracks::from_motion(&c.skeleton, &c.motion)?;
        let points_cm = points_cm(&c.skeleton, &c.motion)?;
        Ok(Some(Loaded {
            entry: entry.clone(),
            path,
            skeleton: c.skeleton,
            motion: c.motion,
            amc_bytes,
            tracks,
            points_cm,
        }))
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.motion.frame_count()
    }

    /// DOF values x 4 bytes: the denominator of every ratio.
    pub fn raw_bytes(&self) -> u64 {
        self.motion.raw_bytes()
    }

    /// Centimetres per skeleton unit (ASF units; 1 when unstated).
    pub fn cm_per_unit(&self) -> f64 {
        self.skeleton.units.cm_per_unit().unwrap_or(1.0)
    }
}

fn points_cm(skel: &Skeleton, motion: &Motion) -> Result<Vec<Vec<DVec3>>> {
    let cm = skel.units.cm_per_unit().unwrap_or(1.0);
    Ok(smoothness::points(skel, motion, cm)?)
}

/// World points of decoded tracks in cm, on the original's skeleton.
pub fn tracks_points_cm(clip: &Loaded, tracks: &Tracks) -> Result<Vec<Vec<DVec3>>> {
    Ok(smoothness::points_of_tracks(
        &clip.skeleton,
        tracks,
        clip.cm_per_unit(),
    )?)
}

/// Where a setup's segment seams lie for the smoothness split: the fixed
/// grid of `S_M` frames, or none (0) for zero-crossing segmentation, whose
/// cuts differ per joint and are not on that grid.
pub fn seam_grid(settings: &Settings) -> usize {
    match settings.segments.rule {
        Segmentation::Fixed => settings.segments.s_m,
        Segmentation::ZeroCrossing => 0,
    }
}

/// Which codec path a row measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Variant {
    /// The codec as shipped: default database, bounded residuals.
    Ours,
    /// No database (hold/extrapolate prediction plus residual only).
    NoDatabase,
    /// The paper's coefficient rule (`ResidualMode::Paper`).
    PaperCoefficients,
    /// The paper's segmentation: cuts at zero-crossings of the angular
    /// acceleration (`Segmentation::ZeroCrossing`).
    ZeroCrossing,
    /// Without the in-loop filter of rotation frames (`smoothing` off:
    /// the codec before it).
    Unfiltered,
    /// The container's own entropy tables only, no trained payload models
    /// (`trained_tables` off: the codec before them).
    OwnTables,
    /// The search of earlier releases (`Search::EARLIER`: refinement
    /// smallest first, primitive ids at 4).
    EarlierSearch,
    /// Without cross-joint coefficient contexts (`joint_contexts` off:
    /// container version 2, as before them).
    NoJointContexts,
    /// The paper's window, `S_M` 32 (the default of streams and of the
    /// releases before 64-frame windows for files): the codec as shipped,
    /// its setup at that `S_M`.
    PaperWindow,
    /// Parent compensation at [`COMPENSATION`] (`Search::compensation`): an
    /// option, smoother for more bytes.
    Compensated,
}

/// The parent compensation of [`Variant::Compensated`].
pub const COMPENSATION: f64 = 0.5;

impl Variant {
    /// Short label.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Ours => "ours",
            Variant::NoDatabase => "no DB",
            Variant::PaperCoefficients => "paper coefficients",
            Variant::ZeroCrossing => "zero-crossing segments",
            Variant::Unfiltered => "no in-loop filter",
            Variant::OwnTables => "own tables only",
            Variant::EarlierSearch => "earlier search",
            Variant::NoJointContexts => "no cross-joint contexts",
            Variant::PaperWindow => "S_M 32 (the paper's window)",
            Variant::Compensated => "parent compensation 0.5 (an option)",
        }
    }
}

/// One encoder configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    /// Codec path.
    pub variant: Variant,
    /// Lower-body threshold.
    pub t_l: f64,
    /// Longest segment.
    pub s_m: usize,
}

impl Setup {
    /// The codec settings: `Settings::default().with_t_l(t_l).with_s_m(s_m)` plus the variant.
    pub fn settings(&self) -> Settings {
        let mut s = Settings::default().with_t_l(self.t_l).with_s_m(self.s_m);
        match self.variant {
            // The paper's window is the setup's `S_M`.
            Variant::Ours | Variant::PaperWindow => {}
            Variant::NoDatabase => s.use_database = false,
            Variant::PaperCoefficients => s.residual = ResidualMode::Paper,
            Variant::ZeroCrossing => s.segments.rule = Segmentation::ZeroCrossing,
            Variant::Unfiltered => s.smoothing = false,
            Variant::OwnTables => s.trained_tables = false,
            Variant::EarlierSearch => s.search = Search::EARLIER,
            Variant::NoJointContexts => s.joint_contexts = false,
            Variant::Compensated => s.search.compensation = COMPENSATION,
        }
        s
    }

    /// A file-name-safe label.
    pub fn slug(&self) -> String {
        let v = match self.variant {
            Variant::Ours => "ours",
            Variant::NoDatabase => "nodb",
            Variant::PaperCoefficients => "paper",
            Variant::ZeroCrossing => "zc",
            Variant::Unfiltered => "nofilter",
            Variant::OwnTables => "own",
            Variant::EarlierSearch => "earlier",
            Variant::NoJointContexts => "nojc",
            Variant::PaperWindow => "sm32",
            Variant::Compensated => "comp",
        };
        format!("{v}_tl{:.0}_sm{}", self.t_l * 1e5, self.s_m)
    }
}

/// The segmenter configuration the encoder derives from `settings`.
pub fn segment_config(settings: &Settings) -> SegmentConfig {
    SegmentConfig {
        s_min: settings.segments.s_min(),
        s_max: settings.segments.s_m,
        ..SegmentConfig::default()
    }
}

/// Frames the encoder must see past a segment's end before it can close it:
/// the zero-crossing segmenter's look-ahead (`max(r + 1, s_min - 1)`, see
/// `SegmentConfig::lookahead`), none for fixed runs.
pub fn lookahead(settings: &Settings) -> usize {
    match settings.segments.rule {
        Segmentation::Fixed => 0,
        Segmentation::ZeroCrossing => segment_config(settings).lookahead(),
    }
}

/// A rotation track's segments as the encoder cuts them.
pub fn segments(track: &[glam::DQuat], settings: &Settings) -> Result<Vec<Segment>> {
    Ok(match settings.segments.rule {
        Segmentation::Fixed => mocap_segment::fixed(track.len(), settings.segments.s_m)?.collect(),
        Segmentation::ZeroCrossing => mocap_segment::segment(track, &segment_config(settings))?,
    })
}

/// Errors of a decoded motion against the original, as read back from disk.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Errors {
    /// Largest quaternion distance on lower-body joints.
    pub max_d_lower: f64,
    /// Largest quaternion distance on upper-body joints.
    pub max_d_upper: f64,
    /// Largest joint rotation error, degrees.
    pub max_angle_deg: f64,
    /// Largest joint translation error (the channels' own, e.g. the root's), cm.
    pub max_translation_cm: f64,
    /// Largest joint position error (origins and tips, by forward kinematics), cm.
    pub max_pos_cm: f64,
    /// Mean joint position error, cm.
    pub mean_pos_cm: f64,
    /// Acceleration and error-jump figures of the same points, cm.
    pub smooth: Smoothness,
}

/// The codec's guarantee measured on decoded tracks against the original
/// clip's: the worst quaternion distance per body group and the worst
/// translation (cm via the ASF units), on every joint and frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Guarantee {
    /// Largest quaternion distance on lower-body joints.
    pub max_d_lower: f64,
    /// Largest quaternion distance on upper-body joints.
    pub max_d_upper: f64,
    /// Largest joint rotation error, degrees.
    pub max_angle_deg: f64,
    /// Largest joint translation error, cm.
    pub max_translation_cm: f64,
}

impl Guarantee {
    /// Whether every error is within the bounds of `settings`.
    pub fn met(&self, settings: &Settings) -> bool {
        self.max_d_lower <= settings.threshold(BodyGroup::Lower)
            && self.max_d_upper <= settings.threshold(BodyGroup::Upper)
            && self.max_translation_cm <= settings.thresholds.t_pos_cm
    }
}

/// Measures [`Guarantee`] of `tracks` (on the original's skeleton) against
/// the original clip's tracks.
pub fn guarantee(orig: &Loaded, tracks: &Tracks, map: &BodyMap) -> Result<Guarantee> {
    let name = &orig.entry.name;
    let cm = orig.cm_per_unit();
    let mut e = Guarantee::default();
    for (j, joint) in orig.skeleton.joints.iter().enumerate() {
        let (a, b) = (&orig.tracks.rotations[j], &tracks.rotations[j]);
        ensure!(
            a.len() == b.len(),
            "{name}: joint {} rotation track lengths differ",
            joint.name
        );
        let mut d = 0.0f64;
        let mut ang = 0.0f64;
        for (p, q) in a.iter().zip(b) {
            d = d.max(rotation::distance(*p, *q));
            ang = ang.max(rotation::angle_between(*p, *q));
        }
        match map.group(j, &joint.name) {
            BodyGroup::Lower => e.max_d_lower = e.max_d_lower.max(d),
            BodyGroup::Upper => e.max_d_upper = e.max_d_upper.max(d),
        }
        e.max_angle_deg = e.max_angle_deg.max(ang.to_degrees());
        let (a, b) = (&orig.tracks.translations[j], &tracks.translations[j]);
        ensure!(
            a.len() == b.len(),
            "{name}: joint {} translation track lengths differ",
            joint.name
        );
        for (p, q) in a.iter().zip(b) {
            e.max_translation_cm = e.max_translation_cm.max((*p - *q).length() * cm);
        }
    }
    Ok(e)
}

/// Compares a motion read back from disk with the original clip; seams of
/// the smoothness figures every `s_m` frames (0: none, see [`seam_grid`]).
pub fn errors(
    orig: &Loaded,
    skel: &Skeleton,
    motion: &Motion,
    map: &BodyMap,
    s_m: usize,
) -> Result<Errors> {
    ensure!(
        motion.frame_count() == orig.frames(),
        "{}: decoded {} frames, original {}",
        orig.entry.name,
        motion.frame_count(),
        orig.frames()
    );
    ensure!(
        skel.joints.len() == orig.skeleton.joints.len(),
        "{}: decoded skeleton has {} joints, original {}",
        orig.entry.name,
        skel.joints.len(),
        orig.skeleton.joints.len()
    );
    let tracks = Tracks::from_motion(skel, motion)?;
    let g = guarantee(orig, &tracks, map)?;
    let mut e = Errors {
        max_d_lower: g.max_d_lower,
        max_d_upper: g.max_d_upper,
        max_angle_deg: g.max_angle_deg,
        max_translation_cm: g.max_translation_cm,
        ..Errors::default()
    };
    let pts = points_cm(skel, motion)?;
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (fa, fb) in orig.points_cm.iter().zip(&pts) {
        ensure!(
            fa.len() == fb.len(),
            "{}: point counts differ",
            orig.entry.name
        );
        for (a, b) in fa.iter().zip(fb) {
            let d = (*a - *b).length();
            e.max_pos_cm = e.max_pos_cm.max(d);
            sum += d;
            n += 1;
        }
    }
    e.mean_pos_cm = if n == 0 { 0.0 } else { sum / n as f64 };
    e.smooth = smoothness::measure(&orig.points_cm, &pts, s_m)?;
    Ok(e)
}

/// Writes a motion to `dir/<stem>.amc` (+ `.asf`), reads it back, deletes
/// the files and returns what was read.
pub fn round_trip(
    dir: &Path,
    stem: &str,
    skel: &Skeleton,
    motion: &Motion,
    fps: f64,
) -> Result<(Skeleton, Motion)> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let amc_path = dir.join(format!("{stem}.amc"));
    let asf_path = dir.join(format!("{stem}.asf"));
    clip::save(&amc_path, skel, motion, Some(&asf_path))
        .with_context(|| format!("writing {}", amc_path.display()))?;
    let back = clip::load(&amc_path, Some(&asf_path), Some(fps), &Limits::default())
        .with_context(|| format!("re-reading {}", amc_path.display()));
    // Remove the files even when reading failed; a removal error is secondary.
    let _ = std::fs::remove_file(&amc_path);
    let _ = std::fs::remove_file(&asf_path);
    let back = back?;
    Ok((back.skeleton, back.motion))
}

/// Median encode and decode time per frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Runs per median.
    pub runs: usize,
    /// Encode, microseconds per frame.
    pub encode_us: f64,
    /// Decode (container to tracks and channel values), microseconds per frame.
    pub decode_us: f64,
    /// Decode to quaternion tracks only (`Decoder::decode_tracks`, what a
    /// renderer needs), microseconds per frame; `None` where not measured.
    pub quats_us: Option<f64>,
}

impl Timing {
    /// Per-frame medians from the medians of `runs` timed runs over
    /// `frames` frames; `None` when timing was skipped.
    pub fn per_frame(
        runs: usize,
        encode: Option<Duration>,
        decode: Option<Duration>,
        frames: usize,
    ) -> Option<Timing> {
        let us = |d: Duration| d.as_secs_f64() * 1e6 / frames.max(1) as f64;
        Some(Timing {
            runs,
            encode_us: us(encode?),
            decode_us: us(decode?),
            quats_us: None,
        })
    }
}

/// One measured row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The configuration.
    pub setup: Setup,
    /// The settings' `s_min`.
    pub s_min: usize,
    /// Frames the segmenter reads past a segment before closing it.
    pub lookahead: usize,
    /// Entropy-coded motion payload.
    pub payload_bytes: usize,
    /// Whole container, embedded skeleton included.
    pub total_bytes: usize,
    /// Embedded skeleton part of the container.
    pub skeleton_bytes: usize,
    /// Errors of the decoded file.
    pub errors: Errors,
    /// Size of the database the stream refers to (0 without).
    pub db_bytes: usize,
    /// Times, when measured.
    pub timing: Option<Timing>,
    /// The encoder's estimated bits by kind, summed over joints, in
    /// `mocap_codec::SymbolKind::ALL` order.
    pub bits_by_kind: [f64; 7],
}

/// Median of durations (upper median for an even count).
pub fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v.get(v.len() / 2).copied().unwrap_or_default()
}

/// Runs `f` once, or `runs` times with timing; returns the last result and
/// the median duration.
pub fn timed<T>(runs: usize, mut f: impl FnMut() -> Result<T>) -> Result<(T, Option<Duration>)> {
    if runs == 0 {
        return Ok((f()?, None));
    }
    let mut times = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let out = f()?;
        times.push(t0.elapsed());
        last = Some(out);
    }
    match last {
        Some(out) => Ok((out, Some(median(times)))),
        None => bail!("no run"),
    }
}

/// Encodes `clip` under `setup`, decodes the stream, checks the decoder
/// reproduces the encoder's tracks, writes the decoded motion to `scratch`,
/// reads it back and measures its errors. With `runs > 0` encode and decode
/// are each repeated `runs` times and their medians reported.
pub fn measure(
    clip: &Loaded,
    setup: Setup,
    db: &Database,
    scratch: &Path,
    runs: usize,
) -> Result<(Row, Encoded)> {
    let settings = setup.settings();
    let encoder = Encoder::new(Some(db), settings.clone())?;
    let (enc, te) = timed(runs, || Ok(encoder.encode(&clip.skeleton, &clip.motion)?))?;
    let decoder = Decoder::new(Some(db));
    let (dec, td) = timed(runs, || Ok(decoder.decode(&enc.bytes, None)?))?;
    ensure!(
        dec.tracks == enc.decoded,
        "{} {}: decoder output differs from the encoder's reconstruction",
        clip.entry.name,
        setup.slug()
    );
    let stem = format!("{}_{}", clip.entry.name, setup.slug());
    let (skel, motion) = round_trip(scratch, &stem, &dec.skeleton, &dec.motion, clip.entry.fps)?;
    let errors = errors(
        clip,
        &skel,
        &motion,
        &settings.thresholds.body_map,
        seam_grid(&settings),
    )?;
    let mut timing = Timing::per_frame(runs, te, td, clip.frames());
    if let Some(t) = &mut timing {
        let (_, tq) = timed(runs, || Ok(decoder.decode_tracks(&enc.bytes, None)?))?;
        t.quats_us = tq.map(|d| d.as_secs_f64() * 1e6 / clip.frames().max(1) as f64);
    }
    let r = &enc.report;
    let mut bits_by_kind = [0.0; 7];
    for j in &r.joints {
        for (sum, b) in bits_by_kind.iter_mut().zip(j.estimated_bits) {
            *sum += b;
        }
    }
    let row = Row {
        setup,
        s_min: settings.segments.s_min(),
        lookahead: lookahead(&settings),
        payload_bytes: r.payload_bytes,
        total_bytes: r.total_bytes,
        skeleton_bytes: r.skeleton_bytes,
        errors,
        db_bytes: if settings.use_database {
            db.encoded_len()
        } else {
            0
        },
        timing,
        bits_by_kind,
    };
    Ok((row, enc))
}
