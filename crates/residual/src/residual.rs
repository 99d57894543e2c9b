//! End-to-end error-bounded coding of one residual segment: transform, step search with a
//! full decode in the loop, and the matching decoder.

use crate::error::{Error, Result};
use crate::multichannel::{forward_frame_major, inverse_frame_major};
use crate::quant::dequantize_into;
use crate::search::{search_step_joint, StepGrid, DEFAULT_ZERO_RATIOS};
use crate::wavelet::{max_levels, Wavelet, Workspace};

/// Parameters of [`encode_residual`].
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualConfig {
    /// Wavelet applied along the frame axis of every channel.
    pub wavelet: Wavelet,
    /// Requested decomposition levels (capped per segment with
    /// [`effective_levels`](crate::effective_levels); the paper uses 4).
    pub levels: usize,
    /// Step grid searched.
    pub grid: StepGrid,
    /// Zero ratios tried (`zero_threshold = ratio * step`), see
    /// [`search_step_joint`].
    pub zero_ratios: Vec<f64>,
}

impl ResidualConfig {
    /// Configuration with [`DEFAULT_ZERO_RATIOS`].
    pub fn new(wavelet: Wavelet, levels: usize, grid: StepGrid) -> Self {
        Self {
            wavelet,
            levels,
            grid,
            zero_ratios: DEFAULT_ZERO_RATIOS.to_vec(),
        }
    }
}

/// An encoded residual segment: everything [`decode_residual`] needs, plus search details.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedResidual {
    /// Number of frames.
    pub frames: usize,
    /// Channels per frame.
    pub channels: usize,
    /// Levels actually applied (`<= max_levels(frames)`); send this, not the request.
    pub levels: usize,
    /// Quantizer step; the decoder needs it (or `grid_index` and the grid).
    pub step: f64,
    /// Index of `step` in the configured grid.
    pub grid_index: u32,
    /// Zero ratio chosen (encoder-side only).
    pub zero_ratio: f64,
    /// Dead-zone threshold used (encoder-side only).
    pub zero_threshold: f64,
    /// Quantization indices in the frame-major coefficient layout of
    /// [`forward_frame_major`].
    pub quantized: Vec<i32>,
    /// Number of trial decodes performed by the search.
    pub trials: u32,
}

/// Largest absolute difference between two frames (`0.0` for empty frames).
pub fn frame_max_abs_error(original: &[f64], decoded: &[f64]) -> f64 {
    original
        .iter()
        .zip(decoded)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// A frame check for [`encode_residual`] accepting a frame iff every channel is within
/// `tolerance` (absolute) of the original.
pub fn max_abs_per_frame(tolerance: f64) -> impl FnMut(usize, &[f64], &[f64]) -> bool {
    move |_, original, decoded| frame_max_abs_error(original, decoded) <= tolerance
}

/// Decodes quantization indices of a `channels`-channel frame-major segment into `out`:
/// dequantize with `step`, then inverse-transform each channel with exactly `levels` levels.
///
/// This is the decoder of [`encode_residual`], and what its search runs on every trial, so an
/// accepted segment decodes to exactly the values that were checked.
///
/// # Errors
/// [`Error::EmptyInput`], [`Error::InvalidParameter`] (`channels == 0`, bad `step`),
/// [`Error::LengthMismatch`] (`quantized.len()` not a multiple of `channels`, or
/// `out.len() != quantized.len()`), [`Error::LevelsOutOfRange`] if `levels >
/// max_levels(frames)` (levels are not capped here: they come from a stream), and the
/// errors of [`dequantize_into`].
pub fn decode_residual_into(
    quantized: &[i32],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    step: f64,
    out: &mut [f64],
    ws: &mut Workspace,
) -> Result<()> {
    if channels == 0 {
        return Err(Error::InvalidParameter {
            name: "channels",
            reason: "must be at least 1",
        });
    }
    if quantized.is_empty() {
        return Err(Error::EmptyInput);
    }
    if quantized.len() % channels != 0 {
        return Err(Error::LengthMismatch {
            expected: (quantized.len() / channels)
                .saturating_add(1)
                .saturating_mul(channels),
            actual: quantized.len(),
        });
    }
    let frames = quantized.len() / channels;
    let max = max_levels(frames);
    if levels > max {
        return Err(Error::LevelsOutOfRange {
            requested: levels,
            max,
            len: frames,
        });
    }
    dequantize_into(quantized, step, out)?;
    inverse_frame_major(out, channels, wavelet, levels, ws)?;
    Ok(())
}

/// [`decode_residual_into`] returning a new frame-major vector.
///
/// # Errors
/// As [`decode_residual_into`].
pub fn decode_residual(
    quantized: &[i32],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    step: f64,
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; quantized.len()];
    decode_residual_into(
        quantized,
        channels,
        wavelet,
        levels,
        step,
        &mut out,
        &mut Workspace::new(),
    )?;
    Ok(out)
}

/// Encodes a residual segment (`residual[f * channels + ch]`, frame-major) with the coarsest
/// grid step for which every decoded frame passes `frame_ok(frame, original, decoded)`.
///
/// Steps: forward transform of every channel ([`forward_frame_major`]); joint step /
/// zero-ratio search ([`search_step_joint`]) in which each trial
/// decodes with [`decode_residual_into`] and calls `frame_ok` on every frame, in order,
/// stopping at the first failure. Returns `Ok(None)` if even the smallest grid step fails.
///
/// `frame_ok` must be deterministic and should be monotone (a finer step never makes a frame
/// worse), which holds in practice for max-error checks such as [`max_abs_per_frame`].
///
/// # Errors
/// As [`forward_frame_major`] for the residual (empty, bad `channels`, length not a multiple,
/// non-finite), and [`Error::InvalidParameter`] for bad `zero_ratios`.
pub fn encode_residual<F>(
    residual: &[f64],
    channels: usize,
    config: &ResidualConfig,
    mut frame_ok: F,
) -> Result<Option<EncodedResidual>>
where
    F: FnMut(usize, &[f64], &[f64]) -> bool,
{
    let mut ws = Workspace::new();
    let mut coeffs = residual.to_vec();
    let levels = forward_frame_major(
        &mut coeffs,
        channels,
        config.wavelet,
        config.levels,
        &mut ws,
    )?;
    let frames = residual.len() / channels;
    let mut decoded = vec![0.0; residual.len()];
    let wavelet = config.wavelet;
    let choice = search_step_joint(&coeffs, &config.grid, &config.zero_ratios, |q, step| {
        if decode_residual_into(q, channels, wavelet, levels, step, &mut decoded, &mut ws).is_err()
        {
            return false;
        }
        residual
            .chunks_exact(channels)
            .zip(decoded.chunks_exact(channels))
            .enumerate()
            .all(|(f, (o, d))| frame_ok(f, o, d))
    })?;
    Ok(choice.map(|c| EncodedResidual {
        frames,
        channels,
        levels,
        step: c.step,
        grid_index: c.index,
        zero_ratio: c.zero_ratio,
        zero_threshold: c.zero_threshold,
        quantized: c.quantized,
        trials: c.calls,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(frames: usize, channels: usize, amp: f64) -> Vec<f64> {
        (0..frames * channels)
            .map(|i| {
                let f = (i / channels) as f64;
                let ch = (i % channels) as f64;
                amp * ((f * 0.4 + ch * 1.3).sin() + 0.3 * (f * 1.7).cos())
            })
            .collect()
    }

    #[test]
    fn encoded_segment_meets_the_bound() {
        let grid = StepGrid::new(1e-5, 80).unwrap();
        for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
            for (frames, channels) in [(16, 4), (32, 3), (13, 4), (1, 3), (2, 4)] {
                let x = residual(frames, channels, 0.05);
                let cfg = ResidualConfig::new(wavelet, 4, grid);
                let tol = 0.002;
                let enc = encode_residual(&x, channels, &cfg, max_abs_per_frame(tol))
                    .unwrap()
                    .unwrap();
                assert_eq!(enc.levels, 4.min(max_levels(frames)));
                assert_eq!((enc.frames, enc.channels), (frames, channels));
                let dec = decode_residual(&enc.quantized, channels, wavelet, enc.levels, enc.step)
                    .unwrap();
                let err = frame_max_abs_error(&x, &dec);
                assert!(err <= tol, "{wavelet:?} {frames}x{channels}: {err}");
                // Coarsest: the next grid step (same ratio) would break the bound.
                if let Some(next) = grid.step(enc.grid_index + 1) {
                    let mut c = x.clone();
                    forward_frame_major(&mut c, channels, wavelet, 4, &mut Workspace::new())
                        .unwrap();
                    let q = crate::quantize(&c, next, enc.zero_ratio * next).unwrap();
                    let d = decode_residual(&q, channels, wavelet, enc.levels, next).unwrap();
                    assert!(frame_max_abs_error(&x, &d) > tol);
                }
            }
        }
    }

    #[test]
    fn looser_bound_gives_coarser_step_and_is_deterministic() {
        let grid = StepGrid::new(1e-5, 80).unwrap();
        let x = residual(16, 4, 0.1);
        let cfg = ResidualConfig::new(Wavelet::Cdf97, 4, grid);
        let tight = encode_residual(&x, 4, &cfg, max_abs_per_frame(0.001))
            .unwrap()
            .unwrap();
        let loose = encode_residual(&x, 4, &cfg, max_abs_per_frame(0.01))
            .unwrap()
            .unwrap();
        assert!(loose.step > tight.step);
        let again = encode_residual(&x, 4, &cfg, max_abs_per_frame(0.001))
            .unwrap()
            .unwrap();
        assert_eq!(tight, again);
    }

    #[test]
    fn frame_check_receives_frames_in_order() {
        let grid = StepGrid::new(1e-4, 40).unwrap();
        let x = residual(8, 3, 1.0);
        let cfg = ResidualConfig::new(Wavelet::Cdf53, 3, grid);
        let mut seen = Vec::new();
        // Per-frame tolerance: frame f may be off by 0.001 * (f + 1).
        let enc = encode_residual(&x, 3, &cfg, |f, o, d| {
            seen.push(f);
            assert_eq!(o.len(), 3);
            frame_max_abs_error(o, d) <= 0.001 * (f as f64 + 1.0)
        })
        .unwrap()
        .unwrap();
        assert!(seen.iter().take(8).copied().eq(0..8));
        let dec = decode_residual(&enc.quantized, 3, Wavelet::Cdf53, enc.levels, enc.step).unwrap();
        for (f, (o, d)) in x.chunks(3).zip(dec.chunks(3)).enumerate() {
            assert!(frame_max_abs_error(o, d) <= 0.001 * (f as f64 + 1.0));
        }
    }

    #[test]
    fn impossible_bound_gives_none() {
        let grid = StepGrid::new(0.1, 8).unwrap();
        let x = residual(16, 4, 1.0);
        let cfg = ResidualConfig::new(Wavelet::Cdf97, 4, grid);
        assert_eq!(
            encode_residual(&x, 4, &cfg, max_abs_per_frame(1e-9)).unwrap(),
            None
        );
        assert_eq!(encode_residual(&x, 4, &cfg, |_, _, _| false).unwrap(), None);
    }

    #[test]
    fn zero_residual_uses_the_largest_step() {
        let grid = StepGrid::new(0.01, 20).unwrap();
        let cfg = ResidualConfig::new(Wavelet::Cdf97, 4, grid);
        let enc = encode_residual(&[0.0; 64], 4, &cfg, max_abs_per_frame(0.0))
            .unwrap()
            .unwrap();
        assert_eq!(enc.grid_index, 19);
        assert!(enc.quantized.iter().all(|&q| q == 0));
    }

    #[test]
    fn errors() {
        let grid = StepGrid::new(0.01, 20).unwrap();
        let cfg = ResidualConfig::new(Wavelet::Cdf97, 4, grid);
        assert_eq!(
            encode_residual(&[], 4, &cfg, max_abs_per_frame(1.0)),
            Err(Error::EmptyInput)
        );
        assert_eq!(
            encode_residual(&[0.0; 7], 4, &cfg, max_abs_per_frame(1.0)),
            Err(Error::LengthMismatch {
                expected: 8,
                actual: 7
            })
        );
        assert_eq!(
            encode_residual(&[0.0, f64::NAN, 0.0], 3, &cfg, max_abs_per_frame(1.0)),
            Err(Error::NonFinite { index: 1 })
        );
        let bad = ResidualConfig {
            zero_ratios: vec![],
            ..cfg.clone()
        };
        assert!(encode_residual(&[0.0; 8], 4, &bad, max_abs_per_frame(1.0)).is_err());
        assert_eq!(
            decode_residual(&[0; 16], 4, Wavelet::Cdf97, 3, 0.1),
            Err(Error::LevelsOutOfRange {
                requested: 3,
                max: 2,
                len: 4
            })
        );
        assert!(decode_residual(&[0; 16], 0, Wavelet::Cdf97, 1, 0.1).is_err());
        assert_eq!(
            decode_residual(&[], 4, Wavelet::Cdf97, 1, 0.1),
            Err(Error::EmptyInput)
        );
        assert!(decode_residual(&[0; 16], 4, Wavelet::Cdf97, 1, 0.0).is_err());
        let mut out = [0.0; 3];
        assert_eq!(
            decode_residual_into(
                &[0; 4],
                4,
                Wavelet::Cdf97,
                0,
                0.1,
                &mut out,
                &mut Workspace::new()
            ),
            Err(Error::LengthMismatch {
                expected: 4,
                actual: 3
            })
        );
    }
}
