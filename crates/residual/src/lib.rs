//! Lifting wavelets and error-bounded quantization of motion residuals.
//!
//! A motion segment that is not close enough to its database primitive is sent as a
//! residual: `n` frames of `c` channels (3 for translations, 4 for quaternions). This crate
//! turns such a residual into small integers whose decoded result stays within a caller's
//! error bound, and back:
//!
//! 1. **Wavelet** ([`wavelet`] module): CDF 9/7 (JPEG 2000 irreversible lifting) or CDF 5/3
//!    (LeGall) along the frame axis, in place, for any length >= 1, whole-sample symmetric
//!    boundaries, multi-level Mallat layout `[approx_L | detail_L | ... | detail_1]`, capped at
//!    [`max_levels`]`(len) = ceil(log2(len))` levels. [`Workspace`] makes repeated calls
//!    allocation-free. Multi-channel helpers ([`forward_frame_major`], ...) transform every
//!    channel of a segment.
//! 2. **Quantization** ([`quant`] module): a uniform quantizer with a dead zone
//!    ([`quantize`], [`dequantize`]) and the paper's fixed path "zero the smallest 50%, then
//!    10-bit uniform" ([`quantize_paper`], [`dequantize_paper`]).
//! 3. **Step search** ([`search`] module): the coarsest step of a fixed geometric grid
//!    ([`StepGrid`], 4 steps per octave) that a caller's decode-and-check closure accepts
//!    ([`search_step`], [`search_step_joint`]), and the whole loop for a residual with a
//!    per-frame check ([`encode_residual`] / [`decode_residual`]).
//!
//! Everything is deterministic: only IEEE-754 basic operations, fixed evaluation order and
//! total orders are used, so the same input gives the same bits on every platform. No
//! function panics; failures are reported as [`Error`].
//!
//! # Example
//!
//! ```
//! use mocap_residual::{
//!     decode_residual, encode_residual, frame_max_abs_error, max_abs_per_frame,
//!     ResidualConfig, StepGrid, Wavelet,
//! };
//!
//! // 16 frames of a 4-channel (quaternion) residual, frame-major.
//! let residual: Vec<f64> = (0..16 * 4).map(|i| 0.01 * (i as f64 * 0.3).sin()).collect();
//!
//! // Steps 1e-5 * 2^(k/4), k = 0..80; 4 wavelet levels as in the paper.
//! let grid = StepGrid::new(1e-5, 80)?;
//! let config = ResidualConfig::new(Wavelet::Cdf97, 4, grid);
//!
//! // Every decoded frame must be within 1e-3 of the original in every channel.
//! let enc = encode_residual(&residual, 4, &config, max_abs_per_frame(1e-3))?
//!     .expect("the smallest step is fine enough");
//!
//! // The decoder needs the indices, the channel count, the wavelet, levels and step.
//! let decoded = decode_residual(&enc.quantized, 4, Wavelet::Cdf97, enc.levels, enc.step)?;
//! for (orig, dec) in residual.chunks(4).zip(decoded.chunks(4)) {
//!     assert!(frame_max_abs_error(orig, dec) <= 1e-3);
//! }
//! # Ok::<(), mocap_residual::Error>(())
//! ```
//!
//! Lower-level use, one channel at a time:
//!
//! ```
//! use mocap_residual::{forward_with, inverse_with, quantize, dequantize, Wavelet, Workspace};
//!
//! let mut ws = Workspace::new();
//! let x: Vec<f64> = (0..13).map(|i| (i as f64).sqrt()).collect();
//! let mut c = x.clone();
//! let levels = forward_with(&mut c, Wavelet::Cdf53, 4, &mut ws)?; // capped to 4 = max_levels(13)
//! let q = quantize(&c, 0.01, 0.02)?;
//! let mut y = dequantize(&q, 0.01)?;
//! inverse_with(&mut y, Wavelet::Cdf53, levels, &mut ws)?;
//! assert!(x.iter().zip(&y).all(|(a, b)| (a - b).abs() < 0.1));
//! # Ok::<(), mocap_residual::Error>(())
//! ```

pub mod error;
pub mod multichannel;
pub mod quant;
pub mod residual;
pub mod search;
pub mod wavelet;

pub use error::{Error, Result};
pub use multichannel::{
    forward_channel_major, forward_frame_major, inverse_channel_major, inverse_frame_major,
};
pub use quant::{
    dequantize, dequantize_into, dequantize_paper, dequantize_ranked, quantize, quantize_into,
    quantize_paper, quantize_ranked, ranked_max_index, ranked_step, MAX_INDEX, PAPER_BITS,
};
pub use residual::{
    decode_residual, decode_residual_into, encode_residual, frame_max_abs_error, max_abs_per_frame,
    EncodedResidual, ResidualConfig,
};
pub use search::{
    search_step, search_step_joint, StepChoice, StepGrid, DEFAULT_ZERO_RATIOS, MAX_GRID_STEPS,
    MAX_ZERO_RATIO,
};
pub use wavelet::{
    effective_levels, forward, forward_with, inverse, inverse_with, max_levels, subbands, BandKind,
    Subband, Wavelet, Workspace,
};
