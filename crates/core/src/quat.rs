//! The project's quaternion distance, shared by every stage that compares
//! rotations (reading, segmentation, the primitive database, the codec).

use glam::{DQuat, DVec4};

/// Sign-invariant distance between unit quaternions:
/// `min(|q1 - q2|, |q1 + q2|)` in R^4 (`q` and `-q` are the same rotation).
///
/// For unit quaternions it lies in `[0, sqrt(2)]` and is 0 exactly when both
/// are the same rotation. Each length is `sqrt(x*x + y*y + z*z + w*w)` summed
/// in that order; the encoder's error bounds are computed with these exact
/// bits, so the arithmetic must not be reordered.
///
/// ```
/// use glam::DQuat;
/// use mocap_core::quat::distance;
/// let q = DQuat::from_rotation_z(0.3);
/// assert_eq!(distance(q, -q), 0.0);
/// ```
#[must_use]
pub fn distance(q1: DQuat, q2: DQuat) -> f64 {
    let a = DVec4::from(q1);
    let b = DVec4::from(q2);
    (a - b).length().min((a + b).length())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The formula written out component by component, as the stages
    /// computed it before they shared this function.
    fn reference(a: DQuat, b: DQuat) -> f64 {
        let minus = ((a.x - b.x) * (a.x - b.x)
            + (a.y - b.y) * (a.y - b.y)
            + (a.z - b.z) * (a.z - b.z)
            + (a.w - b.w) * (a.w - b.w))
            .sqrt();
        let plus = ((a.x + b.x) * (a.x + b.x)
            + (a.y + b.y) * (a.y + b.y)
            + (a.z + b.z) * (a.z + b.z)
            + (a.w + b.w) * (a.w + b.w))
            .sqrt();
        minus.min(plus)
    }

    /// A small deterministic generator, so the test needs no dependency.
    fn quats() -> impl Iterator<Item = DQuat> {
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..2000).map(move |_| DQuat::from_xyzw(next(), next(), next(), next()).normalize())
    }

    #[test]
    fn sign_invariant_and_zero_on_same_rotation() {
        let a = DQuat::from_xyzw(0.1, -0.2, 0.3, 0.9).normalize();
        let b = DQuat::from_xyzw(-0.4, 0.1, 0.2, 0.8).normalize();
        assert_eq!(distance(a, b), distance(a, -b));
        assert_eq!(distance(a, b), distance(-a, b));
        assert_eq!(distance(a, b), distance(b, a));
        assert_eq!(distance(a, a), 0.0);
        assert_eq!(distance(a, -a), 0.0);
        let half_turn = distance(
            DQuat::IDENTITY,
            DQuat::from_rotation_x(std::f64::consts::PI),
        );
        assert!((half_turn - std::f64::consts::SQRT_2).abs() < 1e-15);
    }

    #[test]
    fn same_bits_as_the_written_out_formula() {
        let qs: Vec<DQuat> = quats().collect();
        for pair in qs.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            assert_eq!(distance(a, b).to_bits(), reference(a, b).to_bits());
        }
    }
}
