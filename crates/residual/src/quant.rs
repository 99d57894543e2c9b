//! Scalar quantization of wavelet coefficients.
//!
//! Two quantizers are provided:
//!
//! * [`quantize`] / [`dequantize`]: uniform mid-tread quantizer with a caller-chosen `step`
//!   and a dead zone `zero_threshold`. It is what the error-bounded step search
//!   ([`search_step`](crate::search_step)) drives.
//! * [`quantize_paper`] / [`dequantize_paper`] (and their general form
//!   [`quantize_ranked`] / [`dequantize_ranked`]): the fixed path of the paper, "zero the
//!   smallest 50% of the coefficients in absolute value, then quantize to 10 bits uniformly".
//!
//! All arithmetic is a single IEEE-754 division or multiplication per value followed by
//! `round` (half away from zero), so results are identical on every platform.

use crate::error::{check_finite, Error, Result};

/// Largest magnitude of an index produced by [`quantize`]: indices lie in
/// `-MAX_INDEX..=MAX_INDEX` (`i32::MIN` is never produced, so negation and zig-zag mappings
/// cannot overflow).
pub const MAX_INDEX: i32 = i32::MAX;

/// Bits of the paper's coefficient quantizer.
pub const PAPER_BITS: u32 = 10;

/// Largest index magnitude of a `bits`-bit signed symmetric quantizer:
/// `2^(bits-1) - 1` (511 for 10 bits), so indices fit in `bits` bits two's complement and
/// zero is exactly representable.
///
/// # Errors
/// [`Error::InvalidParameter`] unless `2 <= bits <= 31`.
pub fn ranked_max_index(bits: u32) -> Result<i32> {
    if !(2..=31).contains(&bits) {
        return Err(Error::InvalidParameter {
            name: "bits",
            reason: "must be in 2..=31",
        });
    }
    Ok(((1u32 << (bits - 1)) - 1) as i32)
}

fn check_step(step: f64) -> Result<()> {
    if step.is_finite() && step > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "step",
            reason: "must be finite and > 0",
        })
    }
}

fn check_len(expected: usize, actual: usize) -> Result<()> {
    if expected == actual {
        Ok(())
    } else {
        Err(Error::LengthMismatch { expected, actual })
    }
}

/// Uniform quantization with a dead zone.
///
/// For each coefficient `c`: `0` if `|c| < zero_threshold`, otherwise
/// `round(c / step)` (half away from zero) clamped to `-MAX_INDEX..=MAX_INDEX`.
/// A `zero_threshold` at or below `step / 2` has no effect beyond ordinary rounding.
/// Reconstruction ([`dequantize`]) is `q * step`, so for every unclamped, non-zeroed
/// coefficient the error is at most `step / 2`, and for zeroed ones it is `|c| <
/// zero_threshold`.
///
/// Empty input is allowed (nothing to do).
///
/// # Errors
/// [`Error::InvalidParameter`] if `step` is not finite and positive or `zero_threshold` is
/// not finite and `>= 0`; [`Error::LengthMismatch`] if `out.len() != coeffs.len()`;
/// [`Error::NonFinite`] if a coefficient is NaN or infinite. On error `out` is unchanged.
pub fn quantize_into(
    coeffs: &[f64],
    step: f64,
    zero_threshold: f64,
    out: &mut [i32],
) -> Result<()> {
    check_step(step)?;
    if !(zero_threshold.is_finite() && zero_threshold >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "zero_threshold",
            reason: "must be finite and >= 0",
        });
    }
    check_len(coeffs.len(), out.len())?;
    check_finite(coeffs)?;
    let max = f64::from(MAX_INDEX);
    for (q, &c) in out.iter_mut().zip(coeffs) {
        *q = if c.abs() < zero_threshold {
            0
        } else {
            // c/step may overflow to +-inf for tiny steps; the clamp maps that to the range.
            (c / step).round().clamp(-max, max) as i32
        };
    }
    Ok(())
}

/// [`quantize_into`] returning a new vector.
///
/// # Errors
/// As [`quantize_into`].
pub fn quantize(coeffs: &[f64], step: f64, zero_threshold: f64) -> Result<Vec<i32>> {
    let mut out = vec![0; coeffs.len()];
    quantize_into(coeffs, step, zero_threshold, &mut out)?;
    Ok(out)
}

/// Dequantization for [`quantize_into`]: `out[i] = q[i] * step`.
///
/// # Errors
/// [`Error::InvalidParameter`] for a non-finite or non-positive `step`,
/// [`Error::LengthMismatch`] if `out.len() != q.len()`, [`Error::IndexOutOfRange`] for
/// `i32::MIN` (never produced by the quantizer), [`Error::NonFinite`] if a product
/// overflows (only possible for steps near `f64::MAX`).
pub fn dequantize_into(q: &[i32], step: f64, out: &mut [f64]) -> Result<()> {
    check_step(step)?;
    check_len(q.len(), out.len())?;
    for (index, (o, &v)) in out.iter_mut().zip(q).enumerate() {
        if v < -MAX_INDEX {
            return Err(Error::IndexOutOfRange {
                index,
                value: v,
                max: MAX_INDEX,
            });
        }
        let r = f64::from(v) * step;
        if !r.is_finite() {
            return Err(Error::NonFinite { index });
        }
        *o = r;
    }
    Ok(())
}

/// [`dequantize_into`] returning a new vector.
///
/// # Errors
/// As [`dequantize_into`].
pub fn dequantize(q: &[i32], step: f64) -> Result<Vec<f64>> {
    let mut out = vec![0.0; q.len()];
    dequantize_into(q, step, &mut out)?;
    Ok(out)
}

/// Quantizer step of the ranked quantizer: `max_abs / ranked_max_index(bits)`
/// (`max_abs / 511` for the paper's 10 bits). Computed with one IEEE division, so encoder and
/// decoder derive the same value from the transmitted `max_abs`.
///
/// # Errors
/// As [`ranked_max_index`]; [`Error::InvalidParameter`] if `max_abs` is not finite and `>= 0`.
pub fn ranked_step(max_abs: f64, bits: u32) -> Result<f64> {
    let m = ranked_max_index(bits)?;
    if !(max_abs.is_finite() && max_abs >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "max_abs",
            reason: "must be finite and >= 0",
        });
    }
    Ok(max_abs / f64::from(m))
}

/// Zeroes the `zero_count` smallest coefficients in absolute value, then quantizes the
/// rest uniformly to `bits` bits. Returns `max_abs`, which the decoder needs (see
/// [`dequantize_ranked`]).
///
/// Exact rule:
/// 1. `max_abs = max |c|` over **all** coefficients of the slice (0 for an empty slice).
/// 2. Coefficients are ranked by `(|c|, position)` ascending (ties: lower position first),
///    and the first `min(zero_count, len)` of them are set to index 0.
/// 3. `step = ranked_step(max_abs, bits) = max_abs / (2^(bits-1) - 1)`; every other
///    coefficient becomes `round(c / step)` (half away from zero), clamped to
///    `+-(2^(bits-1) - 1)`. If `max_abs == 0` all indices are 0.
///
/// Each kept coefficient is then reconstructed within `step / 2` (up to rounding).
/// Allocates one `usize` per coefficient for the ranking.
///
/// # Errors
/// As [`ranked_max_index`]; [`Error::LengthMismatch`] if `out.len() != coeffs.len()`;
/// [`Error::NonFinite`] for a NaN/infinite coefficient.
pub fn quantize_ranked(
    coeffs: &[f64],
    zero_count: usize,
    bits: u32,
    out: &mut [i32],
) -> Result<f64> {
    let m = ranked_max_index(bits)?;
    check_len(coeffs.len(), out.len())?;
    check_finite(coeffs)?;
    let max_abs = coeffs.iter().fold(0.0f64, |a, c| a.max(c.abs()));
    let step = ranked_step(max_abs, bits)?;
    let mf = f64::from(m);
    for (q, &c) in out.iter_mut().zip(coeffs) {
        *q = if step > 0.0 {
            (c / step).round().clamp(-mf, mf) as i32
        } else {
            0
        };
    }
    let mut order: Vec<usize> = (0..coeffs.len()).collect();
    // Keys (|c|, position) are distinct, so the unstable sort has a unique result.
    order.sort_unstable_by(|&a, &b| {
        let ca = coeffs.get(a).map_or(0.0, |c| c.abs());
        let cb = coeffs.get(b).map_or(0.0, |c| c.abs());
        ca.total_cmp(&cb).then(a.cmp(&b))
    });
    for &i in order.iter().take(zero_count) {
        if let Some(q) = out.get_mut(i) {
            *q = 0;
        }
    }
    Ok(max_abs)
}

/// Dequantization for [`quantize_ranked`]: `out[i] = q[i] * ranked_step(max_abs, bits)`.
///
/// # Errors
/// As [`ranked_step`]; [`Error::LengthMismatch`] if `out.len() != q.len()`;
/// [`Error::IndexOutOfRange`] if some `|q[i]| > 2^(bits-1) - 1`.
pub fn dequantize_ranked(q: &[i32], max_abs: f64, bits: u32, out: &mut [f64]) -> Result<()> {
    let m = ranked_max_index(bits)?;
    let step = ranked_step(max_abs, bits)?;
    check_len(q.len(), out.len())?;
    if let Some((index, &value)) = q.iter().enumerate().find(|(_, v)| !(-m..=m).contains(*v)) {
        return Err(Error::IndexOutOfRange {
            index,
            value,
            max: m,
        });
    }
    for (o, &v) in out.iter_mut().zip(q) {
        // |v| <= m and step = max_abs / m, so the product stays below max_abs: finite.
        *o = f64::from(v) * step;
    }
    Ok(())
}

/// The paper's coefficient path: zero the smallest 50% of the coefficients in absolute value
/// (`floor(len / 2)` of them), then quantize to [`PAPER_BITS`] = 10 bits uniformly over
/// `[-max_abs, max_abs]` (indices in `-511..=511`). Returns `max_abs`, which must be sent
/// with the indices.
///
/// Same as `quantize_ranked(coeffs, coeffs.len() / 2, 10, out)`.
///
/// # Errors
/// As [`quantize_ranked`].
pub fn quantize_paper(coeffs: &[f64], out: &mut [i32]) -> Result<f64> {
    quantize_ranked(coeffs, coeffs.len() / 2, PAPER_BITS, out)
}

/// Dequantization for [`quantize_paper`]: `dequantize_ranked(q, max_abs, 10, out)`.
///
/// # Errors
/// As [`dequantize_ranked`].
pub fn dequantize_paper(q: &[i32], max_abs: f64, out: &mut [f64]) -> Result<()> {
    dequantize_ranked(q, max_abs, PAPER_BITS, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_basic_rounding_and_dead_zone() {
        let c = [0.0, 0.49, 0.5, -0.5, 1.49, -2.6, 10.0, 0.9];
        assert_eq!(
            quantize(&c, 1.0, 0.0).unwrap(),
            vec![0, 0, 1, -1, 1, -3, 10, 1]
        );
        // Dead zone: strictly below the threshold goes to zero, at the threshold it does not.
        assert_eq!(
            quantize(&c, 1.0, 1.49).unwrap(),
            vec![0, 0, 0, 0, 1, -3, 10, 0]
        );
        assert_eq!(
            quantize(&c, 0.5, 0.0).unwrap(),
            vec![0, 1, 1, -1, 3, -5, 20, 2]
        );
        assert_eq!(quantize(&[], 1.0, 0.0).unwrap(), Vec::<i32>::new());
    }

    #[test]
    fn uniform_clamps() {
        let q = quantize(&[1e300, -1e300, 3.0e9], 1e-300, 0.0).unwrap();
        assert_eq!(q, vec![MAX_INDEX, -MAX_INDEX, MAX_INDEX]);
        let q = quantize(&[3.0e9, -3.0e9], 1.0, 0.0).unwrap();
        assert_eq!(q, vec![MAX_INDEX, -MAX_INDEX]);
    }

    #[test]
    fn uniform_error_bound() {
        let step = 0.037;
        let c: Vec<f64> = (0..500).map(|i| ((i as f64) * 0.731).sin() * 5.0).collect();
        let q = quantize(&c, step, 0.0).unwrap();
        let r = dequantize(&q, step).unwrap();
        for (a, b) in c.iter().zip(&r) {
            assert!((a - b).abs() <= step / 2.0 + 1e-15);
        }
        let t = 0.1;
        let q = quantize(&c, step, t).unwrap();
        let r = dequantize(&q, step).unwrap();
        for ((a, b), &qi) in c.iter().zip(&r).zip(&q) {
            if qi == 0 {
                assert!(a.abs() < t.max(step / 2.0 + 1e-15));
            } else {
                assert!((a - b).abs() <= step / 2.0 + 1e-15);
            }
        }
    }

    #[test]
    fn uniform_errors() {
        let mut out = [0; 2];
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                quantize_into(&[1.0, 2.0], bad, 0.0, &mut out),
                Err(Error::InvalidParameter { name: "step", .. })
            ));
            assert!(matches!(
                dequantize(&[1], bad),
                Err(Error::InvalidParameter { name: "step", .. })
            ));
        }
        for bad in [-1e-9, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                quantize_into(&[1.0, 2.0], 1.0, bad, &mut out),
                Err(Error::InvalidParameter {
                    name: "zero_threshold",
                    ..
                })
            ));
        }
        assert_eq!(
            quantize_into(&[1.0], 1.0, 0.0, &mut out),
            Err(Error::LengthMismatch {
                expected: 1,
                actual: 2
            })
        );
        out = [7, 7];
        assert_eq!(
            quantize_into(&[1.0, f64::NAN], 1.0, 0.0, &mut out),
            Err(Error::NonFinite { index: 1 })
        );
        assert_eq!(out, [7, 7]);
        assert_eq!(
            dequantize(&[0, i32::MIN], 1.0),
            Err(Error::IndexOutOfRange {
                index: 1,
                value: i32::MIN,
                max: MAX_INDEX
            })
        );
        assert_eq!(
            dequantize(&[0, 3], 1e308),
            Err(Error::NonFinite { index: 1 })
        );
        let mut o = [0.0; 3];
        assert_eq!(
            dequantize_into(&[1, 2], 1.0, &mut o),
            Err(Error::LengthMismatch {
                expected: 2,
                actual: 3
            })
        );
    }

    #[test]
    fn ranked_max_index_values() {
        assert_eq!(ranked_max_index(10).unwrap(), 511);
        assert_eq!(ranked_max_index(2).unwrap(), 1);
        assert_eq!(ranked_max_index(31).unwrap(), (1 << 30) - 1);
        assert!(ranked_max_index(1).is_err());
        assert!(ranked_max_index(32).is_err());
    }

    #[test]
    fn paper_zeroes_half_and_uses_ten_bits() {
        let c = [0.1, -4.0, 0.3, 2.0, -0.2, 1.0, 0.05];
        let mut q = [0; 7];
        let max_abs = quantize_paper(&c, &mut q).unwrap();
        assert_eq!(max_abs, 4.0);
        // floor(7/2) = 3 smallest: 0.05, 0.1, -0.2.
        let step = 4.0 / 511.0;
        let expect = |v: f64| (v / step).round() as i32;
        assert_eq!(q, [0, -511, expect(0.3), expect(2.0), 0, expect(1.0), 0]);
        let mut r = [0.0; 7];
        dequantize_paper(&q, max_abs, &mut r).unwrap();
        for (i, (&a, &b)) in c.iter().zip(&r).enumerate() {
            if q[i] != 0 {
                assert!((a - b).abs() <= step / 2.0 + 1e-15);
            } else {
                assert_eq!(b, 0.0);
            }
        }
        assert_eq!(r[1], -4.0);
    }

    #[test]
    fn paper_ties_are_deterministic() {
        // All equal magnitudes: the lower positions are zeroed first.
        let c = [1.0, -1.0, 1.0, -1.0, 1.0];
        let mut q = [0; 5];
        quantize_paper(&c, &mut q).unwrap();
        assert_eq!(q, [0, 0, 511, -511, 511]);
    }

    #[test]
    fn paper_degenerate_inputs() {
        let mut q = [5; 4];
        assert_eq!(quantize_paper(&[0.0; 4], &mut q).unwrap(), 0.0);
        assert_eq!(q, [0; 4]);
        let mut r = [1.0; 4];
        dequantize_paper(&q, 0.0, &mut r).unwrap();
        assert_eq!(r, [0.0; 4]);
        let mut q1 = [0];
        // One coefficient: floor(1/2) = 0 are zeroed.
        assert_eq!(quantize_paper(&[-3.0], &mut q1).unwrap(), 3.0);
        assert_eq!(q1, [-511]);
        let mut e: [i32; 0] = [];
        assert_eq!(quantize_paper(&[], &mut e).unwrap(), 0.0);
        // zero_count larger than the slice zeroes everything.
        let mut q2 = [0; 3];
        quantize_ranked(&[1.0, 2.0, 3.0], 10, 8, &mut q2).unwrap();
        assert_eq!(q2, [0; 3]);
    }

    #[test]
    fn paper_errors() {
        let mut q = [0; 2];
        assert_eq!(
            quantize_paper(&[1.0, f64::INFINITY], &mut q),
            Err(Error::NonFinite { index: 1 })
        );
        assert_eq!(
            quantize_paper(&[1.0], &mut q),
            Err(Error::LengthMismatch {
                expected: 1,
                actual: 2
            })
        );
        let mut r = [0.0; 2];
        assert_eq!(
            dequantize_paper(&[1, 512], 1.0, &mut r),
            Err(Error::IndexOutOfRange {
                index: 1,
                value: 512,
                max: 511
            })
        );
        assert!(matches!(
            dequantize_paper(&[1, 2], f64::NAN, &mut r),
            Err(Error::InvalidParameter {
                name: "max_abs",
                ..
            })
        ));
        assert!(matches!(
            dequantize_paper(&[1, 2], -1.0, &mut r),
            Err(Error::InvalidParameter {
                name: "max_abs",
                ..
            })
        ));
        assert!(quantize_ranked(&[1.0, 2.0], 1, 0, &mut q).is_err());
    }
}
