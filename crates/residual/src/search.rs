//! Deterministic search for the coarsest quantizer step that a caller-supplied check accepts.
//!
//! # Grid
//!
//! Steps come from a fixed geometric grid with four steps per octave:
//!
//! ```text
//! step(k) = min_step * 2^(k / 4),   k = 0, 1, ..., len - 1
//! ```
//!
//! computed as `(min_step * F[k % 4]) * 2^(k div 4)` with the constants
//! `F = [1, 2^0.25, 2^0.5, 2^0.75]` and an exact power of two, so every platform gets the
//! same bits and `step(k + 4) == 2 * step(k)` exactly.
//!
//! # Search
//!
//! [`search_step`] assumes acceptance is monotone (if a step is accepted, every smaller grid
//! step is too). It tests `step(0)` first (rejected: returns `None`), then bisects over
//! `[0, len)` for the largest accepted index, and finally calls the check once more on the
//! chosen step to verify it. If that verification fails (a non-deterministic check) it walks
//! down the grid, re-testing, until a step verifies or none is left. Hence, when a choice is
//! returned, **the last call to `accept` was for that step and returned `true`**: a caller
//! may keep whatever it produced in that call (e.g. the encoded bytes).
//!
//! The number of calls is at most `ceil(log2(len)) + 2` for a deterministic check.
//!
//! # Zero threshold
//!
//! The dead-zone threshold is a fraction of the step, `zero_threshold = zero_ratio * step`.
//! [`search_step_joint`] runs the step search for every ratio of a small fixed list (for
//! example [`DEFAULT_ZERO_RATIOS`]) and keeps the largest accepted step; among equal steps the
//! largest ratio wins (more zeros, cheaper to code), and among equal ratios the first listed.

use crate::error::{check_finite, Error, Result};
use crate::quant::quantize_into;

/// Largest number of grid steps a [`StepGrid`] may have (256 octaves).
pub const MAX_GRID_STEPS: u32 = 1024;

/// Largest accepted zero ratio (`zero_threshold = zero_ratio * step`).
pub const MAX_ZERO_RATIO: f64 = 64.0;

/// Default zero ratios for [`search_step_joint`]: `0.5` (plain rounding, no extra dead zone),
/// `1.0` (dead zone of width `2 * step`) and `1.5` (also zeroes what would round to `+-1`).
pub const DEFAULT_ZERO_RATIOS: [f64; 3] = [0.5, 1.0, 1.5];

/// `2^(j/4)` for `j = 0..4`, correctly rounded.
const QUARTER_OCTAVE: [f64; 4] = [
    1.0,
    1.189_207_115_002_721,
    std::f64::consts::SQRT_2,
    1.681_792_830_507_429,
];

/// Exact `2^e` for `0 <= e <= 1023`.
fn pow2(e: u32) -> f64 {
    f64::from_bits(u64::from(1023 + e.min(1023)) << 52)
}

/// A fixed geometric grid of quantizer steps, `step(k) = min_step * 2^(k/4)` for
/// `k in 0..len` (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepGrid {
    min_step: f64,
    len: u32,
}

impl StepGrid {
    /// Grid of `len` steps starting at `min_step`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `min_step` is finite and positive,
    /// `1 <= len <= MAX_GRID_STEPS`, and the largest step is finite.
    pub fn new(min_step: f64, len: u32) -> Result<Self> {
        if !(min_step.is_finite() && min_step > 0.0) {
            return Err(Error::InvalidParameter {
                name: "min_step",
                reason: "must be finite and > 0",
            });
        }
        if !(1..=MAX_GRID_STEPS).contains(&len) {
            return Err(Error::InvalidParameter {
                name: "len",
                reason: "grid must have 1..=MAX_GRID_STEPS steps",
            });
        }
        let grid = Self { min_step, len };
        if !grid.raw_step(len - 1).is_finite() {
            return Err(Error::InvalidParameter {
                name: "len",
                reason: "largest grid step overflows",
            });
        }
        Ok(grid)
    }

    /// Smallest grid starting at `min_step` whose largest step is `>= max_step`.
    ///
    /// # Errors
    /// As [`StepGrid::new`], and [`Error::InvalidParameter`] if `max_step` is not finite or
    /// more than [`MAX_GRID_STEPS`] steps would be needed.
    pub fn covering(min_step: f64, max_step: f64) -> Result<Self> {
        let probe = Self::new(min_step, 1)?;
        if !max_step.is_finite() {
            return Err(Error::InvalidParameter {
                name: "max_step",
                reason: "must be finite",
            });
        }
        let mut len = 1;
        while probe.raw_step(len - 1) < max_step {
            if len == MAX_GRID_STEPS {
                return Err(Error::InvalidParameter {
                    name: "max_step",
                    reason: "needs more than MAX_GRID_STEPS grid steps",
                });
            }
            len += 1;
        }
        Self::new(min_step, len)
    }

    fn raw_step(&self, k: u32) -> f64 {
        let frac = QUARTER_OCTAVE[(k % 4) as usize];
        (self.min_step * frac) * pow2(k / 4)
    }

    /// Step at grid index `k`, or `None` if `k >= len`.
    pub fn step(&self, k: u32) -> Option<f64> {
        (k < self.len).then(|| self.raw_step(k))
    }

    /// Smallest step (`step(0)`).
    pub fn min_step(&self) -> f64 {
        self.min_step
    }

    /// Largest step (`step(len - 1)`).
    pub fn max_step(&self) -> f64 {
        self.raw_step(self.len - 1)
    }

    /// Number of grid steps.
    pub fn len(&self) -> u32 {
        self.len
    }

    /// Always `false`: a grid has at least one step. Present for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// Result of a step search.
#[derive(Debug, Clone, PartialEq)]
pub struct StepChoice {
    /// Grid index of the chosen step.
    pub index: u32,
    /// Chosen step, `grid.step(index)`; what the decoder needs for dequantization.
    pub step: f64,
    /// Zero ratio used.
    pub zero_ratio: f64,
    /// Dead-zone threshold used, `zero_ratio * step`.
    pub zero_threshold: f64,
    /// Quantization indices at the chosen step, as last passed to `accept`.
    pub quantized: Vec<i32>,
    /// Total number of calls made to `accept`.
    pub calls: u32,
}

fn check_ratio(r: f64) -> Result<()> {
    if r.is_finite() && (0.0..=MAX_ZERO_RATIO).contains(&r) {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "zero_ratio",
            reason: "must be in 0..=MAX_ZERO_RATIO",
        })
    }
}

/// Search state shared by the single and joint searches.
struct Searcher<'a, F> {
    coeffs: &'a [f64],
    grid: &'a StepGrid,
    q: Vec<i32>,
    calls: u32,
    accept: F,
}

impl<F: FnMut(&[i32], f64) -> bool> Searcher<'_, F> {
    fn test(&mut self, k: u32, ratio: f64) -> Result<bool> {
        let step = self.grid.raw_step(k);
        quantize_into(self.coeffs, step, ratio * step, &mut self.q)?;
        self.calls = self.calls.saturating_add(1);
        Ok((self.accept)(&self.q, step))
    }

    /// Largest verified index for `ratio`, or `None`.
    fn search(&mut self, ratio: f64) -> Result<Option<u32>> {
        if !self.test(0, ratio)? {
            return Ok(None);
        }
        let (mut lo, mut hi) = (0u32, self.grid.len());
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if self.test(mid, ratio)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        loop {
            if self.test(lo, ratio)? {
                return Ok(Some(lo));
            }
            if lo == 0 {
                return Ok(None);
            }
            lo -= 1;
        }
    }

    fn choice(self, index: u32, ratio: f64) -> StepChoice {
        let step = self.grid.raw_step(index);
        StepChoice {
            index,
            step,
            zero_ratio: ratio,
            zero_threshold: ratio * step,
            quantized: self.q,
            calls: self.calls,
        }
    }
}

/// Finds the largest step of `grid` whose quantization of `coeffs` (with
/// `zero_threshold = zero_ratio * step`) `accept(quantized, step)` accepts.
///
/// `accept` receives the indices produced by [`quantize_into`] and the
/// step to dequantize them with; it is expected to decode fully and check the caller's error
/// bound. See the [module docs](self) for the bisection, the verification call and the
/// guarantee on the last call. Returns `Ok(None)` if even `step(0)` is rejected.
///
/// # Errors
/// [`Error::NonFinite`] for a NaN/infinite coefficient, [`Error::InvalidParameter`] if
/// `zero_ratio` is not in `0..=MAX_ZERO_RATIO`. `accept` is not called on error.
pub fn search_step<F>(
    coeffs: &[f64],
    grid: &StepGrid,
    zero_ratio: f64,
    accept: F,
) -> Result<Option<StepChoice>>
where
    F: FnMut(&[i32], f64) -> bool,
{
    search_step_joint(coeffs, grid, &[zero_ratio], accept)
}

/// [`search_step`] over several zero ratios; keeps the largest accepted step, ties broken
/// towards the larger ratio, then the earlier entry.
///
/// Runs one full step search per ratio, in the given order. If the winner is not the result
/// of the last search, one more call re-verifies it (walking to the next preferred candidate
/// if that fails), so the last-call guarantee of [`search_step`] holds here too.
///
/// # Errors
/// As [`search_step`], and [`Error::InvalidParameter`] if `zero_ratios` is empty.
pub fn search_step_joint<F>(
    coeffs: &[f64],
    grid: &StepGrid,
    zero_ratios: &[f64],
    accept: F,
) -> Result<Option<StepChoice>>
where
    F: FnMut(&[i32], f64) -> bool,
{
    if zero_ratios.is_empty() {
        return Err(Error::InvalidParameter {
            name: "zero_ratios",
            reason: "must not be empty",
        });
    }
    for &r in zero_ratios {
        check_ratio(r)?;
    }
    check_finite(coeffs)?;
    let mut s = Searcher {
        coeffs,
        grid,
        q: vec![0; coeffs.len()],
        calls: 0,
        accept,
    };
    // (index, ratio, position in the list)
    let mut found: Vec<(u32, f64, usize)> = Vec::with_capacity(zero_ratios.len());
    for (pos, &r) in zero_ratios.iter().enumerate() {
        if let Some(k) = s.search(r)? {
            found.push((k, r, pos));
        }
    }
    // Preference: larger index, then larger ratio, then earlier position.
    found.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
    // If the last search found a step, its verification was the last call so far.
    let last_pos = zero_ratios.len() - 1;
    let mut last_verified = found
        .iter()
        .any(|&(_, _, pos)| pos == last_pos)
        .then_some(last_pos);
    for &(k, r, pos) in &found {
        if last_verified == Some(pos) || s.test(k, r)? {
            return Ok(Some(s.choice(k, r)));
        }
        // This candidate failed re-verification; whatever was last tested is not it.
        last_verified = None;
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_are_exact() {
        let g = StepGrid::new(0.001, 40).unwrap();
        assert_eq!(g.step(0), Some(0.001));
        for k in 0..36 {
            assert_eq!(g.step(k + 4).unwrap(), 2.0 * g.step(k).unwrap());
            assert!(g.step(k + 1).unwrap() > g.step(k).unwrap());
        }
        assert_eq!(g.step(40), None);
        assert_eq!(g.max_step(), g.step(39).unwrap());
        let r = g.step(1).unwrap() / g.step(0).unwrap();
        assert!((r - 2f64.powf(0.25)).abs() < 1e-15);
        assert_eq!(g.len(), 40);
        assert!(!g.is_empty());
        assert_eq!(g.min_step(), 0.001);
    }

    #[test]
    fn quarter_octave_constants() {
        for (j, &f) in QUARTER_OCTAVE.iter().enumerate() {
            assert!((f - 2f64.powf(j as f64 / 4.0)).abs() <= f64::EPSILON);
        }
    }

    #[test]
    fn grid_errors_and_covering() {
        assert!(StepGrid::new(0.0, 4).is_err());
        assert!(StepGrid::new(f64::NAN, 4).is_err());
        assert!(StepGrid::new(1.0, 0).is_err());
        assert!(StepGrid::new(1.0, MAX_GRID_STEPS + 1).is_err());
        assert!(StepGrid::new(1e300, 100).is_ok());
        assert!(StepGrid::new(1e300, 1000).is_err());
        let g = StepGrid::covering(0.01, 1.0).unwrap();
        assert!(g.max_step() >= 1.0);
        assert!(g.step(g.len() - 2).unwrap() < 1.0);
        assert_eq!(StepGrid::covering(0.01, 0.001).unwrap().len(), 1);
        assert!(StepGrid::covering(1e-300, 1e300).is_err());
        assert!(StepGrid::covering(1.0, f64::INFINITY).is_err());
    }

    /// Accepts iff `step <= limit`; records the steps it was called with.
    fn limit_check(limit: f64, log: &mut Vec<f64>) -> impl FnMut(&[i32], f64) -> bool + '_ {
        move |_, step| {
            log.push(step);
            step <= limit
        }
    }

    #[test]
    fn finds_largest_accepted_step_and_verifies() {
        let g = StepGrid::new(0.01, 64).unwrap();
        let coeffs = [0.3, -1.2, 0.05];
        for target in [0, 1, 2, 17, 31, 62, 63] {
            let limit = g.step(target).unwrap();
            let mut log = Vec::new();
            let c = search_step(&coeffs, &g, 0.5, limit_check(limit, &mut log))
                .unwrap()
                .unwrap();
            assert_eq!(c.index, target);
            assert_eq!(c.step, limit);
            assert_eq!(c.zero_threshold, 0.5 * limit);
            assert_eq!(*log.last().unwrap(), limit);
            // 1 initial + 6 bisection + 1 verification.
            assert_eq!(log.len(), 8);
            assert_eq!(c.calls, 8);
            assert_eq!(c.quantized, quantize_ref(&coeffs, limit, 0.5 * limit));
        }
    }

    fn quantize_ref(c: &[f64], step: f64, t: f64) -> Vec<i32> {
        crate::quant::quantize(c, step, t).unwrap()
    }

    #[test]
    fn none_when_smallest_fails() {
        let g = StepGrid::new(0.01, 16).unwrap();
        let mut log = Vec::new();
        let r = search_step(&[1.0], &g, 0.5, limit_check(0.001, &mut log)).unwrap();
        assert_eq!(r, None);
        assert_eq!(log, vec![0.01]);
    }

    #[test]
    fn single_step_grid() {
        let g = StepGrid::new(0.5, 1).unwrap();
        let mut log = Vec::new();
        let c = search_step(&[1.0], &g, 0.5, limit_check(1.0, &mut log))
            .unwrap()
            .unwrap();
        assert_eq!((c.index, c.step), (0, 0.5));
        assert_eq!(log.len(), 2);
    }

    #[test]
    fn accept_sees_quantized_data() {
        // Accept only while the largest index stays >= 4: a data-dependent criterion.
        let g = StepGrid::new(0.125, 32).unwrap();
        let coeffs = [1.0, -0.5, 0.25];
        let c = search_step(&coeffs, &g, 0.5, |q, _| {
            q.iter().map(|v| v.abs()).max() >= Some(4)
        })
        .unwrap()
        .unwrap();
        // 1.0 / 0.25 = 4 is the largest grid step keeping index 4.
        assert_eq!(c.step, 0.25);
        assert_eq!(c.quantized, vec![4, -2, 1]);
    }

    #[test]
    fn nondeterministic_check_falls_back() {
        // Rejects the first verification, accepts everything else up to 1.0.
        let g = StepGrid::new(0.25, 12).unwrap();
        let mut seen = Vec::new();
        let mut rejected_once = false;
        let c = search_step(&[1.0], &g, 0.5, |_, step| {
            let repeat = seen.contains(&step.to_bits());
            seen.push(step.to_bits());
            if repeat && !rejected_once {
                rejected_once = true;
                return false;
            }
            step <= 1.0
        })
        .unwrap()
        .unwrap();
        // 1.0 is index 8; its verification fails, so index 7 is tested and returned.
        assert_eq!(c.index, 7);
        assert_eq!(c.step, g.step(7).unwrap());
        assert_eq!(seen.last(), Some(&c.step.to_bits()));
    }

    /// Accepts iff at least `k` indices are non-zero and `step <= cap`: monotone in the step
    /// for every ratio, and stricter for larger ratios (they zero more).
    fn nonzero_check(
        k: usize,
        cap: f64,
        log: &mut Vec<(f64, Vec<i32>)>,
    ) -> impl FnMut(&[i32], f64) -> bool + '_ {
        move |q, step| {
            log.push((step, q.to_vec()));
            q.iter().filter(|&&v| v != 0).count() >= k && step <= cap
        }
    }

    #[test]
    fn joint_prefers_larger_step_then_larger_ratio() {
        let g = StepGrid::new(1.0 / 64.0, 64).unwrap();
        let coeffs = [1.0, 0.5, 0.25, 0.125];
        // Two non-zeros needed, i.e. 0.5 must survive: ratio 0.5 -> step <= 1.0 (k = 24),
        // ratio 1.0 -> step <= 0.5 (k = 20), ratio 1.5 -> step <= 1/3 (k = 17).
        for (ratio, k) in [(0.5, 24), (1.0, 20), (1.5, 17)] {
            let mut log = Vec::new();
            let c = search_step(&coeffs, &g, ratio, nonzero_check(2, 1e9, &mut log))
                .unwrap()
                .unwrap();
            assert_eq!(c.index, k, "ratio {ratio}");
        }
        let mut log = Vec::new();
        let c = search_step_joint(
            &coeffs,
            &g,
            &DEFAULT_ZERO_RATIOS,
            nonzero_check(2, 1e9, &mut log),
        )
        .unwrap()
        .unwrap();
        assert_eq!((c.index, c.step, c.zero_ratio), (24, 1.0, 0.5));
        // The winner came from the first search, so a re-verification call was made last.
        let last = log.last().unwrap();
        assert_eq!((last.0, &last.1), (c.step, &c.quantized));
        assert_eq!(c.quantized, quantize_ref(&coeffs, 1.0, 0.5));
        assert_eq!(c.calls as usize, log.len());

        // Capped at 0.25 (k = 16) every ratio reaches the cap: the largest ratio wins.
        let mut log = Vec::new();
        let c = search_step_joint(
            &coeffs,
            &g,
            &[0.5, 1.5, 1.0],
            nonzero_check(2, 0.25, &mut log),
        )
        .unwrap()
        .unwrap();
        assert_eq!((c.index, c.zero_ratio, c.zero_threshold), (16, 1.5, 0.375));
        let last = log.last().unwrap();
        assert_eq!((last.0, &last.1), (c.step, &c.quantized));

        // The winner is the last search's result: no extra call.
        let mut log = Vec::new();
        let c = search_step_joint(&coeffs, &g, &[1.0, 0.5], nonzero_check(2, 1e9, &mut log))
            .unwrap()
            .unwrap();
        assert_eq!((c.index, c.zero_ratio), (24, 0.5));
        let single_calls = {
            let mut l = Vec::new();
            let a = search_step(&coeffs, &g, 1.0, nonzero_check(2, 1e9, &mut l)).unwrap();
            let b = search_step(&coeffs, &g, 0.5, nonzero_check(2, 1e9, &mut l)).unwrap();
            a.unwrap().calls + b.unwrap().calls
        };
        assert_eq!(c.calls, single_calls);

        // No ratio accepted at all.
        let mut log = Vec::new();
        let r = search_step_joint(
            &coeffs,
            &g,
            &DEFAULT_ZERO_RATIOS,
            nonzero_check(5, 1e9, &mut log),
        );
        assert_eq!(r.unwrap(), None);
        assert_eq!(log.len(), 3);
    }

    #[test]
    fn errors() {
        let g = StepGrid::new(0.1, 8).unwrap();
        let mut called = false;
        let r = search_step(&[1.0, f64::NAN], &g, 0.5, |_, _| {
            called = true;
            true
        });
        assert_eq!(r, Err(Error::NonFinite { index: 1 }));
        assert!(!called);
        for bad in [-0.1, f64::NAN, 65.0] {
            assert!(matches!(
                search_step(&[1.0], &g, bad, |_, _| true),
                Err(Error::InvalidParameter {
                    name: "zero_ratio",
                    ..
                })
            ));
        }
        assert!(matches!(
            search_step_joint(&[1.0], &g, &[], |_, _| true),
            Err(Error::InvalidParameter {
                name: "zero_ratios",
                ..
            })
        ));
        // Empty coefficients are fine: the check decides.
        let c = search_step(&[], &g, 0.5, |q, _| q.is_empty())
            .unwrap()
            .unwrap();
        assert_eq!(c.index, 7);
    }
}
