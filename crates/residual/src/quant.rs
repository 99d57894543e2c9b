//! Weighted dead-zone quantization of wavelet coefficients, the paper's fixed
//! coefficient rule, and the bit-cost estimate the step search compares with.
//!
//! Every coefficient `c` has a step multiplier `w` (its subband's weight, see
//! [`ResidualCoder`](crate::ResidualCoder)); with `s = step * w`:
//!
//! ```text
//! q = 0                 if |c| < ratio * s        (dead zone)
//! q = round(c / s)      otherwise, clamped to +-1e9
//! c' = q * step * w     (dequantization)
//! ```
//!
//! `ratio = 0.5` is plain rounding; larger ratios widen the zero bin.

use crate::grid::StepGrid;

/// Largest quantized magnitude produced by [`quantize_weighted`] (keeps any
/// input, however large, representable).
pub const MAX_INDEX: i32 = 1_000_000_000;

/// Magnitude bits of the paper's rule (10-bit values: `|q| <= 511`).
pub const PAPER_BITS: u32 = 10;

/// Quantizes `coeffs` with per-coefficient step multipliers `weights` and a
/// dead zone of `ratio * step * weight` (see the [module docs](self)).
/// `out` is cleared and refilled; extra coefficients or weights are ignored.
pub fn quantize_weighted(
    coeffs: &[f64],
    weights: &[f64],
    step: f64,
    ratio: f64,
    out: &mut Vec<i32>,
) {
    // Zeros first, then only the values outside the dead zone (most are
    // inside it at the steps the search tries): the loop has no pushes.
    out.clear();
    out.resize(coeffs.len().min(weights.len()), 0);
    for ((o, &c), &w) in out.iter_mut().zip(coeffs).zip(weights) {
        let s = step * w;
        if c.abs() < ratio * s {
            continue;
        }
        // `detmath::round` is `f64::round` without the library call (NaN
        // gives 0, as it always did).
        *o = mocap_core::detmath::round(c / s).clamp(-f64::from(MAX_INDEX), f64::from(MAX_INDEX))
            as i32;
    }
}

/// Dequantizes: `out[i] = q[i] * step * weights[i]` (cleared and refilled).
pub fn dequantize_weighted(q: &[i32], weights: &[f64], step: f64, out: &mut Vec<f64>) {
    out.clear();
    out.extend(q.iter().zip(weights).map(|(v, w)| f64::from(*v) * step * w));
}

/// Rough bit cost of quantized coefficients, to compare candidates: 0.4 bit
/// per zero, `2 + 2 log2(|v| + 1)` per nonzero value (a sign, an
/// Elias-gamma-like magnitude). Only its order matters.
pub fn cost_estimate(q: &[i32]) -> f64 {
    let small = small_costs();
    q.iter()
        .map(|&v| {
            let m = v.unsigned_abs();
            match small.get(m as usize) {
                Some(c) => *c,
                None => nonzero_cost(m),
            }
        })
        .sum()
}

/// Cost of a value of magnitude `m > 0` in [`cost_estimate`].
fn nonzero_cost(m: u32) -> f64 {
    // `m <= 2^31`, so `m + 1` does not overflow.
    2.0 + 2.0 * mocap_core::detmath::log2(f64::from(m + 1))
}

/// [`cost_estimate`]'s cost of each magnitude below 64 (0 included), the
/// same values it computes otherwise: the logarithm is taken once.
fn small_costs() -> &'static [f64; 64] {
    static TABLE: std::sync::OnceLock<[f64; 64]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|m| if m == 0 { 0.4 } else { nonzero_cost(m as u32) }))
}

/// The paper's coefficient rule: zero the smallest half of the coefficients
/// (by magnitude; ties: the earlier first), quantize the rest uniformly to
/// [`PAPER_BITS`] bits with the smallest grid step for which
/// `max |c| / w / step <= 511`. Fills `out` and returns the grid index of the
/// step. There is no error bound.
pub fn quantize_paper(coeffs: &[f64], weights: &[f64], grid: &StepGrid, out: &mut Vec<i32>) -> u32 {
    let max_abs = coeffs
        .iter()
        .zip(weights)
        .fold(0.0f64, |a, (c, w)| a.max(c.abs() / w));
    let top = (1i32 << (PAPER_BITS - 1)) - 1;
    let want = max_abs / f64::from(top);
    let mut k = 0;
    while k + 1 < grid.len() && grid.step(k).unwrap_or(f64::MAX) < want {
        k += 1;
    }
    let step = grid.step(k).unwrap_or(1.0);
    let mut order: Vec<usize> = (0..coeffs.len()).collect();
    order.sort_by(|&a, &b| coeffs[a].abs().total_cmp(&coeffs[b].abs()).then(a.cmp(&b)));
    quantize_weighted(coeffs, weights, step, 0.0, out);
    for v in out.iter_mut() {
        *v = (*v).clamp(-top, top);
    }
    for &i in order.iter().take(coeffs.len() / 2) {
        if let Some(v) = out.get_mut(i) {
            *v = 0;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_zone_and_rounding() {
        let mut q = Vec::new();
        quantize_weighted(&[0.4, 0.6, -1.4, -1.6, 2.0], &[1.0; 5], 1.0, 0.5, &mut q);
        assert_eq!(q, [0, 1, -1, -2, 2]);
        quantize_weighted(&[0.4, 0.6, -1.4, -1.6, 2.0], &[1.0; 5], 1.0, 0.7, &mut q);
        assert_eq!(q, [0, 0, -1, -2, 2]);
        // Weights scale the step.
        quantize_weighted(&[3.0, 3.0], &[1.0, 3.0], 1.0, 0.5, &mut q);
        assert_eq!(q, [3, 1]);
        quantize_weighted(&[1e300, -1e300], &[1.0; 2], 1e-300, 0.5, &mut q);
        assert_eq!(q, [MAX_INDEX, -MAX_INDEX]);
        let mut d = Vec::new();
        dequantize_weighted(&[3, 1], &[1.0, 3.0], 0.5, &mut d);
        assert_eq!(d, [1.5, 1.5]);
    }

    #[test]
    fn rounding_error_is_half_a_step() {
        let c: Vec<f64> = (0..200)
            .map(|i| ((i * 37) % 101) as f64 * 0.013 - 0.6)
            .collect();
        let w: Vec<f64> = (0..200).map(|i| [1.0, 3.0, 2.0, 1.5][i % 4]).collect();
        let (mut q, mut d) = (Vec::new(), Vec::new());
        quantize_weighted(&c, &w, 0.01, 0.5, &mut q);
        dequantize_weighted(&q, &w, 0.01, &mut d);
        for ((a, b), w) in c.iter().zip(&d).zip(&w) {
            assert!((a - b).abs() <= 0.5 * 0.01 * w + 1e-15);
        }
    }

    #[test]
    fn cost_orders_by_magnitude_and_count() {
        assert!(cost_estimate(&[0, 0, 0]) < cost_estimate(&[0, 1, 0]));
        assert!(cost_estimate(&[0, 1, 0]) < cost_estimate(&[0, 5, 0]));
        assert_eq!(cost_estimate(&[1]), cost_estimate(&[-1]));
        assert_eq!(cost_estimate(&[]), 0.0);
    }

    #[test]
    fn paper_zeroes_half_and_uses_ten_bits() {
        let grid = StepGrid::new(1e-4, 64).unwrap();
        let c: Vec<f64> = (0..20).map(|i| (i as f64 - 9.5) * 0.01).collect();
        let mut q = Vec::new();
        let k = quantize_paper(&c, &[1.0; 20], &grid, &mut q);
        assert_eq!(q.iter().filter(|v| **v == 0).count(), 10);
        assert!(q.iter().all(|v| v.abs() <= 511));
        let step = grid.step(k).unwrap();
        assert!(0.095 / step <= 511.0);
        assert!(k == 0 || 0.095 / grid.step(k - 1).unwrap() > 511.0);
        // The largest magnitudes survive; ties go to the earlier index.
        assert_ne!(q[0], 0);
        assert_ne!(q[19], 0);
        let mut q2 = Vec::new();
        quantize_paper(&[0.1, 0.1, 0.1, 0.1], &[1.0; 4], &grid, &mut q2);
        assert_eq!(&q2[..2], &[0, 0]);
        assert!(q2[2] != 0 && q2[3] != 0);
    }
}
