//! The database file format.
//!
//! ```text
//! offset  size  field
//! 0       6     magic b"MCPDB\0"
//! 6       2     format version, u16 little-endian (currently 1)
//! 8       8     fingerprint, u64 little-endian: fingerprint(version, body)
//! 16      4     body length in bytes, u32 little-endian
//! 20      ...   body
//! ```
//!
//! The body is a sequence of postcard values (varint integers, little-endian floats,
//! length-prefixed UTF-8 strings). Counts are explicit fields written before the items
//! they count, so the decoder checks each against [`Limits`] and against the bytes left
//! before allocating anything for it:
//!
//! ```text
//! BodyHeader { frames, k_min, k_max: u32, err_threshold: f64, seed: u64,
//!              max_iterations, min_segments, clip_count, joint_count: u32 }
//! clip_count x str                                    training clip names
//! joint_count x {
//!     JointHeader { name: str, dof: u8, primitive_count: u32,
//!                   training_error: Option<f64> }
//!     primitive_count x frames x [f32; 4]             (x, y, z, w)
//!     primitive_count x u32                           usage counts
//! }
//! ```
//!
//! The encoding of a given database is unique (the decoder rejects any other byte string
//! that would decode to the same values), so the fingerprint identifies the content.

use glam::DQuat;
use serde::{Deserialize, Serialize};

use crate::db::{JointParts, JointPrimitives, TrainParams};
use crate::rng::mix64;
use crate::train::JointSpec;
use crate::{Error, Limits, Result};

/// Magic bytes at the start of every database file.
pub const MAGIC: [u8; 6] = *b"MCPDB\0";

/// The format version this crate writes and reads.
pub const FORMAT_VERSION: u16 = 1;

/// Bytes before the body.
pub const HEADER_LEN: usize = 20;

/// Encoded size of one stored quaternion (four f32).
const QUAT_BYTES: u64 = 16;

#[derive(Serialize, Deserialize)]
struct BodyHeader {
    frames: u32,
    k_min: u32,
    k_max: u32,
    err_threshold: f64,
    seed: u64,
    max_iterations: u32,
    min_segments: u32,
    clip_count: u32,
    joint_count: u32,
}

#[derive(Serialize, Deserialize)]
struct JointHeader<'a> {
    name: &'a str,
    dof: u8,
    primitive_count: u32,
    training_error: Option<f64>,
}

/// 64-bit fingerprint of a body.
///
/// The body is read as little-endian 64-bit words (the last one zero-padded); each step
/// `h = rotl((h ^ mix(w)) * C, 29)` is a bijection of `h` for a fixed word and gives
/// different results for different words, so any change confined to one word always
/// changes the result. The length is folded in at the end and `mix` is the SplitMix64
/// finalizer. Not cryptographic: it detects corruption and identifies content.
pub fn fingerprint(version: u16, body: &[u8]) -> u64 {
    const C: u64 = 0x9E37_79B9_7F4A_7C15;
    let word = |c: &[u8]| c.iter().rev().fold(0u64, |a, &b| (a << 8) | u64::from(b));
    let mut h = mix64(0x4D43_5044_4246_5052 ^ u64::from(version));
    for chunk in body.chunks(8) {
        h = (h ^ mix64(word(chunk))).wrapping_mul(C).rotate_left(29);
    }
    mix64(h ^ body.len() as u64)
}

fn u32_of(v: usize, what: &str) -> Result<u32> {
    u32::try_from(v).map_err(|_| Error::InvalidArgument(format!("{what} {v} exceeds u32")))
}

fn put<T: Serialize + ?Sized>(out: &mut Vec<u8>, value: &T) -> Result<()> {
    let buf = std::mem::take(out);
    *out = postcard::to_extend(value, buf).map_err(|e| Error::Encode(e.to_string()))?;
    Ok(())
}

pub(crate) fn encode_body(params: &TrainParams, joints: &[JointPrimitives]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    put(
        &mut out,
        &BodyHeader {
            frames: u32_of(params.frames, "frames")?,
            k_min: u32_of(params.k_min, "k_min")?,
            k_max: u32_of(params.k_max, "k_max")?,
            err_threshold: params.err_threshold,
            seed: params.seed,
            max_iterations: u32_of(params.max_iterations, "max_iterations")?,
            min_segments: u32_of(params.min_segments, "min_segments")?,
            clip_count: u32_of(params.clip_names.len(), "clip count")?,
            joint_count: u32_of(joints.len(), "joint count")?,
        },
    )?;
    for name in &params.clip_names {
        put(&mut out, name.as_str())?;
    }
    for j in joints {
        put(
            &mut out,
            &JointHeader {
                name: &j.spec().name,
                dof: j.spec().dof,
                primitive_count: u32_of(j.primitive_count(), "primitive count")?,
                training_error: j.training_error(),
            },
        )?;
        for q in j.quats() {
            // Exact: stored values are f32-representable.
            put(&mut out, &[q.x as f32, q.y as f32, q.z as f32, q.w as f32])?;
        }
        for u in j.usage() {
            put(&mut out, u)?;
        }
    }
    Ok(out)
}

/// Header plus body.
pub(crate) fn frame(fingerprint: u64, body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + body.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&fingerprint.to_le_bytes());
    // `Database::from_parts` rejects bodies beyond u32::MAX bytes, so this is exact.
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(body);
    out
}

fn le_u64(b: &[u8]) -> u64 {
    b.iter().rev().fold(0u64, |a, &x| (a << 8) | u64::from(x))
}

/// Checks the header and returns the body (fingerprint verified).
pub(crate) fn unframe<'a>(bytes: &'a [u8], limits: &Limits) -> Result<&'a [u8]> {
    Limits::check("input bytes", bytes.len() as u64, limits.max_bytes)?;
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes.get(..magic_len) != MAGIC.get(..magic_len) {
        return Err(Error::BadMagic);
    }
    let (Some(header), Some(body)) = (bytes.get(..HEADER_LEN), bytes.get(HEADER_LEN..)) else {
        return Err(Error::Truncated { what: "header" });
    };
    let version = le_u64(header.get(6..8).unwrap_or_default()) as u16;
    if version != FORMAT_VERSION {
        return Err(Error::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let stored = le_u64(header.get(8..16).unwrap_or_default());
    let body_len = le_u64(header.get(16..20).unwrap_or_default());
    if (body.len() as u64) < body_len {
        return Err(Error::Truncated { what: "body" });
    }
    if body.len() as u64 > body_len {
        return Err(Error::Malformed {
            what: "file",
            detail: format!("{} bytes after the body", body.len() as u64 - body_len),
        });
    }
    let computed = fingerprint(version, body);
    if stored != computed {
        return Err(Error::FingerprintMismatch { stored, computed });
    }
    Ok(body)
}

/// A cursor over postcard values.
struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take<T: Deserialize<'a>>(&mut self, what: &'static str) -> Result<T> {
        match postcard::take_from_bytes::<T>(self.rest) {
            Ok((v, rest)) => {
                self.rest = rest;
                Ok(v)
            }
            Err(postcard::Error::DeserializeUnexpectedEnd) => Err(Error::Truncated { what }),
            Err(e) => Err(Error::Malformed {
                what,
                detail: e.to_string(),
            }),
        }
    }

    /// Checks that `count` items of at least `min_bytes` each can still follow.
    fn ensure(&self, count: u64, min_bytes: u64, what: &'static str) -> Result<()> {
        if count.saturating_mul(min_bytes) > self.rest.len() as u64 {
            Err(Error::Truncated { what })
        } else {
            Ok(())
        }
    }

    fn name(&mut self, what: &'static str, limits: &Limits) -> Result<String> {
        let s: &str = self.take(what)?;
        Limits::check(what, s.len() as u64, limits.max_name_len)?;
        Ok(s.to_owned())
    }
}

pub(crate) fn decode_body(body: &[u8], limits: &Limits) -> Result<(TrainParams, Vec<JointParts>)> {
    let mut r = Reader { rest: body };
    let h: BodyHeader = r.take("body header")?;
    Limits::check(
        "frames per primitive",
        h.frames.into(),
        limits.max_frames_per_primitive,
    )?;
    if h.frames == 0 {
        return Err(Error::Malformed {
            what: "body header",
            detail: "zero frames per primitive".into(),
        });
    }
    let frames = h.frames as usize;

    Limits::check("clip count", h.clip_count.into(), limits.max_clips)?;
    r.ensure(h.clip_count.into(), 1, "clip names")?;
    let mut clip_names = Vec::with_capacity(h.clip_count as usize);
    for _ in 0..h.clip_count {
        clip_names.push(r.name("clip name", limits)?);
    }

    Limits::check("joint count", h.joint_count.into(), limits.max_joints)?;
    // A joint header is at least 4 bytes (name length, dof, count, option tag).
    r.ensure(h.joint_count.into(), 4, "joints")?;
    let mut joints = Vec::with_capacity(h.joint_count as usize);
    for _ in 0..h.joint_count {
        let jh: JointHeader<'_> = r.take("joint header")?;
        Limits::check("joint name", jh.name.len() as u64, limits.max_name_len)?;
        let spec = JointSpec::new(jh.name, jh.dof);
        let k = u64::from(jh.primitive_count);
        Limits::check("primitives per joint", k, limits.max_primitives)?;
        // Quaternions plus at least one byte per usage count must still be there.
        r.ensure(k, u64::from(h.frames) * QUAT_BYTES + 1, "primitives")?;
        let mut primitives = Vec::with_capacity(k as usize);
        for _ in 0..k {
            let mut prim = Vec::with_capacity(frames);
            for _ in 0..frames {
                let [x, y, z, w]: [f32; 4] = r.take("primitive")?;
                prim.push(DQuat::from_xyzw(
                    f64::from(x),
                    f64::from(y),
                    f64::from(z),
                    f64::from(w),
                ));
            }
            primitives.push(prim);
        }
        let mut usage = Vec::with_capacity(k as usize);
        for _ in 0..k {
            usage.push(r.take::<u32>("usage count")?);
        }
        joints.push(JointParts {
            spec,
            primitives,
            usage,
            training_error: jh.training_error,
        });
    }
    if !r.rest.is_empty() {
        return Err(Error::NonCanonical);
    }
    let params = TrainParams {
        frames,
        k_min: h.k_min as usize,
        k_max: h.k_max as usize,
        err_threshold: h.err_threshold,
        seed: h.seed,
        max_iterations: h.max_iterations as usize,
        min_segments: h.min_segments as usize,
        clip_names,
    };
    Ok((params, joints))
}
