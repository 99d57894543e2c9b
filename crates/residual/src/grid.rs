//! The fixed geometric grid of quantizer steps.
//!
//! ```text
//! step(k) = min_step * 2^(k / 4),   k = 0, 1, ..., len - 1
//! ```
//!
//! computed as `(min_step * F[k % 4]) * 2^(k div 4)` with the constants
//! `F = [1, 2^0.25, 2^0.5, 2^0.75]` and an exact power of two, so every platform gets the
//! same bits and `step(k + 4) == 2 * step(k)` exactly. A step is sent as its grid index.

use crate::error::{Error, Result};

/// Largest number of grid steps a [`StepGrid`] may have (256 octaves).
pub const MAX_GRID_STEPS: u32 = 1024;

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
}
