//! Transcendental functions with the same bits on every platform.
//!
//! `f64::sin`, `f64::atan2`, `f64::exp`, ... call the platform's C library,
//! whose results may differ in the last bit between systems (glibc, musl,
//! macOS, MSVC) or versions. Every value that decides what the encoder writes,
//! or what the decoder reconstructs, goes through this module instead, so a
//! clip encodes to the same bytes and decodes to the same values everywhere.
//!
//! The functions are those of the pure-Rust [`libm`] crate (a port of musl's
//! math library): plain IEEE-754 arithmetic in a fixed order. Rust never
//! contracts `a * b + c` into a fused multiply-add on its own, and the only
//! hardware paths `libm` takes (`sqrt`, `fma`, `floor`, `ceil`, `trunc`,
//! `rint`) are correctly rounded, so software and hardware give the same bits.
//! Accuracy is within 1 ulp of the exact result (musl's bound).
//!
//! Basic arithmetic, `sqrt`, `abs`, `floor`, `round`, `mul_add`, `powi(2)`
//! and `to_radians`/`to_degrees` (a multiplication by a constant) are
//! already exact or fixed by IEEE-754 and need no wrapper; [`round`] gives
//! `f64::round`'s bits without the library call it compiles to on baseline
//! x86-64, for inner loops.
//!
//! The one exception is a 32-bit x86 target without SSE2, where `f64`
//! arithmetic itself runs on the x87 unit with extended intermediates; no
//! library can make those bits match.

/// Sine of `x` (radians).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` (radians).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// `(sin x, cos x)` with one argument reduction; the same bits as
/// [`sin`] and [`cos`] called separately.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// [`sin_cos`] of four arguments: the same bits lane by lane. Where every
/// argument needs no range reduction (`2^-27 sqrt 2 <= |x| <= pi/4`, as
/// half-angles of small rotations), the polynomial kernels run on all four
/// at once, branch-free; a lane outside that range goes through
/// [`sin_cos`].
#[inline]
pub fn sin_cos_4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    // The kernels of musl's (FreeBSD msun's) `__sin` and `__cos` with no
    // reduction tail, operation for operation, as `libm` evaluates them.
    // Developed at SunPro, a Sun Microsystems, Inc. business; permission to
    // use, copy, modify, and distribute this software is freely granted,
    // provided that this notice is preserved.
    let s1 = f64::from_bits(0xbfc55555_55555549);
    let s2 = f64::from_bits(0x3f811111_1110f8a6);
    let s3 = f64::from_bits(0xbf2a01a0_19c161d5);
    let s4 = f64::from_bits(0x3ec71de3_57b1fe7d);
    let s5 = f64::from_bits(0xbe5ae5e6_8a2b9ceb);
    let s6 = f64::from_bits(0x3de5d93a_5acfd57c);
    let c1 = f64::from_bits(0x3fa55555_5555554c);
    let c2 = f64::from_bits(0xbf56c16c_16c15177);
    let c3 = f64::from_bits(0x3efa01a0_19cb1590);
    let c4 = f64::from_bits(0xbe927e4f_809c52ad);
    let c5 = f64::from_bits(0x3e21ee9e_bdb4b1c4);
    let c6 = f64::from_bits(0xbda8fae9_be8838d4);
    let mut s = [0.0; 4];
    let mut c = [0.0; 4];
    for i in 0..4 {
        let x = x[i];
        let z = x * x;
        let w = z * z;
        let r = s2 + z * (s3 + z * s4) + z * w * (s5 + z * s6);
        let v = z * x;
        s[i] = x + v * (s1 + z * r);
        let r = z * (c1 + z * (c2 + z * c3)) + w * w * (c4 + z * (c5 + z * c6));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        c[i] = w + (((1.0 - w) - hz) + (z * r - x * 0.0));
    }
    for i in 0..4 {
        // The bounds of `sin_cos`'s kernel-only path, on the high word of |x|.
        let high = (x[i].to_bits() >> 32) as u32 & 0x7fff_ffff;
        if !(0x3e46_a09e..=0x3fe9_21fb).contains(&high) {
            (s[i], c[i]) = sin_cos(x[i]);
        }
    }
    (s, c)
}

/// Arctangent of `x`, in `[-pi/2, pi/2]`.
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// Four-quadrant arctangent of `y / x`, in `[-pi, pi]` (the signs of both
/// arguments pick the quadrant, as for `f64::atan2`).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// Arcsine of `x`, in `[-pi/2, pi/2]`; NaN outside `[-1, 1]`.
#[inline]
pub fn asin(x: f64) -> f64 {
    libm::asin(x)
}

/// Arccosine of `x`, in `[0, pi]`; NaN outside `[-1, 1]`.
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// `2^x`; exact for integer `x` in the normal range.
#[inline]
pub fn exp2(x: f64) -> f64 {
    libm::exp2(x)
}

/// Natural logarithm of `x`.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// Base-2 logarithm of `x`; exact for powers of two.
#[inline]
pub fn log2(x: f64) -> f64 {
    libm::log2(x)
}

/// `x^y`; exact where the result is representable (e.g. small integer powers
/// of two).
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// `sqrt(x^2 + y^2)` without intermediate overflow or underflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// `v.round()` (half away from zero), the same value and sign of zero for
/// every input, without the library call `f64::round` compiles to on
/// targets without a rounding instruction (baseline x86-64).
#[inline]
pub fn round(v: f64) -> f64 {
    // From 2^52 on every f64 is an integer; NaN and infinities take this
    // path too (`round` returns them unchanged).
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let a = v.abs();
    if v.is_nan() || a >= TWO_52 {
        return v;
    }
    // Below 2^52, adding and removing 2^52 rounds to the nearest integer,
    // ties to even (exact: the sum's ulp is 1); a tie rounded down goes up,
    // as `round` takes ties away from zero. Float additions only, no
    // conversion to an integer register.
    let t = (a + TWO_52) - TWO_52;
    let t = if a - t == 0.5 { t + 1.0 } else { t };
    t.copysign(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};

    /// Distance in units in the last place (0 for equal values, counting
    /// across zero for values of opposite sign).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        // Map the sign-magnitude bit patterns onto a monotone integer line.
        let key = |v: f64| {
            let i = v.to_bits() as i64;
            if i < 0 {
                i64::MIN - i
            } else {
                i
            }
        };
        key(a).abs_diff(key(b))
    }

    /// `n + 1` evenly spaced points in `[lo, hi]`.
    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64)
    }

    /// Both libraries are within 1 ulp of the exact value, so within 2 of
    /// each other.
    const TOL: u64 = 2;

    #[test]
    fn trig_matches_std() {
        // Euler angles of mocap files (degrees up to a few turns) halved,
        // and SLERP angles.
        for x in grid(-4.0 * TAU, 4.0 * TAU, 40_000).chain([0.0, -0.0, 1e-300, 1e-9, PI]) {
            assert!(ulps(sin(x), x.sin()) <= TOL, "sin {x}");
            assert!(ulps(cos(x), x.cos()) <= TOL, "cos {x}");
            let (s, c) = sin_cos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (sin(x).to_bits(), cos(x).to_bits())
            );
        }
    }

    #[test]
    fn four_lanes_give_the_bits_of_one() {
        // The kernel's range and its edges, tiny and large arguments, and
        // lanes that mix them (which fall back lane by lane).
        let xs: Vec<f64> = grid(-1.0, 1.0, 4_001)
            .chain(grid(-1e-7, 1e-7, 400))
            .chain([
                0.0,
                -0.0,
                1e-300,
                1.5e-8,
                2.2e-8,
                PI / 4.0,
                -PI / 4.0,
                PI / 4.0 + 1e-6,
                3.0,
            ])
            .chain([f64::NAN, f64::INFINITY])
            .collect();
        for c in xs.windows(4) {
            let x = [c[0], c[1], c[2], c[3]];
            let (s, k) = sin_cos_4(x);
            for i in 0..4 {
                let (ws, wk) = sin_cos(x[i]);
                assert_eq!(s[i].to_bits(), ws.to_bits(), "sin {}", x[i]);
                assert_eq!(k[i].to_bits(), wk.to_bits(), "cos {}", x[i]);
            }
        }
    }

    #[test]
    fn inverse_trig_matches_std() {
        for a in grid(-PI, PI, 20_000) {
            for r in [1e-12, 0.3, 1.0, 7.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                assert!(ulps(atan2(y, x), y.atan2(x)) <= TOL, "atan2 {y} {x}");
            }
            assert!(ulps(atan(a), a.atan()) <= TOL, "atan {a}");
        }
        for x in grid(-1.0, 1.0, 20_000) {
            assert!(ulps(asin(x), x.asin()) <= TOL, "asin {x}");
            assert!(ulps(acos(x), x.acos()) <= TOL, "acos {x}");
        }
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(acos(1.0), 0.0);
        assert!(acos(1.0 + 1e-15).is_nan());
        assert!(atan2(f64::NAN, 1.0).is_nan());
    }

    #[test]
    fn exp_log_matches_std() {
        for x in grid(-40.0, 40.0, 20_000) {
            assert!(ulps(exp(x), x.exp()) <= TOL, "exp {x}");
            assert!(ulps(exp2(x), x.exp2()) <= TOL, "exp2 {x}");
        }
        for x in grid(1e-6, 1e6, 20_000).chain(grid(0.5, 2.0, 2_000)) {
            assert!(ulps(ln(x), x.ln()) <= TOL, "ln {x}");
            assert!(ulps(log2(x), x.log2()) <= TOL, "log2 {x}");
            assert!(ulps(powf(x, 0.37), x.powf(0.37)) <= TOL, "powf {x}");
            assert!(
                ulps(hypot(x, 0.7 * x), x.hypot(0.7 * x)) <= TOL,
                "hypot {x}"
            );
        }
        for e in -1000..1000 {
            let p = f64::from(e);
            assert_eq!(exp2(p), 2f64.powi(e));
            assert_eq!(log2(2f64.powi(e)), p);
            assert_eq!(powf(2.0, p / 4.0 * 4.0), 2f64.powi(e));
        }
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert_eq!(hypot(1e300, 1e300), 1e300 * std::f64::consts::SQRT_2);
    }

    /// The bits themselves, pinned: a platform or dependency update that
    /// changed any result in the last place fails here before it changes
    /// an encoded byte.
    #[test]
    fn bits_are_pinned() {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for x in grid(-10.0, 10.0, 4_001) {
            let (s, c) = sin_cos(x);
            mix(s);
            mix(c);
            mix(atan2(x, 1.5));
            mix(atan(x));
            mix(exp(x));
            mix(exp2(x));
            mix(hypot(x, 0.3));
            let u = x / 10.0;
            mix(asin(u));
            mix(acos(u));
            let p = x.abs() + 1e-3;
            mix(ln(p));
            mix(log2(p));
            mix(powf(p, 0.37));
        }
        assert_eq!(h, 0x25ae_4b7a_e57a_5503, "fold of all results: {h:#018x}");
    }

    #[test]
    fn round_is_f64_round() {
        let mut vals = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = f64::from_bits(s);
            vals.push(x);
            vals.push((s >> 11) as f64 / (1u64 << 40) as f64 - 4096.0);
        }
        for v in vals {
            if v.is_nan() {
                assert!(round(v).is_nan());
            } else {
                assert_eq!(round(v).to_bits(), v.round().to_bits(), "{v:e}");
            }
        }
    }
}
