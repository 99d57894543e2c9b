//! Per-channel transforms of a multi-channel segment (`frames x channels`).
//!
//! A motion residual is `n` frames of `c` channels (3 for a translation, 4 for a quaternion).
//! The wavelet runs along the frame axis of every channel with the same level count.
//!
//! Two buffer layouts are supported:
//!
//! * **frame-major** (the crate's main layout, the natural order of motion data):
//!   `data[f * channels + ch]` is channel `ch` of frame `f`. After the forward transform
//!   `data[i * channels + ch]` is coefficient `i` (in the [layout](crate::wavelet) of
//!   [`subbands`](crate::subbands)) of channel `ch`, so a "row" of coefficients stays
//!   interleaved like a frame.
//! * **channel-major**: `data[ch * frames + f]`; each channel is a contiguous run of
//!   `frames` values that is transformed in place.

use crate::error::{check_finite, Error, Result};
use crate::wavelet::{
    effective_levels, forward_unchecked, inverse_unchecked, inverse_window_unchecked, scratch_len,
    LevelWindows, Wavelet, Workspace,
};

/// Number of frames of a `channels`-channel buffer of `len` values.
fn frames_of(len: usize, channels: usize) -> Result<usize> {
    if channels == 0 {
        return Err(Error::InvalidParameter {
            name: "channels",
            reason: "must be at least 1",
        });
    }
    if len == 0 {
        return Err(Error::EmptyInput);
    }
    if len % channels != 0 {
        return Err(Error::LengthMismatch {
            expected: (len / channels).saturating_add(1).saturating_mul(channels),
            actual: len,
        });
    }
    Ok(len / channels)
}

#[derive(Clone, Copy)]
enum Dir {
    Forward,
    Inverse,
}

fn run(x: &mut [f64], scratch: &mut [f64], wavelet: Wavelet, levels: usize, dir: Dir) {
    match dir {
        Dir::Forward => forward_unchecked(x, scratch, wavelet, levels),
        Dir::Inverse => inverse_unchecked(x, scratch, wavelet, levels),
    }
}

fn frame_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
    dir: Dir,
) -> Result<usize> {
    let frames = frames_of(data.len(), channels)?;
    check_finite(data)?;
    let levels = effective_levels(frames, levels);
    if levels == 0 {
        return Ok(0);
    }
    if channels == 3 {
        // The codec's residuals: all three channels of a frame in one pass
        // (no gather per channel, three lanes per lifting step).
        let need = frames + scratch_len(frames);
        if ws.buf3.len() < need {
            ws.buf3.resize(need, [0.0; 3]);
        }
        let (rows, scratch) = ws.buf3.split_at_mut(frames);
        for (r, v) in rows.iter_mut().zip(data.chunks_exact(3)) {
            *r = [v[0], v[1], v[2]];
        }
        match dir {
            Dir::Forward => forward_unchecked(rows, scratch, wavelet, levels),
            Dir::Inverse => inverse_unchecked(rows, scratch, wavelet, levels),
        }
        for (v, r) in data.chunks_exact_mut(3).zip(rows.iter()) {
            v.copy_from_slice(r);
        }
        return Ok(levels);
    }
    // Layout in the workspace: one gathered channel, then the lifting scratch.
    ws.reserve(frames + scratch_len(frames));
    let (column, scratch) = ws.buf.split_at_mut(frames);
    for ch in 0..channels {
        for (c, v) in column
            .iter_mut()
            .zip(data.iter().skip(ch).step_by(channels))
        {
            *c = *v;
        }
        run(column, scratch, wavelet, levels, dir);
        for (v, c) in data
            .iter_mut()
            .skip(ch)
            .step_by(channels)
            .zip(column.iter())
        {
            *v = *c;
        }
    }
    Ok(levels)
}

fn channel_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
    dir: Dir,
) -> Result<usize> {
    let frames = frames_of(data.len(), channels)?;
    check_finite(data)?;
    let levels = effective_levels(frames, levels);
    ws.reserve(scratch_len(frames));
    for column in data.chunks_exact_mut(frames) {
        run(column, &mut ws.buf, wavelet, levels, dir);
    }
    Ok(levels)
}

/// Forward transform of every channel of a frame-major buffer (`data[f * channels + ch]`),
/// in place, with the same level count for all channels.
///
/// Returns the applied level count, `min(levels, max_levels(frames))`.
///
/// # Errors
/// [`Error::InvalidParameter`] if `channels == 0`, [`Error::EmptyInput`] for an empty buffer,
/// [`Error::LengthMismatch`] if `data.len()` is not a multiple of `channels`,
/// [`Error::NonFinite`] for a NaN/infinite value (data untouched).
pub fn forward_frame_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    frame_major(data, channels, wavelet, levels, ws, Dir::Forward)
}

/// Inverse of [`forward_frame_major`].
///
/// # Errors
/// As [`forward_frame_major`].
pub fn inverse_frame_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    frame_major(data, channels, wavelet, levels, ws, Dir::Inverse)
}

/// [`inverse_frame_major`] for the frames `want` alone: on return the values of those frames
/// are exactly (bit for bit) what [`inverse_frame_major`] gives, the others are unspecified.
/// Each level is inverted only on the window the finer one reads, so a few frames of a long
/// buffer cost a fraction of the whole (random access to one frame of a segment).
///
/// # Errors
/// As [`forward_frame_major`], and [`Error::InvalidParameter`] if `want` is not within the
/// buffer's frames.
pub fn inverse_frame_major_window(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
    want: core::ops::Range<usize>,
) -> Result<usize> {
    let frames = frames_of(data.len(), channels)?;
    if want.start > want.end || want.end > frames {
        return Err(Error::InvalidParameter {
            name: "want",
            reason: "must be a range of the buffer's frames",
        });
    }
    if channels != 3 {
        return inverse_frame_major(data, channels, wavelet, levels, ws);
    }
    check_finite(data)?;
    let levels = effective_levels(frames, levels);
    let rows = window3(frames, levels, wavelet, ws, want.clone(), |i| {
        [data[3 * i], data[3 * i + 1], data[3 * i + 2]]
    });
    store_rows(data, rows, want);
    Ok(levels)
}

/// A 3-channel frame-major block of quantized coefficients as the decoder dequantizes it:
/// value `i` is `q[i] * step * weights[i]`, as [`crate::quant::dequantize_weighted`] computes
/// it. `q` and `weights` hold the same number of values, a multiple of 3.
#[derive(Clone, Copy)]
pub(crate) struct Quantized<'a> {
    pub q: &'a [i32],
    pub weights: &'a [f64],
    pub step: f64,
}

impl Quantized<'_> {
    fn frames(&self) -> usize {
        self.q.len() / 3
    }

    /// Row `p` dequantized, and whether its values are finite.
    #[inline(always)]
    fn row(&self, p: usize) -> ([f64; 3], bool) {
        self.dequantize(&self.q[3 * p..3 * p + 3], &self.weights[3 * p..3 * p + 3])
    }

    /// One row of 3 values and their weights dequantized, and whether they are finite.
    #[inline(always)]
    fn dequantize(&self, q: &[i32], w: &[f64]) -> ([f64; 3], bool) {
        let v = [
            f64::from(q[0]) * self.step * w[0],
            f64::from(q[1]) * self.step * w[1],
            f64::from(q[2]) * self.step * w[2],
        ];
        (v, v[0].is_finite() & v[1].is_finite() & v[2].is_finite())
    }

    /// The error for the first value of `indices` that is not finite. Non-finite values are
    /// rare (a step or weight far out of range): callers flag them while they dequantize and
    /// locate them here.
    fn non_finite(&self, mut indices: impl Iterator<Item = usize>) -> Error {
        let bad =
            indices.find(|&i| !(f64::from(self.q[i]) * self.step * self.weights[i]).is_finite());
        Error::NonFinite {
            index: bad.unwrap_or(0),
        }
    }
}

/// Dequantization and [`inverse_frame_major`] of a block in one: the coefficients are
/// dequantized straight into the transform's rows, so `out` gets the bits of the two steps one
/// after the other. The block holds at least one frame.
///
/// # Errors
/// [`Error::NonFinite`] for the first coefficient that dequantizes to NaN or infinity.
pub(crate) fn decode3(
    block: Quantized<'_>,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
    out: &mut Vec<f64>,
) -> Result<()> {
    let frames = block.frames();
    let levels = effective_levels(frames, levels);
    let need = frames + scratch_len(frames);
    if ws.buf3.len() < need {
        ws.buf3.resize(need, [0.0; 3]);
    }
    let (rows, scratch) = ws.buf3.split_at_mut(frames);
    let mut finite = true;
    for ((r, q), w) in rows
        .iter_mut()
        .zip(block.q.chunks_exact(3))
        .zip(block.weights.chunks_exact(3))
    {
        let (v, ok) = block.dequantize(q, w);
        *r = v;
        finite &= ok;
    }
    if !finite {
        return Err(block.non_finite(0..block.q.len()));
    }
    inverse_unchecked(rows, scratch, wavelet, levels);
    out.clear();
    out.extend(rows.iter().flatten());
    Ok(())
}

/// Dequantization and [`inverse_frame_major_window`] of a block in one: only the coefficients
/// the wanted frames' windows read are dequantized, so the frames `want` of `out`
/// (`q.len()` values) get the bits of the whole decode; the other values of `out` are
/// unspecified. `want` lies within the block's frames.
///
/// # Errors
/// [`Error::NonFinite`] for a coefficient read that dequantizes to NaN or infinity.
pub(crate) fn decode_window3(
    block: Quantized<'_>,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
    want: core::ops::Range<usize>,
    out: &mut Vec<f64>,
) -> Result<()> {
    let frames = block.frames();
    let levels = effective_levels(frames, levels);
    let mut finite = true;
    let rows = window3(frames, levels, wavelet, ws, want.clone(), |p| {
        let (v, ok) = block.row(p);
        finite &= ok;
        v
    });
    if !finite {
        let windows = LevelWindows::new(frames, levels, want);
        return Err(block.non_finite(windows.reads().flat_map(|r| 3 * r.start..3 * r.end)));
    }
    // Only the wanted frames are written: the rest of `out` is unspecified.
    if out.len() != block.q.len() {
        out.resize(block.q.len(), 0.0);
    }
    store_rows(out, rows, want);
    Ok(())
}

/// The windowed inverse of `frames` rows of 3 channels in the workspace, the stored
/// coefficient rows read through `coeff` (a position of the multi-level layout to its row);
/// returns the rows, of which `want` hold the result.
fn window3(
    frames: usize,
    levels: usize,
    wavelet: Wavelet,
    ws: &mut Workspace,
    want: core::ops::Range<usize>,
    coeff: impl FnMut(usize) -> [f64; 3],
) -> &[[f64; 3]] {
    // The rows, then the window of one level.
    if ws.buf3.len() < 2 * frames {
        ws.buf3.resize(2 * frames, [0.0; 3]);
    }
    let (rows, buf) = ws.buf3.split_at_mut(frames);
    let windows = LevelWindows::new(frames, levels, want);
    inverse_window_unchecked(rows, buf, wavelet, &windows, coeff);
    rows
}

/// Copies rows `want` into the frame-major `out`.
fn store_rows(out: &mut [f64], rows: &[[f64; 3]], want: core::ops::Range<usize>) {
    for (v, r) in out[3 * want.start..3 * want.end]
        .chunks_exact_mut(3)
        .zip(&rows[want])
    {
        v.copy_from_slice(r);
    }
}

/// Forward transform of every channel of a channel-major buffer (`data[ch * frames + f]`),
/// in place, with the same level count for all channels.
///
/// # Errors
/// As [`forward_frame_major`].
pub fn forward_channel_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    channel_major(data, channels, wavelet, levels, ws, Dir::Forward)
}

/// Inverse of [`forward_channel_major`].
///
/// # Errors
/// As [`forward_frame_major`].
pub fn inverse_channel_major(
    data: &mut [f64],
    channels: usize,
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    channel_major(data, channels, wavelet, levels, ws, Dir::Inverse)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{bits, XorShift};
    use crate::wavelet::forward;

    #[test]
    fn a_window_of_frames_has_the_bits_of_the_whole_inverse() {
        let mut rng = XorShift(0x9e37_79b9_7f4a_7c15_u64);
        let mut next = |m: u64| rng.below(m);
        let mut ws = Workspace::new();
        for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
            for frames in (1..=140).chain([192, 255, 256, 300]) {
                // Coefficients as the codec has them: mostly zero, some large.
                let coeffs: Vec<f64> = (0..frames * 3)
                    .map(|_| match next(4) {
                        0 => (next(2001) as f64 - 1000.0) * 0.37,
                        _ => 0.0,
                    })
                    .collect();
                for levels in [1, 2, 4] {
                    let mut whole = coeffs.clone();
                    inverse_frame_major(&mut whole, 3, wavelet, levels, &mut ws).unwrap();
                    for _ in 0..6 {
                        let a = next(frames as u64) as usize;
                        let b = (a + 1 + next(4) as usize).min(frames);
                        let mut part = coeffs.clone();
                        inverse_frame_major_window(&mut part, 3, wavelet, levels, &mut ws, a..b)
                            .unwrap();
                        assert_eq!(
                            bits(&part[3 * a..3 * b]),
                            bits(&whole[3 * a..3 * b]),
                            "{wavelet:?}, {frames} frames, {levels} levels, frames {a}..{b}"
                        );
                    }
                    // Every frame at once is the whole inverse.
                    let mut all = coeffs.clone();
                    inverse_frame_major_window(&mut all, 3, wavelet, levels, &mut ws, 0..frames)
                        .unwrap();
                    assert_eq!(bits(&all), bits(&whole));
                }
            }
        }
        let mut x = vec![0.0; 12];
        assert!(inverse_frame_major_window(&mut x, 3, Wavelet::Cdf97, 2, &mut ws, 2..5).is_err());
    }

    fn frame_major_signal(frames: usize, channels: usize) -> Vec<f64> {
        (0..frames * channels)
            .map(|i| {
                let f = (i / channels) as f64;
                let ch = (i % channels) as f64;
                (f * 0.3 + ch).sin() * (ch + 1.0) + f * 0.01 * ch
            })
            .collect()
    }

    #[test]
    fn frame_major_equals_per_channel_transform() {
        let mut ws = Workspace::new();
        for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
            for (frames, channels) in [(16, 4), (17, 3), (1, 4), (2, 3), (33, 1)] {
                let x = frame_major_signal(frames, channels);
                let mut y = x.clone();
                let l = forward_frame_major(&mut y, channels, wavelet, 4, &mut ws).unwrap();
                assert_eq!(l, effective_levels(frames, 4));
                for ch in 0..channels {
                    let mut col: Vec<f64> = x.iter().skip(ch).step_by(channels).copied().collect();
                    forward(&mut col, wavelet, 4).unwrap();
                    let got: Vec<f64> = y.iter().skip(ch).step_by(channels).copied().collect();
                    assert_eq!(col, got, "{wavelet:?} {frames}x{channels} ch {ch}");
                }
                inverse_frame_major(&mut y, channels, wavelet, 4, &mut ws).unwrap();
                let err = x
                    .iter()
                    .zip(&y)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-12);
            }
        }
    }

    #[test]
    fn three_channels_side_by_side_equal_each_channel_alone_bit_for_bit() {
        let mut ws = Workspace::new();
        for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
            for frames in 1..40 {
                let x = frame_major_signal(frames, 3);
                let (mut fwd, mut inv) = (x.clone(), x.clone());
                forward_frame_major(&mut fwd, 3, wavelet, 4, &mut ws).unwrap();
                inverse_frame_major(&mut inv, 3, wavelet, 4, &mut ws).unwrap();
                for ch in 0..3 {
                    let col: Vec<f64> = x.iter().skip(ch).step_by(3).copied().collect();
                    let (mut f, mut i) = (col.clone(), col);
                    let mut scratch = vec![0.0; frames];
                    let levels = effective_levels(frames, 4);
                    forward_unchecked(&mut f, &mut scratch, wavelet, levels);
                    inverse_unchecked(&mut i, &mut scratch, wavelet, levels);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    let got_f: Vec<f64> = fwd.iter().skip(ch).step_by(3).copied().collect();
                    let got_i: Vec<f64> = inv.iter().skip(ch).step_by(3).copied().collect();
                    assert_eq!(bits(&got_f), bits(&f), "{wavelet:?} {frames} ch {ch}");
                    assert_eq!(bits(&got_i), bits(&i), "{wavelet:?} {frames} ch {ch}");
                }
            }
        }
    }

    #[test]
    fn channel_major_matches_frame_major() {
        let mut ws = Workspace::new();
        let (frames, channels) = (19, 4);
        let fm = frame_major_signal(frames, channels);
        let mut cm = vec![0.0; fm.len()];
        for f in 0..frames {
            for ch in 0..channels {
                cm[ch * frames + f] = fm[f * channels + ch];
            }
        }
        let mut a = fm.clone();
        let mut b = cm.clone();
        forward_frame_major(&mut a, channels, Wavelet::Cdf97, 3, &mut ws).unwrap();
        forward_channel_major(&mut b, channels, Wavelet::Cdf97, 3, &mut ws).unwrap();
        for f in 0..frames {
            for ch in 0..channels {
                assert_eq!(a[f * channels + ch], b[ch * frames + f]);
            }
        }
        inverse_channel_major(&mut b, channels, Wavelet::Cdf97, 3, &mut ws).unwrap();
        let err = cm
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12);
    }

    #[test]
    fn errors() {
        let mut ws = Workspace::new();
        let mut d = vec![0.0; 10];
        assert_eq!(
            forward_frame_major(&mut d, 4, Wavelet::Cdf97, 2, &mut ws),
            Err(Error::LengthMismatch {
                expected: 12,
                actual: 10
            })
        );
        assert!(matches!(
            forward_channel_major(&mut d, 0, Wavelet::Cdf97, 2, &mut ws),
            Err(Error::InvalidParameter {
                name: "channels",
                ..
            })
        ));
        let mut e: Vec<f64> = vec![];
        assert_eq!(
            inverse_frame_major(&mut e, 3, Wavelet::Cdf53, 2, &mut ws),
            Err(Error::EmptyInput)
        );
        d[7] = f64::NEG_INFINITY;
        assert_eq!(
            inverse_channel_major(&mut d, 5, Wavelet::Cdf53, 2, &mut ws),
            Err(Error::NonFinite { index: 7 })
        );
    }
}
