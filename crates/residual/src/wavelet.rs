//! One-dimensional lifting wavelet transforms (CDF 9/7 and CDF 5/3) with whole-sample
//! symmetric extension, for any length >= 1, and their multi-level (Mallat) form.
//!
//! # Single level
//!
//! A length-`n` signal `x` is split into `ceil(n/2)` approximation samples (the even
//! positions `x[0], x[2], ...`) and `floor(n/2)` detail samples (the odd positions), lifted,
//! and stored de-interleaved as `[approx | detail]`.
//!
//! Boundaries use whole-sample symmetric extension (`x[-i] = x[i]`,
//! `x[n-1+i] = x[n-1-i]`), so every length, odd or even, is transformed without padding and
//! the output has exactly `n` coefficients. A length-1 signal is returned unchanged (its
//! symmetric extension is constant, which the low-pass maps to itself).
//!
//! # Normalization
//!
//! Both wavelets use the JPEG 2000 normalization: the analysis low-pass has DC gain 1 and the
//! analysis high-pass has gain 2 at the Nyquist frequency. For CDF 9/7 this is the lifting of
//! ITU-T T.800 Annex F (four lifting steps, then approximation `/ K` and detail `* K`); the
//! equivalent filter bank is the 9-tap / 7-tap pair
//! `h0 = [0.02674875741080976, -0.01686411844287495, -0.07822326652898785, 0.2668641184428723,
//! 0.6029490182363579, ...]` (symmetric) and
//! `h1 = [0.09127176311424948, -0.05754352622849957, -0.5912717631142470, 1.115087052456994, ...]`
//! (symmetric). For CDF 5/3 it is predict `-1/2`, update `+1/4`, no scaling, i.e.
//! `h0 = [-1/8, 1/4, 3/4, 1/4, -1/8]`, `h1 = [-1/2, 1, -1/2]`.
//!
//! # Multi level
//!
//! Level 1 transforms the whole signal; level `k + 1` transforms the approximation band of
//! level `k` (the first `ceil(len_k / 2)` samples). After `L` levels the layout is
//!
//! ```text
//! [ approx_L | detail_L | detail_{L-1} | ... | detail_1 ]
//! ```
//!
//! where level `k` runs on `len_k = ceil(n / 2^(k-1))` samples and produces
//! `ceil(len_k / 2)` approximation and `floor(len_k / 2)` detail coefficients.
//! [`subbands`] lists the ranges.
//!
//! The requested level count is capped at [`max_levels`]`(n)` so that no level runs on fewer
//! than 2 samples; the transforms return the number of levels actually applied.
//!
//! Only IEEE-754 additions and multiplications (and one division by `K`) are used, in a fixed
//! order, so results are bit-identical across platforms.

use crate::error::{check_finite, Error, Result};
use std::ops::Range;

/// CDF 9/7 first predict coefficient (JPEG 2000 irreversible transform).
pub const CDF97_ALPHA: f64 = -1.586_134_342_059_924;
/// CDF 9/7 first update coefficient.
pub const CDF97_BETA: f64 = -0.052_980_118_572_961;
/// CDF 9/7 second predict coefficient.
pub const CDF97_GAMMA: f64 = 0.882_911_075_530_934;
/// CDF 9/7 second update coefficient.
pub const CDF97_DELTA: f64 = 0.443_506_852_043_971;
/// CDF 9/7 scaling: approximation samples are divided by `K`, detail samples multiplied.
pub const CDF97_K: f64 = 1.230_174_104_914_001;

/// CDF 5/3 (LeGall) predict coefficient.
pub const CDF53_PREDICT: f64 = -0.5;
/// CDF 5/3 (LeGall) update coefficient.
pub const CDF53_UPDATE: f64 = 0.25;

/// Wavelet used by the transforms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Wavelet {
    /// Cohen-Daubechies-Feauveau 9/7 (JPEG 2000 irreversible), the paper's choice.
    Cdf97,
    /// Cohen-Daubechies-Feauveau 5/3 (LeGall), floating-point version.
    Cdf53,
}

/// Largest number of decomposition levels for a signal of `len` samples such that every
/// level runs on at least 2 samples.
///
/// Level `k` runs on `ceil(len / 2^(k-1))` samples, so the rule is
/// `max_levels(len) = ceil(log2(len))` for `len >= 1`, and 0 for `len <= 1`:
/// `1 -> 0, 2 -> 1, 3..=4 -> 2, 5..=8 -> 3, 9..=16 -> 4, 17..=32 -> 5`.
pub fn max_levels(len: usize) -> usize {
    if len <= 1 {
        0
    } else {
        (usize::BITS - (len - 1).leading_zeros()) as usize
    }
}

/// Number of levels the transforms actually apply when `requested` are asked for on a signal
/// of `len` samples: `min(requested, max_levels(len))`.
pub fn effective_levels(len: usize, requested: usize) -> usize {
    requested.min(max_levels(len))
}

/// Kind of a subband in the multi-level layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BandKind {
    /// The coarsest approximation (low-pass) band.
    Approx,
    /// A detail (high-pass) band.
    Detail,
}

/// One subband of a multi-level decomposition: see [`subbands`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Subband {
    /// Approximation or detail.
    pub kind: BandKind,
    /// Decomposition level, 1 = finest. The approximation band carries the coarsest level
    /// (0 when no level was applied).
    pub level: usize,
    /// Positions of the band in the coefficient array.
    pub range: Range<usize>,
}

/// Input length of level `k` (1-based) for a signal of `len` samples: `ceil(len / 2^(k-1))`.
fn level_len(len: usize, k: usize) -> usize {
    let mut n = len;
    for _ in 1..k {
        n = n.div_ceil(2);
    }
    n
}

/// Subbands of a `levels`-level decomposition of a `len`-sample signal, in storage order:
/// the approximation band first, then details from the coarsest to the finest level.
///
/// `levels` is capped with [`effective_levels`]. The ranges are contiguous, non-overlapping
/// and cover `0..len`; empty bands are omitted (only the approximation of an empty signal).
pub fn subbands(len: usize, levels: usize) -> Vec<Subband> {
    let levels = effective_levels(len, levels);
    let mut out = Vec::with_capacity(levels + 1);
    let approx = level_len(len, levels + 1);
    if approx > 0 {
        out.push(Subband {
            kind: BandKind::Approx,
            level: levels,
            range: 0..approx,
        });
    }
    let mut start = approx;
    for k in (1..=levels).rev() {
        let n = level_len(len, k);
        let nd = n / 2;
        out.push(Subband {
            kind: BandKind::Detail,
            level: k,
            range: start..start + nd,
        });
        start += nd;
    }
    out
}

/// Reusable scratch memory for the transforms, so that repeated per-segment calls do not
/// allocate.
///
/// The buffer grows on demand to the largest size needed so far (proportional to the length
/// of the data being transformed, never to a header value) and is never shrunk.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    pub(crate) buf: Vec<f64>,
    /// Frames of 3 channels (rotation vectors, translations), transformed
    /// side by side.
    pub(crate) buf3: Vec<[f64; 3]>,
}

impl Workspace {
    /// Empty workspace; grows on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// Workspace pre-sized for signals of up to `max_len` samples and up to `max_len` frames
    /// in the multi-channel helpers.
    pub fn with_capacity(max_len: usize) -> Self {
        let mut ws = Self::new();
        ws.reserve(max_len.saturating_add(max_len / 2));
        ws
    }

    /// Current capacity in `f64` values (for tests and diagnostics).
    pub fn capacity(&self) -> usize {
        self.buf.capacity()
    }

    /// Makes `buf` at least `len` long (never shrinks).
    pub(crate) fn reserve(&mut self, len: usize) {
        if self.buf.len() < len {
            self.buf.resize(len, 0.0);
        }
    }
}

/// A sample the lifting steps run on: one value, or the values of several
/// channels of a frame side by side (every channel of a frame-major segment
/// transformed in one pass, with the same arithmetic per channel as alone).
pub(crate) trait Sample: Copy {
    /// `self += c * (l + r)`.
    fn lift(&mut self, c: f64, l: Self, r: Self);
    /// `f` applied to every value.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
}

impl Sample for f64 {
    #[inline(always)]
    fn lift(&mut self, c: f64, l: f64, r: f64) {
        *self += c * (l + r);
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> f64 {
        f(self)
    }
}

impl<const N: usize> Sample for [f64; N] {
    #[inline(always)]
    fn lift(&mut self, c: f64, l: Self, r: Self) {
        for k in 0..N {
            self[k] += c * (l[k] + r[k]);
        }
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = self;
        for v in &mut out {
            *v = f(*v);
        }
        out
    }
}

/// Whole-sample-symmetric lifting step on the odd positions:
/// `x[2i+1] += c * (x[2i] + x[2i+2])`, with `x[n] := x[n-2]` at the right edge.
///
/// Walks (odd, next even) pairs carrying the left neighbour, so the loop has
/// neither a branch nor a bounds check per sample; the arithmetic per sample
/// is the same as the plain indexed loop, so are the bits.
fn lift_odd<T: Sample>(x: &mut [T], c: f64) {
    let Some((first, rest)) = x.split_first_mut() else {
        return;
    };
    let mut l = *first;
    let mut pairs = rest.chunks_exact_mut(2);
    for p in &mut pairs {
        let r = p[1];
        p[0].lift(c, l, r);
        l = r;
    }
    // Even length: the last odd position has no right neighbour.
    if let [odd] = pairs.into_remainder() {
        odd.lift(c, l, l);
    }
}

/// Whole-sample-symmetric lifting step on the even positions:
/// `x[2i] += c * (x[2i-1] + x[2i+1])`, with `x[-1] := x[1]` and `x[n] := x[n-2]`.
/// Lengths below 2 are left unchanged. Pairs as in [`lift_odd`].
fn lift_even<T: Sample>(x: &mut [T], c: f64) {
    if x.len() < 2 {
        return;
    }
    let first = x[1];
    x[0].lift(c, first, first);
    let mut l = first;
    let mut pairs = x[2..].chunks_exact_mut(2);
    for p in &mut pairs {
        let r = p[1];
        p[0].lift(c, l, r);
        l = r;
    }
    // Odd length: the last even position has no right neighbour.
    if let [even] = pairs.into_remainder() {
        even.lift(c, l, l);
    }
}

fn scale<T: Sample>(x: &mut [T], even: impl Fn(f64) -> f64, odd: impl Fn(f64) -> f64) {
    let mut pairs = x.chunks_exact_mut(2);
    for p in &mut pairs {
        p[0] = p[0].map(&even);
        p[1] = p[1].map(&odd);
    }
    if let [v] = pairs.into_remainder() {
        *v = v.map(&even);
    }
}

fn lift_forward<T: Sample>(x: &mut [T], wavelet: Wavelet) {
    match wavelet {
        Wavelet::Cdf97 => {
            lift_odd(x, CDF97_ALPHA);
            lift_even(x, CDF97_BETA);
            lift_odd(x, CDF97_GAMMA);
            lift_even(x, CDF97_DELTA);
            scale(x, |s| s / CDF97_K, |d| d * CDF97_K);
        }
        Wavelet::Cdf53 => {
            lift_odd(x, CDF53_PREDICT);
            lift_even(x, CDF53_UPDATE);
        }
    }
}

/// The inverse's first step, the scaling (CDF 9/7 only), on one approximation value.
fn unscale_even(s: f64) -> f64 {
    s * CDF97_K
}

/// The inverse's scaling on one detail value.
fn unscale_odd(d: f64) -> f64 {
    d / CDF97_K
}

/// The inverse's lifting steps, after its scaling.
fn lift_inverse<T: Sample>(x: &mut [T], wavelet: Wavelet) {
    match wavelet {
        Wavelet::Cdf97 => {
            lift_even(x, -CDF97_DELTA);
            lift_odd(x, -CDF97_GAMMA);
            lift_even(x, -CDF97_BETA);
            lift_odd(x, -CDF97_ALPHA);
        }
        Wavelet::Cdf53 => {
            lift_even(x, -CDF53_UPDATE);
            lift_odd(x, -CDF53_PREDICT);
        }
    }
}

/// Interleaved `[s0 d0 s1 d1 ...]` -> `[s0 s1 ... | d0 d1 ...]`; `scratch.len() >= x.len()/2`.
fn deinterleave<T: Sample>(x: &mut [T], scratch: &mut [T]) {
    let n = x.len();
    let na = n.div_ceil(2);
    let nd = n / 2;
    for (s, v) in scratch.iter_mut().zip(x.iter().skip(1).step_by(2)) {
        *s = *v;
    }
    // Ascending order is safe: destination i never exceeds source 2i.
    for i in 1..na {
        x[i] = x[2 * i];
    }
    x[na..].copy_from_slice(&scratch[..nd]);
}

/// Scratch values needed by one transform call on `len` samples.
pub(crate) fn scratch_len(len: usize) -> usize {
    len / 2
}

/// One forward level on `x` (any length; lengths 0 and 1 are left unchanged).
fn forward_level<T: Sample>(x: &mut [T], scratch: &mut [T], wavelet: Wavelet) {
    if x.len() < 2 {
        return;
    }
    lift_forward(x, wavelet);
    deinterleave(x, scratch);
}

/// One inverse level on `x` (any length; lengths 0 and 1 are left unchanged).
fn inverse_level<T: Sample>(x: &mut [T], scratch: &mut [T], wavelet: Wavelet) {
    if x.len() < 2 {
        return;
    }
    // The inverse's scaling is done while interleaving: one pass less, the same operation on
    // each value.
    match wavelet {
        Wavelet::Cdf97 => interleave_mapped(x, scratch, unscale_even, unscale_odd),
        Wavelet::Cdf53 => interleave_mapped(x, scratch, |v| v, |v| v),
    }
    lift_inverse(x, wavelet);
}

/// Inverse of [`deinterleave`], with `even` applied to the approximation values and `odd` to
/// the details as they move; `scratch.len() >= x.len() / 2`.
fn interleave_mapped<T: Sample>(
    x: &mut [T],
    scratch: &mut [T],
    even: impl Fn(f64) -> f64,
    odd: impl Fn(f64) -> f64,
) {
    let n = x.len();
    let na = n.div_ceil(2);
    let nd = n / 2;
    scratch[..nd].copy_from_slice(&x[na..]);
    // Descending order is safe: destination 2i is never below any unread source j < i.
    for i in (1..na).rev() {
        x[2 * i] = x[i].map(&even);
    }
    x[0] = x[0].map(&even);
    for (v, s) in x.iter_mut().skip(1).step_by(2).zip(scratch[..nd].iter()) {
        *v = s.map(&odd);
    }
}

/// Multi-level forward transform without validation; `scratch.len() >= x.len() / 2`.
pub(crate) fn forward_unchecked<T: Sample>(
    x: &mut [T],
    scratch: &mut [T],
    wavelet: Wavelet,
    levels: usize,
) {
    let mut n = x.len();
    for _ in 0..levels {
        forward_level(&mut x[..n], scratch, wavelet);
        n = n.div_ceil(2);
    }
}

/// Multi-level inverse transform without validation; `scratch.len() >= x.len() / 2`.
pub(crate) fn inverse_unchecked<T: Sample>(
    x: &mut [T],
    scratch: &mut [T],
    wavelet: Wavelet,
    levels: usize,
) {
    for k in (1..=levels).rev() {
        let n = level_len(x.len(), k);
        inverse_level(&mut x[..n], scratch, wavelet);
    }
}

/// Samples either side of a window that an inverse level reads beyond what
/// it outputs: each of its (at most 4) lifting steps reads one neighbour, so
/// the mirrored value at a window edge cut inside the signal changes at most
/// the 4 samples next to it.
const WINDOW_MARGIN: usize = 4;

/// What the windowed inverse ([`inverse_window_unchecked`]) of a `len`-sample signal does per
/// level: the outputs wanted and the inputs read, each level's window the one its finer level
/// reads (widened by [`WINDOW_MARGIN`], at an even start so the lifting steps see the same
/// parities).
pub(crate) struct LevelWindows {
    len: usize,
    levels: usize,
    want: core::ops::Range<usize>,
}

impl LevelWindows {
    /// The windows of samples `want` of a `levels`-level inverse of `len` samples (`want`
    /// within `0..len`, `levels` at most [`max_levels`]).
    pub(crate) fn new(len: usize, levels: usize, want: core::ops::Range<usize>) -> Self {
        Self { len, levels, want }
    }

    /// Level `k`'s (1 = finest) outputs `a..b`, inputs `lo..hi` and signal length. Computed
    /// on demand from the finest level: a few steps for the codec's 4 levels, where a table of
    /// every possible level costs more to fill and move than to recompute (measured).
    fn window(&self, k: usize) -> (usize, usize, usize, usize, usize) {
        let (mut a, mut b) = (self.want.start, self.want.end);
        let mut n = self.len;
        for level in 1..=k {
            let lo = a.saturating_sub(WINDOW_MARGIN) & !1;
            let hi = (b + WINDOW_MARGIN).min(n);
            if level == k {
                return (a, b, lo, hi, n);
            }
            // The even inputs are the coarser level's outputs.
            (a, b) = (lo / 2, hi.div_ceil(2));
            n = n.div_ceil(2);
        }
        (a, b, a, b, n)
    }

    /// The stored coefficients the windowed inverse reads, as ranges of positions in the
    /// multi-level layout: the approximation band's, then each level's detail band's.
    pub(crate) fn reads(&self) -> impl Iterator<Item = core::ops::Range<usize>> + '_ {
        let approx = (self.levels > 0).then(|| {
            let (_, _, lo, hi, _) = self.window(self.levels);
            lo / 2..hi.div_ceil(2)
        });
        let details = (1..=self.levels).map(move |k| {
            let (_, _, lo, hi, n) = self.window(k);
            let na = n.div_ceil(2);
            na + lo / 2..na + hi / 2
        });
        approx.into_iter().chain(details)
    }
}

/// [`inverse_unchecked`] for the samples `windows` wants alone, reading the stored
/// coefficients through `coeff` (a position in the multi-level layout to its value): on return
/// those samples of `x` hold exactly (bit for bit) what the whole transform of the coefficients
/// leaves there, the rest of `x` is unspecified and its input is never read; only the positions
/// [`LevelWindows::reads`] gives are asked for, each once. A window cut inside the signal changes
/// only values the finer level does not read. `x.len()` and `buf.len()` must be at least the
/// signal's length, and `windows` made for that length.
pub(crate) fn inverse_window_unchecked<T: Sample>(
    x: &mut [T],
    buf: &mut [T],
    wavelet: Wavelet,
    windows: &LevelWindows,
    mut coeff: impl FnMut(usize) -> T,
) {
    if windows.levels == 0 {
        for p in windows.want.clone() {
            x[p] = coeff(p);
        }
        return;
    }
    for k in (1..=windows.levels).rev() {
        let (a, b, lo, hi, n) = windows.window(k);
        if a >= b {
            continue;
        }
        let na = n.div_ceil(2);
        let w = &mut buf[..hi - lo];
        // `lo` is even: the window's even positions are the coarser level's outputs (at the
        // coarsest level its stored approximation), its odd ones this level's details.
        let half = lo / 2;
        let coarsest = k == windows.levels;
        let mut pairs = w.chunks_exact_mut(2);
        for (pair, p) in (&mut pairs).zip(half..) {
            pair[0] = if coarsest { coeff(p) } else { x[p] };
            pair[1] = coeff(na + p);
        }
        if let [v] = pairs.into_remainder() {
            let p = half + (hi - lo) / 2;
            *v = if coarsest { coeff(p) } else { x[p] };
        }
        if wavelet == Wavelet::Cdf97 {
            scale(w, unscale_even, unscale_odd);
        }
        if w.len() >= 2 {
            lift_inverse_window(w, wavelet, a - lo..b - lo);
        }
        x[a..b].copy_from_slice(&w[a - lo..b - lo]);
    }
}

/// The lifting steps of [`lift_inverse`], each on the positions the later
/// steps read from it alone: step `s` of `S` on `out` widened by `S - s` either side (each
/// step reads one neighbour), so `out` gets the bits of the whole level's steps and nothing
/// else is computed where the window is wider than that. `x.len() >= 2`.
fn lift_inverse_window<T: Sample>(x: &mut [T], wavelet: Wavelet, out: core::ops::Range<usize>) {
    let n = x.len();
    let span = |reach: usize| out.start.saturating_sub(reach)..(out.end + reach).min(n);
    match wavelet {
        Wavelet::Cdf97 => {
            lift_range(x, -CDF97_DELTA, 0, span(3));
            lift_range(x, -CDF97_GAMMA, 1, span(2));
            lift_range(x, -CDF97_BETA, 0, span(1));
            lift_range(x, -CDF97_ALPHA, 1, span(0));
        }
        Wavelet::Cdf53 => {
            lift_range(x, -CDF53_UPDATE, 0, span(1));
            lift_range(x, -CDF53_PREDICT, 1, span(0));
        }
    }
}

/// One lifting step (of [`lift_even`] for `parity` 0, [`lift_odd`] for 1) on the positions
/// of that parity within `range` alone, with the same mirrored neighbours at the ends of `x`
/// and the same arithmetic per sample. `x.len() >= 2`.
fn lift_range<T: Sample>(x: &mut [T], c: f64, parity: usize, range: core::ops::Range<usize>) {
    let n = x.len();
    let mut i = range.start + ((range.start & 1) ^ parity);
    if i == 0 {
        let first = x[1];
        x[0].lift(c, first, first);
        i = 2;
    }
    // Interior positions have both neighbours.
    let end = range.end.min(n - 1);
    while i < end {
        let (l, r) = (x[i - 1], x[i + 1]);
        x[i].lift(c, l, r);
        i += 2;
    }
    // The last sample, when in range, has no right neighbour.
    if i == n - 1 && i < range.end {
        let l = x[i - 1];
        x[i].lift(c, l, l);
    }
}

fn prepare(data: &[f64], levels: usize) -> Result<usize> {
    if data.is_empty() {
        return Err(Error::EmptyInput);
    }
    check_finite(data)?;
    Ok(effective_levels(data.len(), levels))
}

/// Forward multi-level transform of `data` in place.
///
/// Applies `min(levels, max_levels(data.len()))` levels and returns that number; the
/// resulting layout is described in the [module docs](self). Allocates a scratch buffer of
/// `data.len() / 2` values; use [`forward_with`] to reuse one.
///
/// # Errors
/// [`Error::EmptyInput`] for an empty slice, [`Error::NonFinite`] if a sample is NaN or
/// infinite (the data is then left untouched).
pub fn forward(data: &mut [f64], wavelet: Wavelet, levels: usize) -> Result<usize> {
    forward_with(data, wavelet, levels, &mut Workspace::new())
}

/// Inverse of [`forward`]: reconstructs the signal in place from its coefficients.
///
/// `levels` must be the value given to (or returned by) [`forward`]; it is capped the same way
/// and the applied count is returned.
///
/// # Errors
/// [`Error::EmptyInput`] for an empty slice, [`Error::NonFinite`] if a coefficient is NaN or
/// infinite (the data is then left untouched).
pub fn inverse(data: &mut [f64], wavelet: Wavelet, levels: usize) -> Result<usize> {
    inverse_with(data, wavelet, levels, &mut Workspace::new())
}

/// [`forward`] using `ws` for scratch memory: no allocation once `ws` has grown to
/// `data.len() / 2` values.
///
/// # Errors
/// As [`forward`].
pub fn forward_with(
    data: &mut [f64],
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    let levels = prepare(data, levels)?;
    ws.reserve(scratch_len(data.len()));
    forward_unchecked(data, &mut ws.buf, wavelet, levels);
    Ok(levels)
}

/// [`inverse`] using `ws` for scratch memory: no allocation once `ws` has grown to
/// `data.len() / 2` values.
///
/// # Errors
/// As [`inverse`].
pub fn inverse_with(
    data: &mut [f64],
    wavelet: Wavelet,
    levels: usize,
    ws: &mut Workspace,
) -> Result<usize> {
    let levels = prepare(data, levels)?;
    ws.reserve(scratch_len(data.len()));
    inverse_unchecked(data, &mut ws.buf, wavelet, levels);
    Ok(levels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lifting steps as first written (one branch per sample): the
    /// branch-free ones must give the same bits.
    fn lift_odd_reference(x: &mut [f64], c: f64) {
        let n = x.len();
        let mut i = 1;
        while i < n {
            let l = x[i - 1];
            let r = if i + 1 < n { x[i + 1] } else { l };
            x[i] += c * (l + r);
            i += 2;
        }
    }

    fn lift_even_reference(x: &mut [f64], c: f64) {
        let n = x.len();
        let mut i = 0;
        while i < n {
            let l = if i >= 1 { x[i - 1] } else { x[i + 1] };
            let r = if i + 1 < n { x[i + 1] } else { l };
            x[i] += c * (l + r);
            i += 2;
        }
    }

    #[test]
    fn lifting_matches_the_reference_bit_for_bit() {
        for n in 2..70 {
            let x = signal(n, n as u64);
            let (mut a, mut b) = (x.clone(), x.clone());
            lift_odd(&mut a, CDF97_ALPHA);
            lift_odd_reference(&mut b, CDF97_ALPHA);
            lift_even(&mut a, CDF97_BETA);
            lift_even_reference(&mut b, CDF97_BETA);
            let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "n {n}");
        }
    }

    const WAVELETS: [Wavelet; 2] = [Wavelet::Cdf97, Wavelet::Cdf53];

    fn signal(n: usize, seed: u64) -> Vec<f64> {
        // Small deterministic LCG so the test needs no RNG crate.
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = (s >> 11) as f64 / (1u64 << 53) as f64;
                (i as f64 * 0.37).sin() * 3.0 + (r - 0.5) * 2.0
            })
            .collect()
    }

    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn max_levels_table() {
        let expect = [
            (0, 0),
            (1, 0),
            (2, 1),
            (3, 2),
            (4, 2),
            (5, 3),
            (8, 3),
            (9, 4),
            (16, 4),
            (17, 5),
            (32, 5),
            (33, 6),
        ];
        for (len, l) in expect {
            assert_eq!(max_levels(len), l, "len {len}");
        }
        assert_eq!(max_levels(usize::MAX), usize::BITS as usize);
        // The defining property: every applied level runs on >= 2 samples, one more would not.
        for len in 1..=1000 {
            let l = max_levels(len);
            for k in 1..=l {
                assert!(level_len(len, k) >= 2);
            }
            assert!(level_len(len, l + 1) < 2);
        }
    }

    #[test]
    fn perfect_reconstruction_all_lengths_and_levels() {
        let mut ws = Workspace::new();
        for wavelet in WAVELETS {
            for n in 1..=300 {
                let x = signal(n, n as u64);
                for levels in 0..=4 {
                    let mut y = x.clone();
                    let applied = forward_with(&mut y, wavelet, levels, &mut ws).unwrap();
                    assert_eq!(applied, effective_levels(n, levels));
                    if applied > 0 {
                        assert!(max_abs_diff(&x, &y) > 1e-3, "transform did nothing");
                    }
                    inverse_with(&mut y, wavelet, levels, &mut ws).unwrap();
                    let err = max_abs_diff(&x, &y);
                    assert!(err <= 1e-12, "{wavelet:?} n={n} L={levels} err={err}");
                }
            }
        }
    }

    #[test]
    fn length_one_and_zero_levels_are_identity() {
        for wavelet in WAVELETS {
            let mut one = [4.25];
            assert_eq!(forward(&mut one, wavelet, 4).unwrap(), 0);
            assert_eq!(one, [4.25]);
            let x = signal(17, 3);
            let mut y = x.clone();
            assert_eq!(forward(&mut y, wavelet, 0).unwrap(), 0);
            assert_eq!(x, y);
        }
    }

    #[test]
    fn levels_are_capped() {
        for wavelet in WAVELETS {
            let x = signal(5, 9);
            let mut a = x.clone();
            let mut b = x.clone();
            assert_eq!(forward(&mut a, wavelet, 50).unwrap(), 3);
            assert_eq!(forward(&mut b, wavelet, 3).unwrap(), 3);
            assert_eq!(a, b);
            assert_eq!(inverse(&mut a, wavelet, 50).unwrap(), 3);
            assert!(max_abs_diff(&a, &x) < 1e-12);
        }
    }

    #[test]
    fn constant_signal_has_zero_details_and_unit_dc_gain() {
        for wavelet in WAVELETS {
            for n in [2usize, 3, 7, 16, 33] {
                let mut y = vec![2.5; n];
                let levels = forward(&mut y, wavelet, 4).unwrap();
                let bands = subbands(n, levels);
                for b in &bands {
                    for &v in &y[b.range.clone()] {
                        match b.kind {
                            BandKind::Approx => assert!((v - 2.5).abs() < 1e-12),
                            BandKind::Detail => assert!(v.abs() < 1e-12, "{wavelet:?} {n}"),
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn nyquist_gain_is_two() {
        // Alternating signal: details are -2 (odd samples are -1, evens +1), approx ~0.
        for wavelet in WAVELETS {
            let mut y: Vec<f64> = (0..32)
                .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
                .collect();
            forward(&mut y, wavelet, 1).unwrap();
            for &s in &y[..16] {
                assert!(s.abs() < 1e-12, "{wavelet:?} approx {s}");
            }
            for &d in &y[16..] {
                assert!((d + 2.0).abs() < 1e-12, "{wavelet:?} detail {d}");
            }
        }
    }

    #[test]
    fn subband_layout() {
        let b = subbands(16, 4);
        let ranges: Vec<_> = b
            .iter()
            .map(|s| (s.kind, s.level, s.range.clone()))
            .collect();
        assert_eq!(
            ranges,
            vec![
                (BandKind::Approx, 4, 0..1),
                (BandKind::Detail, 4, 1..2),
                (BandKind::Detail, 3, 2..4),
                (BandKind::Detail, 2, 4..8),
                (BandKind::Detail, 1, 8..16),
            ]
        );
        // Odd length: 13 -> 7|6, 7 -> 4|3, 4 -> 2|2.
        let b = subbands(13, 3);
        let ranges: Vec<_> = b.iter().map(|s| s.range.clone()).collect();
        assert_eq!(ranges, vec![0..2, 2..4, 4..7, 7..13]);
        assert_eq!(
            subbands(1, 3),
            vec![Subband {
                kind: BandKind::Approx,
                level: 0,
                range: 0..1
            }]
        );
        assert!(subbands(0, 3).is_empty());
        for n in 1..200 {
            for l in 0..8 {
                let b = subbands(n, l);
                let mut next = 0;
                for s in &b {
                    assert_eq!(s.range.start, next);
                    next = s.range.end;
                }
                assert_eq!(next, n);
            }
        }
    }

    #[test]
    fn subbands_match_transform_placement() {
        // An impulse in the finest detail of the coefficients maps back to a signal whose
        // forward transform is that impulse again (checks the layout is really used).
        for wavelet in WAVELETS {
            let n = 21;
            let levels = 3;
            for b in subbands(n, levels) {
                for pos in b.range.clone() {
                    let mut c = vec![0.0; n];
                    c[pos] = 1.0;
                    let mut x = c.clone();
                    inverse(&mut x, wavelet, levels).unwrap();
                    forward(&mut x, wavelet, levels).unwrap();
                    assert!(max_abs_diff(&x, &c) < 1e-12);
                }
            }
        }
    }

    #[test]
    fn workspace_stops_growing() {
        let mut ws = Workspace::new();
        let mut x = signal(64, 1);
        forward_with(&mut x, Wavelet::Cdf97, 4, &mut ws).unwrap();
        let cap = ws.capacity();
        assert!(cap >= 32);
        for n in 1..=64 {
            let mut x = signal(n, 2);
            forward_with(&mut x, Wavelet::Cdf97, 4, &mut ws).unwrap();
            inverse_with(&mut x, Wavelet::Cdf97, 4, &mut ws).unwrap();
        }
        assert_eq!(ws.capacity(), cap);
        let ws2 = Workspace::with_capacity(64);
        assert!(ws2.capacity() >= 32);
    }

    #[test]
    fn with_and_without_workspace_agree_bitwise() {
        let mut ws = Workspace::with_capacity(8);
        for wavelet in WAVELETS {
            let x = signal(77, 5);
            let mut a = x.clone();
            let mut b = x.clone();
            forward(&mut a, wavelet, 4).unwrap();
            forward_with(&mut b, wavelet, 4, &mut ws).unwrap();
            assert_eq!(
                a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn errors() {
        let mut empty: [f64; 0] = [];
        assert_eq!(
            forward(&mut empty, Wavelet::Cdf97, 1),
            Err(Error::EmptyInput)
        );
        assert_eq!(
            inverse(&mut empty, Wavelet::Cdf53, 1),
            Err(Error::EmptyInput)
        );
        let mut bad = [1.0, 2.0, f64::NAN, 4.0];
        assert_eq!(
            forward(&mut bad, Wavelet::Cdf97, 2),
            Err(Error::NonFinite { index: 2 })
        );
        assert_eq!(bad[..2], [1.0, 2.0]);
        let mut inf = [f64::INFINITY];
        assert_eq!(
            inverse(&mut inf, Wavelet::Cdf53, 2),
            Err(Error::NonFinite { index: 0 })
        );
    }
}
