//! The step search: for each dead-zone ratio, the coarsest grid step that a
//! caller-supplied check accepts, and the cheapest of those by
//! [`cost_estimate`].
//!
//! The check receives candidate quantized values and their step and is
//! expected to decode fully and test the caller's error bound (see
//! [`ResidualCoder::code`](crate::ResidualCoder::code), which wraps it in a
//! per-frame check). Acceptance is assumed monotone (a finer step passes when
//! a coarser one does); the chosen step is verified once more, walking down
//! the grid should the check not be monotone, so the returned values always
//! passed.
//!
//! The search gallops from a hint (a joint's step changes little between
//! segments) before it bisects; outcomes are remembered per (step, values),
//! since nearby dead-zone ratios often quantize to the same values. The
//! result depends only on the inputs and on the check's answers.

use crate::grid::StepGrid;
use crate::quant::{cost_estimate, quantize_weighted};

/// The dead-zone ratios measured best with context-coded coefficients: 0.5
/// is plain rounding, the others zero slightly more.
pub const ZERO_RATIOS: [f64; 3] = [0.5, 0.6, 0.7];

/// A step the check accepted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StepChoice {
    /// Grid index of the step (what is sent).
    pub index: u32,
    /// Quantized coefficients at that step.
    pub quantized: Vec<i32>,
}

/// Finds, for each ratio of `zero_ratios` in order, the largest grid step
/// `check(quantized, step)` accepts (galloping from `hint`, then bisection),
/// and returns the cheapest by [`cost_estimate`] (ties: the earlier ratio).
/// `None` when no ratio passes even at the finest step.
pub fn search_step(
    coeffs: &[f64],
    weights: &[f64],
    grid: &StepGrid,
    zero_ratios: &[f64],
    hint: Option<u32>,
    mut check: impl FnMut(&[i32], f64) -> bool,
) -> Option<StepChoice> {
    let mut q = Vec::with_capacity(coeffs.len());
    let mut best: Option<(f64, u32, Vec<i32>)> = None;
    let len = grid.len();
    // Outcomes per (step index, values): the values of every entry side by
    // side in one buffer (`n` per entry), so no trial allocates.
    let n = coeffs.len().min(weights.len());
    let mut memo: Vec<(u32, bool)> = Vec::new();
    let mut memo_values: Vec<i32> = Vec::new();
    'ratios: for &ratio in zero_ratios {
        let mut test = |k: u32, q: &mut Vec<i32>| -> bool {
            let step = grid.step(k).unwrap_or(f64::MAX);
            quantize_weighted(coeffs, weights, step, ratio, q);
            let known = memo.iter().enumerate().find(|(e, (mk, _))| {
                *mk == k && memo_values.get(e * n..(e + 1) * n) == Some(&q[..])
            });
            if let Some((_, (_, ok))) = known {
                return *ok;
            }
            let ok = check(q, step);
            memo.push((k, ok));
            memo_values.extend_from_slice(q);
            ok
        };
        // Bracket [lo passes, hi fails].
        let (mut lo, mut hi) = match hint.filter(|h| *h < len) {
            Some(h) if test(h, &mut q) => {
                let (mut lo, mut d) = (h, 1u32);
                loop {
                    let k = lo.saturating_add(d);
                    if k >= len {
                        break (lo, len);
                    }
                    if test(k, &mut q) {
                        lo = k;
                        d = d.saturating_mul(2);
                    } else {
                        break (lo, k);
                    }
                }
            }
            Some(h) => {
                let (mut hi, mut d) = (h, 1u32);
                loop {
                    if hi <= d {
                        if !test(0, &mut q) {
                            continue 'ratios;
                        }
                        break (0, hi);
                    }
                    let k = hi - d;
                    if test(k, &mut q) {
                        break (k, hi);
                    }
                    hi = k;
                    d = d.saturating_mul(2);
                }
            }
            None => {
                if !test(0, &mut q) {
                    continue;
                }
                (0, len)
            }
        };
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if test(mid, &mut q) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Leave `q` holding the choice, verified (the check may be non-monotone).
        while lo > 0 && !test(lo, &mut q) {
            lo -= 1;
        }
        if lo == 0 && !test(0, &mut q) {
            continue;
        }
        let c = cost_estimate(&q);
        if best.as_ref().map_or(true, |(bc, _, _)| c < *bc) {
            best = Some((c, lo, q.clone()));
        }
    }
    best.map(|(_, index, quantized)| StepChoice { index, quantized })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Accepts iff every dequantized value is within `tol` of `c`.
    fn within<'a>(c: &'a [f64], tol: f64) -> impl FnMut(&[i32], f64) -> bool + 'a {
        move |q, step| {
            c.iter()
                .zip(q)
                .all(|(a, v)| (a - f64::from(*v) * step).abs() <= tol)
        }
    }

    #[test]
    fn finds_the_coarsest_passing_step_from_any_hint() {
        let grid = StepGrid::new(1e-4, 64).unwrap();
        let c: Vec<f64> = (0..24)
            .map(|i| ((i * 7) % 11) as f64 * 0.003 - 0.015)
            .collect();
        let w = vec![1.0; c.len()];
        let cold = search_step(&c, &w, &grid, &[0.5], None, within(&c, 0.002)).unwrap();
        let step = grid.step(cold.index).unwrap();
        assert!(within(&c, 0.002)(&cold.quantized, step));
        for hint in [0, 3, cold.index, cold.index + 7, 63, 500] {
            let warm = search_step(&c, &w, &grid, &[0.5], Some(hint), within(&c, 0.002)).unwrap();
            assert_eq!(warm, cold, "hint {hint}");
        }
        // A rounding quantizer passes up to twice the tolerance.
        let next = grid.step(cold.index + 1).unwrap();
        assert!(next > 0.004 - 1e-12 || !within(&c, 0.002)(&cold.quantized, next));
    }

    #[test]
    fn none_when_even_the_finest_step_fails() {
        let grid = StepGrid::new(1.0, 8).unwrap();
        let c = [0.3, -0.2];
        assert_eq!(
            search_step(&c, &[1.0; 2], &grid, &ZERO_RATIOS, None, within(&c, 1e-6)),
            None
        );
        assert_eq!(
            search_step(&c, &[1.0; 2], &grid, &ZERO_RATIOS, Some(4), |_, _| false),
            None
        );
    }

    #[test]
    fn cheapest_ratio_wins_and_a_non_monotone_check_is_verified() {
        let grid = StepGrid::new(1e-3, 32).unwrap();
        let c: Vec<f64> = (0..16).map(|i| (i as f64 * 0.37).sin() * 0.05).collect();
        let w = vec![1.0; c.len()];
        let r = search_step(&c, &w, &grid, &ZERO_RATIOS, None, within(&c, 0.01)).unwrap();
        for ratio in ZERO_RATIOS {
            if let Some(one) = search_step(&c, &w, &grid, &[ratio], None, within(&c, 0.01)) {
                assert!(cost_estimate(&r.quantized) <= cost_estimate(&one.quantized));
            }
        }
        // Accepts only even indices: the result must be one the check passed.
        let mut seen = Vec::new();
        let odd = search_step(&c, &w, &grid, &[0.5], None, |q, s| {
            let k = (0..32).find(|&k| grid.step(k) == Some(s)).unwrap();
            seen.push((k, q.to_vec()));
            k % 2 == 0 && k < 20
        })
        .unwrap();
        assert_eq!(odd.index % 2, 0);
    }
}
