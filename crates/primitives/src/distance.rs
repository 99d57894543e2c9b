//! The paper's quaternion and segment distances.
//!
//! `d(q1, q2) = min(|q1 - q2|, |q1 + q2|)` in R^4, which does not depend on the sign of
//! either quaternion (q and -q are the same rotation). The distance of two segments of equal
//! length is the maximum of `d` over corresponding frames.
//!
//! Internally everything works on squared distances (the square root is monotone, so the
//! maximum and minimum commute with it) and takes the root only at the end.

use glam::DQuat;

use crate::{Error, Result};

/// Squared sign-invariant distance, computed from both sums of squares directly so that
/// non-unit inputs give exactly `min(|a-b|^2, |a+b|^2)`.
#[inline]
pub(crate) fn quat_dist2(a: DQuat, b: DQuat) -> f64 {
    let (mx, my, mz, mw) = (a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w);
    let (px, py, pz, pw) = (a.x + b.x, a.y + b.y, a.z + b.z, a.w + b.w);
    let minus = mx * mx + my * my + mz * mz + mw * mw;
    let plus = px * px + py * py + pz * pz + pw * pw;
    if plus < minus {
        plus
    } else {
        minus
    }
}

/// Squared segment distance (max over frames), stopping as soon as the running maximum
/// reaches `bound`; the returned value is then `>= bound` but not necessarily exact.
/// Slices must have equal length (callers check).
#[inline]
pub(crate) fn segment_dist2_bounded(a: &[DQuat], b: &[DQuat], bound: f64) -> f64 {
    let mut run = 0.0f64;
    for (&p, &q) in a.iter().zip(b) {
        let d = quat_dist2(p, q);
        if d > run {
            run = d;
            if run >= bound {
                break;
            }
        }
    }
    run
}

/// Exact squared segment distance.
#[inline]
pub(crate) fn segment_dist2(a: &[DQuat], b: &[DQuat]) -> f64 {
    segment_dist2_bounded(a, b, f64::INFINITY)
}

/// Sign-invariant distance of two quaternions: `min(|a - b|, |a + b|)` in R^4, the same
/// function as every other stage uses. For finite inputs it has the bits of
/// `quat_dist2(a, b).sqrt()`, the squared form this crate searches with.
///
/// ```
/// use glam::DQuat;
/// use mocap_primitives::quat_distance;
/// let q = DQuat::from_rotation_z(0.3);
/// assert_eq!(quat_distance(q, -q), 0.0);
/// ```
pub use mocap_core::quat::distance as quat_distance;

/// The paper's segment distance: the maximum over frames of [`quat_distance`].
///
/// # Errors
/// [`Error::SegmentLength`] when the segments differ in length.
pub fn segment_distance(a: &[DQuat], b: &[DQuat]) -> Result<f64> {
    if a.len() != b.len() {
        return Err(Error::SegmentLength {
            expected: a.len(),
            found: b.len(),
        });
    }
    Ok(segment_dist2(a, b).sqrt())
}

/// Returns `q` or `-q`, whichever is nearer to `reference` in R^4 (`q` on a tie).
///
/// The stored primitives have an arbitrary sign per frame relative to any given segment;
/// code that subtracts quaternions (residuals) aligns signs with this first.
#[must_use]
pub fn align_sign(q: DQuat, reference: DQuat) -> DQuat {
    if dot(q, reference) < 0.0 {
        -q
    } else {
        q
    }
}

#[inline]
pub(crate) fn dot(a: DQuat, b: DQuat) -> f64 {
    a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w
}

/// Checks that every component is finite.
pub(crate) fn check_finite(segment: &[DQuat]) -> Result<()> {
    for (frame, q) in segment.iter().enumerate() {
        if !(q.x.is_finite() && q.y.is_finite() && q.z.is_finite() && q.w.is_finite()) {
            return Err(Error::NonFinite { frame });
        }
    }
    Ok(())
}

/// Checks that every quaternion is finite and has norm within `tol` of 1.
pub(crate) fn check_unit(segment: &[DQuat], tol: f64) -> Result<()> {
    check_finite(segment)?;
    for (frame, &q) in segment.iter().enumerate() {
        let norm = dot(q, q).sqrt();
        if (norm - 1.0).abs() > tol {
            return Err(Error::NotUnit { frame, norm });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_is_sign_invariant_and_matches_definition() {
        let a = DQuat::from_xyzw(0.1, -0.2, 0.3, 0.9).normalize();
        let b = DQuat::from_xyzw(-0.4, 0.1, 0.2, 0.8).normalize();
        let direct = (a - b).length().min((a + b).length());
        assert!((quat_distance(a, b) - direct).abs() < 1e-15);
        assert_eq!(quat_distance(a, b), quat_distance(a, -b));
        assert_eq!(quat_distance(a, b), quat_distance(-a, b));
        assert_eq!(quat_distance(a, -a), 0.0);
    }

    #[test]
    fn distance_has_the_bits_of_the_squared_form() {
        // The public distance is the shared one; the searches here use the squared form. Both
        // must order candidates alike, so on finite inputs (unit or not) the bits agree.
        let mut s = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        for i in 0..5000 {
            let mut a = DQuat::from_xyzw(next(), next(), next(), next());
            let b = DQuat::from_xyzw(next(), next(), next(), next());
            if i % 2 == 0 {
                a = a.normalize();
            }
            let want = quat_dist2(a, b).sqrt();
            assert_eq!(quat_distance(a, b).to_bits(), want.to_bits());
            let b = b.normalize();
            assert_eq!(
                quat_distance(a, b).to_bits(),
                quat_dist2(a, b).sqrt().to_bits()
            );
        }
    }

    #[test]
    fn segment_distance_is_frame_max() {
        let a = [DQuat::IDENTITY, DQuat::from_rotation_x(0.2)];
        let b = [DQuat::from_rotation_y(0.1), -DQuat::from_rotation_x(0.25)];
        let want = quat_distance(a[0], b[0]).max(quat_distance(a[1], b[1]));
        assert_eq!(segment_distance(&a, &b), Ok(want));
        assert!(matches!(
            segment_distance(&a, &b[..1]),
            Err(Error::SegmentLength { .. })
        ));
    }

    #[test]
    fn bounded_distance_stops_at_bound() {
        let a = [DQuat::IDENTITY; 3];
        let b = [
            DQuat::from_rotation_x(1.0),
            DQuat::IDENTITY,
            DQuat::from_rotation_x(2.0),
        ];
        let full = segment_dist2(&a, &b);
        let partial = segment_dist2_bounded(&a, &b, 1e-3);
        assert!(partial >= 1e-3 && partial < full);
    }

    #[test]
    fn align_sign_picks_nearer_hemisphere() {
        let r = DQuat::from_rotation_z(0.1);
        let q = -DQuat::from_rotation_z(0.2);
        assert_eq!(align_sign(q, r), -q);
        assert_eq!(align_sign(-q, r), -q);
    }
}
