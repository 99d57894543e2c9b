//! The in-loop temporal filter of rotation tracks (`Settings::smoothing`).
//!
//! The decoder replaces every rotation frame that has both neighbours in a
//! filtered run by the `[1, 2, 1] / 4` average of the three frames (in R^4,
//! signs aligned to the middle one), projected onto the joint's DOFs; the
//! encoder checks its bound on exactly these frames, so the guarantee holds
//! on what the decoder outputs. It removes the frame-to-frame error that
//! reads as jitter, which the per-frame bound leaves free.
//!
//! Every segment says whether its frames are filtered. A run is a stretch
//! of filtered segments not cut apart: a seam is cut at an intra segment,
//! before and after an unfiltered segment, and everywhere in a stream (so a
//! packet's frames never wait for the next one). A frame at the end of a
//! run stays as decoded, so the encoder checks a segment's last frame as it
//! is, and again filtered when it codes the next segment.

use glam::DQuat;
use mocap_io::rotation::distance;

use crate::core::predict::Dofs;

/// The filtered frame `b` between its neighbours `a` and `c`.
pub(crate) fn smooth(a: DQuat, b: DQuat, c: DQuat, dofs: &Dofs) -> DQuat {
    // A still stretch (holds) stays as it is: part of the definition, so
    // encoder and decoder skip the same work.
    if a == b && b == c {
        return b;
    }
    dofs.project(average(a, b, c))
}

/// The `[1, 2, 1]` sum of three frames, signs aligned to the middle one:
/// what [`smooth`] projects.
#[inline]
fn average(a: DQuat, b: DQuat, c: DQuat) -> DQuat {
    let a = if a.dot(b) < 0.0 { -a } else { a };
    let c = if c.dot(b) < 0.0 { -c } else { c };
    // Component by component, in a fixed order: the same bits everywhere.
    DQuat::from_xyzw(
        (a.x + 2.0 * b.x) + c.x,
        (a.y + 2.0 * b.y) + c.y,
        (a.z + 2.0 * b.z) + c.z,
        (a.w + 2.0 * b.w) + c.w,
    )
}

/// What the filter means for one segment being coded.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SegFilter {
    /// The segment's frames are filtered.
    pub(crate) on: bool,
    /// The decoded frame before the segment, when the seam is open (the
    /// first frame is filtered with it).
    pub(crate) left: Option<DQuat>,
    /// The decoded frame two before and the original frame one before the
    /// segment, when the previous segment's last frame is filtered with this
    /// segment's first one.
    pub(crate) back: Option<(DQuat, DQuat)>,
}

impl SegFilter {
    /// Whether output frame `f` of a `len`-frame segment is within `bound`
    /// of `orig[f]`, given the decoded (blended, projected) frames `x(i)`;
    /// on the first frame also the previous segment's last output frame.
    #[inline(always)]
    pub(crate) fn frame_ok(
        &self,
        f: usize,
        len: usize,
        x: impl FnMut(usize) -> DQuat,
        orig: &[DQuat],
        dofs: &Dofs,
        bound: f64,
    ) -> bool {
        // NaN distances fail.
        self.frame_distance(f, len, x, orig, dofs) <= bound
    }

    /// The largest distance to `orig[f]` that [`frame_ok`](Self::frame_ok)
    /// compares with the bound on frame `f` (NaN propagates).
    #[inline(always)]
    pub(crate) fn frame_distance(
        &self,
        f: usize,
        len: usize,
        mut x: impl FnMut(usize) -> DQuat,
        orig: &[DQuat],
        dofs: &Dofs,
    ) -> f64 {
        let xf = x(f);
        let y = match (self.on && f + 1 < len, f, self.left) {
            (true, 0, Some(l)) => smooth(l, xf, x(1), dofs),
            (true, 0, None) | (false, _, _) => xf,
            (true, _, _) => {
                let (a, c) = (x(f - 1), x(f + 1));
                smooth(a, xf, c, dofs)
            }
        };
        let main = distance(y, orig[f]);
        let back = match (f, self.on, self.left, self.back) {
            (0, true, Some(l), Some((l2, o))) => distance(smooth(l2, l, xf, dofs), o),
            _ => 0.0,
        };
        if main.is_nan() || back.is_nan() {
            f64::NAN
        } else {
            main.max(back)
        }
    }

    /// Whether every output frame of decoded frames `x` is within `bound`.
    pub(crate) fn all_ok(&self, x: &[DQuat], orig: &[DQuat], dofs: &Dofs, bound: f64) -> bool {
        (0..x.len()).all(|f| self.frame_ok(f, x.len(), |i| x[i], orig, dofs, bound))
    }
}

/// Whether the seam before a segment is open (the filter runs across it):
/// the seam may be open at all (`seam`: not the first segment, not intra,
/// a filtered clip) and both segments are filtered.
pub(crate) fn seam_open(seam: bool, prev_on: bool, on: bool) -> bool {
    seam && prev_on && on
}

impl SegFilter {
    /// The filter of a segment coded filtered or not (`on`) after the
    /// track's previous segment `prev`, with decoded frames `prev2, prev`
    /// before it and original frame `orig_prev`; `seam` as for
    /// [`seam_open`].
    pub(crate) fn new(
        prev: Option<&FilterSpan>,
        on: bool,
        seam: bool,
        (last, last2): (DQuat, DQuat),
        orig_prev: DQuat,
    ) -> Self {
        let open = seam_open(seam, prev.is_some_and(|p| p.on), on);
        SegFilter {
            on,
            left: open.then_some(last),
            back: (open && prev.is_some_and(FilterSpan::open_end)).then_some((last2, orig_prev)),
        }
    }
}

/// A segment of a decoded track as the filter sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FilterSpan {
    /// Frames.
    pub(crate) len: usize,
    /// Filtered.
    pub(crate) on: bool,
    /// Its seam with the previous segment is open.
    pub(crate) left: bool,
}

impl FilterSpan {
    /// The span of a segment of `len` frames, filtered or not (`on`), after
    /// the track's previous segment `prev`; `seam` as for [`seam_open`].
    pub(crate) fn after(prev: Option<&FilterSpan>, len: usize, on: bool, seam: bool) -> Self {
        FilterSpan {
            len,
            on,
            left: seam_open(seam, prev.is_some_and(|p| p.on), on),
        }
    }

    /// Its last frame has its left neighbour in its run (it is filtered
    /// when the next seam is open).
    fn open_end(&self) -> bool {
        self.on && (self.len >= 2 || self.left)
    }
}

/// Applies the filter to a decoded track in place (`spans` cover it in
/// order).
pub(crate) fn filter_track(track: &mut [DQuat], spans: &[FilterSpan], dofs: &Dofs) {
    // Every frame is filtered from the unfiltered ones around it: the one
    // before is kept aside before it is overwritten, the one after is not
    // written yet (no copy of the track). The sums are formed first and
    // projected run by run, several frames at once.
    let mut start = 0;
    let mut run: Option<usize> = None;
    let mut before: Option<DQuat> = None;
    for (k, s) in spans.iter().enumerate() {
        let right_open = spans.get(k + 1).is_some_and(|n| n.left);
        let end = (start + s.len).min(track.len());
        for t in start..end {
            let has_left = t > start || s.left;
            let has_right = t + 1 < end || right_open;
            let (a, b) = (before, track[t]);
            let c = track.get(t + 1).copied();
            match (s.on && has_left && has_right, a, c) {
                // A still stretch stays as it is (see `smooth`).
                (true, Some(a), Some(c)) if !(a == b && b == c) => {
                    track[t] = average(a, b, c);
                    run.get_or_insert(t);
                }
                _ => {
                    if let Some(r) = run.take() {
                        dofs.project_slice(&mut track[r..t]);
                    }
                }
            }
            before = Some(b);
        }
        start = end;
    }
    if let Some(r) = run {
        dofs.project_slice(&mut track[r..start]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mocap_io::model::{Axis, Convention};
    use mocap_io::rotation::axis_quat;

    fn span(len: usize, on: bool, left: bool) -> FilterSpan {
        FilterSpan { len, on, left }
    }

    fn track(n: usize) -> Vec<DQuat> {
        (0..n)
            .map(|i| axis_quat(Axis::X, 0.1 * i as f64 + 0.05 * (i % 3) as f64))
            .collect()
    }

    #[test]
    fn the_track_filter_follows_the_runs() {
        let dofs = Dofs::new(vec![Axis::X], Convention::Acclaim);
        let raw = track(12);
        // Segments of 4: filtered, filtered with the seam open, unfiltered.
        let spans = [
            span(4, true, false),
            span(4, true, true),
            span(4, false, false),
        ];
        let mut t = raw.clone();
        filter_track(&mut t, &spans, &dofs);
        let s = |i: usize| smooth(raw[i - 1], raw[i], raw[i + 1], &dofs);
        assert_eq!(t[0], raw[0], "a track's first frame has no left neighbour");
        for (i, q) in t.iter().enumerate().take(7).skip(1) {
            assert_eq!(*q, s(i), "frame {i}: inside the run, across the open seam");
        }
        assert_eq!(t[7], raw[7], "the run ends before the unfiltered segment");
        assert_eq!(&t[8..], &raw[8..]);
        assert!(distance(t[2], raw[2]) > 0.0);
    }

    #[test]
    fn the_encoder_check_sees_the_decoder_output() {
        // The frames SegFilter judges are the frames filter_track writes,
        // the previous segment's last one included.
        let dofs = Dofs::new(vec![Axis::X], Convention::Acclaim);
        let raw = track(8);
        let spans = [span(4, true, false), span(4, true, true)];
        let mut out = raw.clone();
        filter_track(&mut out, &spans, &dofs);
        let first = SegFilter::new(
            None,
            true,
            false,
            (DQuat::IDENTITY, DQuat::IDENTITY),
            DQuat::IDENTITY,
        );
        assert_eq!((first.left, first.back), (None, None));
        // The decoder's spans are the encoder's.
        assert_eq!(FilterSpan::after(None, 4, true, false).left, spans[0].left);
        assert_eq!(
            FilterSpan::after(Some(&spans[0]), 4, true, true).left,
            spans[1].left
        );
        let second = SegFilter::new(Some(&spans[0]), true, true, (raw[3], raw[2]), out[3]);
        assert_eq!(second.left, Some(raw[3]));
        assert_eq!(second.back, Some((raw[2], out[3])));
        let seg = &raw[4..];
        for f in 0..4 {
            assert!(
                second.frame_ok(f, 4, |i| seg[i], &out[4..], &dofs, 0.0),
                "frame {f}"
            );
        }
        // Against frames 1e-3 away, no frame passes at 1e-4.
        let far: Vec<DQuat> = out[4..]
            .iter()
            .map(|q| *q * axis_quat(Axis::X, 2e-3))
            .collect();
        assert!((0..4).all(|f| !second.frame_ok(f, 4, |i| seg[i], &far, &dofs, 1e-4)));
        // A seam after an unfiltered segment stays cut.
        let cut = span(4, false, false);
        let s = SegFilter::new(Some(&cut), true, true, (raw[3], raw[2]), raw[3]);
        assert_eq!((s.left, s.back), (None, None));
    }
}
