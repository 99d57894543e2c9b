//! Cutting a rotation track at zero-crossings of angular acceleration.
//!
//! # Definitions
//!
//! For a track `q_0 .. q_{N-1}` (unit quaternions):
//!
//! - **Angular speed** `w_j = angular_speed(q_j, q_{j+1})` for
//!   `j = 0 .. N-2`: the rotation angle between consecutive frames, radians
//!   per frame (see [`angular_speed`]).
//! - **Smoothed speed** `s_j = sum_k c_k * w_{clamp(j + k, 0, N-2)}` for
//!   `k = -r ..= r`, with the normalized binomial kernel `c` (see
//!   [`binomial_kernel`]) of radius `r` = [`SegmentConfig::smoothing`]
//!   (`r = 0` gives `s = w`). Near both ends the first and last speeds are repeated.
//!   Terms are summed in increasing `k`, so results are bit-reproducible.
//! - **Acceleration** `a_f = s_f - s_{f-1}` for `f = 1 .. N-2`, located at
//!   frame `f`.
//! - **Sign** of `a_f`: `+1` above [`SegmentConfig::dead_band`], `-1` below
//!   its negative, else `0`.
//! - **Crossing** at frame `f`: `a_f` has a non-zero sign opposite to the
//!   last non-zero sign before it. Then the smoothed speed has a local
//!   extremum just before `f` (`s_{f-1}`, the speed from frame `f - 1` to
//!   `f`, when no zero sign intervenes), so `f` starts a new segment.
//!
//! # Cutting rule
//!
//! Frames `f = 1, 2, ..` are visited in order with the current segment
//! starting at `start` (initially 0). Frame `f` becomes a cut, closing the
//! segment `[start, f)`, when `f - start == s_max` (forced), or when there is
//! a crossing at `f` and `f - start >= s_min` (a crossing closer than `s_min`
//! is skipped, though its sign still counts). The last frame, which has no
//! acceleration, can only be a forced cut.
//!
//! **Tail rule.** Let the final segment be `T` and the one before it `P`.
//! When `|T| < s_min`, the two are merged if `|P| + |T| <= s_max`; otherwise
//! their shared boundary moves to `N - s_min`, so `T` gets exactly `s_min`
//! frames. This only changes segments the streaming segmenter has not yet
//! returned, so [`segment`] and [`IncrementalSegmenter`] agree.
//!
//! # Guarantees
//!
//! The segments are half-open frame ranges `[start, end)`, non-empty, in
//! order, and partition `0..N` exactly (`N = 0` gives no segments, `N = 1`
//! one segment). If `N >= s_min` every segment's length lies in
//! `[s_min, s_max]`; otherwise the single segment is the whole track
//! (shorter than `s_min`). This relies on `s_max >= 2 * s_min - 1`, which
//! [`SegmentConfig::validate`] enforces.
//!
//! # Streaming
//!
//! [`IncrementalSegmenter`] applies the same rule frame by frame. Whether
//! frame `f` is a cut is known once frame `f + r + 1` has arrived; a
//! decided segment is then held until `s_min` frames after it exist (only
//! then can the tail rule no longer change it). Segment `[start, end)` is
//! thus returned by the push of frame `end + L`, with the look-ahead
//! `L = max(r + 1, s_min - 1)` ([`SegmentConfig::lookahead`]; 7 for the
//! defaults), and every frame is returned at most `s_max + L` frames after
//! it arrived.
//!
//! # Choice of the defaults
//!
//! Measured by this crate's `real_data` test on CMU clips 61_04 and 61_06
//! (60 fps), 02_02, 91_04 and 135_04 (120 fps), over the 25 joints that move
//! (the clavicles and fingers are constant in these files):
//!
//! - **Smoothing.** Unsmoothed, the acceleration changes sign every 1.75 to
//!   2.34 frames on average, at both frame rates: it flips almost every
//!   frame, which is capture noise, not motion. Binomial radius 1, 2 and 3
//!   give a crossing every 2.9-3.6, 3.7-4.4 and 4.4-5.1 frames, radius 8
//!   every 6.9-7.5. The spacing keeps growing steadily (about as `r^0.4`)
//!   with no plateau where only the motion's own extrema would remain, so a
//!   wider kernel sets the time scale rather than revealing one. Radius 2
//!   (`[1, 4, 6, 4, 1] / 16`, a Gaussian of one frame) removes the
//!   frame-to-frame flicker with 3 frames of look-ahead, which the default
//!   `s_min` hides anyway: any radius up to `s_min - 2` adds no delay.
//! - **`s_min = 8`.** Crossings are so frequent that segment lengths are
//!   governed by `s_min`: with radius 2 and `s_max = 32` the mean length is
//!   6.1-6.5 frames for `s_min = 4`, 8.1-8.6 for 6 and 10.1-10.6 for 8, and
//!   at most 0.2% of segments reach `s_max`. `s_min = 8` gives about 40%
//!   fewer segments (primitive references to transmit) than 4, while 95-97%
//!   of segments still have at most 16 frames, the length they are
//!   normalized to for matching, so normalization rarely drops detail. The
//!   price is a look-ahead of 7 frames instead of 3 (58 ms at 120 fps).
//! - **`dead_band = 1e-9`.** With 0, the constant joints produce crossings
//!   from rounding noise (about 10% on top of the moving joints' count);
//!   1e-12 to 1e-7 remove those and leave the moving joints' crossings all
//!   but unchanged (at most 38 of 14450 go, on 91_04, where some frames
//!   repeat exactly); from 1e-6 real crossings start to disappear.

use std::ops::Range;

use glam::DQuat;

use crate::error::{Error, Result};
use crate::quat::{angular_speed, check_unit};

/// A half-open frame range `[start, end)` of a track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Segment {
    /// First frame of the segment.
    pub start: usize,
    /// One past the last frame of the segment.
    pub end: usize,
}

impl Segment {
    /// Number of frames (`end - start`, 0 if `end < start`).
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// Whether the segment holds no frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The frame range, for slicing a track: `&track[seg.range()]`.
    pub fn range(&self) -> Range<usize> {
        self.start..self.end
    }

    /// Whether frame `f` lies in the segment.
    pub fn contains(&self, f: usize) -> bool {
        self.start <= f && f < self.end
    }
}

/// Largest accepted [`SegmentConfig::smoothing`] radius.
pub const MAX_SMOOTHING_RADIUS: usize = 8;

/// The normalized binomial kernel of radius `r` (`2r + 1` weights
/// `C(2r, k) / 4^r`, exact binary fractions summing to 1), or `None` when
/// `r > MAX_SMOOTHING_RADIUS`.
pub fn binomial_kernel(r: usize) -> Option<Vec<f64>> {
    kernel_array(r).map(|(k, n)| k[..n].to_vec())
}

fn kernel_array(r: usize) -> Option<([f64; 2 * MAX_SMOOTHING_RADIUS + 1], usize)> {
    if r > MAX_SMOOTHING_RADIUS {
        return None;
    }
    // Pascal's triangle row 2r; entries stay below 2^53, so every step and
    // the final power-of-two scaling are exact.
    let mut k = [0.0f64; 2 * MAX_SMOOTHING_RADIUS + 1];
    k[0] = 1.0;
    for row in 1..=2 * r {
        for i in (1..=row).rev() {
            k[i] += k[i - 1];
        }
    }
    let scale = 0.25f64.powi(r as i32);
    for v in &mut k[..=2 * r] {
        *v *= scale;
    }
    Some((k, 2 * r + 1))
}

/// Parameters of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentConfig {
    /// Shortest segment a crossing may close (frames, `>= 1`).
    pub s_min: usize,
    /// Longest segment (frames); a segment reaching it is cut. Must be at
    /// least `2 * s_min - 1`.
    pub s_max: usize,
    /// Radius `r` of the binomial kernel applied to the angular speed
    /// (`0..=MAX_SMOOTHING_RADIUS`; 0 disables smoothing). Each step of
    /// radius adds a frame of decision delay, see [`lookahead`](Self::lookahead).
    pub smoothing: usize,
    /// Accelerations with `|a| <= dead_band` (radians per frame squared)
    /// have sign 0, so floating-point noise on a motionless joint does not
    /// produce crossings. Must be finite and `>= 0`.
    pub dead_band: f64,
}

impl Default for SegmentConfig {
    /// `s_min = 8`, `s_max = 32`, `smoothing = 2` (kernel `[1, 4, 6, 4, 1] / 16`),
    /// `dead_band = 1e-9`.
    fn default() -> Self {
        SegmentConfig {
            s_min: 8,
            s_max: 32,
            smoothing: 2,
            dead_band: 1e-9,
        }
    }
}

impl SegmentConfig {
    /// The default configuration with another `s_max`.
    pub fn with_s_max(s_max: usize) -> Self {
        SegmentConfig {
            s_max,
            ..SegmentConfig::default()
        }
    }

    /// Checks `s_min >= 1`, `s_max >= 2 * s_min - 1`,
    /// `smoothing <= MAX_SMOOTHING_RADIUS` and that `dead_band` is finite and
    /// non-negative.
    pub fn validate(&self) -> Result<()> {
        if self.smoothing > MAX_SMOOTHING_RADIUS {
            return Err(Error::InvalidConfig(
                "smoothing radius above MAX_SMOOTHING_RADIUS",
            ));
        }
        if self.s_min == 0 {
            return Err(Error::InvalidConfig("s_min must be at least 1"));
        }
        // Needed by the tail rule to keep both final segments within bounds.
        let fits = match self.s_min.checked_mul(2) {
            Some(twice) => self.s_max >= twice - 1,
            None => false,
        };
        if !fits {
            return Err(Error::InvalidConfig("s_max must be at least 2 * s_min - 1"));
        }
        if !(self.dead_band.is_finite() && self.dead_band >= 0.0) {
            return Err(Error::InvalidConfig(
                "dead_band must be finite and non-negative",
            ));
        }
        Ok(())
    }

    /// Look-ahead `L = max(r + 1, s_min - 1)` in frames, `r` the smoothing
    /// radius.
    ///
    /// The streaming segmenter returns segment `[start, end)` from the
    /// [`push`](IncrementalSegmenter::push) of frame `end + L` (0-based):
    /// deciding whether `end` is a cut needs `a_end`, hence frames up to
    /// `end + r + 1`, and the segment is held until frames up to
    /// `end + s_min - 1` exist because the tail rule may still change it.
    /// So frame `i` is returned no later than by the push of frame
    /// `i + s_max + L`.
    pub fn lookahead(&self) -> usize {
        (self.smoothing + 1).max(self.s_min.saturating_sub(1))
    }
}

/// Speeds kept by the streaming segmenter: a window of `2r + 1 <= 17`.
const RING: usize = 32;

/// Streaming segmenter: feed frames one at a time with
/// [`push`](Self::push), then call [`finish`](Self::finish).
///
/// It stores a few speeds and the last frame, not the track: the caller
/// keeps the frames of segments not yet returned (at most
/// `s_max + lookahead` of them, see [`SegmentConfig::lookahead`]).
/// The concatenation of everything returned is exactly what [`segment`]
/// returns for the whole track.
///
/// ```
/// use glam::DQuat;
/// use mocap_segment::{IncrementalSegmenter, SegmentConfig};
///
/// let mut seg = IncrementalSegmenter::new(SegmentConfig::default())?;
/// let mut out = Vec::new();
/// for f in 0..200 {
///     let q = DQuat::from_rotation_x((f as f64 * 0.05).sin());
///     out.extend(seg.push(q)?);
/// }
/// out.extend(seg.finish());
/// assert_eq!(out.first().map(|s| s.start), Some(0));
/// assert_eq!(out.last().map(|s| s.end), Some(200));
/// # Ok::<(), mocap_segment::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct IncrementalSegmenter {
    cfg: SegmentConfig,
    kernel: [f64; 2 * MAX_SMOOTHING_RADIUS + 1],
    /// Kernel length `2r + 1`.
    taps: usize,
    radius: usize,
    /// Frames received.
    frames: usize,
    /// Last frame received (meaningful when `frames > 0`).
    prev: DQuat,
    /// Speed `w_j` at `ring[j % RING]`.
    ring: [f64; RING],
    /// Index of the next smoothed speed to compute.
    next_s: usize,
    /// `s_{next_s - 1}`.
    prev_s: f64,
    /// Last non-zero acceleration sign.
    last_sign: i8,
    /// Start of the open segment.
    start: usize,
    /// Decided segment that the tail rule may still change.
    held: Option<Segment>,
}

impl IncrementalSegmenter {
    /// A segmenter for `cfg` (validated with [`SegmentConfig::validate`]).
    pub fn new(cfg: SegmentConfig) -> Result<Self> {
        cfg.validate()?;
        let (kernel, taps) = kernel_array(cfg.smoothing).ok_or(Error::InvalidConfig(
            "smoothing radius above MAX_SMOOTHING_RADIUS",
        ))?;
        Ok(IncrementalSegmenter {
            cfg,
            kernel,
            taps,
            radius: cfg.smoothing,
            frames: 0,
            prev: DQuat::IDENTITY,
            ring: [0.0; RING],
            next_s: 0,
            prev_s: 0.0,
            last_sign: 0,
            start: 0,
            held: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &SegmentConfig {
        &self.cfg
    }

    /// Number of frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Adds the next frame; returns a segment once it is final.
    ///
    /// At most one segment is returned per frame. A quaternion that is not
    /// finite or not unit (within [`NORM_TOLERANCE`](crate::NORM_TOLERANCE))
    /// is rejected with [`Error::NonFinite`] or [`Error::NotUnit`] (its
    /// `index` is the frame number it would have had) and leaves the
    /// segmenter unchanged, so the caller may skip or repair the frame.
    pub fn push(&mut self, q: DQuat) -> Result<Option<Segment>> {
        check_unit(q, self.frames)?;
        let i = self.frames;
        if i > 0 {
            self.ring[(i - 1) % RING] = angular_speed(self.prev, q);
        }
        self.prev = q;
        self.frames += 1;
        let mut out = None;
        // Speeds 0..i are known; s_f needs w_{f+r}. One speed arrives per
        // frame, so at most one s_f becomes computable.
        if i > 0 && self.next_s + self.radius < i {
            if let Some(cut) = self.smooth_step(i - 1) {
                out = self.held.replace(cut);
            }
        }
        if out.is_none() {
            out = self.release_ready();
        }
        Ok(out)
    }

    /// Ends the track and returns the remaining segments, in order.
    ///
    /// These are the decisions that needed the end of the track (the last
    /// accelerations, whose smoothing window reaches past it), the tail rule,
    /// and the final segment: at most `lookahead + 2` segments. A segmenter
    /// that received no frames returns none.
    pub fn finish(mut self) -> Vec<Segment> {
        let n = self.frames;
        let mut out = Vec::new();
        if n == 0 {
            return out;
        }
        if n >= 2 {
            let last_speed = n - 2;
            while self.next_s <= last_speed {
                if let Some(cut) = self.smooth_step(last_speed) {
                    out.extend(self.held.replace(cut));
                }
                out.extend(self.release_ready());
            }
            // Positions 1..=n-2 are done; frame n-1 has no acceleration.
            if let Some(cut) = self.evaluate(n - 1, None) {
                out.extend(self.held.replace(cut));
            }
            out.extend(self.release_ready());
        }
        let tail = Segment {
            start: self.start,
            end: n,
        };
        match self.held.take() {
            None => out.push(tail),
            // Still held, so the tail is shorter than s_min.
            Some(p) => {
                if tail.end - p.start <= self.cfg.s_max {
                    out.push(Segment {
                        start: p.start,
                        end: n,
                    });
                } else {
                    // |P| + |T| > s_max >= 2 s_min - 1, so both parts keep
                    // at least s_min frames.
                    let cut = n.saturating_sub(self.cfg.s_min);
                    out.push(Segment {
                        start: p.start,
                        end: cut,
                    });
                    out.push(Segment { start: cut, end: n });
                }
            }
        }
        out
    }

    /// Computes `s_f` for `f = next_s` with speeds clamped to
    /// `0..=last_speed`, then evaluates frame `f` if it has an acceleration.
    fn smooth_step(&mut self, last_speed: usize) -> Option<Segment> {
        let f = self.next_s;
        let mut s = 0.0;
        for (k, c) in self.kernel.iter().take(self.taps).enumerate() {
            let j = (f + k).saturating_sub(self.radius).min(last_speed);
            s += c * self.ring[j % RING];
        }
        let prev = self.prev_s;
        self.prev_s = s;
        self.next_s = f + 1;
        if f == 0 {
            None
        } else {
            self.evaluate(f, Some(s - prev))
        }
    }

    /// Applies the cutting rule at frame `f` with acceleration `a`.
    fn evaluate(&mut self, f: usize, a: Option<f64>) -> Option<Segment> {
        let sign = sign(a, self.cfg.dead_band);
        let crossing = sign != 0 && self.last_sign != 0 && sign != self.last_sign;
        if sign != 0 {
            self.last_sign = sign;
        }
        let len = f.saturating_sub(self.start);
        if len >= self.cfg.s_max || (crossing && len >= self.cfg.s_min) {
            let seg = Segment {
                start: self.start,
                end: f,
            };
            self.start = f;
            Some(seg)
        } else {
            None
        }
    }

    /// Releases the held segment once `s_min` frames after it exist: the
    /// tail rule can then no longer touch it.
    fn release_ready(&mut self) -> Option<Segment> {
        match self.held {
            Some(h) if self.frames >= h.end.saturating_add(self.cfg.s_min) => self.held.take(),
            _ => None,
        }
    }
}

fn sign(a: Option<f64>, dead_band: f64) -> i8 {
    match a {
        Some(a) if a > dead_band => 1,
        Some(a) if a < -dead_band => -1,
        _ => 0,
    }
}

/// Segments a whole track (see the [module docs](self) for the rule).
///
/// Runs [`IncrementalSegmenter`] over the track, so the result is identical
/// to streaming. Errors: [`Error::InvalidConfig`] for a bad `cfg`;
/// [`Error::NonFinite`] / [`Error::NotUnit`] for the first bad frame.
pub fn segment(track: &[DQuat], cfg: &SegmentConfig) -> Result<Vec<Segment>> {
    let mut seg = IncrementalSegmenter::new(*cfg)?;
    let mut out = Vec::with_capacity(track.len() / cfg.s_min.max(1) + 1);
    for &q in track {
        out.extend(seg.push(q)?);
    }
    out.extend(seg.finish());
    Ok(out)
}

/// Frames at which the smoothed angular acceleration changes sign, with no
/// length bounds: every `f` in `1..N-1` with a crossing as defined in the
/// [module docs](self). Only `cfg.smoothing` and `cfg.dead_band` are used.
///
/// Computed directly on the whole track (not by the streaming code), which
/// makes it a reference for tests and a measure of how often a joint's
/// motion would ask for a cut.
pub fn crossings(track: &[DQuat], cfg: &SegmentConfig) -> Result<Vec<usize>> {
    cfg.validate()?;
    for (i, &q) in track.iter().enumerate() {
        check_unit(q, i)?;
    }
    let w: Vec<f64> = track
        .windows(2)
        .map(|p| angular_speed(p[0], p[1]))
        .collect();
    let Some(last) = w.len().checked_sub(1) else {
        return Ok(Vec::new());
    };
    let r = cfg.smoothing;
    let kernel = binomial_kernel(r).unwrap_or_default();
    let s: Vec<f64> = (0..w.len())
        .map(|j| {
            let mut acc = 0.0;
            for (k, c) in kernel.iter().enumerate() {
                let idx = (j + k).saturating_sub(r).min(last);
                acc += c * w.get(idx).copied().unwrap_or(0.0);
            }
            acc
        })
        .collect();
    let mut out = Vec::new();
    let mut last_sign = 0i8;
    for (f, pair) in s.windows(2).enumerate() {
        let sg = sign(Some(pair[1] - pair[0]), cfg.dead_band);
        if sg != 0 {
            if last_sign != 0 && sg != last_sign {
                out.push(f + 1);
            }
            last_sign = sg;
        }
    }
    Ok(out)
}

/// Runs of `n` frames covering `0..len` (the last run may be shorter), as
/// used for the root translation, which the paper codes in 32-frame
/// segments. `len = 0` gives no segments; `n = 0` is
/// [`Error::InvalidArgument`].
pub fn fixed(len: usize, n: usize) -> Result<FixedRuns> {
    if n == 0 {
        return Err(Error::InvalidArgument("run length must be at least 1"));
    }
    Ok(FixedRuns { next: 0, len, n })
}

/// Iterator returned by [`fixed`].
#[derive(Debug, Clone)]
pub struct FixedRuns {
    next: usize,
    len: usize,
    n: usize,
}

impl Iterator for FixedRuns {
    type Item = Segment;

    fn next(&mut self) -> Option<Segment> {
        if self.next >= self.len {
            return None;
        }
        let start = self.next;
        let end = start.saturating_add(self.n).min(self.len);
        self.next = end;
        Some(Segment { start, end })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.len.saturating_sub(self.next).div_ceil(self.n.max(1));
        (left, Some(left))
    }
}

impl ExactSizeIterator for FixedRuns {}
