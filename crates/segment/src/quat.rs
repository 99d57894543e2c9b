//! Quaternion helpers: validation, angular speed, the project's distance and
//! short-arc SLERP.

use glam::{DQuat, DVec4};

use crate::error::{Error, Result};
use mocap_core::detmath::{atan2, sin};

/// Largest accepted deviation of an input quaternion's norm from 1.
///
/// Tracks built from Euler angles are unit to about 1e-15; a looser bound
/// than that only forgives data that went through `f32` or text once.
pub const NORM_TOLERANCE: f64 = 1e-6;

/// Below this angle (radians, in R^4) between two quaternions, [`slerp`]
/// interpolates linearly and renormalizes; the difference from the exact
/// great-circle point is of order `theta^3`, far below `f64` resolution.
const NLERP_BELOW: f64 = 1e-6;

/// Checks that `q` is finite and unit within [`NORM_TOLERANCE`]; `index`
/// is reported in the error.
pub fn check_unit(q: DQuat, index: usize) -> Result<()> {
    if !q.is_finite() {
        return Err(Error::NonFinite { index });
    }
    let norm = q.length();
    if (norm - 1.0).abs() > NORM_TOLERANCE {
        return Err(Error::NotUnit { index, norm });
    }
    Ok(())
}

/// Rotation angle in radians (`0..=pi`) from `a` to `b`, sign-invariant.
///
/// Computed as `2 * atan2(|d.xyz|, |d.w|)` with `d = conj(a) * b`
/// (`a^-1 * b` for unit `a`): unlike `2 * acos|a.b|` it keeps full precision
/// for the small angles between consecutive mocap frames, where `acos` near
/// 1 loses half the digits. It is invariant to the scale of `a` and `b`.
/// `atan2` is [`mocap_core::detmath::atan2`], so the result has the same
/// bits on every platform.
pub fn angular_speed(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    2.0 * atan2(d.xyz().length(), d.w.abs())
}

/// The project's sign-invariant distance between unit quaternions:
/// `min(|q1 - q2|, |q1 + q2|)` in R^4 (`q` and `-q` are the same rotation).
pub use mocap_core::quat::distance;

/// Spherical linear interpolation from `a` (`u = 0`) to `b` (`u = 1`)
/// along the short arc: when `a . b < 0`, `-b` is used, so the result at
/// `u = 1` may be `-b` (the same rotation). `u` is clamped to `[0, 1]`. The
/// result is normalized.
///
/// The angle is taken as `2 * atan2(|a - b|, |a + b|)`, accurate at any
/// size; below 1e-6 rad the normalized linear blend is used instead.
/// `sin` and `atan2` come from [`mocap_core::detmath`], so the result has
/// the same bits on every platform. Inputs are expected to be unit
/// quaternions; NaN inputs give a NaN result, never a panic.
pub fn slerp(a: DQuat, b: DQuat, u: f64) -> DQuat {
    let u = u.clamp(0.0, 1.0);
    let av = DVec4::from(a);
    let mut bv = DVec4::from(b);
    if av.dot(bv) < 0.0 {
        bv = -bv;
    }
    // In [0, pi/2] since a . b >= 0.
    let theta = 2.0 * atan2((av - bv).length(), (av + bv).length());
    let v = if theta < NLERP_BELOW {
        av * (1.0 - u) + bv * u
    } else {
        let s = sin(theta);
        av * (sin((1.0 - u) * theta) / s) + bv * (sin(u * theta) / s)
    };
    DQuat::from_vec4(normalized(v))
}

/// `v / |v|` (glam's `normalize` may assert on zero length under a feature
/// another crate could enable; this never panics).
pub(crate) fn normalized(v: DVec4) -> DVec4 {
    v * (1.0 / v.length())
}
