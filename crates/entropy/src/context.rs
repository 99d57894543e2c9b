//! Context selection of context-coded coefficient channels (see the crate docs, "Context
//! channels"): the block geometry derived from the caller's classes, and the context of every
//! symbol computed from the values before it. Encoder and decoder share this code, so the
//! contexts agree by construction.

/// Largest number of classes of a context channel.
pub(crate) const MAX_CLASSES: u8 = 16;
/// Largest stride of a context channel.
pub(crate) const MAX_STRIDE: u8 = 16;

/// Significance contexts per class: end-of-run flag times neighbourhood score `0..4`.
pub(crate) const SIG_PER_CLASS: usize = 8;
/// Magnitude contexts: has-parent flag times neighbourhood magnitude bucket `0..4`.
pub(crate) const MAG_CONTEXTS: usize = 8;
/// Binary "magnitude above `k + 1`" flags (`k = 0, 1`) coded before the magnitude token; each
/// has its own [`MAG_CONTEXTS`] contexts.
pub(crate) const GT_FLAGS: usize = 2;
/// Sign contexts: sign of the previous step times sign of the parent (none / + / -).
pub(crate) const SIGN_CONTEXTS: usize = 9;

/// Lower bounds of the neighbourhood magnitude buckets `1..4` (bucket 0 is below 2).
const MAG_BUCKETS: [u64; 3] = [2, 6, 16];

/// Where a position sits in its block: its class run, the run before it, and its neighbours
/// (all earlier positions of the block).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Geometry {
    pub(crate) class: u8,
    /// True on the last step of the run (no position of this signal follows in the run).
    pub(crate) run_end: bool,
    /// First position of the current step (earlier signals of the step lie in `step..i`).
    pub(crate) step: usize,
    /// Same signal, previous step of the run.
    pub(crate) prev: Option<usize>,
    /// Same signal in the previous run, at the proportional step.
    pub(crate) parent: Option<usize>,
    /// The parent's previous and next steps, where they lie in the previous run.
    pub(crate) parent_prev: Option<usize>,
    pub(crate) parent_next: Option<usize>,
}

/// Walks the positions of one block in increasing order and reports their geometry.
///
/// Runs are maximal stretches of equal class. Within a run at `a..b` a position `i` has
/// offset `o = i - a`, signal `o % stride` and step `o / stride`. The parent of a position in
/// a run preceded by the run `ap..a` is the same signal at step
/// `floor(step * steps(ap..a) / steps(a..b))` of that run, where `steps(r) = ceil(len / stride)`,
/// if that position lies inside it.
#[derive(Debug)]
pub(crate) struct Walker<'c> {
    classes: &'c [u8],
    stride: usize,
    /// Current run `start..end` and the start of the run before it.
    start: usize,
    end: usize,
    prev_start: Option<usize>,
}

impl<'c> Walker<'c> {
    pub(crate) fn new(classes: &'c [u8], stride: u8) -> Self {
        Self {
            classes,
            stride: usize::from(stride.max(1)),
            start: 0,
            end: 0,
            prev_start: None,
        }
    }

    /// Geometry of position `i`; call with `i = 0, 1, 2, ...` in order.
    pub(crate) fn at(&mut self, i: usize) -> Geometry {
        let class = self.classes.get(i).copied().unwrap_or(0);
        if i >= self.end {
            if i > 0 {
                self.prev_start = Some(self.start);
            }
            self.start = i;
            let len = self
                .classes
                .get(i..)
                .map_or(0, |rest| rest.iter().take_while(|&&c| c == class).count());
            self.end = i + len.max(1);
        }
        let s = self.stride;
        let a = self.start;
        let o = i - a;
        let parent = self.prev_start.and_then(|ap| {
            let steps_prev = (a - ap).div_ceil(s) as u64;
            let steps_cur = (self.end - a).div_ceil(s).max(1) as u64;
            // Both factors are below 2^32 for any block that fits in memory; saturation only
            // guards the arithmetic.
            let tp = ((o / s) as u64).saturating_mul(steps_prev) / steps_cur;
            let j = usize::try_from(tp)
                .ok()?
                .checked_mul(s)?
                .checked_add(o % s)?
                .checked_add(ap)?;
            (j < a).then_some(j)
        });
        let ap = self.prev_start.unwrap_or(0);
        Geometry {
            class,
            run_end: i + s >= self.end,
            step: i - o % s,
            prev: (o >= s).then(|| i - s),
            parent,
            parent_prev: parent.and_then(|p| p.checked_sub(s)).filter(|&p| p >= ap),
            parent_next: parent.map(|p| p + s).filter(|&p| p < a),
        }
    }
}

/// Contexts of one position, computed from the values before it in its block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Contexts {
    pub(crate) sig: usize,
    pub(crate) mag: usize,
    pub(crate) sign: usize,
}

fn sign_state(v: i32) -> usize {
    match v.signum() {
        0 => 0,
        1 => 1,
        _ => 2,
    }
}

/// Contexts of position `before.len()` of a block whose earlier values are `before`.
///
/// * significance: `(class * 2 + run_end) * 4 + min(3, score)` with the neighbourhood
///   score `n_step + 2 nz(prev) + 2 nz(parent) + nz(parent_prev) + nz(parent_next)`, where
///   `n_step` counts the nonzero earlier signals of the same step;
/// * magnitude: `has_parent * 4 + bucket(|prev| + |parent| + floor(sum_step / 2))` with the
///   bucket edges 2, 6, 16 and `sum_step` the sum of the earlier signals' magnitudes;
/// * sign: `3 * s(prev) + s(parent)` with `s` 0 for none or zero, 1 positive, 2 negative.
pub(crate) fn contexts(before: &[i32], g: &Geometry) -> Contexts {
    let value = |j: Option<usize>| j.and_then(|j| before.get(j)).copied().unwrap_or(0);
    let nz = |j: Option<usize>| usize::from(value(j) != 0);
    let prev = value(g.prev);
    let parent = value(g.parent);
    let same = before.get(g.step..).unwrap_or(&[]);
    let n_step = same.iter().filter(|&&v| v != 0).count();
    let score = n_step + 2 * nz(g.prev) + 2 * nz(g.parent) + nz(g.parent_prev) + nz(g.parent_next);
    let sig = (usize::from(g.class) * 2 + usize::from(g.run_end)) * 4 + score.min(3);
    let sum_step: u64 = same.iter().map(|v| u64::from(v.unsigned_abs())).sum();
    let nbm = u64::from(prev.unsigned_abs()) + u64::from(parent.unsigned_abs()) + sum_step / 2;
    let bucket = MAG_BUCKETS.iter().take_while(|&&e| nbm >= e).count();
    let mag = usize::from(g.parent.is_some()) * 4 + bucket;
    let sign = 3 * sign_state(prev) + sign_state(parent);
    Contexts { sig, mag, sign }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry(classes: &[u8], stride: u8) -> Vec<Geometry> {
        let mut w = Walker::new(classes, stride);
        (0..classes.len()).map(|i| w.at(i)).collect()
    }

    #[test]
    fn dyadic_layout_links_parents() {
        // Frames [approx 2 | d4 2 | d3 4] of 3 interleaved signals.
        let classes: Vec<u8> = [0u8, 0, 1, 1, 2, 2, 2, 2]
            .iter()
            .flat_map(|&c| [c; 3])
            .collect();
        let g = geometry(&classes, 3);
        // Approximation: no parent; previous step within the run only.
        assert_eq!(g[0].parent, None);
        assert_eq!(g[0].prev, None);
        assert_eq!(g[4].prev, Some(1));
        assert!(!g[2].run_end && g[3].run_end && g[5].run_end);
        // d4 frame 1, signal 2 -> approx frame 1, signal 2 (equal sizes).
        assert_eq!(g[11].parent, Some(5));
        assert_eq!(g[11].step, 9);
        // d3 frames 0..4 -> d4 frames 0, 0, 1, 1.
        let parents: Vec<Option<usize>> = (12..24).map(|i| g[i].parent).collect();
        assert_eq!(
            parents,
            [6, 7, 8, 6, 7, 8, 9, 10, 11, 9, 10, 11].map(Some).to_vec()
        );
        assert!(g[21].run_end && !g[20].run_end);
    }

    #[test]
    fn contexts_follow_the_formulas() {
        let classes = [0u8, 0, 0, 0, 1, 1];
        let g = geometry(&classes, 2);
        // Position 3: signal 1 of step 1; earlier in step: position 2; prev: position 1.
        let c = contexts(&[5, 0, -3], &g[3]);
        // Class 0, run end, score 1; magnitude 3 / 2 = 1 is bucket 0; no parent.
        assert_eq!(c.sig, 4 + 1);
        assert_eq!(c.mag, 0);
        assert_eq!(c.sign, 0);
        // Position 4: run 1, parent = position 0 (value 5), its next step position 2 is
        // nonzero too, no prev: score 2 + 1.
        let c = contexts(&[5, 0, -3, 7], &g[4]);
        assert_eq!(
            (g[4].parent, g[4].parent_prev, g[4].parent_next),
            (Some(0), None, Some(2))
        );
        assert_eq!(c.sig, 3 * 4 + 3);
        assert_eq!(c.mag, 4 + 1);
        assert_eq!(c.sign, 1);
        // Position 5: parent = position 1 (zero), parent's next step 3 nonzero, earlier
        // signal 4 nonzero: score 1 + 1.
        let c = contexts(&[5, 0, -3, 7, -2], &g[5]);
        assert_eq!(g[5].parent_next, Some(3));
        assert_eq!(c.sig, 3 * 4 + 2);
        assert_eq!(c.mag, 4);
        assert_eq!(c.sign, 0);
    }
}
