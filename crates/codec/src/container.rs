//! The versioned container around a coded clip.
//!
//! Layout, versions 2 and 3 (little-endian; `varint` = unsigned LEB128; `num` = a
//! positive number: tag u8, 0 = f64 follows, 1..=23 = the decimal `m / 10^(tag - 1)`
//! with `m` a varint in 1..2^53, computed as that one f64 division):
//!
//! ```text
//! magic "MOCZ" | version u8 | flags u8 (bit0 skeleton embedded, bit1 paper residual rule,
//!   bit2 zero-crossing segmentation with transmitted lengths, bit3 intra period present,
//!   bit4 seam blend present, bit5 rotation tracks filtered in the loop,
//!   bit6 intra seams blended, bit7 trained payload models)
//! t_l num | t_u_ratio num | t_pos (skeleton units) num | s_m varint | s_min varint
//!   [intra period varint, only with flag bit3; absent means 0]
//!   [seam blend frames varint, only with flag bit4; absent means 0]
//! database u8: 0 none, 1 fingerprint u64 follows, 2 the built-in database of
//!   format 2 (fingerprint e5c2065272888ae5)
//! [payload models u8, only with flag bit7: bit0 pooled (else per joint class);
//!   bits 1-7: 0 fingerprint u64 follows, 1 the first built-in payload models
//!   (fingerprint `BUILTIN_PAYLOAD_MODELS_V1`, e17f7a90296e028e), 2 the second
//!   (`BUILTIN_PAYLOAD_MODELS_V2`, 567181aaf5943c86), 3 those with cross-joint
//!   contexts trained at S_M 32 (`BUILTIN_PAYLOAD_MODELS_V3`, 453fe37acf31bb34),
//!   4 today's, trained at S_M 64 (`BUILTIN_PAYLOAD_MODELS`, c34b28533dfbeb1a)]
//! fps num | frame_time: tag 24 = exactly 1 / fps, else a num | frames varint
//!   | angle unit u8 | first AMC frame number varint
//! skeleton kind u8 (0 ASF text, 1 BVH text, 2 compact ASF, 3 compact BVH)
//!   embedded, kind 0/1: raw length varint | deflated text (length-prefixed)
//!   embedded, kind 2/3: compact skeleton (length-prefixed, see `skeleton`)
//!   else (kind 0/1):    skeleton fingerprint u64
//! AMC header: line count varint | per line a tag u8: 0 text (length-prefixed),
//!   1 ":FULLY-SPECIFIED", 2 ":DEGREES", 3 ":RADIANS", 4 "#!OML:ASF " then the
//!   rest (length-prefixed)
//! body groups: ceil(joints / 8) bytes, bit set = upper body
//! payload: length-prefixed mixed entropy stream
//! CRC32 (IEEE) of everything before it, u32
//! ```
//!
//! Version 3 differs from version 2 in the payload alone: each joint's
//! rotation coefficients are coded in contexts that also see its reference
//! joints' coefficients ([`Settings::joint_contexts`](crate::Settings::joint_contexts)).
//!
//! Version 1 (still read) has the same fields in plain form: every `num` and
//! the frame time an f64, the database fingerprint a u64, every AMC header
//! line length-prefixed text. Version 2 saves 56 B on a CMU AMC clip (its
//! fixed header is about 110 B, most of it the AMC file's first line).
//!
//! The skeleton travels in the compact form of [`crate::skeleton`] when that
//! gives it back exactly and is smaller, else as the text this project's own
//! writers produce (ASF, or a BVH hierarchy with no frames), deflated;
//! decoding parses text with the ordinary parsers, and a compact skeleton is
//! written back as that text and re-read, so a hostile skeleton meets the
//! same checks as a file. Either way the fingerprint is that of the text.

use mocap_io::{AngleUnit, Convention, Skeleton};

use crate::bytes::{ByteReader, ByteWriter};
use crate::error::{Error, Result};
use crate::settings::{BodyGroup, ResidualMode, Segmentation};
use crate::Limits;

/// Container magic bytes.
pub const MAGIC: [u8; 4] = *b"MOCZ";
/// Container format version written (with cross-joint contexts; without,
/// version 2 is written, as before they existed).
pub const VERSION: u8 = 3;
/// The version without cross-joint contexts, still written without them.
const VERSION_2: u8 = 2;
/// The first version, still read.
const VERSION_1: u8 = 1;
/// Database fingerprint a version-2 container names by tag 2 alone.
pub const BUILTIN_DATABASE_V2: u64 = 0xe5c2_0652_7288_8ae5;
/// Payload models a container names by tag 4 alone: the built-in ones
/// ([`crate::stream::models::default_payload_models`]), with cross-joint
/// contexts, trained at the default `S_M` (64).
pub const BUILTIN_PAYLOAD_MODELS: u64 = 0xc34b_2853_3dfb_eb1a;
/// Payload models a container names by tag 3 alone: the built-in ones with
/// cross-joint contexts trained at the paper's `S_M` (32), which encoders
/// with short windows use.
pub const BUILTIN_PAYLOAD_MODELS_V3: u64 = 0x453f_e37a_cf31_bb34;
/// Payload models a container names by tag 2 alone: the built-in ones
/// without cross-joint contexts (still written by encoders with
/// [`Settings::joint_contexts`](crate::Settings::joint_contexts) off).
pub const BUILTIN_PAYLOAD_MODELS_V2: u64 = 0x5671_81aa_f594_3c86;
/// Payload models a container names by tag 1 alone: the built-in ones of the
/// first release with payload models (still read).
pub const BUILTIN_PAYLOAD_MODELS_V1: u64 = 0xe17f_7a90_296e_028e;

/// Trained models a container's payload is coded with (tables the payload
/// may replace by its own; see [`Settings::trained_tables`](crate::Settings::trained_tables)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PayloadModels {
    /// Fingerprint of the models ([`crate::stream::StreamModels::fingerprint`]).
    pub fingerprint: u64,
    /// One mode and one rotation coefficient model for every joint, instead
    /// of one per joint class.
    pub pooled: bool,
}

/// Exact powers of ten for the decimal numbers (10^22 is the last exact f64).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];
/// Largest decimal mantissa (every integer below it is an exact f64).
const MAX_MANTISSA: u64 = 1 << 53;
/// Frame-time tag: exactly `1 / fps`.
const RECIPROCAL_TAG: u8 = 24;
/// AMC header lines with a code of their own (tags 1..=3).
const AMC_LINES: [&str; 3] = [":FULLY-SPECIFIED", ":DEGREES", ":RADIANS"];
/// AMC header line prefix with a code of its own (tag 4).
const AMC_PREFIX: &str = "#!OML:ASF ";

/// The shortest decimal `m / 10^e` that is exactly `v` (writers' side of
/// `num`).
fn short_decimal(v: f64) -> Option<(u64, u8)> {
    if !(v.is_finite() && v > 0.0) {
        return None;
    }
    for (e, p) in POW10.iter().enumerate() {
        let m = (v * p).round();
        if m >= 1.0 && m < MAX_MANTISSA as f64 && m / p == v {
            return Some((m as u64, e as u8));
        }
    }
    None
}

/// Writes a `num`.
fn write_num(w: &mut ByteWriter, v: f64) {
    match short_decimal(v) {
        Some((m, e)) => {
            w.u8(e + 1);
            w.varint(m);
        }
        None => {
            w.u8(0);
            w.f64(v);
        }
    }
}

/// Reads the rest of a `num` whose tag is `tag`.
fn read_num_tagged(r: &mut ByteReader<'_>, tag: u8, what: &'static str) -> Result<f64> {
    match tag {
        0 => r.f64(what),
        1..=23 => {
            let m = r.varint(what)?;
            if m == 0 || m >= MAX_MANTISSA {
                return Err(Error::malformed_at(
                    "decimal mantissa out of range",
                    format!("{what}: decimal mantissa {m}"),
                ));
            }
            Ok(m as f64 / POW10[usize::from(tag - 1)])
        }
        t => Err(Error::malformed_at(
            "unknown number form",
            format!("{what}: number tag {t}"),
        )),
    }
}

/// Reads a `num`.
fn read_num(r: &mut ByteReader<'_>, what: &'static str) -> Result<f64> {
    let tag = r.u8(what)?;
    read_num_tagged(r, tag, what)
}
/// Most AMC header lines a container carries.
pub const MAX_HEADER_LINES: usize = 4096;
/// Longest AMC header line a container carries.
pub const MAX_HEADER_LINE_BYTES: usize = 1 << 16;

/// Everything in the container before the payload.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// `t_L`.
    pub t_l: f64,
    /// `t_U / t_L`.
    pub t_u_ratio: f64,
    /// Translation bound in skeleton units.
    pub t_pos: f64,
    /// Longest segment.
    pub s_m: usize,
    /// Shortest segment at a crossing.
    pub s_min: usize,
    /// Residual rule.
    pub residual: ResidualMode,
    /// Segmentation rule.
    pub segmentation: Segmentation,
    /// Intra period of the tracks (see [`crate::Settings::intra_period`]).
    pub intra_period: usize,
    /// Seam blend frames (see [`crate::Settings::seam_blend`]).
    pub seam_blend: usize,
    /// Rotation tracks filtered in the loop (see [`crate::Settings::smoothing`]).
    pub smoothing: bool,
    /// Intra seams blended (see [`crate::Settings::intra_blend`]).
    pub intra_blend: bool,
    /// Database fingerprint, 0 when none was used.
    pub database: u64,
    /// Frames per second.
    pub fps: f64,
    /// Seconds per frame as the source stated it.
    pub frame_time: f64,
    /// Frame count.
    pub frames: usize,
    /// Angle unit of the output motion.
    pub angle: AngleUnit,
    /// First AMC frame number.
    pub first_frame_number: u64,
    /// Fingerprint of the skeleton text.
    pub skeleton_fingerprint: u64,
    /// Whether the skeleton text is embedded.
    pub skeleton_embedded: bool,
    /// Bytes the embedded skeleton takes in the container (0 when not embedded).
    pub skeleton_bytes: usize,
    /// AMC header lines.
    pub amc_header: Vec<String>,
    /// Body group of every joint.
    pub groups: Vec<BodyGroup>,
    /// Trained payload models, `None`: the payload's own tables only.
    pub payload_models: Option<PayloadModels>,
    /// Rotation coefficients coded in contexts of their reference joints'
    /// (see [`Settings::joint_contexts`](crate::Settings::joint_contexts)):
    /// container version 3.
    pub joint_contexts: bool,
}

impl Header {
    /// The motion in the skeleton's own DOFs of decoded `tracks` whose first
    /// frame is frame `first` of the stream, with this header's metadata.
    pub fn motion(
        &self,
        skel: &Skeleton,
        tracks: &mocap_io::tracks::Tracks,
        first: usize,
    ) -> Result<mocap_io::Motion> {
        let mut motion = tracks.to_motion(skel, self.angle, None)?;
        motion.frame_time = self.frame_time;
        motion.fps = self.fps;
        motion.first_frame_number = self.first_frame_number.saturating_add(first as u64);
        motion.amc_header.clone_from(&self.amc_header);
        Ok(motion)
    }
}

/// 64-bit FNV-1a, a stable fingerprint over bytes (the skeleton text and the
/// stream models are fingerprinted with it).
pub use mocap_core::hash::fnv1a;

/// The canonical text of a skeleton (what is embedded and fingerprinted).
pub fn skeleton_text(s: &Skeleton) -> Result<(u8, String)> {
    Ok(match s.convention {
        Convention::Acclaim => (0, mocap_io::asf::write(s)?),
        Convention::Bvh => {
            let m = mocap_io::Motion::new(s.channel_count(), 30.0, AngleUnit::Degrees);
            (1, mocap_io::bvh::write(s, &m)?)
        }
    })
}

/// Writes a whole container; also returns the bytes the embedded skeleton
/// takes (0 when only its fingerprint is written).
pub fn write(h: &Header, skeleton: &Skeleton, payload: &[u8]) -> Result<(Vec<u8>, usize)> {
    let mut w = ByteWriter::default();
    w.buf.extend_from_slice(&MAGIC);
    w.u8(if h.joint_contexts { VERSION } else { VERSION_2 });
    let mut flags = 0u8;
    if h.skeleton_embedded {
        flags |= 1;
    }
    if h.residual == ResidualMode::Paper {
        flags |= 2;
    }
    if h.segmentation == Segmentation::ZeroCrossing {
        flags |= 4;
    }
    if h.intra_period != 0 {
        flags |= 8;
    }
    if h.seam_blend != 0 {
        flags |= 16;
    }
    if h.smoothing {
        flags |= 32;
    }
    if h.intra_blend {
        flags |= 64;
    }
    if h.payload_models.is_some() {
        flags |= 128;
    }
    w.u8(flags);
    write_num(&mut w, h.t_l);
    write_num(&mut w, h.t_u_ratio);
    write_num(&mut w, h.t_pos);
    w.varint(h.s_m as u64);
    w.varint(h.s_min as u64);
    if h.intra_period != 0 {
        w.varint(h.intra_period as u64);
    }
    if h.seam_blend != 0 {
        w.varint(h.seam_blend as u64);
    }
    match h.database {
        0 => w.u8(0),
        BUILTIN_DATABASE_V2 => w.u8(2),
        fp => {
            w.u8(1);
            w.u64(fp);
        }
    }
    if let Some(m) = h.payload_models {
        let pooled = u8::from(m.pooled);
        if m.fingerprint == BUILTIN_PAYLOAD_MODELS {
            w.u8(8 | pooled);
        } else if m.fingerprint == BUILTIN_PAYLOAD_MODELS_V3 {
            w.u8(6 | pooled);
        } else if m.fingerprint == BUILTIN_PAYLOAD_MODELS_V2 {
            w.u8(4 | pooled);
        } else if m.fingerprint == BUILTIN_PAYLOAD_MODELS_V1 {
            w.u8(2 | pooled);
        } else {
            w.u8(pooled);
            w.u64(m.fingerprint);
        }
    }
    write_num(&mut w, h.fps);
    if h.frame_time == 1.0 / h.fps {
        w.u8(RECIPROCAL_TAG);
    } else {
        write_num(&mut w, h.frame_time);
    }
    w.varint(h.frames as u64);
    w.u8(match h.angle {
        AngleUnit::Degrees => 0,
        AngleUnit::Radians => 1,
    });
    w.varint(h.first_frame_number);
    let (kind, text) = skeleton_text(skeleton)?;
    let skel_start;
    if h.skeleton_embedded {
        let mut t = ByteWriter::default();
        t.varint(text.len() as u64);
        t.bytes(&miniz_oxide::deflate::compress_to_vec(text.as_bytes(), 10));
        let mut embedded = (kind, t.buf);
        if let Some((k, c)) = crate::skeleton::encode(skeleton) {
            let mut cw = ByteWriter::default();
            cw.bytes(&c);
            if cw.buf.len() < embedded.1.len() {
                embedded = (k, cw.buf);
            }
        }
        w.u8(embedded.0);
        skel_start = w.buf.len();
        w.buf.extend_from_slice(&embedded.1);
    } else {
        w.u8(kind);
        skel_start = w.buf.len();
        w.u64(fnv1a(text.as_bytes()));
    }
    let skeleton_bytes = if h.skeleton_embedded {
        w.buf.len() - skel_start
    } else {
        0
    };
    w.varint(h.amc_header.len() as u64);
    for l in &h.amc_header {
        if let Some(i) = AMC_LINES.iter().position(|k| k == l) {
            w.u8(i as u8 + 1);
        } else if let Some(rest) = l.strip_prefix(AMC_PREFIX) {
            w.u8(4);
            w.bytes(rest.as_bytes());
        } else {
            w.u8(0);
            w.bytes(l.as_bytes());
        }
    }
    let mut bits = vec![0u8; h.groups.len().div_ceil(8)];
    for (i, g) in h.groups.iter().enumerate() {
        if *g == BodyGroup::Upper {
            bits[i / 8] |= 1 << (i % 8);
        }
    }
    w.buf.extend_from_slice(&bits);
    w.bytes(payload);
    let crc = crc32fast::hash(&w.buf);
    w.u32(crc);
    Ok((w.buf, skeleton_bytes))
}

/// The lines of `amc_header` that a container codes in one byte each (the
/// standard keywords such as `:FULLY-SPECIFIED`), in order: what a stream's
/// repeated headers keep, leaving free text (the `#!OML:ASF` line with its
/// path) to the headers that embed the skeleton.
pub fn keyword_amc_lines(amc_header: &[String]) -> Vec<String> {
    amc_header
        .iter()
        .filter(|l| AMC_LINES.contains(&l.as_str()))
        .cloned()
        .collect()
}

/// A parsed container: header, skeleton and the payload bytes.
#[derive(Debug, Clone)]
pub struct Parsed<'a> {
    /// The header.
    pub header: Header,
    /// The skeleton (embedded, or the one supplied).
    pub skeleton: Skeleton,
    /// The entropy-coded payload.
    pub payload: &'a [u8],
}

/// Parses and checks a container. `skeleton` is used when the stream does not
/// embed one (its fingerprint must match) and ignored otherwise.
pub fn read<'a>(
    bytes: &'a [u8],
    skeleton: Option<&Skeleton>,
    limits: &Limits,
) -> Result<Parsed<'a>> {
    if bytes.len() as u64 > limits.max_stream_bytes {
        return Err(Error::LimitExceeded {
            what: "stream bytes",
            limit: limits.max_stream_bytes,
            found: bytes.len() as u64,
        });
    }
    if bytes.len() < MAGIC.len() || bytes[..4] != MAGIC {
        return Err(Error::malformed("not a mocap-codec stream (bad magic)"));
    }
    if bytes.len() < 10 {
        return Err(Error::Truncated(
            "stream shorter than its fixed header".into(),
        ));
    }
    let body = &bytes[..bytes.len() - 4];
    let mut tail = [0u8; 4];
    tail.copy_from_slice(&bytes[bytes.len() - 4..]);
    let stored = u32::from_le_bytes(tail);
    let mut r = ByteReader::new(body);
    r.take(4, "magic")?;
    let version = r.u8("version")?;
    if !(VERSION_1..=VERSION).contains(&version) {
        return Err(Error::Unsupported(format!(
            "container version {version} (this decoder reads {VERSION_1} to {VERSION})"
        )));
    }
    let v1 = version == VERSION_1;
    let computed = crc32fast::hash(body);
    if computed != stored {
        return Err(Error::Checksum { stored, computed });
    }
    let flags = r.u8("flags")?;
    if v1 && flags & 128 != 0 {
        return Err(Error::Unsupported(format!("flags {flags:#04x}")));
    }
    let num = |r: &mut ByteReader<'_>, what: &'static str| {
        if v1 {
            r.f64(what)
        } else {
            read_num(r, what)
        }
    };
    let t_l = num(&mut r, "t_l")?;
    let t_u_ratio = num(&mut r, "t_u_ratio")?;
    let t_pos = num(&mut r, "t_pos")?;
    if !(t_l > 0.0 && t_u_ratio > 0.0 && t_pos > 0.0) {
        return Err(Error::malformed("non-positive thresholds"));
    }
    let s_m = r.bounded("s_m", limits.max_segment as u64)? as usize;
    let s_min = r.bounded("s_min", s_m as u64)? as usize;
    if s_m < 1 || s_min < 1 {
        return Err(Error::malformed("segment bounds"));
    }
    let intra_period = if flags & 8 != 0 {
        let p = r.bounded("intra period", crate::settings::MAX_INTRA_PERIOD as u64)?;
        if p == 0 {
            return Err(Error::malformed("intra period flag with period 0"));
        }
        p as usize
    } else {
        0
    };
    let seam_blend = if flags & 16 != 0 {
        let b = r.bounded("seam blend", crate::settings::MAX_SEAM_BLEND as u64)?;
        if b == 0 {
            return Err(Error::malformed("seam blend flag with 0 frames"));
        }
        b as usize
    } else {
        0
    };
    if flags & 64 != 0 && (intra_period == 0 || seam_blend == 0) {
        return Err(Error::malformed(
            "intra blend flag without an intra period and a seam blend",
        ));
    }
    let database = if v1 {
        r.u64("database fingerprint")?
    } else {
        match r.u8("database")? {
            0 => 0,
            1 => r.u64("database fingerprint")?,
            2 => BUILTIN_DATABASE_V2,
            t => {
                return Err(Error::malformed_at(
                    "unknown database tag",
                    format!("database tag {t}"),
                ))
            }
        }
    };
    let payload_models = if flags & 128 != 0 {
        let tag = r.u8("payload models")?;
        let pooled = tag & 1 == 1;
        let fingerprint = match tag >> 1 {
            0 => r.u64("payload models fingerprint")?,
            1 => BUILTIN_PAYLOAD_MODELS_V1,
            2 => BUILTIN_PAYLOAD_MODELS_V2,
            3 => BUILTIN_PAYLOAD_MODELS_V3,
            4 => BUILTIN_PAYLOAD_MODELS,
            t => {
                return Err(Error::malformed_at(
                    "unknown payload models tag",
                    format!("payload models tag {t}"),
                ))
            }
        };
        Some(PayloadModels {
            fingerprint,
            pooled,
        })
    } else {
        None
    };
    let fps = num(&mut r, "fps")?;
    let frame_time = if v1 {
        r.f64("frame time")?
    } else {
        match r.u8("frame time")? {
            RECIPROCAL_TAG => 1.0 / fps,
            tag => read_num_tagged(&mut r, tag, "frame time")?,
        }
    };
    if !(fps > 0.0 && frame_time > 0.0) {
        return Err(Error::malformed("non-positive frame rate"));
    }
    let frames = r.bounded("frames", limits.max_frames as u64)? as usize;
    let angle = match r.u8("angle unit")? {
        0 => AngleUnit::Degrees,
        1 => AngleUnit::Radians,
        a => {
            return Err(Error::malformed_at(
                "unknown angle unit",
                format!("angle unit {a}"),
            ))
        }
    };
    let first_frame_number = r.varint("first frame number")?;
    let kind = r.u8("skeleton kind")?;
    let embedded = flags & 1 != 0;
    // The compact kinds exist only embedded.
    if kind > 4 || (kind > 1 && !embedded) {
        return Err(Error::malformed_at(
            "unknown skeleton kind",
            format!("skeleton kind {kind}"),
        ));
    }
    let io_limits = limits.skeleton_io();
    let skel_start = r.pos();
    let (skeleton, fingerprint) = if embedded && kind > 1 {
        let c = r.bytes("compact skeleton", limits.max_skeleton_bytes)?;
        crate::skeleton::decode(kind, c, limits)?
    } else if embedded {
        let raw_len = r.bounded("skeleton text length", limits.max_skeleton_bytes)? as usize;
        let z = r.bytes("skeleton", limits.max_skeleton_bytes)?;
        let text = miniz_oxide::inflate::decompress_to_vec_with_limit(z, raw_len).map_err(|e| {
            Error::malformed_at(
                "embedded skeleton does not inflate",
                format!("skeleton does not inflate: {e:?}"),
            )
        })?;
        if text.len() != raw_len {
            return Err(Error::malformed("skeleton length mismatch"));
        }
        let fp = fnv1a(&text);
        let text = std::str::from_utf8(&text)
            .map_err(|_| Error::malformed("skeleton text is not UTF-8"))?;
        let s = if kind == 0 {
            mocap_io::asf::parse_str(text, &io_limits)?
        } else {
            mocap_io::bvh::parse_str(text, &io_limits)?.skeleton
        };
        (s, fp)
    } else {
        let fp = r.u64("skeleton fingerprint")?;
        let s = skeleton.ok_or(Error::SkeletonRequired(fp))?;
        let (_, text) = skeleton_text(s)?;
        if fnv1a(text.as_bytes()) != fp {
            return Err(Error::SkeletonRequired(fp));
        }
        (s.clone(), fp)
    };
    let skeleton_bytes = if embedded { r.pos() - skel_start } else { 0 };
    let lines = r.bounded("AMC header lines", MAX_HEADER_LINES as u64)? as usize;
    let mut amc_header = Vec::with_capacity(lines.min(64));
    for _ in 0..lines {
        let tag = if v1 { 0 } else { r.u8("AMC header line")? };
        let prefix = match tag {
            0 => "",
            1..=3 => {
                amc_header.push(AMC_LINES[usize::from(tag - 1)].to_string());
                continue;
            }
            4 => AMC_PREFIX,
            t => {
                return Err(Error::malformed_at(
                    "unknown AMC header line tag",
                    format!("AMC header line tag {t}"),
                ))
            }
        };
        let b = r.bytes("AMC header line", MAX_HEADER_LINE_BYTES as u64)?;
        let s =
            std::str::from_utf8(b).map_err(|_| Error::malformed("AMC header line is not UTF-8"))?;
        amc_header.push(format!("{prefix}{s}"));
    }
    let nj = skeleton.joints.len();
    let bits = r.take(nj.div_ceil(8), "body groups")?;
    let groups = (0..nj)
        .map(|i| {
            if bits[i / 8] >> (i % 8) & 1 == 1 {
                BodyGroup::Upper
            } else {
                BodyGroup::Lower
            }
        })
        .collect();
    let payload = r.bytes("payload", limits.max_stream_bytes)?;
    if r.remaining() != 0 {
        return Err(Error::malformed_at(
            "bytes after the payload",
            format!("{} bytes after the payload", r.remaining()),
        ));
    }
    Ok(Parsed {
        header: Header {
            t_l,
            t_u_ratio,
            t_pos,
            s_m,
            s_min,
            segmentation: if flags & 4 != 0 {
                Segmentation::ZeroCrossing
            } else {
                Segmentation::Fixed
            },
            intra_period,
            seam_blend,
            smoothing: flags & 32 != 0,
            intra_blend: flags & 64 != 0,
            residual: if flags & 2 != 0 {
                ResidualMode::Paper
            } else {
                ResidualMode::Bounded
            },
            database,
            fps,
            frame_time,
            frames,
            angle,
            first_frame_number,
            skeleton_fingerprint: fingerprint,
            skeleton_embedded: embedded,
            skeleton_bytes,
            amc_header,
            groups,
            payload_models,
            joint_contexts: version == VERSION,
        },
        skeleton,
        payload,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num_bytes(v: f64) -> Vec<u8> {
        let mut w = ByteWriter::default();
        write_num(&mut w, v);
        w.buf
    }

    #[test]
    fn numbers_come_back_bit_for_bit_and_short_decimals_are_short() {
        let values = [
            0.01,
            2.0,
            120.0,
            1.0 / 120.0,
            0.1 / 5.6444,
            0.3,
            1.0 / 3.0,
            123_456.789,
            1e-300,
            5e-324,
            f64::MIN_POSITIVE,
            1e300,
            f64::MAX,
            9_007_199_254_740_991.0,
            9_007_199_254_740_992.0,
        ];
        for v in values {
            let b = num_bytes(v);
            let mut r = ByteReader::new(&b);
            let back = read_num(&mut r, "v").expect("read");
            assert_eq!(back.to_bits(), v.to_bits(), "{v}");
            assert_eq!(r.remaining(), 0, "{v}");
        }
        for (v, n) in [(0.01, 2), (2.0, 2), (120.0, 2), (0.1, 2), (0.008333, 3)] {
            assert_eq!(num_bytes(v).len(), n, "{v}");
        }
        // Not a short decimal: the f64 itself.
        assert_eq!(num_bytes(1.0 / 3.0).len(), 9);
    }

    #[test]
    fn malformed_numbers_are_errors() {
        let two_53 = [3, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x10];
        let inf = [0, 0, 0, 0, 0, 0, 0, 0xf0, 0x7f];
        let cases: [&[u8]; 5] = [&[1, 0], &[25, 1], &two_53, &inf, &[2]];
        for b in cases {
            let mut r = ByteReader::new(b);
            assert!(read_num(&mut r, "v").is_err(), "{b:?}");
        }
    }

    fn fixture() -> (Header, Skeleton, Vec<u8>) {
        let clip = crate::test_clip();
        let db = crate::default_database().expect("database");
        let enc = crate::Encoder::new(Some(&db), crate::Settings::default())
            .and_then(|e| e.encode(&clip.skeleton, &clip.motion))
            .expect("encode");
        let p = read(&enc.bytes, None, &Limits::default()).expect("read");
        (p.header, clip.skeleton, p.payload.to_vec())
    }

    #[test]
    fn every_header_form_comes_back() {
        let (h, skel, payload) = fixture();
        let lines = |l: &[&str]| l.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let variants = [
            h.clone(),
            Header {
                amc_header: lines(&[
                    "#!OML:ASF x.ASF",
                    "#!OML:ASF ",
                    ":FULLY-SPECIFIED",
                    ":DEGREES",
                    ":RADIANS",
                    ":DEGREES ",
                    "",
                    "# other",
                ]),
                database: 0,
                fps: 29.97,
                frame_time: 0.0333667,
                ..h.clone()
            },
            Header {
                database: 0x0123_4567_89ab_cdef,
                fps: 1.0 / 3.0,
                frame_time: 3.0,
                t_l: 1.0 / 7.0,
                ..h.clone()
            },
            Header {
                joint_contexts: !h.joint_contexts,
                payload_models: None,
                ..h.clone()
            },
        ];
        for v in variants {
            let (bytes, _) = write(&v, &skel, &payload).expect("write");
            let back = read(&bytes, None, &Limits::default()).expect("read");
            assert_eq!(back.header, v);
            assert_eq!(back.payload, &payload[..]);
        }
        // The default clip's built-in database and frame time take a byte each.
        assert_eq!(h.database, BUILTIN_DATABASE_V2);
        assert_eq!(h.frame_time, 1.0 / h.fps);
    }

    #[test]
    fn unknown_tags_are_errors() {
        let (h, skel, payload) = fixture();
        let (bytes, _) = write(&h, &skel, &payload).expect("write");
        // The database tag follows the thresholds, s_m, s_min and the seam
        // blend: find it by writing a header with another database.
        let other = Header {
            database: 0,
            ..h.clone()
        };
        let (b0, _) = write(&other, &skel, &payload).expect("write");
        let at = bytes
            .iter()
            .zip(&b0)
            .position(|(a, b)| a != b)
            .expect("differs");
        assert_eq!((bytes[at], b0[at]), (2, 0));
        let mut bad = bytes.clone();
        bad[at] = 3;
        let n = bad.len() - 4;
        let crc = crc32fast::hash(&bad[..n]);
        bad[n..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            read(&bad, None, &Limits::default()),
            Err(Error::Malformed { .. })
        ));
    }
}
