//! `sin` and `atan2` from basic IEEE-754 operations and `sqrt` only.
//!
//! The platform `libm` may differ in the last bit between systems; these
//! fixed polynomials give the same bits everywhere, so segment boundaries
//! and resampled frames are reproducible across platforms. Accuracy is a
//! few ulp over the ranges used here.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// `(-1)^k / (2k + 1)!`, k = 0..12 (correctly rounded).
const SIN: [f64; 12] = [
    1.0,
    -0.16666666666666666,
    0.008333333333333333,
    -0.0001984126984126984,
    2.7557319223985893e-06,
    -2.505210838544172e-08,
    1.6059043836821613e-10,
    -7.647163731819816e-13,
    2.8114572543455206e-15,
    -8.22063524662433e-18,
    1.9572941063391263e-20,
    -3.868170170630684e-23,
];

/// `(-1)^k / (2k + 1)`, k = 0..12 (correctly rounded).
const ATAN: [f64; 12] = [
    1.0,
    -0.3333333333333333,
    0.2,
    -0.14285714285714285,
    0.1111111111111111,
    -0.09090909090909091,
    0.07692307692307693,
    -0.06666666666666667,
    0.058823529411764705,
    -0.05263157894736842,
    0.047619047619047616,
    -0.043478260869565216,
];

/// `tan(pi / 8)`.
const TAN_PI_8: f64 = 0.41421356237309503;

/// Odd series `x * sum c_k x^2k` by Horner's rule.
fn odd_series(x: f64, c: &[f64; 12]) -> f64 {
    let x2 = x * x;
    let mut acc = 0.0;
    for &ck in c.iter().rev() {
        acc = acc * x2 + ck;
    }
    x * acc
}

/// `sin(x)` for `x` in `[0, pi/2]` (Taylor series to `x^23`; the first
/// omitted term is below 1e-20 there).
pub(crate) fn sin_quadrant(x: f64) -> f64 {
    odd_series(x, &SIN)
}

/// `atan(t)` for `t` in `[0, 1]`.
fn atan_unit(t: f64) -> f64 {
    // atan(t) = pi/4 + atan((t - 1) / (t + 1)) brings t into
    // [-tan(pi/8), tan(pi/8)]; one half-angle step,
    // atan(z) = 2 atan(z / (1 + sqrt(1 + z^2))), brings it below 0.2, where
    // the series to z^23 is exact to 1e-19.
    let (base, z) = if t > TAN_PI_8 {
        (FRAC_PI_4, (t - 1.0) / (t + 1.0))
    } else {
        (0.0, t)
    };
    let h = z / (1.0 + (1.0 + z * z).sqrt());
    base + 2.0 * odd_series(h, &ATAN)
}

/// `atan2(y, x)` for `y >= 0`, `x >= 0`: the angle in `[0, pi/2]`; 0 for
/// `(0, 0)`. NaN inputs give NaN.
pub(crate) fn atan2_quadrant(y: f64, x: f64) -> f64 {
    if y == 0.0 && x == 0.0 {
        0.0
    } else if y <= x {
        atan_unit(y / x)
    } else {
        FRAC_PI_2 - atan_unit(x / y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_matches_std() {
        let n = 20_000;
        for i in 0..=n {
            let x = FRAC_PI_2 * i as f64 / n as f64;
            let (a, b) = (sin_quadrant(x), x.sin());
            assert!((a - b).abs() <= 4.0 * f64::EPSILON * b.max(1e-300), "{x}");
        }
        for x in [1e-300, 1e-20, 1e-8] {
            assert_eq!(sin_quadrant(x), x);
        }
    }

    #[test]
    fn atan2_matches_std() {
        let n = 20_000;
        for i in 0..=n {
            let a = FRAC_PI_2 * i as f64 / n as f64;
            let (y, x) = (a.sin(), a.cos());
            let (got, want) = (atan2_quadrant(y, x), y.atan2(x));
            assert!(
                (got - want).abs() <= 4.0 * f64::EPSILON * want.max(1e-300),
                "{a}"
            );
            let (got, want) = (atan2_quadrant(3.0 * y, 3.0 * x), (3.0 * y).atan2(3.0 * x));
            assert!(
                (got - want).abs() <= 4.0 * f64::EPSILON * want.max(1e-300),
                "{a}"
            );
        }
        for y in [1e-300f64, 1e-16, 1e-12, 1e-6] {
            let want = y.atan2(1.0);
            assert!((atan2_quadrant(y, 1.0) - want).abs() <= 2.0 * f64::EPSILON * want);
        }
        assert_eq!(atan2_quadrant(0.0, 0.0), 0.0);
        assert_eq!(atan2_quadrant(0.0, 1.0), 0.0);
        assert_eq!(atan2_quadrant(1.0, 0.0), FRAC_PI_2);
        assert!(atan2_quadrant(f64::NAN, 1.0).is_nan());
        assert!(atan2_quadrant(1.0, f64::NAN).is_nan());
    }
}
