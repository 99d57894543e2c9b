//! Euler angles <-> unit quaternions for every channel order, and
//! back-conversion of a quaternion to a joint's own 1, 2 or 3 rotation DOFs.
//!
//! Angles here are radians. Quaternions are `glam::DQuat` (f64), Hamilton
//! convention, acting on column vectors (`q * v`).
//!
//! Back-conversion takes an optional *hint*: a nearby set of angles (the
//! original values, or the previous frame). Among the angle sets that give
//! the same rotation (the two Tait-Bryan branches, 2*pi wraps, and the
//! one-parameter family at gimbal lock) the one closest to the hint is
//! returned, so values -> quaternion -> values reproduces the input.
//!
//! Trigonometry goes through [`mocap_core::detmath`], so every conversion
//! has the same bits on every platform (these values reach the bitstream).

use glam::{DMat3, DQuat, DVec3, DVec4};
use mocap_core::detmath;

use crate::model::{Axis, Convention};

/// Rotation by `angle` radians about a coordinate axis.
pub fn axis_quat(axis: Axis, angle: f64) -> DQuat {
    let (s, c) = detmath::sin_cos(angle * 0.5);
    match axis {
        Axis::X => DQuat::from_xyzw(s, 0.0, 0.0, c),
        Axis::Y => DQuat::from_xyzw(0.0, s, 0.0, c),
        Axis::Z => DQuat::from_xyzw(0.0, 0.0, s, c),
    }
}

/// Composes per-axis rotations listed in file order under a convention.
///
/// `Acclaim`: `q = q_n * ... * q_1` (first listed is applied first);
/// `Bvh`: `q = q_1 * ... * q_n`. Extra angles beyond `axes.len()` are ignored.
pub fn euler_to_quat(axes: &[Axis], angles: &[f64], convention: Convention) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for (a, t) in axes.iter().zip(angles) {
        let r = axis_quat(*a, *t);
        q = match convention {
            Convention::Acclaim => r * q,
            Convention::Bvh => q * r,
        };
    }
    q
}

/// The paper's sign-invariant distance between unit quaternions:
/// `min(|q1 - q2|, |q1 + q2|)` in R^4.
pub use mocap_core::quat::distance;

/// Rotation angle between two unit quaternions, in radians (0..=pi).
pub fn angle_between(q1: DQuat, q2: DQuat) -> f64 {
    let d = DVec4::from(q1).dot(DVec4::from(q2)).abs().min(1.0);
    2.0 * detmath::acos(d)
}

/// Returns `x + 2*pi*k` closest to `h`.
fn wrap_to(x: f64, h: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    x + tau * detmath::round((h - x) / tau)
}

fn mat(q: DQuat) -> [[f64; 3]; 3] {
    // Row-major copy: m[r][c].
    let m = DMat3::from_quat(q);
    let c = [m.x_axis, m.y_axis, m.z_axis];
    let mut out = [[0.0; 3]; 3];
    for (ci, col) in c.iter().enumerate() {
        out[0][ci] = col.x;
        out[1][ci] = col.y;
        out[2][ci] = col.z;
    }
    out
}

/// Decomposes `q = R_i(a) R_j(b) R_k(c)` (product order, distinct axes).
fn decompose3(q: DQuat, ax: [Axis; 3], hint: Option<[f64; 3]>) -> [f64; 3] {
    let (i, j, k) = (ax[0].index(), ax[1].index(), ax[2].index());
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let pi = std::f64::consts::PI;
    // b and c from N = R_i(-a) q = R_j(b) R_k(c): column k of N gives b, row
    // j gives c, well conditioned even where a is not.
    let rest = |a: f64| -> [f64; 3] {
        let n = mat(axis_quat(ax[0], -a) * q);
        [
            a,
            detmath::atan2(s * n[i][k], n[k][k]),
            detmath::atan2(s * n[j][i], n[j][j]),
        ]
    };
    let m = mat(q);
    let a0 = detmath::atan2(-s * m[j][k], m[k][k]);
    // Only whether |cos b| is below 1e-3 matters, and the hypotenuse is at
    // least the larger leg (within an ulp): it is computed only near there.
    let (cj, ck) = (m[j][k], m[k][k]);
    let near_lock = cj.abs().max(ck.abs()) < 2e-3 && detmath::hypot(cj, ck) < 1e-3;
    // The other Tait-Bryan branch is (a + pi, pi - b, c + pi): the same rotation.
    let v1 = rest(a0);
    let v2 = [v1[0] + pi, pi - v1[1], v1[2] + pi];
    let Some(h) = hint else {
        return [wrap_to(v1[0], 0.0), v1[1], v1[2]];
    };
    let near = |v: [f64; 3]| -> ([f64; 3], f64) {
        let w = [
            wrap_to(v[0], h[0]),
            wrap_to(v[1], h[1]),
            wrap_to(v[2], h[2]),
        ];
        let d = (0..3).map(|t| (w[t] - h[t]).powi(2)).sum::<f64>();
        (w, d)
    };
    let (w1, d1) = near(v1);
    // With the hint within 1 rad of the first branch (d1 < 1, as between
    // consecutive frames), the second branch's first angle is at least
    // pi - 1 from it, so d2 > (pi - 1)^2 > d1 and its wraps need not run.
    let (best, best_d) = if d1 < 1.0 {
        (w1, d1)
    } else {
        let (w2, d2) = near(v2);
        if d2 < d1 {
            (w2, d2)
        } else {
            (w1, d1)
        }
    };
    if near_lock {
        // Near gimbal lock `a` is ill-conditioned; the hint's own value is as
        // valid as any (when it reproduces the rotation) and keeps the round
        // trip of the original values exact.
        let (w3, d3) = near(rest(h[0]));
        let back = axis_quat(ax[0], w3[0]) * axis_quat(ax[1], w3[1]) * axis_quat(ax[2], w3[2]);
        if distance(back, q) <= 1e-12 && d3 < best_d {
            return w3;
        }
    }
    best
}

/// Best fit `(u, v)` of `q ~ R_p(x) R_r(y)` (product order, `p != r`) with
/// `u = (cos x/2, sin x/2)`, `v = (cos y/2, sin y/2)`.
///
/// `R_p(x) R_r(y) = cx cy + sx cy e_p + cx sy e_r + sx sy e_t` with
/// `e_t = e_p x e_r`, so its components form the rank-1 matrix
/// `[[w, b], [a, c]] = u v^T` (`a, b, c` the components along `e_p, e_r, e_t`).
/// The closest such rotation to `q` in R^4 is given by the top singular
/// vectors of `q`'s matrix: closed form, no iteration and no trigonometry.
fn fit2_uv(q: DQuat, p: Axis, r: Axis) -> ([f64; 2], [f64; 2]) {
    let ep = p.unit();
    let er = r.unit();
    fit2_uv_units(q, ep, er, ep.cross(er))
}

/// [`fit2_uv`] with the axes' unit vectors and `e_t = e_p x e_r` given.
#[inline]
fn fit2_uv_units(q: DQuat, ep: DVec3, er: DVec3, et: DVec3) -> ([f64; 2], [f64; 2]) {
    let vq = DVec3::new(q.x, q.y, q.z);
    let (w, a, b, c) = (q.w, vq.dot(ep), vq.dot(er), vq.dot(et));
    // A = [[w, b], [a, c]]; S = A^T A.
    let s00 = w * w + a * a;
    let s01 = w * b + a * c;
    let s11 = b * b + c * c;
    let half = 0.5 * (s00 - s11);
    let lam = 0.5 * (s00 + s11) + (half * half + s01 * s01).sqrt();
    // Eigenvector of S for lam, from the better-conditioned row.
    let (v0, v1) = if s00 >= s11 {
        (lam - s11, s01)
    } else {
        (s01, lam - s00)
    };
    let n = (v0 * v0 + v1 * v1).sqrt();
    let v = if n > 1e-300 {
        [v0 / n, v1 / n]
    } else {
        [1.0, 0.0]
    };
    let u0 = w * v[0] + b * v[1];
    let u1 = a * v[0] + c * v[1];
    let m = (u0 * u0 + u1 * u1).sqrt();
    let u = if m > 1e-300 {
        [u0 / m, u1 / m]
    } else {
        [1.0, 0.0]
    };
    (u, v)
}

/// The rotation closest to `q` (in the R^4 distance, up to sign) that a
/// joint with these rotation axes (file order, under `convention`) can hold:
/// `q` itself for 3 axes, the twist about the axis for 1, the best fit for 2,
/// identity for none. No trigonometry: cheap enough for inner loops.
/// (Components are at most 1 in magnitude, so plain square roots cannot overflow.)
pub fn project_to_axes(q: DQuat, axes: &[Axis], convention: Convention) -> DQuat {
    AxesProjection::new(axes, convention).project(q)
}

/// [`project_to_axes`] for one joint's axes, prepared once for projecting
/// many rotations: the same bits, without sorting out the axes per call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxesProjection(Projection);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Projection {
    /// No rotation axes.
    Identity,
    /// One axis: the twist about it.
    Twist(DVec3),
    /// Two distinct axes in product order, `e_t = e_p x e_r`.
    Fit { ep: DVec3, er: DVec3, et: DVec3 },
    /// Three axes (or a repeated pair): any rotation, normalized.
    Free,
}

impl AxesProjection {
    /// The projection of a joint with these rotation axes (file order, under
    /// `convention`).
    pub fn new(axes: &[Axis], convention: Convention) -> Self {
        Self(match axes {
            [] => Projection::Identity,
            [a] => Projection::Twist(a.unit()),
            [a0, a1] => {
                let (p, r) = match convention {
                    Convention::Acclaim => (*a1, *a0),
                    Convention::Bvh => (*a0, *a1),
                };
                if p == r {
                    Projection::Free
                } else {
                    let (ep, er) = (p.unit(), r.unit());
                    Projection::Fit {
                        ep,
                        er,
                        et: ep.cross(er),
                    }
                }
            }
            _ => Projection::Free,
        })
    }

    /// The rotation closest to `q` these axes can hold (see
    /// [`project_to_axes`]).
    #[inline]
    pub fn project(&self, q: DQuat) -> DQuat {
        match self.0 {
            Projection::Identity => DQuat::IDENTITY,
            Projection::Twist(e) => {
                let q = q.normalize();
                let t = DVec3::new(q.x, q.y, q.z).dot(e);
                let n = (t * t + q.w * q.w).sqrt();
                if n < 1e-300 {
                    return DQuat::IDENTITY;
                }
                let v = e * (t / n);
                DQuat::from_xyzw(v.x, v.y, v.z, q.w / n)
            }
            Projection::Fit { ep, er, et } => {
                let q = q.normalize();
                let (u, v) = fit2_uv_units(q, ep, er, et);
                let vec = ep * (u[1] * v[0]) + er * (u[0] * v[1]) + et * (u[1] * v[1]);
                DQuat::from_xyzw(vec.x, vec.y, vec.z, u[0] * v[0]).normalize()
            }
            Projection::Free => q.normalize(),
        }
    }

    /// Projects every rotation of `qs` in place: the bits of
    /// [`project`](Self::project) on each, computed four at a time without
    /// branches so the square roots and divisions of neighbouring frames
    /// overlap (they bound the cost of a frame-by-frame projection).
    pub fn project_slice(&self, qs: &mut [DQuat]) {
        let mut chunks = qs.chunks_exact_mut(LANES);
        for c in &mut chunks {
            let c: &mut [DQuat; LANES] = c.try_into().expect("chunk of LANES");
            self.project_lanes(c);
        }
        let rest = chunks.into_remainder();
        if !rest.is_empty() {
            let mut c = [DQuat::IDENTITY; LANES];
            c[..rest.len()].copy_from_slice(rest);
            self.project_lanes(&mut c);
            rest.copy_from_slice(&c[..rest.len()]);
        }
    }

    /// [`project`](Self::project) on four rotations, lane by lane: the same
    /// operations in the same order, the branches turned into selects.
    #[inline]
    fn project_lanes(&self, c: &mut [DQuat; LANES]) {
        let mut l = Lanes::load(c);
        match self.0 {
            Projection::Identity => {
                c.fill(DQuat::IDENTITY);
                return;
            }
            Projection::Free => l.normalize(),
            Projection::Twist(e) => {
                l.normalize();
                for i in 0..LANES {
                    let (x, y, z, w) = (l.x[i], l.y[i], l.z[i], l.w[i]);
                    let t = x * e.x + y * e.y + z * e.z;
                    let n = (t * t + w * w).sqrt();
                    let tiny = n < 1e-300;
                    let k = t / n;
                    l.x[i] = if tiny { 0.0 } else { e.x * k };
                    l.y[i] = if tiny { 0.0 } else { e.y * k };
                    l.z[i] = if tiny { 0.0 } else { e.z * k };
                    l.w[i] = if tiny { 1.0 } else { w / n };
                }
            }
            Projection::Fit { ep, er, et } => {
                l.normalize();
                let [u0, u1, v0, v1] = l.fit_uv(ep, er, et);
                for i in 0..LANES {
                    let (kp, kr, kt) = (u1[i] * v0[i], u0[i] * v1[i], u1[i] * v1[i]);
                    l.x[i] = ep.x * kp + er.x * kr + et.x * kt;
                    l.y[i] = ep.y * kp + er.y * kr + et.y * kt;
                    l.z[i] = ep.z * kp + er.z * kr + et.z * kt;
                    l.w[i] = u0[i] * v0[i];
                }
                l.normalize();
            }
        }
        l.store(c);
    }
}

/// Normalizes every rotation of `qs` in place: the bits of
/// `DQuat::normalize` on each, four at a time.
pub fn normalize_slice(qs: &mut [DQuat]) {
    let mut chunks = qs.chunks_exact_mut(LANES);
    for c in &mut chunks {
        let c: &mut [DQuat; LANES] = c.try_into().expect("chunk of LANES");
        let mut l = Lanes::load(c);
        l.normalize();
        l.store(c);
    }
    for q in chunks.into_remainder() {
        *q = q.normalize();
    }
}

/// Rotations [`AxesProjection::project_slice`] works on at once.
const LANES: usize = 4;

/// Four quaternions by component, for loops the compiler can vectorize.
struct Lanes {
    x: [f64; LANES],
    y: [f64; LANES],
    z: [f64; LANES],
    w: [f64; LANES],
}

impl Lanes {
    #[inline(always)]
    fn load(c: &[DQuat; LANES]) -> Self {
        Lanes {
            x: c.map(|q| q.x),
            y: c.map(|q| q.y),
            z: c.map(|q| q.z),
            w: c.map(|q| q.w),
        }
    }

    #[inline(always)]
    fn store(&self, c: &mut [DQuat; LANES]) {
        for (i, q) in c.iter_mut().enumerate() {
            *q = DQuat::from_xyzw(self.x[i], self.y[i], self.z[i], self.w[i]);
        }
    }

    /// [`fit2_uv_units`] on every lane (unit quaternions): `[u0, u1, v0, v1]`.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // one lane of several arrays per step
    fn fit_uv(&self, ep: DVec3, er: DVec3, et: DVec3) -> [[f64; LANES]; 4] {
        let mut out = [[0.0; LANES]; 4];
        for i in 0..LANES {
            let (x, y, z, w) = (self.x[i], self.y[i], self.z[i], self.w[i]);
            let a = x * ep.x + y * ep.y + z * ep.z;
            let b = x * er.x + y * er.y + z * er.z;
            let c = x * et.x + y * et.y + z * et.z;
            let s00 = w * w + a * a;
            let s01 = w * b + a * c;
            let s11 = b * b + c * c;
            let half = 0.5 * (s00 - s11);
            let lam = 0.5 * (s00 + s11) + (half * half + s01 * s01).sqrt();
            let first = s00 >= s11;
            let v0 = if first { lam - s11 } else { s01 };
            let v1 = if first { s01 } else { lam - s00 };
            let n = (v0 * v0 + v1 * v1).sqrt();
            let vn = n > 1e-300;
            let (v0, v1) = (if vn { v0 / n } else { 1.0 }, if vn { v1 / n } else { 0.0 });
            let u0 = w * v0 + b * v1;
            let u1 = a * v0 + c * v1;
            let m = (u0 * u0 + u1 * u1).sqrt();
            let um = m > 1e-300;
            out[0][i] = if um { u0 / m } else { 1.0 };
            out[1][i] = if um { u1 / m } else { 0.0 };
            out[2][i] = v0;
            out[3][i] = v1;
        }
        out
    }

    /// `DQuat::normalize`'s operations: a multiply by the reciprocal length.
    #[inline(always)]
    fn normalize(&mut self) {
        for i in 0..LANES {
            let (x, y, z, w) = (self.x[i], self.y[i], self.z[i], self.w[i]);
            let r = 1.0 / (x * x + y * y + z * z + w * w).sqrt();
            self.x[i] = x * r;
            self.y[i] = y * r;
            self.z[i] = z * r;
            self.w[i] = w * r;
        }
    }
}

/// Best fit of `q ~ R_p(x) R_r(y)` (product order) as angles.
fn fit2(q: DQuat, p: Axis, r: Axis, hint: Option<[f64; 2]>) -> [f64; 2] {
    let (u, v) = fit2_uv(q, p, r);
    let x = 2.0 * detmath::atan2(u[1], u[0]);
    let y = 2.0 * detmath::atan2(v[1], v[0]);
    match hint {
        // Each angle is free up to 2*pi for the rotation it makes.
        Some(h) => [wrap_to(x, h[0]), wrap_to(y, h[1])],
        None => [wrap_to(x, 0.0), wrap_to(y, 0.0)],
    }
}

/// Converts a rotation back to a joint's own DOFs.
///
/// `axes` are the joint's rotation axes in file order under `convention`;
/// `out` receives one angle (radians) per axis. 1 DOF: the twist about the
/// axis (the closest rotation about it); 2 DOF: the least-squares best fit in
/// R^4; 3 DOF: the exact Tait-Bryan angles. `hint` (same length as `axes`)
/// selects among equivalent solutions. Returns `false` (leaving `out`
/// untouched) when `axes` repeats an axis, has more than 3 entries, or `out`
/// is shorter than `axes`.
pub fn quat_to_euler(
    q: DQuat,
    axes: &[Axis],
    convention: Convention,
    hint: Option<&[f64]>,
    out: &mut [f64],
) -> bool {
    let n = axes.len();
    if out.len() < n || hint.is_some_and(|h| h.len() < n) {
        return false;
    }
    match EulerAxes::new(axes, convention) {
        Some(e) => {
            e.convert(q, hint, out);
            true
        }
        None => false,
    }
}

/// A joint's rotation axes checked and put in product order once, for
/// converting many rotations: [`convert`](Self::convert) gives the bits of
/// [`quat_to_euler`] without redoing that per call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EulerAxes {
    prod: [Axis; 3],
    n: usize,
    convention: Convention,
}

impl EulerAxes {
    /// The axes of a joint (file order) under a convention; `None` when they
    /// repeat an axis or are more than 3 (where [`quat_to_euler`] fails).
    pub fn new(axes: &[Axis], convention: Convention) -> Option<Self> {
        let n = axes.len();
        if n > 3 {
            return None;
        }
        for (k, a) in axes.iter().enumerate() {
            if axes[..k].contains(a) {
                return None;
            }
        }
        // Work in product order: Acclaim lists axes in reverse product order.
        let mut prod = [Axis::X; 3];
        for (t, p) in prod.iter_mut().enumerate().take(n) {
            *p = axes[Self::src(convention, n, t)];
        }
        Some(EulerAxes {
            prod,
            n,
            convention,
        })
    }

    /// Rotation DOFs.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True for a joint without rotation DOFs.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// File position of product-order axis `t`.
    #[inline]
    fn src(convention: Convention, n: usize, t: usize) -> usize {
        match convention {
            Convention::Acclaim => n - 1 - t,
            Convention::Bvh => t,
        }
    }

    /// [`quat_to_euler`] for these axes: `out` (and `hint`, if given) hold at
    /// least [`len`](Self::len) values in file order.
    ///
    /// # Panics
    /// When `out` or `hint` is shorter than [`len`](Self::len).
    pub fn convert(&self, q: DQuat, hint: Option<&[f64]>, out: &mut [f64]) {
        let (n, prod) = (self.n, self.prod);
        let mut hprod = [0.0; 3];
        if let Some(h) = hint {
            for (t, v) in hprod.iter_mut().enumerate().take(n) {
                *v = h[Self::src(self.convention, n, t)];
            }
        }
        let q = q.normalize();
        let mut res = [0.0; 3];
        match n {
            0 => {}
            1 => {
                let ax = prod[0].unit();
                let v = DVec3::new(q.x, q.y, q.z).dot(ax);
                let th = 2.0 * detmath::atan2(v, q.w);
                res[0] = match hint {
                    Some(_) => wrap_to(th, hprod[0]),
                    None => wrap_to(th, 0.0),
                };
            }
            2 => {
                let r = fit2(q, prod[0], prod[1], hint.map(|_| [hprod[0], hprod[1]]));
                res[0] = r[0];
                res[1] = r[1];
            }
            _ => {
                res = decompose3(q, prod, hint.map(|_| hprod));
            }
        }
        for (t, r) in res.iter().enumerate().take(n) {
            out[Self::src(self.convention, n, t)] = *r;
        }
    }
}

impl EulerAxes {
    /// The part of [`convert`](Self::convert) that needs no hint, for four
    /// rotations at once: for two axes, the fit's angles before their wrap
    /// (the fit computed as [`AxesProjection::project_slice`] does, four at
    /// a time); `None` for other axis counts.
    pub(crate) fn fit2_angles_4(&self, qs: &[DQuat; LANES]) -> Option<[[f64; 2]; LANES]> {
        if self.n != 2 {
            return None;
        }
        let (ep, er) = (self.prod[0].unit(), self.prod[1].unit());
        let mut l = Lanes::load(qs);
        l.normalize();
        let [u0, u1, v0, v1] = l.fit_uv(ep, er, ep.cross(er));
        Some(std::array::from_fn(|i| {
            [
                2.0 * detmath::atan2(u1[i], u0[i]),
                2.0 * detmath::atan2(v1[i], v0[i]),
            ]
        }))
    }

    /// [`convert`](Self::convert) of a two-axis rotation from its
    /// [`fit2_angles_4`](Self::fit2_angles_4) angles: the same values.
    pub(crate) fn convert_fit2(&self, xy: [f64; 2], hint: Option<&[f64]>, out: &mut [f64]) {
        let src = |t: usize| Self::src(self.convention, 2, t);
        let r = match hint {
            // Each angle is free up to 2*pi for the rotation it makes.
            Some(h) => [wrap_to(xy[0], h[src(0)]), wrap_to(xy[1], h[src(1)])],
            None => [wrap_to(xy[0], 0.0), wrap_to(xy[1], 0.0)],
        };
        out[src(0)] = r[0];
        out[src(1)] = r[1];
    }
}

/// The six orders of three distinct axes (every Tait-Bryan order), in a
/// fixed order formats may index.
pub const AXIS_ORDERS: [[Axis; 3]; 6] = [
    [Axis::X, Axis::Y, Axis::Z],
    [Axis::X, Axis::Z, Axis::Y],
    [Axis::Y, Axis::X, Axis::Z],
    [Axis::Y, Axis::Z, Axis::X],
    [Axis::Z, Axis::X, Axis::Y],
    [Axis::Z, Axis::Y, Axis::X],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conventions_are_reverses() {
        let ang = [0.3, -0.7, 1.1];
        for o in AXIS_ORDERS {
            let a = euler_to_quat(&o, &ang, Convention::Acclaim);
            let ro = [o[2], o[1], o[0]];
            let ra = [ang[2], ang[1], ang[0]];
            let b = euler_to_quat(&ro, &ra, Convention::Bvh);
            assert!(distance(a, b) < 1e-15);
        }
    }

    #[test]
    fn acclaim_xyz_is_rz_ry_rx() {
        let q = euler_to_quat(
            &[Axis::X, Axis::Y, Axis::Z],
            &[0.1, 0.2, 0.3],
            Convention::Acclaim,
        );
        let m =
            DMat3::from_rotation_z(0.3) * DMat3::from_rotation_y(0.2) * DMat3::from_rotation_x(0.1);
        assert!(distance(q, DQuat::from_mat3(&m)) < 1e-15);
    }

    #[test]
    fn round_trip_three_dof_including_gimbal() {
        let vals = [
            -3.0,
            -std::f64::consts::FRAC_PI_2,
            -0.9,
            0.0,
            0.4,
            std::f64::consts::FRAC_PI_2,
            2.9,
            3.5,
            -6.0,
        ];
        for conv in [Convention::Acclaim, Convention::Bvh] {
            for o in AXIS_ORDERS {
                for &a in &vals {
                    for &b in &vals {
                        for &c in &vals {
                            let ang = [a, b, c];
                            let q = euler_to_quat(&o, &ang, conv);
                            let mut out = [0.0; 3];
                            assert!(quat_to_euler(q, &o, conv, Some(&ang), &mut out));
                            for t in 0..3 {
                                assert!(
                                    (out[t] - ang[t]).abs().to_degrees() < 1e-9,
                                    "{o:?} {ang:?} -> {out:?}"
                                );
                            }
                            let mut free = [0.0; 3];
                            quat_to_euler(q, &o, conv, None, &mut free);
                            assert!(distance(euler_to_quat(&o, &free, conv), q) < 1e-12);
                            assert!(free[1].abs() <= std::f64::consts::FRAC_PI_2 + 1e-12);
                        }
                    }
                }
            }
        }
    }

    /// A deterministic stream of values in `[-1, 1)` (a 64-bit LCG).
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// `decompose3` as first written: both branches wrapped and compared,
    /// the gimbal test on the hypotenuse itself.
    fn decompose3_reference(q: DQuat, ax: [Axis; 3], h: [f64; 3]) -> [f64; 3] {
        let (i, j, k) = (ax[0].index(), ax[1].index(), ax[2].index());
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let rest = |a: f64| -> [f64; 3] {
            let n = mat(axis_quat(ax[0], -a) * q);
            [
                a,
                detmath::atan2(s * n[i][k], n[k][k]),
                detmath::atan2(s * n[j][i], n[j][j]),
            ]
        };
        let m = mat(q);
        let cos_b = detmath::hypot(m[j][k], m[k][k]);
        let v1 = rest(detmath::atan2(-s * m[j][k], m[k][k]));
        let pi = std::f64::consts::PI;
        let v2 = [v1[0] + pi, pi - v1[1], v1[2] + pi];
        let near = |v: [f64; 3]| {
            let w = [0, 1, 2].map(|t| wrap_to(v[t], h[t]));
            (w, (0..3).map(|t| (w[t] - h[t]).powi(2)).sum::<f64>())
        };
        let ((w1, d1), (w2, d2)) = (near(v1), near(v2));
        let (best, best_d) = if d2 < d1 { (w2, d2) } else { (w1, d1) };
        if cos_b < 1e-3 {
            let (w3, d3) = near(rest(h[0]));
            let back = axis_quat(ax[0], w3[0]) * axis_quat(ax[1], w3[1]) * axis_quat(ax[2], w3[2]);
            if distance(back, q) <= 1e-12 && d3 < best_d {
                return w3;
            }
        }
        best
    }

    #[test]
    fn two_axis_fits_four_at_once_convert_as_one() {
        let mut next = uniform(0x5851_f42d_4c95_7f2d_u64);
        for conv in [Convention::Acclaim, Convention::Bvh] {
            for axes in [[Axis::X, Axis::Y], [Axis::Z, Axis::X], [Axis::Y, Axis::Z]] {
                let e = EulerAxes::new(&axes, conv).expect("two distinct axes");
                for _ in 0..300 {
                    let qs: [DQuat; 4] = std::array::from_fn(|_| {
                        DQuat::from_xyzw(next(), next(), next(), next()) * 1.5
                    });
                    let fits = e.fit2_angles_4(&qs).expect("two axes");
                    for (q, xy) in qs.iter().zip(fits) {
                        let h = [next() * 7.0, next() * 7.0];
                        for hint in [None, Some(&h[..])] {
                            let (mut got, mut want) = ([0.0; 2], [0.0; 2]);
                            e.convert_fit2(xy, hint, &mut got);
                            e.convert(*q, hint, &mut want);
                            assert_eq!(
                                got.map(f64::to_bits),
                                want.map(f64::to_bits),
                                "{axes:?} {q:?}"
                            );
                        }
                    }
                }
            }
        }
        let three = EulerAxes::new(&[Axis::X, Axis::Y, Axis::Z], Convention::Bvh).expect("axes");
        assert!(three.fit2_angles_4(&[DQuat::IDENTITY; 4]).is_none());
    }

    #[test]
    fn decompose3_skips_only_work_that_cannot_change_its_result() {
        let mut next = uniform(0x853c_49e6_748f_ea9b_u64);
        let half_pi = std::f64::consts::FRAC_PI_2;
        for case in 0..6000 {
            let o = AXIS_ORDERS[case % 6];
            // Middle angles near gimbal lock too, and hints near, far and
            // half a turn away from the angles.
            let b = if case % 5 == 0 {
                half_pi - next().abs() * 2e-3
            } else {
                next() * 3.0
            };
            let ang = [next() * 4.0, b, next() * 4.0];
            let q = euler_to_quat(&o, &ang, Convention::Bvh);
            let spread = [1e-3, 0.3, 0.9, 2.0, 7.0][case % 5];
            let h = [0, 1, 2].map(|t| ang[t] + next() * spread);
            let got = decompose3(q, o, Some(h)).map(f64::to_bits);
            let want = decompose3_reference(q, o, h).map(f64::to_bits);
            assert_eq!(got, want, "{o:?} {ang:?} {h:?}");
        }
    }

    #[test]
    fn projecting_a_slice_gives_the_bits_of_one_by_one() {
        // Arbitrary rotations, unnormalized ones, and the degenerate cases
        // the selects stand in for (zero, a rotation the axes cannot hold).
        let mut next = uniform(0x9e37_79b9_7f4a_7c15_u64);
        let mut qs: Vec<DQuat> = (0..403)
            .map(|i| {
                let q = DQuat::from_xyzw(next(), next(), next(), next());
                if i % 7 == 0 {
                    q * 3.0
                } else {
                    q
                }
            })
            .collect();
        qs.extend([
            DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0),
            DQuat::from_xyzw(0.0, 1.0, 0.0, 0.0),
            DQuat::from_xyzw(0.0, 0.0, 1.0, 0.0),
            DQuat::from_xyzw(0.0, 0.0, 0.0, -1.0),
            DQuat::from_xyzw(-0.0, 0.5, -0.5, 0.0),
        ]);
        let sets: [&[Axis]; 7] = [
            &[],
            &[Axis::X],
            &[Axis::Z],
            &[Axis::X, Axis::Y],
            &[Axis::Z, Axis::X],
            &[Axis::Y, Axis::Y],
            &[Axis::Z, Axis::Y, Axis::X],
        ];
        for axes in sets {
            for conv in [Convention::Acclaim, Convention::Bvh] {
                let p = AxesProjection::new(axes, conv);
                for len in [0, 1, 3, 4, 5, qs.len()] {
                    let mut got = qs[..len].to_vec();
                    p.project_slice(&mut got);
                    let mut unit = qs[..len].to_vec();
                    normalize_slice(&mut unit);
                    for (q, u) in qs.iter().zip(&unit) {
                        assert_eq!(
                            u.to_array().map(f64::to_bits),
                            q.normalize().to_array().map(f64::to_bits)
                        );
                    }
                    for (q, g) in qs.iter().zip(&got) {
                        let want = p.project(*q);
                        let bits = |q: DQuat| q.to_array().map(f64::to_bits);
                        assert_eq!(bits(*g), bits(want), "{axes:?} {conv:?} {q:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn one_dof_twist_and_two_dof_fit() {
        let q = axis_quat(Axis::X, 2.5);
        let mut out = [0.0];
        quat_to_euler(q, &[Axis::X], Convention::Acclaim, Some(&[2.4]), &mut out);
        assert!((out[0] - 2.5).abs() < 1e-14);
        quat_to_euler(
            q,
            &[Axis::X],
            Convention::Acclaim,
            Some(&[2.5 - 6.3]),
            &mut out,
        );
        assert!((out[0] - (2.5 - std::f64::consts::TAU)).abs() < 1e-13);

        let axes = [Axis::X, Axis::Z];
        let ang = [0.7, -1.2];
        let q = euler_to_quat(&axes, &ang, Convention::Acclaim);
        let mut o2 = [0.0; 2];
        quat_to_euler(q, &axes, Convention::Acclaim, None, &mut o2);
        assert!((o2[0] - 0.7).abs() < 1e-12 && (o2[1] + 1.2).abs() < 1e-12);
        // A rotation off the 2-DOF manifold: the fit is no worse than the
        // truncated decomposition and locally optimal.
        let off = q * axis_quat(Axis::Y, 0.05);
        quat_to_euler(off, &axes, Convention::Acclaim, None, &mut o2);
        let d0 = distance(euler_to_quat(&axes, &o2, Convention::Acclaim), off);
        for (dx, dy) in [(1e-4, 0.0), (-1e-4, 0.0), (0.0, 1e-4), (0.0, -1e-4)] {
            let p = [o2[0] + dx, o2[1] + dy];
            assert!(distance(euler_to_quat(&axes, &p, Convention::Acclaim), off) >= d0 - 1e-15);
        }
    }

    #[test]
    fn two_dof_beyond_ninety_degrees() {
        // A CMU thumb: rx near -180, rz near 97 (the middle angle of the
        // embedding order exceeds 90 degrees).
        let axes = [Axis::X, Axis::Z];
        let ang = [(-180.554f64).to_radians(), 96.9674f64.to_radians()];
        let q = euler_to_quat(&axes, &ang, Convention::Acclaim);
        let mut out = [0.0; 2];
        quat_to_euler(q, &axes, Convention::Acclaim, None, &mut out);
        assert!(distance(euler_to_quat(&axes, &out, Convention::Acclaim), q) < 1e-12);
        quat_to_euler(q, &axes, Convention::Acclaim, Some(&ang), &mut out);
        assert!((out[0] - ang[0]).abs() < 1e-12 && (out[1] - ang[1]).abs() < 1e-12);
    }

    #[test]
    fn projection_is_nearest_on_the_dof_manifold() {
        let axes2 = [[Axis::X, Axis::Z], [Axis::Y, Axis::X], [Axis::Z, Axis::Y]];
        let mut seed = 0x1234_5678_u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 6.0 - 3.0
        };
        for conv in [Convention::Acclaim, Convention::Bvh] {
            for axes in axes2 {
                for _ in 0..200 {
                    let on = euler_to_quat(&axes, &[rnd(), rnd()], conv);
                    assert!(distance(project_to_axes(on, &axes, conv), on) < 1e-12);
                    let off =
                        (on * axis_quat(Axis::Y, 0.1 * rnd()) * axis_quat(Axis::X, 0.1 * rnd()))
                            .normalize();
                    let p = project_to_axes(off, &axes, conv);
                    let dp = distance(p, off);
                    // No sampled point of the manifold is closer.
                    for _ in 0..50 {
                        let other = euler_to_quat(&axes, &[rnd(), rnd()], conv);
                        assert!(distance(other, off) >= dp - 1e-12);
                    }
                    // And the angle back-conversion reproduces the projection.
                    let mut out = [0.0; 2];
                    quat_to_euler(off, &axes, conv, None, &mut out);
                    assert!(distance(euler_to_quat(&axes, &out, conv), p) < 1e-12);
                }
            }
            for a in [Axis::X, Axis::Y, Axis::Z] {
                let q = (axis_quat(a, 1.0) * axis_quat(Axis::Y, 0.2)).normalize();
                let p = project_to_axes(q, &[a], conv);
                let mut out = [0.0];
                quat_to_euler(q, &[a], conv, None, &mut out);
                assert!(distance(axis_quat(a, out[0]), p) < 1e-12);
            }
        }
    }

    #[test]
    fn rejects_bad_axes() {
        let mut out = [0.0; 3];
        assert!(!quat_to_euler(
            DQuat::IDENTITY,
            &[Axis::X, Axis::X],
            Convention::Bvh,
            None,
            &mut out
        ));
        assert!(!quat_to_euler(
            DQuat::IDENTITY,
            &[Axis::X; 4],
            Convention::Bvh,
            None,
            &mut out
        ));
    }

    #[test]
    fn distance_is_sign_invariant() {
        let q = axis_quat(Axis::Y, 0.3);
        assert!(distance(q, -q) < 1e-15);
        assert!((distance(q, DQuat::IDENTITY) - distance(-q, DQuat::IDENTITY)).abs() < 1e-15);
    }
}
