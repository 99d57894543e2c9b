//! What the pages draw: a skeleton reduced to points and bones, world
//! positions per frame in centimetres, and their compact packing (16-bit
//! quantization in a shared bounding box, frame deltas, zlib, base64).

use glam::DVec3;
use mocap_io::clip::Clip;
use mocap_io::{fk, Motion, Skeleton};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::Limits;

/// A skeleton as the pages draw it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// Joint names, in skeleton order.
    pub joints: Vec<String>,
    /// Per joint: lower body (threshold `t_L`) or not (`t_U`).
    pub lower: Vec<bool>,
    /// Number of points: every joint origin (index = joint index), then the
    /// tips of leaf joints.
    pub points: usize,
    /// Joint whose tip each point after the origins is.
    pub tip_of: Vec<usize>,
    /// Bones as `[from point, to point, owner joint]`; the owner is the joint
    /// whose global rotation carries the bone.
    pub bones: Vec<[usize; 3]>,
}

impl Figure {
    /// The figure of a skeleton: bones from each parent's origin to its
    /// children's origins, plus origin-to-tip bones of leaves.
    pub fn of(skel: &Skeleton) -> Figure {
        let n = skel.joints.len();
        let children = skel.children();
        let mut bones = Vec::new();
        for (j, joint) in skel.joints.iter().enumerate() {
            if let Some(p) = joint.parent {
                bones.push([p, j, p]);
            }
        }
        let mut tip_of = Vec::new();
        for (j, joint) in skel.joints.iter().enumerate() {
            let leaf = children.get(j).map_or(true, Vec::is_empty);
            if joint.tip.is_some() && leaf {
                bones.push([j, n + tip_of.len(), j]);
                tip_of.push(j);
            }
        }
        let map = mocap_codec::BodyMap::default();
        Figure {
            joints: skel.joints.iter().map(|j| j.name.clone()).collect(),
            lower: skel
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| map.group(i, &j.name) == mocap_codec::BodyGroup::Lower)
                .collect(),
            points: n + tip_of.len(),
            tip_of,
            bones,
        }
    }
}

/// Centimetres per skeleton unit: the ASF unit, else 1 (BVH states none).
pub fn cm_per_unit(skel: &Skeleton) -> f64 {
    skel.units.cm_per_unit().unwrap_or(1.0)
}

/// World positions of a figure's points, frame-major, in centimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct Positions {
    /// Frames.
    pub frames: usize,
    /// Points per frame.
    pub points: usize,
    /// `values[f * points + p]`.
    pub values: Vec<DVec3>,
}

impl Positions {
    /// Computes positions with forward kinematics.
    pub fn of(skel: &Skeleton, motion: &Motion, fig: &Figure, limits: &Limits) -> Result<Self> {
        check(
            "frames",
            motion.frame_count() as u64,
            limits.max_frames as u64,
        )?;
        check("points", fig.points as u64, limits.max_points as u64)?;
        let cm = cm_per_unit(skel);
        let poses = fk::poses(skel, motion)?;
        let mut values = Vec::with_capacity(poses.len() * fig.points);
        for pose in &poses {
            values.extend(pose.origins.iter().map(|o| *o * cm));
            for &j in &fig.tip_of {
                let t = pose.tips.get(j).copied().flatten();
                let o = pose.origins.get(j).copied().unwrap_or(DVec3::ZERO);
                values.push(t.unwrap_or(o) * cm);
            }
        }
        Ok(Positions {
            frames: poses.len(),
            points: fig.points,
            values,
        })
    }

    /// Point `p` at frame `f`.
    pub fn get(&self, f: usize, p: usize) -> Option<DVec3> {
        if p >= self.points {
            return None;
        }
        self.values.get(f * self.points + p).copied()
    }
}

pub(crate) fn check(what: &'static str, found: u64, limit: u64) -> Result<()> {
    if found > limit {
        Err(Error::LimitExceeded { what, limit, found })
    } else {
        Ok(())
    }
}

/// The quantization box shared by every clip of a page: 16 bits per axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuantBox {
    /// Lower corner (cm).
    pub min: [f64; 3],
    /// Centimetres per quantization step, per axis.
    pub scale: [f64; 3],
}

impl QuantBox {
    /// The box enclosing every position given.
    pub fn enclosing<'a>(sets: impl IntoIterator<Item = &'a Positions>) -> QuantBox {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for s in sets {
            for v in &s.values {
                if v.is_finite() {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            lo = DVec3::ZERO;
            hi = DVec3::ONE;
        }
        let ext = (hi - lo).max(DVec3::splat(1e-6));
        QuantBox {
            min: lo.to_array(),
            scale: (ext / 65535.0).to_array(),
        }
    }

    /// Quantizes one coordinate to `-32768..=32767`.
    pub fn quantize(&self, axis: usize, x: f64) -> i16 {
        let (m, s) = match (self.min.get(axis), self.scale.get(axis)) {
            (Some(m), Some(s)) => (*m, *s),
            _ => return 0,
        };
        let q = ((x - m) / s).round();
        let q = if q.is_finite() {
            q.clamp(0.0, 65535.0)
        } else {
            0.0
        };
        (q as i32 - 32768) as i16
    }

    /// The centre of a quantization cell.
    pub fn dequantize(&self, axis: usize, q: i16) -> f64 {
        let (m, s) = match (self.min.get(axis), self.scale.get(axis)) {
            (Some(m), Some(s)) => (*m, *s),
            _ => return 0.0,
        };
        m + (f64::from(q) + 32768.0) * s
    }

    /// Quantizes a whole position set, frame-major, x y z interleaved.
    pub fn quantize_all(&self, pos: &Positions) -> Vec<i16> {
        let mut out = Vec::with_capacity(pos.values.len() * 3);
        for v in &pos.values {
            for a in 0..3 {
                out.push(self.quantize(a, v[a]));
            }
        }
        out
    }
}

/// Packs quantized positions: each value minus the same value one frame
/// earlier (wrapping), little-endian, zlib, base64. Motion is smooth, so the
/// deltas are small and deflate well.
pub fn pack_positions(q: &[i16], values_per_frame: usize) -> String {
    let mut bytes = Vec::with_capacity(q.len() * 2);
    for (i, &v) in q.iter().enumerate() {
        let prev = if i >= values_per_frame {
            q.get(i - values_per_frame).copied().unwrap_or(0)
        } else {
            0
        };
        bytes.extend_from_slice(&v.wrapping_sub(prev).to_le_bytes());
    }
    pack_bytes(&bytes)
}

/// Packs `q` as its difference from `reference` (wrapping), for distorted
/// versions of one original: the differences are mostly tiny.
pub fn pack_difference(q: &[i16], reference: &[i16]) -> String {
    let mut bytes = Vec::with_capacity(q.len() * 2);
    for (i, &v) in q.iter().enumerate() {
        let r = reference.get(i).copied().unwrap_or(0);
        bytes.extend_from_slice(&v.wrapping_sub(r).to_le_bytes());
    }
    pack_bytes(&bytes)
}

/// Packs unsigned 16-bit values (little-endian, zlib, base64).
pub fn pack_u16(values: &[u16]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    pack_bytes(&bytes)
}

/// zlib at a fixed level, then base64: the same bytes on every platform.
pub fn pack_bytes(bytes: &[u8]) -> String {
    base64(&miniz_oxide::deflate::compress_to_vec_zlib(bytes, 9))
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [
            c.first().copied().unwrap_or(0),
            c.get(1).copied().unwrap_or(0),
            c.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                out.push(char::from(A[((n >> (18 - 6 * k)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The packed positions of one clip, ready to embed.
#[derive(Debug, Clone, Serialize)]
pub struct PackedClip {
    /// Label shown above the clip.
    pub label: String,
    /// Frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
    /// What to draw.
    pub figure: Figure,
    /// [`pack_positions`] of the quantized positions.
    pub pos: String,
}

/// Loads nothing: poses a clip and returns its figure and positions.
pub fn pose_clip(clip: &Clip, limits: &Limits) -> Result<(Figure, Positions)> {
    let fig = Figure::of(&clip.skeleton);
    let pos = Positions::of(&clip.skeleton, &clip.motion, &fig, limits)?;
    Ok((fig, pos))
}

/// A motion cut to frames `start..start + len` (clamped to the clip).
pub fn excerpt(motion: &Motion, start: usize, len: usize) -> Motion {
    let n = motion.frame_count();
    let s = start.min(n);
    let e = s.saturating_add(len).min(n);
    let c = motion.channels;
    let mut m = motion.clone();
    m.values = motion.values.get(s * c..e * c).unwrap_or(&[]).to_vec();
    m.first_frame_number = motion.first_frame_number.saturating_add(s as u64);
    m
}

/// Serializes to JSON that is safe inside a `<script>` element.
pub(crate) fn script_json<T: Serialize>(v: &T) -> Result<String> {
    Ok(serde_json::to_string(v)?.replace("</", "<\\/"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (i, o) in cases {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn quantization_error_is_half_a_step() {
        let pos = Positions {
            frames: 2,
            points: 2,
            values: vec![
                DVec3::new(-100.0, 0.0, 3.0),
                DVec3::new(50.0, 180.0, -40.0),
                DVec3::new(12.345, 99.9, 0.0),
                DVec3::new(0.0, 1.0, 2.0),
            ],
        };
        let b = QuantBox::enclosing([&pos]);
        for v in &pos.values {
            for a in 0..3 {
                let back = b.dequantize(a, b.quantize(a, v[a]));
                assert!((back - v[a]).abs() <= b.scale[a] * 0.5 + 1e-12);
            }
        }
        assert_eq!(b.quantize(0, f64::NAN), -32768);
        assert_eq!(b.quantize(0, 1e9), 32767);
    }

    #[test]
    fn excerpt_clamps() {
        let mut m = Motion::new(2, 30.0, mocap_io::AngleUnit::Degrees);
        for f in 0..5 {
            m.push_frame(&[f as f64, 0.0]).unwrap();
        }
        assert_eq!(excerpt(&m, 1, 2).values, vec![1.0, 0.0, 2.0, 0.0]);
        assert_eq!(excerpt(&m, 4, 9).frame_count(), 1);
        assert_eq!(excerpt(&m, 9, 9).frame_count(), 0);
    }
}
