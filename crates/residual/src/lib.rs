//! Lifting wavelets and error-bounded quantization of motion residuals: the
//! residual stage exactly as the codec runs it.
//!
//! A motion segment that its prediction does not reproduce closely enough is sent as a
//! residual: `n` frames of `c` channels (3 for rotation vectors and translations). This crate
//! turns such a residual into small integers whose decoded result stays within a caller's
//! error bound, and back:
//!
//! 1. **Wavelet** ([`wavelet`] module): CDF 9/7 (JPEG 2000 irreversible lifting) or CDF 5/3
//!    (LeGall) along the frame axis, in place, for any length >= 1, whole-sample symmetric
//!    boundaries, multi-level Mallat layout `[approx_L | detail_L | ... | detail_1]`, capped at
//!    [`max_levels`]`(len) = ceil(log2(len))` levels. [`Workspace`] makes repeated calls
//!    allocation-free. Multi-channel helpers ([`forward_frame_major`], ...) transform every
//!    channel of a segment.
//! 2. **Quantization** ([`quant`] module): a uniform quantizer with per-subband step weights
//!    and a dead zone ([`quantize_weighted`]), and the paper's fixed rule "zero the smallest
//!    50 %, then 10 bits" ([`quantize_paper`]).
//! 3. **Step search** ([`search`] module): per dead-zone ratio, the coarsest step of a fixed
//!    geometric grid ([`StepGrid`], 4 steps per octave) that a caller's check accepts, the
//!    cheapest of those kept ([`search_step`]).
//! 4. **The segment coder** ([`ResidualCoder`]): transform, weights, search against a
//!    caller-supplied per-frame check, refinement that spends the slack the bound leaves, and
//!    the matching decode. Its [`Default`] is the configuration the codec is measured with.
//!
//! Only IEEE-754 basic operations, fixed evaluation order and total orders are used in the
//! transform, the grid and the quantizer, and the cost estimate takes its logarithm from
//! `mocap_core::detmath`, so the same input gives the same bits on every platform. No
//! function panics; failures are reported as [`Error`].
//!
//! # Example
//!
//! ```
//! use mocap_residual::{ResidualCoder, StepGrid, Workspace};
//!
//! // 16 frames of a 3-channel residual, frame-major.
//! let residual: Vec<f64> = (0..16 * 3).map(|i| 0.01 * (i as f64 * 0.3).sin()).collect();
//! let coder = ResidualCoder::default(); // CDF 9/7, 4 levels, 3 channels
//! let grid = StepGrid::new(1e-5, 64)?;
//! let mut ws = Workspace::new();
//!
//! // Every decoded frame must be within 1e-3 of the original in every channel.
//! let check = |f: usize, d: &[f64]| (0..3).all(|c| (residual[3 * f + c] - d[c]).abs() <= 1e-3);
//! let choice = coder.code(&residual, 16, &grid, None, &mut ws, check)?
//!     .expect("the smallest step is fine enough");
//! let step = grid.step(choice.index).unwrap_or(1.0);
//! let mut q = choice.quantized;
//! coder.refine(&mut q, 16, step, check)?;
//!
//! // The decoder needs the indices and the step index.
//! let (mut weights, mut decoded) = (Vec::new(), Vec::new());
//! coder.weights(16, &mut weights);
//! coder.decode(&q, 16, step, &weights, &mut decoded, &mut ws)?;
//! assert!((0..16).all(|f| check(f, &decoded[3 * f..3 * f + 3])));
//! # Ok::<(), mocap_residual::Error>(())
//! ```
//!
//! Lower-level use, one channel at a time:
//!
//! ```
//! use mocap_residual::{forward_with, inverse_with, Wavelet, Workspace};
//!
//! let mut ws = Workspace::new();
//! let x: Vec<f64> = (0..13).map(|i| (i as f64).sqrt()).collect();
//! let mut c = x.clone();
//! let levels = forward_with(&mut c, Wavelet::Cdf53, 4, &mut ws)?; // capped to 4 = max_levels(13)
//! inverse_with(&mut c, Wavelet::Cdf53, levels, &mut ws)?;
//! assert!(x.iter().zip(&c).all(|(a, b)| (a - b).abs() < 1e-12));
//! # Ok::<(), mocap_residual::Error>(())
//! ```

pub mod coder;
pub mod error;
pub mod grid;
pub mod multichannel;
pub mod quant;
pub mod search;
pub mod wavelet;

#[cfg(test)]
mod testing;

pub use coder::{RefineOrder, RefineScratch, ResidualCoder, BAND_WEIGHTS, MAX_CODER_LEVELS};
pub use error::{Error, Result};
pub use grid::{StepGrid, MAX_GRID_STEPS};
pub use multichannel::{
    forward_channel_major, forward_frame_major, inverse_channel_major, inverse_frame_major,
    inverse_frame_major_window,
};
pub use quant::{
    cost_estimate, dequantize_weighted, quantize_paper, quantize_weighted, MAX_INDEX, PAPER_BITS,
};
pub use search::{search_step, StepChoice, ZERO_RATIOS};
pub use wavelet::{
    effective_levels, forward, forward_with, inverse, inverse_with, max_levels, subbands, BandKind,
    Subband, Wavelet, Workspace,
};
