//! The versioned container around a coded clip.
//!
//! Layout (little-endian; `varint` = unsigned LEB128):
//!
//! ```text
//! magic "MOCZ" | version u8 | flags u8 (bit0 skeleton embedded, bit1 paper residual rule,
//!   bit2 zero-crossing segmentation with transmitted lengths, bit3 intra period present,
//!   bit4 seam blend present, bit5 rotation tracks filtered in the loop,
//!   bit6 intra seams blended)
//! t_l f64 | t_u_ratio f64 | t_pos (skeleton units) f64 | s_m varint | s_min varint
//!   [intra period varint, only with flag bit3; absent means 0]
//!   [seam blend frames varint, only with flag bit4; absent means 0]
//! database fingerprint u64 (0: no database used)
//! fps f64 | frame_time f64 | frames varint | angle unit u8 | first AMC frame number varint
//! skeleton kind u8 (0 ASF text, 1 BVH text, 2 compact ASF, 3 compact BVH)
//!   embedded, kind 0/1: raw length varint | deflated text (length-prefixed)
//!   embedded, kind 2/3: compact skeleton (length-prefixed, see `skeleton`)
//!   else (kind 0/1):    skeleton fingerprint u64
//! AMC header: line count varint | lines (length-prefixed)
//! body groups: ceil(joints / 8) bytes, bit set = upper body
//! payload: length-prefixed mixed entropy stream
//! CRC32 (IEEE) of everything before it, u32
//! ```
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
/// Container format version.
pub const VERSION: u8 = 1;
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
    w.u8(VERSION);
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
    w.u8(flags);
    w.f64(h.t_l);
    w.f64(h.t_u_ratio);
    w.f64(h.t_pos);
    w.varint(h.s_m as u64);
    w.varint(h.s_min as u64);
    if h.intra_period != 0 {
        w.varint(h.intra_period as u64);
    }
    if h.seam_blend != 0 {
        w.varint(h.seam_blend as u64);
    }
    w.u64(h.database);
    w.f64(h.fps);
    w.f64(h.frame_time);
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
        w.bytes(l.as_bytes());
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
    if version != VERSION {
        return Err(Error::Unsupported(format!(
            "container version {version} (this decoder reads {VERSION})"
        )));
    }
    let computed = crc32fast::hash(body);
    if computed != stored {
        return Err(Error::Checksum { stored, computed });
    }
    let flags = r.u8("flags")?;
    if flags & !127 != 0 {
        return Err(Error::Unsupported(format!("flags {flags:#04x}")));
    }
    let t_l = r.f64("t_l")?;
    let t_u_ratio = r.f64("t_u_ratio")?;
    let t_pos = r.f64("t_pos")?;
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
    let database = r.u64("database fingerprint")?;
    let fps = r.f64("fps")?;
    let frame_time = r.f64("frame time")?;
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
    if kind > 3 || (kind > 1 && !embedded) {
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
        let b = r.bytes("AMC header line", MAX_HEADER_LINE_BYTES as u64)?;
        let s =
            std::str::from_utf8(b).map_err(|_| Error::malformed("AMC header line is not UTF-8"))?;
        amc_header.push(s.to_string());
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
        },
        skeleton,
        payload,
    })
}
