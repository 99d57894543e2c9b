//! Segment prediction from what the decoder already has, rotation vectors,
//! and the projection onto a joint's DOFs: shared by every encoder and
//! decoder so both compute bit-identical results.

use glam::{DQuat, DVec3};
use mocap_core::detmath;
use mocap_io::rotation::{normalize_slice, AxesProjection};
use mocap_io::{Axis, Convention};

use crate::error::Result;

/// Frames of a normalized primitive.
pub const PRIMITIVE_FRAMES: usize = 16;

/// Residual mode symbols: predictor and whether a residual follows.
pub const MODES: u32 = 8;
/// Translation mode symbols.
pub const TMODES: u32 = 4;

/// How a segment is predicted before any residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Predictor {
    /// Every frame equals the last decoded frame.
    Hold,
    /// The last decoded frame-to-frame change continued at half rate (damped:
    /// measured slightly better than the full rate on the CMU clips).
    Extrapolate,
    /// A database primitive, stretched to the segment length.
    Primitive(u32),
    /// A database primitive's motion relative to its first frame, applied
    /// from the last decoded frame (continuity instead of absolute pose).
    Anchored(u32),
}

impl Predictor {
    /// Mode symbol for this predictor with or without a residual.
    pub fn mode(self, residual: bool) -> u32 {
        let base = match self {
            Predictor::Hold => 0,
            Predictor::Extrapolate => 2,
            Predictor::Primitive(_) => 4,
            Predictor::Anchored(_) => 6,
        };
        base + u32::from(residual)
    }
}

/// Rotation vector (axis * angle) of a unit quaternion, shortest arc.
pub fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-300 {
        return v * 2.0;
    }
    let angle = 2.0 * detmath::atan2(s, q.w);
    v * (angle / s)
}

/// Unit quaternion of a rotation vector.
pub fn exp(v: DVec3) -> DQuat {
    let a = v.length();
    if a < 1e-300 {
        return DQuat::IDENTITY;
    }
    let (s, c) = detmath::sin_cos(a * 0.5);
    let k = s / a;
    DQuat::from_xyzw(v.x * k, v.y * k, v.z * k, c)
}

/// `p(i) * exp(r_i)` for every frame `i` of the rotation residual `res`
/// (3 values per frame), appended to `out`: the bits of [`exp`] and the
/// product frame by frame, four frames at once.
pub fn compose(p: impl Fn(usize) -> DQuat, res: &[f64], out: &mut Vec<DQuat>) {
    let r = |i: usize| DVec3::new(res[3 * i], res[3 * i + 1], res[3 * i + 2]);
    compose_with(p, r, res.len() / 3, |_, q| out.push(q));
}

/// [`compose`] of `n` frames with rotation vectors `r(i)`, each product
/// handed to `emit` with its frame, in frame order.
pub fn compose_with(
    p: impl Fn(usize) -> DQuat,
    r: impl Fn(usize) -> DVec3,
    n: usize,
    mut emit: impl FnMut(usize, DQuat),
) {
    let full = n - n % 4;
    for i in (0..full).step_by(4) {
        let v: [DVec3; 4] = std::array::from_fn(|l| r(i + l));
        let a = v.map(|v| (v.x * v.x + v.y * v.y + v.z * v.z).sqrt());
        // A lane `exp` takes as the identity gets any argument.
        let tiny = a.map(|a| a < 1e-300);
        let half: [f64; 4] = std::array::from_fn(|l| if tiny[l] { 0.5 } else { a[l] * 0.5 });
        let (s, co) = detmath::sin_cos_4(half);
        for l in 0..4 {
            let e = if tiny[l] {
                DQuat::IDENTITY
            } else {
                let k = s[l] / a[l];
                DQuat::from_xyzw(v[l].x * k, v[l].y * k, v[l].z * k, co[l])
            };
            emit(i + l, p(i + l) * e);
        }
    }
    for i in full..n {
        emit(i, p(i) * exp(r(i)));
    }
}

/// A joint's rotation DOFs: decoded rotations are projected onto them so the
/// checked error is the error of what the output file will hold.
#[derive(Debug, Clone)]
pub struct Dofs {
    projection: AxesProjection,
}

impl Dofs {
    /// DOFs with these rotation axes (file order) under a convention.
    pub fn new(axes: Vec<Axis>, convention: Convention) -> Self {
        Dofs {
            projection: AxesProjection::new(&axes, convention),
        }
    }

    /// The rotation the joint's own DOFs can hold closest to `q`.
    #[inline]
    pub fn project(&self, q: DQuat) -> DQuat {
        self.projection.project(q)
    }

    /// [`project`](Self::project) on every rotation of `qs`, in place (the
    /// same bits, several frames at once).
    #[inline]
    pub fn project_slice(&self, qs: &mut [DQuat]) {
        self.projection.project_slice(qs);
    }
}

/// Fills `out` with the rotation prediction of a segment of `len` frames.
#[cfg(test)]
pub fn predict_rotation(
    p: Predictor,
    prev: DQuat,
    prev2: DQuat,
    primitive: Option<&[DQuat]>,
    len: usize,
    out: &mut Vec<DQuat>,
) -> Result<()> {
    predict_rotation_with(p, prev, prev2, primitive, None, len, 0..len, out)
}

/// Frames `frames` of [`predict_rotation`] (a range within `0..len`), with
/// the primitive already resampled to `len` frames where `resampled` has it
/// (from a [`PrimitiveCache`](crate::cache::PrimitiveCache)): each frame's
/// bits are those of the whole prediction, computed alone, so random access
/// predicts only the frames it rebuilds.
#[allow(clippy::too_many_arguments)]
pub fn predict_rotation_with(
    p: Predictor,
    prev: DQuat,
    prev2: DQuat,
    primitive: Option<&[DQuat]>,
    resampled: Option<&[DQuat]>,
    len: usize,
    frames: std::ops::Range<usize>,
    out: &mut Vec<DQuat>,
) -> Result<()> {
    out.clear();
    let frames = frames.start.min(len)..frames.end.min(len);
    let n = frames.len();
    match p {
        Predictor::Hold => out.extend(std::iter::repeat(prev).take(n)),
        Predictor::Extrapolate => {
            let w = log(prev2.inverse() * prev);
            let first = frames.start;
            compose_with(
                |_| prev,
                |i| w * (0.5 * (first + i + 1) as f64),
                n,
                |_, q| out.push(q),
            );
            normalize_slice(out);
        }
        Predictor::Primitive(_) | Predictor::Anchored(_) => {
            let Some(prim) = primitive else {
                // Callers resolve the primitive (and reject unknown ids) first.
                debug_assert!(false, "primitive predictor without a primitive");
                out.extend(std::iter::repeat(prev).take(n));
                return Ok(());
            };
            match resampled {
                Some(r) if r.len() == len => out.extend_from_slice(&r[frames]),
                _ => {
                    mocap_segment::resample(prim, len, out)?;
                    out.truncate(frames.end);
                    out.drain(..frames.start);
                }
            }
            if let (Predictor::Anchored(_), Some(&first)) = (p, prim.first()) {
                let base = prev * first.inverse();
                for q in out.iter_mut() {
                    *q = base * *q;
                }
                normalize_slice(out);
            }
        }
    }
    Ok(())
}

/// Fills `out` with the translation prediction of a segment.
pub fn predict_translation(
    p: Predictor,
    prev: DVec3,
    prev2: DVec3,
    len: usize,
    out: &mut Vec<DVec3>,
) {
    out.clear();
    match p {
        Predictor::Extrapolate => {
            let d = prev - prev2;
            out.extend((0..len).map(|i| prev + d * (i + 1) as f64));
        }
        _ => out.extend(std::iter::repeat(prev).take(len)),
    }
}

/// The seam blend of one rotation segment: its first frames go from the
/// continuation of the previous segment's decoded motion (last frame and
/// last frame-to-frame change, full rate so the velocity carries over)
/// towards the newly decoded frames, with weights `(f + 1) / (frames + 1)`,
/// so the error changes over several frames instead of jumping at the seam. Encoder and decoder apply
/// it to the same DOF-projected frames, so the encoder checks what the
/// decoder outputs.
#[derive(Debug, Clone, Copy)]
pub struct SeamBlend {
    prev: DQuat,
    velocity: DVec3,
    frames: usize,
    /// The continuation on the first frames, computed once: the encoder
    /// asks for it on every trial of the step search.
    cont: [DQuat; CACHED_FRAMES],
}

/// Blended frames whose continuation [`SeamBlend`] keeps (the default
/// blend is 4 frames); later ones are computed when asked for.
const CACHED_FRAMES: usize = 8;

impl SeamBlend {
    /// The blend of `frames` frames after the decoded frames `prev2`, `prev`
    /// (0 frames: none).
    pub fn new(frames: usize, prev: DQuat, prev2: DQuat) -> Self {
        let mut b = SeamBlend {
            prev,
            velocity: DVec3::ZERO,
            frames,
            cont: [DQuat::IDENTITY; CACHED_FRAMES],
        };
        if frames > 0 {
            let v = log(prev2.inverse() * prev);
            b.velocity = v;
            // `continuation` for the cached frames, four at once.
            let n = frames.min(CACHED_FRAMES);
            compose_with(|_| prev, |f| v * (f + 1) as f64, n, |f, q| b.cont[f] = q);
            normalize_slice(&mut b.cont[..n]);
        }
        b
    }

    fn continuation(&self, f: usize) -> DQuat {
        (self.prev * exp(self.velocity * (f + 1) as f64)).normalize()
    }

    /// Frames blended.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The continuation of the previous motion on frame `f` and the weight
    /// of the new frame, or `None` when `f` is not blended.
    pub fn at(&self, f: usize) -> Option<(DQuat, f64)> {
        if f >= self.frames {
            return None;
        }
        // Linear weights: smoothstep ones remove more of the seam but pin
        // the first frames closer to the continuation: 4 % larger payloads
        // at 4 frames, and the transition only moves inside the segment.
        let a = (f + 1) as f64 / (self.frames + 1) as f64;
        let c = match self.cont.get(f) {
            Some(c) => *c,
            None => self.continuation(f),
        };
        Some((c, a))
    }

    /// Output frame `f` for the decoded, DOF-projected frame `x`.
    pub fn apply(&self, f: usize, x: DQuat, dofs: &Dofs) -> DQuat {
        match self.at(f) {
            Some(_) => dofs.project(self.unprojected(f, x)),
            None => x,
        }
    }

    /// Frame `f`'s blend of `x` before the projection (`x` itself where
    /// `f` is not blended).
    #[inline]
    fn unprojected(&self, f: usize, x: DQuat) -> DQuat {
        match self.at(f) {
            Some((c, a)) => (c * exp(log(c.inverse() * x) * a)).normalize(),
            None => x,
        }
    }

    /// Applies the blend to a decoded, DOF-projected segment.
    pub fn apply_all(&self, out: &mut [DQuat], dofs: &Dofs) {
        self.apply_from(0, out, dofs);
    }

    /// Applies the blend to decoded, DOF-projected frames `first..` of a
    /// segment, held in `out`: the bits of [`apply`](Self::apply) on each,
    /// the blended frames projected together.
    pub fn apply_from(&self, first: usize, out: &mut [DQuat], dofs: &Dofs) {
        let n = self.frames.saturating_sub(first).min(out.len());
        let blended = &mut out[..n];
        // `unprojected` frame by frame: the logarithms one by one, the
        // exponentials and products four at once.
        let mut from = [(DQuat::IDENTITY, DVec3::ZERO); CACHED_FRAMES];
        for (i, x) in blended.iter().enumerate().take(CACHED_FRAMES) {
            if let Some((c, a)) = self.at(first + i) {
                from[i] = (c, log(c.inverse() * *x) * a);
            }
        }
        let lanes = n.min(CACHED_FRAMES);
        compose_with(|i| from[i].0, |i| from[i].1, lanes, |i, q| blended[i] = q);
        normalize_slice(&mut blended[..lanes]);
        for (f, q) in (first..).zip(blended.iter_mut()).skip(lanes) {
            *q = self.unprojected(f, *q);
        }
        dofs.project_slice(blended);
    }
}

/// Applies a decoded rotation residual to a prediction and projects to DOFs.
pub fn apply_rotation(pred: &[DQuat], res: &[f64], dofs: &Dofs, out: &mut Vec<DQuat>) {
    out.clear();
    compose(|i| pred[i], &res[..3 * pred.len()], out);
    dofs.project_slice(out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_exp_inverse() {
        for v in [
            DVec3::ZERO,
            DVec3::new(0.1, -0.2, 0.3),
            DVec3::new(3.0, 0.0, 0.0),
        ] {
            let q = exp(v);
            assert!((log(q) - v).length() < 1e-12, "{v:?}");
        }
        let q = DQuat::from_xyzw(0.0, 0.6, 0.0, -0.8);
        assert!(mocap_io::rotation::distance(exp(log(q)), q) < 1e-12);
    }

    #[test]
    fn projection_onto_one_dof() {
        let d = Dofs::new(vec![Axis::X], Convention::Acclaim);
        let q = mocap_io::rotation::axis_quat(Axis::X, 0.5)
            * mocap_io::rotation::axis_quat(Axis::Y, 0.1);
        let p = d.project(q);
        assert!(p.y.abs() < 1e-15 && p.z.abs() < 1e-15);
    }

    #[test]
    fn seam_blend_starts_from_the_continuation() {
        let d = Dofs::new(vec![Axis::Z], Convention::Acclaim);
        let a = mocap_io::rotation::axis_quat(Axis::Z, 0.1);
        let b = mocap_io::rotation::axis_quat(Axis::Z, 0.2);
        let x = mocap_io::rotation::axis_quat(Axis::Z, 1.0);
        let blend = SeamBlend::new(4, b, a);
        // Frame 0: a fifth of the way from the continuation (0.3) to x.
        let want = mocap_io::rotation::axis_quat(Axis::Z, 0.3 + 0.2 * 0.7);
        assert!(mocap_io::rotation::distance(blend.apply(0, x, &d), want) < 1e-12);
        // Past the blend, and without one, frames are unchanged.
        assert_eq!(blend.apply(4, x, &d), x);
        assert_eq!(SeamBlend::new(0, b, a).apply(0, x, &d), x);
    }

    #[test]
    fn four_frame_forms_give_the_bits_of_one_frame_forms() {
        let bits = |q: DQuat| q.to_array().map(f64::to_bits);
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        // Rotation vectors of every size the kernel sees and some it does
        // not (zero, tiny, past a half-turn), so lanes fall back one by one.
        let mut res = Vec::new();
        for i in 0..203 {
            let scale = [0.0, 1e-9, 0.01, 0.3, 2.0, 5.0][i % 6];
            res.extend([next() * scale, next() * scale, next() * scale]);
        }
        let pred: Vec<DQuat> = (0..203)
            .map(|_| DQuat::from_xyzw(next(), next(), next(), next()).normalize())
            .collect();
        let mut out = Vec::new();
        compose(|i| pred[i], &res, &mut out);
        assert_eq!(out.len(), pred.len());
        for (i, q) in out.iter().enumerate() {
            let r = DVec3::new(res[3 * i], res[3 * i + 1], res[3 * i + 2]);
            assert_eq!(bits(*q), bits(pred[i] * exp(r)), "frame {i}");
        }
        // The seam blend: its continuations and its blended frames.
        let d = Dofs::new(vec![Axis::Z, Axis::X], Convention::Acclaim);
        for frames in [1, 4, 7, 10] {
            let blend = SeamBlend::new(frames, pred[1], pred[0]);
            for f in 0..frames.min(CACHED_FRAMES) {
                assert_eq!(bits(blend.cont[f]), bits(blend.continuation(f)));
            }
            for first in [0, 1, 3] {
                let mut x: Vec<DQuat> = pred[2..14].to_vec();
                d.project_slice(&mut x);
                let mut got = x.clone();
                blend.apply_from(first, &mut got, &d);
                for (i, (g, x)) in got.iter().zip(&x).enumerate() {
                    let want = blend.apply(first + i, *x, &d);
                    assert_eq!(bits(*g), bits(want), "{frames} frames, from {first}, {i}");
                }
            }
        }
    }

    #[test]
    fn extrapolation_continues_half_rate() {
        let a = mocap_io::rotation::axis_quat(Axis::Z, 0.1);
        let b = mocap_io::rotation::axis_quat(Axis::Z, 0.2);
        let mut out = Vec::new();
        predict_rotation(Predictor::Extrapolate, b, a, None, 3, &mut out).unwrap();
        // Damped: half of the 0.1 step per frame, three frames on.
        let want = mocap_io::rotation::axis_quat(Axis::Z, 0.35);
        assert!(mocap_io::rotation::distance(out[2], want) < 1e-12);
    }
}
