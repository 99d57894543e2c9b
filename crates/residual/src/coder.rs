//! The residual coder of one segment: wavelet transform along the frames,
//! per-subband step weights, the bounded step search or the paper's rule, a
//! refinement that spends the slack the bound leaves, and the matching decode.
//!
//! A residual is `len` frames of `channels` values, frame-major. The caller
//! supplies the error bound as a per-frame check `check(frame, decoded)` on the
//! fully decoded residual of that frame, so this stage stays free of what the
//! values mean (rotation vectors, translations, ...).

use crate::error::{Error, Result};
use crate::grid::StepGrid;
use crate::multichannel::{
    decode3, decode_window3, forward_frame_major, inverse_frame_major, inverse_frame_major_window,
    Quantized,
};
use crate::quant::{dequantize_weighted, quantize_paper};
use crate::search::{search_step, StepChoice, ZERO_RATIOS};
use crate::wavelet::{effective_levels, inverse_with, subbands, BandKind, Wavelet, Workspace};

/// Step multiplier per subband of the measured configuration: index 0 the
/// approximation, `k` the detail band of level `k` (1 = finest). Finer detail
/// bands tolerate a coarser step under a per-frame error bound.
pub const BAND_WEIGHTS: [f64; 5] = [1.0, 3.0, 2.0, 1.5, 1.0];

/// Largest number of wavelet levels a coder accepts.
pub const MAX_CODER_LEVELS: usize = 32;

/// Refinement passes: the first tries to zero each coefficient, the others to
/// move each a unit towards zero.
const REFINE_PASSES: usize = 3;

/// The order in which [`ResidualCoder::refine`] tries the nonzero
/// coefficients (each pass in the same order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum RefineOrder {
    /// From the last position back, so the finest band first (the Mallat
    /// layout puts it last): each of its coefficients touches few frames,
    /// so spending the slack on them first zeroes more values. Measured
    /// with the codec at `t_L = 0.01`: payload -0.4 % on eight CMU AMC clips
    /// and -1.9 % on seven held-out CMU BVH conversions against
    /// [`SmallestFirst`](Self::SmallestFirst).
    #[default]
    FinestFirst,
    /// Smallest magnitude first, ties by position: the order of earlier
    /// releases (their encoders' output, byte for byte).
    SmallestFirst,
}

/// How one segment's residual is coded (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualCoder {
    wavelet: Wavelet,
    levels: usize,
    channels: usize,
    band_weights: Vec<f64>,
    zero_ratios: Vec<f64>,
    refine_order: RefineOrder,
}

impl Default for ResidualCoder {
    /// The configuration the codec's results are measured with: CDF 9/7,
    /// 4 levels, 3 channels, [`BAND_WEIGHTS`], [`ZERO_RATIOS`].
    fn default() -> Self {
        ResidualCoder {
            wavelet: Wavelet::Cdf97,
            levels: 4,
            channels: 3,
            band_weights: BAND_WEIGHTS.to_vec(),
            zero_ratios: ZERO_RATIOS.to_vec(),
            refine_order: RefineOrder::default(),
        }
    }
}

impl ResidualCoder {
    /// A coder with unit band weights and plain rounding (ratio 0.5).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for 0 channels or levels above [`MAX_CODER_LEVELS`].
    pub fn new(wavelet: Wavelet, levels: usize, channels: usize) -> Result<Self> {
        if channels == 0 {
            return Err(Error::InvalidParameter {
                name: "channels",
                reason: "must be at least 1",
            });
        }
        if levels > MAX_CODER_LEVELS {
            return Err(Error::InvalidParameter {
                name: "levels",
                reason: "must be at most MAX_CODER_LEVELS",
            });
        }
        Ok(ResidualCoder {
            wavelet,
            levels,
            channels,
            band_weights: vec![1.0; levels + 1],
            zero_ratios: vec![0.5],
            refine_order: RefineOrder::default(),
        })
    }

    /// This coder with step multipliers per subband (`levels + 1` values:
    /// the approximation, then detail levels from the finest).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a wrong count or a weight that is not
    /// finite and positive.
    pub fn with_band_weights(mut self, weights: &[f64]) -> Result<Self> {
        if weights.len() != self.levels + 1 {
            return Err(Error::InvalidParameter {
                name: "band_weights",
                reason: "needs levels + 1 values",
            });
        }
        if !weights.iter().all(|w| w.is_finite() && *w > 0.0) {
            return Err(Error::InvalidParameter {
                name: "band_weights",
                reason: "must be finite and > 0",
            });
        }
        self.band_weights = weights.to_vec();
        Ok(self)
    }

    /// This coder with the dead-zone ratios the search tries, in order.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an empty list or a ratio outside `0..=64`.
    pub fn with_zero_ratios(mut self, ratios: &[f64]) -> Result<Self> {
        if ratios.is_empty() || !ratios.iter().all(|r| (0.0..=64.0).contains(r)) {
            return Err(Error::InvalidParameter {
                name: "zero_ratios",
                reason: "must be a non-empty list of values in 0..=64",
            });
        }
        self.zero_ratios = ratios.to_vec();
        Ok(self)
    }

    /// This coder with its refinement trying coefficients in `order`.
    pub fn with_refine_order(mut self, order: RefineOrder) -> Self {
        self.refine_order = order;
        self
    }

    /// The order the refinement tries coefficients in.
    pub fn refine_order(&self) -> RefineOrder {
        self.refine_order
    }

    /// The step multipliers per subband (see
    /// [`with_band_weights`](Self::with_band_weights)).
    pub fn band_weights(&self) -> &[f64] {
        &self.band_weights
    }

    /// The wavelet.
    pub fn wavelet(&self) -> Wavelet {
        self.wavelet
    }

    /// Levels requested (capped per segment by [`effective_levels`]).
    pub fn levels(&self) -> usize {
        self.levels
    }

    /// Values per frame.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Context classes of [`classes`](Self::classes): the approximation and
    /// one per detail level.
    pub fn class_count(&self) -> u8 {
        self.levels as u8 + 1
    }

    /// Step multiplier of every coefficient of a `len`-frame segment
    /// (frame-major, like the coefficients).
    pub fn weights(&self, len: usize, out: &mut Vec<f64>) {
        self.per_band(len, 1.0, out, |kind, level| match kind {
            BandKind::Approx => self.band_weights[0],
            _ => self.band_weights[level.min(self.levels)],
        });
    }

    /// Context class of every coefficient of a `len`-frame segment
    /// (frame-major): 0 for the approximation band, then the detail bands
    /// from coarse to fine (`class_count() - level`), equal for the channels
    /// of a frame. An entropy coder conditions on it.
    pub fn classes(&self, len: usize, out: &mut Vec<u8>) {
        self.per_band(len, 0, out, |kind, level| match kind {
            BandKind::Approx => 0,
            _ => self
                .class_count()
                .saturating_sub(level.min(self.levels) as u8),
        });
    }

    /// Fills `out` (`len * channels`, frame-major) with `value(kind, level)`
    /// of each coefficient's subband.
    fn per_band<T: Copy>(
        &self,
        len: usize,
        fill: T,
        out: &mut Vec<T>,
        value: impl Fn(BandKind, usize) -> T,
    ) {
        let ch = self.channels;
        out.clear();
        out.resize(len * ch, fill);
        for b in subbands(len, self.levels) {
            let v = value(b.kind, b.level);
            for f in b.range {
                for c in 0..ch {
                    if let Some(o) = out.get_mut(f * ch + c) {
                        *o = v;
                    }
                }
            }
        }
    }

    /// Checks that `q` and `weights` hold `len * channels` values.
    fn check_block(&self, q: &[i32], weights: &[f64], len: usize) -> Result<()> {
        let n = len * self.channels;
        for actual in [q.len(), weights.len()] {
            if actual != n {
                return Err(Error::LengthMismatch {
                    expected: n,
                    actual,
                });
            }
        }
        Ok(())
    }

    /// Decodes quantized coefficients of `len` frames into the residual
    /// `res` (frame-major); `weights` comes from [`weights`](Self::weights).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when `q` or `weights` do not hold
    /// `len * channels` values.
    pub fn decode(
        &self,
        q: &[i32],
        len: usize,
        step: f64,
        weights: &[f64],
        res: &mut Vec<f64>,
        ws: &mut Workspace,
    ) -> Result<()> {
        self.check_block(q, weights, len)?;
        let levels = effective_levels(len, self.levels);
        if self.channels == 3 && len > 0 {
            // The codec's blocks: dequantized straight into the transform's rows.
            return decode3(
                Quantized { q, weights, step },
                self.wavelet,
                levels,
                ws,
                res,
            );
        }
        dequantize_weighted(q, weights, step, res);
        inverse_frame_major(res, self.channels, self.wavelet, levels, ws)?;
        Ok(())
    }

    /// [`decode`](Self::decode) for the frames `frames` alone: their values
    /// in `res` are exactly those `decode` gives, the other frames' are
    /// unspecified. The inverse transform runs only on what those frames
    /// need (random access to a few frames of a long segment).
    ///
    /// # Errors
    /// As [`decode`](Self::decode), and [`Error::InvalidParameter`] when
    /// `frames` is not within `0..len`.
    #[allow(clippy::too_many_arguments)]
    pub fn decode_frames(
        &self,
        q: &[i32],
        len: usize,
        step: f64,
        weights: &[f64],
        frames: core::ops::Range<usize>,
        res: &mut Vec<f64>,
        ws: &mut Workspace,
    ) -> Result<()> {
        self.check_block(q, weights, len)?;
        if frames.start > frames.end || frames.end > len {
            return Err(Error::InvalidParameter {
                name: "frames",
                reason: "must be a range of the segment's frames",
            });
        }
        let levels = effective_levels(len, self.levels);
        if self.channels == 3 {
            // Only the coefficients the frames need are dequantized.
            return decode_window3(
                Quantized { q, weights, step },
                self.wavelet,
                levels,
                ws,
                frames,
                res,
            );
        }
        dequantize_weighted(q, weights, step, res);
        inverse_frame_major_window(res, self.channels, self.wavelet, levels, ws, frames)?;
        Ok(())
    }

    /// Codes one residual segment: wavelet transform, then the bounded step
    /// search (every fully decoded frame must pass `check(frame, decoded)`),
    /// warm-started from `hint` (the previous segment's step index).
    /// `None` when no grid step passes.
    ///
    /// # Errors
    /// From the transform: a residual whose length is not `len * channels`.
    pub fn code(
        &self,
        res: &[f64],
        len: usize,
        grid: &StepGrid,
        hint: Option<u32>,
        ws: &mut Workspace,
        mut check: impl FnMut(usize, &[f64]) -> bool,
    ) -> Result<Option<StepChoice>> {
        let ch = self.channels;
        self.code_windowed(res, len, grid, hint, ws, |t, all| {
            check(t, &all[ch * t..ch * t + ch])
        })
    }

    /// As [`code`](Self::code), for a check that may read every decoded
    /// frame: `check(frame, all)` gets the whole decoded segment
    /// (frame-major) and judges frame `frame` (e.g. after a filter across
    /// neighbouring frames).
    ///
    /// # Errors
    /// As [`code`](Self::code).
    pub fn code_windowed(
        &self,
        res: &[f64],
        len: usize,
        grid: &StepGrid,
        hint: Option<u32>,
        ws: &mut Workspace,
        mut check: impl FnMut(usize, &[f64]) -> bool,
    ) -> Result<Option<StepChoice>> {
        let (c, w) = self.transform(res, len, ws)?;
        let mut dec = Vec::with_capacity(res.len());
        let mut ws2 = Workspace::new();
        // The frame that failed last is tried first: failures tend to recur
        // on the same frame, and the outcome (all frames pass) does not
        // depend on the order.
        let mut last_fail = 0usize;
        Ok(search_step(
            &c,
            &w,
            grid,
            &self.zero_ratios,
            hint,
            |q, step| {
                if self.decode(q, len, step, &w, &mut dec, &mut ws2).is_err() {
                    return false;
                }
                let first = last_fail.min(len.saturating_sub(1));
                if len > 0 && !check(first, &dec) {
                    return false;
                }
                for t in (0..len).filter(|&t| t != first) {
                    if !check(t, &dec) {
                        last_fail = t;
                        return false;
                    }
                }
                true
            },
        ))
    }

    /// Codes one residual segment by the paper's fixed rule
    /// ([`quantize_paper`]); no error bound.
    ///
    /// # Errors
    /// As [`code`](Self::code).
    pub fn code_paper(
        &self,
        res: &[f64],
        len: usize,
        grid: &StepGrid,
        ws: &mut Workspace,
    ) -> Result<StepChoice> {
        let (c, w) = self.transform(res, len, ws)?;
        let mut quantized = Vec::new();
        let index = quantize_paper(&c, &w, grid, &mut quantized);
        Ok(StepChoice { index, quantized })
    }

    fn transform(
        &self,
        res: &[f64],
        len: usize,
        ws: &mut Workspace,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let mut c = res.to_vec();
        let levels = effective_levels(len, self.levels);
        forward_frame_major(&mut c, self.channels, self.wavelet, levels, ws)?;
        let mut w = Vec::new();
        self.weights(len, &mut w);
        Ok((c, w))
    }

    /// Spends the slack the bound leaves after the step search: tries to zero
    /// each nonzero coefficient (in the coder's [`RefineOrder`]), then to
    /// move each remaining one a unit towards zero (twice, in the same
    /// order), keeping every change after
    /// which every decoded frame still passes `check(frame, decoded)`.
    /// Deterministic. The result is verified with a full decode; should that
    /// ever disagree, the unrefined coefficients are kept.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when `q` does not hold `len * channels` values.
    pub fn refine(
        &self,
        q: &mut [i32],
        len: usize,
        step: f64,
        mut check: impl FnMut(usize, &[f64]) -> bool,
    ) -> Result<()> {
        let ch = self.channels;
        self.refine_windowed(q, len, step, 0, |t, all| {
            check(t, &all[ch * t..ch * t + ch])
        })
    }

    /// As [`refine`](Self::refine), for a check that reads the decoded
    /// frames up to `reach` frames either side of the one it judges
    /// (`check(frame, all)`, as in [`code_windowed`](Self::code_windowed)):
    /// after a change, the frames within `reach` of the changed ones are
    /// checked again.
    ///
    /// # Errors
    /// As [`refine`](Self::refine).
    pub fn refine_windowed(
        &self,
        q: &mut [i32],
        len: usize,
        step: f64,
        reach: usize,
        check: impl FnMut(usize, &[f64]) -> bool,
    ) -> Result<()> {
        self.refine_windowed_in(q, len, step, reach, &mut RefineScratch::default(), check)
    }

    /// [`refine_windowed`](Self::refine_windowed) with its buffers and the
    /// synthesis vectors of the segment length kept in `scratch` across
    /// calls (same result).
    ///
    /// # Errors
    /// As [`refine`](Self::refine).
    pub fn refine_windowed_in(
        &self,
        q: &mut [i32],
        len: usize,
        step: f64,
        reach: usize,
        scratch: &mut RefineScratch,
        check: impl FnMut(usize, &[f64]) -> bool,
    ) -> Result<()> {
        self.refine_windowed_observed(q, len, step, reach, scratch, check, |_, _| {})
    }

    /// [`refine_windowed_in`](Self::refine_windowed_in) that also tells
    /// `accepted(frames, all)` about every change it keeps: the frames it
    /// checked for it (every frame whose check reads a changed value) and
    /// the decoded values after it (a caller may keep what its checks found
    /// on those frames). Same result.
    ///
    /// # Errors
    /// As [`refine`](Self::refine).
    #[allow(clippy::too_many_arguments)]
    pub fn refine_windowed_observed(
        &self,
        q: &mut [i32],
        len: usize,
        step: f64,
        reach: usize,
        scratch: &mut RefineScratch,
        mut check: impl FnMut(usize, &[f64]) -> bool,
        mut accepted: impl FnMut(std::ops::RangeInclusive<usize>, &[f64]),
    ) -> Result<()> {
        let ch = self.channels;
        if q.len() != len * ch {
            return Err(Error::LengthMismatch {
                expected: len * ch,
                actual: q.len(),
            });
        }
        let levels = effective_levels(len, self.levels);
        scratch.synthesis(self.wavelet, levels, len, reach)?;
        let RefineScratch {
            ws,
            basis,
            spans,
            weights: w,
            dec,
            saved,
            original,
            order,
            ..
        } = scratch;
        self.weights(len, w);
        original.clear();
        original.extend_from_slice(q);
        self.decode(q, len, step, w, dec, ws)?;
        order.clear();
        match self.refine_order {
            RefineOrder::FinestFirst => order.extend((0..q.len()).rev().filter(|&i| q[i] != 0)),
            RefineOrder::SmallestFirst => {
                order.extend((0..q.len()).filter(|&i| q[i] != 0));
                order.sort_by_key(|&i| (q[i].unsigned_abs(), i));
            }
        }
        saved.clear();
        saved.resize(len, 0.0);
        for pass in 0..REFINE_PASSES {
            for &i in order.iter() {
                let old = q[i];
                if old == 0 {
                    continue;
                }
                let new = if pass == 0 { 0 } else { old - old.signum() };
                let (f, c) = (i / ch, i % ch);
                let delta = f64::from(new - old) * step * w[i];
                let row = &basis[f * len..(f + 1) * len];
                for (t, b) in row.iter().enumerate() {
                    saved[t] = dec[ch * t + c];
                    if *b != 0.0 {
                        dec[ch * t + c] += delta * b;
                    }
                }
                let (lo, hi) = spans[f];
                let ok = if reach == 0 {
                    row.iter()
                        .enumerate()
                        .all(|(t, b)| *b == 0.0 || check(t, dec))
                } else {
                    (lo..=hi).all(|t| check(t, dec))
                };
                if ok {
                    q[i] = new;
                    accepted(lo..=hi, dec);
                } else {
                    for (t, v) in saved.iter().enumerate() {
                        dec[ch * t + c] = *v;
                    }
                }
            }
        }
        // The incremental sums differ from the decoder's by rounding only (far
        // below any useful bound margin); verify with the decoder's arithmetic.
        self.decode(q, len, step, w, dec, ws)?;
        if !(0..len).all(|t| check(t, dec)) {
            q.copy_from_slice(original);
        }
        Ok(())
    }
}

/// Buffers of [`ResidualCoder::refine_windowed_in`], reused across segments,
/// with the synthesis vectors of the last segment layout refined (they depend
/// only on the wavelet, the levels and the length).
#[derive(Debug, Clone, Default)]
pub struct RefineScratch {
    ws: Workspace,
    /// Layout of the synthesis vectors below: wavelet, levels, length, reach.
    layout: Option<(Wavelet, usize, usize, usize)>,
    /// Synthesis vector of every coefficient position, `len` rows of `len`.
    basis: Vec<f64>,
    /// Frames to check per basis row: its support widened by the reach.
    spans: Vec<(usize, usize)>,
    weights: Vec<f64>,
    dec: Vec<f64>,
    saved: Vec<f64>,
    original: Vec<i32>,
    order: Vec<usize>,
}

impl RefineScratch {
    /// Makes `basis` and `spans` those of this layout.
    fn synthesis(
        &mut self,
        wavelet: Wavelet,
        levels: usize,
        len: usize,
        reach: usize,
    ) -> Result<()> {
        let layout = (wavelet, levels, len, reach);
        if self.layout == Some(layout) {
            return Ok(());
        }
        self.layout = None;
        // The transform is linear and per channel: one coefficient change
        // moves the decoded residual of its channel by a known vector, and
        // only the frames in that vector's support (widened by `reach`) need
        // checking again.
        self.basis.clear();
        self.basis.resize(len * len, 0.0);
        for (f, row) in self.basis.chunks_mut(len.max(1)).enumerate() {
            row[f] = 1.0;
            inverse_with(row, wavelet, levels, &mut self.ws)?;
        }
        self.spans.clear();
        self.spans.extend(self.basis.chunks(len.max(1)).map(|row| {
            let lo = row.iter().position(|b| *b != 0.0).unwrap_or(0);
            let hi = row.iter().rposition(|b| *b != 0.0).unwrap_or(0);
            (
                lo.saturating_sub(reach),
                (hi + reach).min(len.saturating_sub(1)),
            )
        }));
        self.layout = Some(layout);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{bits, XorShift};

    #[test]
    fn decoding_some_frames_gives_the_bits_of_the_whole_decode() {
        let mut rng = XorShift(0x2545_f491_4f6c_dd1d_u64);
        let mut next = |m: u64| rng.below(m);
        let (mut ws, mut w, mut whole, mut part) = (Workspace::new(), vec![], vec![], vec![]);
        for channels in [3, 1] {
            for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
                let coder = ResidualCoder::new(wavelet, 4, channels).unwrap();
                for len in (1..=70).chain([96, 128, 192]) {
                    coder.weights(len, &mut w);
                    let q: Vec<i32> = (0..len * channels)
                        .map(|_| match next(3) {
                            0 => next(41) as i32 - 20,
                            _ => 0,
                        })
                        .collect();
                    coder
                        .decode(&q, len, 0.003, &w, &mut whole, &mut ws)
                        .unwrap();
                    for _ in 0..8 {
                        let a = next(len as u64) as usize;
                        let b = (a + 1 + next(3) as usize).min(len);
                        let c = channels;
                        coder
                            .decode_frames(&q, len, 0.003, &w, a..b, &mut part, &mut ws)
                            .unwrap();
                        assert_eq!(
                            bits(&part[c * a..c * b]),
                            bits(&whole[c * a..c * b]),
                            "{wavelet:?}, {channels} channels, {len} frames, frames {a}..{b}"
                        );
                    }
                }
                let q = vec![0; 8 * channels];
                coder.weights(8, &mut w);
                assert!(coder
                    .decode_frames(&q, 8, 1.0, &w, 7..9, &mut part, &mut ws)
                    .is_err());
            }
        }
    }

    /// The default coder, 32 frames, a grid for bound 0.01 and a tighter
    /// check bound.
    fn setup() -> (ResidualCoder, usize, StepGrid, f64) {
        (
            ResidualCoder::default(),
            32,
            StepGrid::new(0.01 / 64.0, 64).unwrap(),
            0.004,
        )
    }

    /// A deterministic 3-channel residual of `len` frames.
    fn signal(len: usize, amp: f64, f1: f64, f2: f64) -> Vec<f64> {
        (0..len * 3)
            .map(|i| amp * ((i as f64) * f1).sin() + 0.01 * ((i * i) as f64 * f2).cos())
            .collect()
    }

    #[test]
    fn refinement_keeps_the_bound_and_only_shrinks() {
        let (coder, len, grid, bound) = setup();
        let res = signal(len, 0.05, 0.37, 0.11);
        let frame_ok = |f: usize, r: &[f64]| (0..3).all(|c| (res[3 * f + c] - r[c]).abs() <= bound);
        let mut ws = Workspace::new();
        let c0 = coder
            .code(&res, len, &grid, None, &mut ws, frame_ok)
            .unwrap()
            .unwrap();
        let step = grid.step(c0.index).unwrap();
        let mut q = c0.quantized.clone();
        coder.refine(&mut q, len, step, frame_ok).unwrap();
        assert!(q
            .iter()
            .zip(&c0.quantized)
            .all(|(a, b)| a.unsigned_abs() <= b.unsigned_abs()));
        let nz = |v: &[i32]| v.iter().filter(|x| **x != 0).count();
        assert!(nz(&q) < nz(&c0.quantized));
        let mut w = Vec::new();
        coder.weights(len, &mut w);
        let mut dec = Vec::new();
        coder.decode(&q, len, step, &w, &mut dec, &mut ws).unwrap();
        assert!(res.iter().zip(&dec).all(|(a, b)| (a - b).abs() <= bound));
        // A warm-started search finds the same step as a cold one here.
        let c2 = coder
            .code(&res, len, &grid, Some(c0.index + 5), &mut ws, frame_ok)
            .unwrap()
            .unwrap();
        assert_eq!(c2.index, c0.index);
    }

    #[test]
    fn both_refinement_orders_keep_the_bound() {
        // Each order keeps the bound and only shrinks, and the two differ
        // somewhere (else the setting would mean nothing). Which codes
        // smaller is measured on real clips, not on these synthetic residuals.
        let (coder, len, grid, bound) = setup();
        let mut ws = Workspace::new();
        let mut w = Vec::new();
        coder.weights(len, &mut w);
        let mut differ = false;
        for k in 0..12 {
            let res = signal(len, 0.03 + 0.01 * k as f64, 0.17 + 0.05 * k as f64, 0.13);
            let frame_ok =
                |f: usize, r: &[f64]| (0..3).all(|c| (res[3 * f + c] - r[c]).abs() <= bound);
            let c0 = coder
                .code(&res, len, &grid, None, &mut ws, frame_ok)
                .unwrap()
                .unwrap();
            let step = grid.step(c0.index).unwrap();
            let mut out = Vec::new();
            for order in [RefineOrder::FinestFirst, RefineOrder::SmallestFirst] {
                let c = coder.clone().with_refine_order(order);
                assert_eq!(c.refine_order(), order);
                let mut q = c0.quantized.clone();
                c.refine(&mut q, len, step, frame_ok).unwrap();
                assert!(q
                    .iter()
                    .zip(&c0.quantized)
                    .all(|(a, b)| a.unsigned_abs() <= b.unsigned_abs()));
                let mut dec = Vec::new();
                c.decode(&q, len, step, &w, &mut dec, &mut ws).unwrap();
                assert!(res.iter().zip(&dec).all(|(a, b)| (a - b).abs() <= bound));
                out.push(q);
            }
            differ |= out[0] != out[1];
        }
        assert!(differ, "the orders never differ");
    }

    #[test]
    fn windowed_checks_see_the_neighbours() {
        // A check on the average of each frame with its neighbours: the
        // search and the refinement must leave every frame passing it.
        let (coder, len, grid, bound) = setup();
        let res = signal(len, 0.04, 0.21, 0.07);
        let smooth = |v: &[f64], t: usize, c: usize| {
            let a = v[3 * t.saturating_sub(1) + c];
            let b = v[3 * (t + 1).min(len - 1) + c];
            (a + 2.0 * v[3 * t + c] + b) / 4.0
        };
        let ok = |t: usize, all: &[f64]| {
            (0..3).all(|c| (smooth(&res, t, c) - smooth(all, t, c)).abs() <= bound)
        };
        let mut ws = Workspace::new();
        let c0 = coder
            .code_windowed(&res, len, &grid, None, &mut ws, ok)
            .unwrap()
            .unwrap();
        let step = grid.step(c0.index).unwrap();
        let mut q = c0.quantized.clone();
        coder.refine_windowed(&mut q, len, step, 1, ok).unwrap();
        let nz = |v: &[i32]| v.iter().filter(|x| **x != 0).count();
        assert!(nz(&q) < nz(&c0.quantized));
        let mut w = Vec::new();
        coder.weights(len, &mut w);
        let mut dec = Vec::new();
        coder.decode(&q, len, step, &w, &mut dec, &mut ws).unwrap();
        assert!((0..len).all(|t| ok(t, &dec)));
    }

    #[test]
    fn observed_refinement_reports_every_kept_change() {
        // Same result as without an observer, and the frames it reports
        // for each kept change hold every value that changed.
        let (coder, len, grid, bound) = setup();
        let res = signal(len, 0.04, 0.21, 0.07);
        let ok = |t: usize, all: &[f64]| {
            (0..3).all(|c| (res[3 * t + c] - all[3 * t + c]).abs() <= bound)
        };
        let mut ws = Workspace::new();
        let c0 = coder
            .code_windowed(&res, len, &grid, None, &mut ws, ok)
            .unwrap()
            .unwrap();
        let step = grid.step(c0.index).unwrap();
        for reach in [0, 1] {
            let mut plain = c0.quantized.clone();
            coder
                .refine_windowed(&mut plain, len, step, reach, ok)
                .unwrap();
            let mut q = c0.quantized.clone();
            let mut w = Vec::new();
            coder.weights(len, &mut w);
            let mut state = Vec::new();
            coder
                .decode(&q, len, step, &w, &mut state, &mut ws)
                .unwrap();
            let mut kept = 0;
            coder
                .refine_windowed_observed(
                    &mut q,
                    len,
                    step,
                    reach,
                    &mut RefineScratch::default(),
                    ok,
                    |frames, all| {
                        for (t, (a, b)) in all.chunks(3).zip(state.chunks_mut(3)).enumerate() {
                            if a != b {
                                assert!(frames.contains(&t), "reach {reach}: frame {t}");
                            }
                            b.copy_from_slice(a);
                        }
                        kept += 1;
                    },
                )
                .unwrap();
            assert_eq!(q, plain, "reach {reach}");
            assert!(kept > 0, "reach {reach}");
        }
    }

    #[test]
    fn weights_and_classes_follow_the_subbands() {
        let coder = ResidualCoder::default();
        let (mut w, mut k) = (Vec::new(), Vec::new());
        coder.weights(32, &mut w);
        coder.classes(32, &mut k);
        assert_eq!(w.len(), 96);
        // Mallat layout: 2 approximation frames, then levels 4, 3, 2, 1.
        assert_eq!(&w[..6], &[1.0; 6]);
        assert_eq!(&k[..6], &[0; 6]);
        assert_eq!(w[95], 3.0);
        assert_eq!(k[95], 4);
        assert_eq!(k[6], 1);
        // Short segments cap the levels.
        coder.classes(1, &mut k);
        assert_eq!(k, [0, 0, 0]);
    }

    #[test]
    fn parameters_are_checked() {
        assert!(ResidualCoder::new(Wavelet::Cdf53, 2, 0).is_err());
        assert!(ResidualCoder::new(Wavelet::Cdf53, 99, 1).is_err());
        let c = ResidualCoder::new(Wavelet::Cdf53, 2, 1).unwrap();
        assert!(c.clone().with_band_weights(&[1.0, 2.0]).is_err());
        assert!(c.clone().with_band_weights(&[1.0, 2.0, -1.0]).is_err());
        assert!(c.clone().with_zero_ratios(&[]).is_err());
        let c = c.with_band_weights(&[1.0, 2.0, 3.0]).unwrap();
        let mut ws = Workspace::new();
        let mut out = Vec::new();
        let e = c.decode(&[1, 2], 3, 0.1, &[1.0; 3], &mut out, &mut ws);
        assert!(matches!(e, Err(Error::LengthMismatch { .. })));
        assert!(c.refine(&mut [1, 2], 3, 0.1, |_, _| true).is_err());
    }

    #[test]
    fn paper_rule_is_unbounded_but_reversible() {
        let coder = ResidualCoder::new(Wavelet::Cdf97, 4, 1).unwrap();
        let res: Vec<f64> = (0..20).map(|i| (i as f64 * 0.3).sin()).collect();
        let grid = StepGrid::new(1e-4, 64).unwrap();
        let mut ws = Workspace::new();
        let c = coder.code_paper(&res, 20, &grid, &mut ws).unwrap();
        assert!(c.quantized.iter().filter(|v| **v == 0).count() >= 10);
        let mut w = Vec::new();
        coder.weights(20, &mut w);
        let mut dec = Vec::new();
        let step = grid.step(c.index).unwrap();
        coder
            .decode(&c.quantized, 20, step, &w, &mut dec, &mut ws)
            .unwrap();
        assert!(res.iter().zip(&dec).all(|(a, b)| (a - b).abs() < 0.5));
    }
}
