//! Context selection of context-coded coefficient channels (see the crate docs, "Context
//! channels"): the block geometry derived from the caller's classes, and the context of every
//! symbol computed from the values before it. Encoder and decoder share this code, so the
//! contexts agree by construction.

/// Largest number of classes of a context channel.
pub(crate) const MAX_CLASSES: u8 = 16;
/// Largest stride of a context channel.
pub(crate) const MAX_STRIDE: u8 = 16;
/// Most reference states of a context channel.
pub(crate) const MAX_REFS: u8 = 8;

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

/// Capacity of a [`GeometryCache`] (entries), and the longest block it keeps; codec-like
/// callers use a handful of block layouts, each far shorter than this.
const CACHE_ENTRIES: usize = 4;
const CACHE_MAX_LEN: usize = 1024;

/// Where a position sits in its block, in the form the coding loops consume: its
/// neighbours (all earlier positions of the block) and what of its class run the contexts
/// need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Pos {
    /// `prev`, `parent`, `parent_prev` and `parent_next` (see [`Positions`]); a neighbour
    /// that does not exist is the block length, a position read as zero.
    pub(crate) links: [usize; 4],
    /// `(class * 2 + run_end) * 4`, the significance context before the score.
    pub(crate) sig_base: u8,
    /// Offset in its step: the earlier signals of the step are the `step_off` positions
    /// just before this one.
    pub(crate) step_off: u8,
    pub(crate) has_parent: bool,
}

/// The positions of one block in increasing order, with their geometry.
///
/// Runs are maximal stretches of equal class. Within a run at `a..b` a position `i` has
/// offset `o = i - a`, signal `o % stride` and step `o / stride`. The parent of a position in
/// a run preceded by the run `ap..a` is the same signal at step
/// `floor(step * steps(ap..a) / steps(a..b))` of that run, where `steps(r) = ceil(len / stride)`,
/// if that position lies inside it.
///
/// Everything that depends only on the run or the step is computed once per run or step
/// (the parent step incrementally, without a division), so a position costs a few
/// additions.
#[derive(Debug, Clone)]
pub(crate) struct Positions<'c> {
    classes: &'c [u8],
    stride: usize,
    /// Next position.
    i: usize,
    /// Current run `start..end` and the start of the run before it.
    start: usize,
    end: usize,
    prev_start: Option<usize>,
    /// Step counts `P` of the previous run and `C` of the current one.
    steps_prev: u64,
    steps_cur: u64,
    /// `P / C` and `P % C`, and whether `step * P` cannot overflow in this run (then the
    /// parent step follows incrementally).
    quot: u64,
    rem: u64,
    exact: bool,
    /// Class part of the significance context: `class * 8`.
    class_base: u8,
    /// Signal and step of position `i` in its run.
    signal: usize,
    step: usize,
    /// Parent step `floor(step * P / C)` of the current step, and `step * P % C`.
    parent_step: u64,
    parent_rem: u64,
    /// Parent of signal 0 of the current step, before the bounds check.
    parent_base: Option<usize>,
    /// Lets tests take the dividing path that only blocks beyond memory need.
    #[cfg(test)]
    always_divide: bool,
}

impl<'c> Positions<'c> {
    pub(crate) fn new(classes: &'c [u8], stride: u8) -> Self {
        Self {
            classes,
            stride: usize::from(stride.max(1)),
            i: 0,
            start: 0,
            end: 0,
            prev_start: None,
            steps_prev: 0,
            steps_cur: 1,
            quot: 0,
            rem: 0,
            exact: true,
            class_base: 0,
            signal: 0,
            step: 0,
            parent_step: 0,
            parent_rem: 0,
            parent_base: None,
            #[cfg(test)]
            always_divide: false,
        }
    }

    /// Enters the run starting at `i`; out of line, as runs are far fewer than positions.
    #[inline(never)]
    fn start_run(&mut self, i: usize, class: u8) {
        if i > 0 {
            self.prev_start = Some(self.start);
        }
        self.start = i;
        let len = self
            .classes
            .get(i..)
            .map_or(0, |rest| rest.iter().take_while(|&&c| c == class).count());
        self.end = i + len.max(1);
        let s = self.stride;
        let (p, c) = (
            self.prev_start.map_or(0, |ap| (i - ap).div_ceil(s) as u64),
            (self.end - i).div_ceil(s).max(1) as u64,
        );
        (self.steps_prev, self.steps_cur) = (p, c);
        (self.quot, self.rem) = (p / c, p % c);
        // Steps stay below `C`, so `step * P` stays below `P * C`.
        self.exact = p.checked_mul(c).is_some();
        #[cfg(test)]
        {
            self.exact &= !self.always_divide;
        }
        // Classes are checked to be below 16 before any block is coded.
        self.class_base = class.wrapping_mul(8);
        self.signal = 0;
        self.step = 0;
        self.parent_step = 0;
        self.parent_rem = 0;
        self.set_parent_base();
    }

    /// Moves to the next step of the run.
    #[inline(always)]
    fn next_step(&mut self) {
        self.step += 1;
        if self.exact {
            self.parent_step += self.quot;
            self.parent_rem += self.rem;
            if self.parent_rem >= self.steps_cur {
                self.parent_rem -= self.steps_cur;
                self.parent_step += 1;
            }
        } else {
            // Saturation only guards the arithmetic of blocks far beyond memory.
            self.parent_step = (self.step as u64).saturating_mul(self.steps_prev) / self.steps_cur;
        }
        self.set_parent_base();
    }

    /// Parent position of signal 0 of the current step (unchecked against the run).
    #[inline(always)]
    fn set_parent_base(&mut self) {
        let (tp, s) = (self.parent_step, self.stride);
        self.parent_base = self
            .prev_start
            .and_then(|ap| usize::try_from(tp).ok()?.checked_mul(s)?.checked_add(ap));
    }
}

impl Iterator for Positions<'_> {
    type Item = Pos;

    #[inline(always)]
    fn next(&mut self) -> Option<Pos> {
        let i = self.i;
        let &class = self.classes.get(i)?;
        if i >= self.end {
            self.start_run(i, class);
        }
        let s = self.stride;
        let a = self.start;
        let ap = self.prev_start.unwrap_or(0);
        let parent = self
            .parent_base
            .and_then(|b| b.checked_add(self.signal))
            .filter(|&j| j < a);
        let run_end = i.saturating_add(s) >= self.end;
        let none = self.classes.len();
        let pos = Pos {
            links: [
                if self.step > 0 { i - s } else { none },
                parent.unwrap_or(none),
                parent
                    .and_then(|p| p.checked_sub(s))
                    .filter(|&p| p >= ap)
                    .unwrap_or(none),
                parent.map(|p| p + s).filter(|&p| p < a).unwrap_or(none),
            ],
            sig_base: self.class_base.wrapping_add(u8::from(run_end) * 4),
            // The signal is below the stride, at most 16.
            step_off: self.signal as u8,
            has_parent: parent.is_some(),
        };
        self.i = i + 1;
        self.signal += 1;
        if self.signal == s {
            self.signal = 0;
            self.next_step();
        }
        Some(pos)
    }
}

/// The geometry of one block layout.
#[derive(Debug, Clone)]
struct Geometry {
    stride: u8,
    classes: Vec<u8>,
    /// One per class once complete; shorter while (or if) recording stopped early.
    positions: Vec<Pos>,
}

/// What a [`GeometryCache`] knows of a block layout.
#[derive(Debug)]
pub(crate) enum Layout<'g> {
    /// The positions of every value.
    Known(&'g [Pos]),
    /// Not kept yet: walk the block with [`Positions`] and push every position here
    /// (empty, with room for the block), so that the next block of this layout finds it.
    Record(&'g mut Vec<Pos>),
    /// Too long to keep: walk it with [`Positions`].
    Walk,
}

/// The geometry of the last few block layouts (classes and stride) coded, so that blocks of
/// a repeated layout skip recomputing it.
#[derive(Debug, Clone, Default)]
pub(crate) struct GeometryCache {
    entries: Vec<Geometry>,
    /// Entry replaced next once the cache is full.
    next: usize,
}

impl GeometryCache {
    /// What is known of the layout of a block with these classes and stride. A layout seen
    /// for the first time is recorded while it is walked, which costs less than walking it
    /// twice; a recording cut short (a decoding error) is simply recorded again.
    pub(crate) fn lookup(&mut self, classes: &[u8], stride: u8) -> Layout<'_> {
        if classes.len() > CACHE_MAX_LEN {
            return Layout::Walk;
        }
        let found = self
            .entries
            .iter()
            .position(|g| g.stride == stride && g.classes == classes);
        let k = match found {
            Some(k) => k,
            None if self.entries.len() < CACHE_ENTRIES => {
                self.entries.push(Geometry {
                    stride,
                    classes: classes.to_vec(),
                    positions: Vec::with_capacity(classes.len()),
                });
                self.entries.len() - 1
            }
            None => {
                let k = self.next % CACHE_ENTRIES;
                self.next = k + 1;
                let Some(g) = self.entries.get_mut(k) else {
                    return Layout::Walk;
                };
                // Reuses the evicted entry's buffers.
                g.stride = stride;
                g.classes.clear();
                g.classes.extend_from_slice(classes);
                g.positions.clear();
                k
            }
        };
        match self.entries.get_mut(k) {
            Some(g) if g.positions.len() == classes.len() => Layout::Known(&g.positions),
            Some(g) => {
                g.positions.clear();
                g.positions.reserve(classes.len());
                Layout::Record(&mut g.positions)
            }
            None => Layout::Walk,
        }
    }
}

#[inline(always)]
fn value_at(block: &[i32], j: usize) -> i32 {
    block.get(j).copied().unwrap_or(0)
}

fn sign_state(v: i32) -> usize {
    match v.signum() {
        0 => 0,
        1 => 1,
        _ => 2,
    }
}

/// Counts over the earlier signals of the current step, kept while walking a block's
/// positions in order.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StepSums {
    nonzero: usize,
    magnitude: u64,
}

impl StepSums {
    /// Moves to position `p`: a new step starts with nothing before it.
    #[inline(always)]
    pub(crate) fn enter(&mut self, p: &Pos) {
        if p.step_off == 0 {
            *self = Self::default();
        }
    }

    /// Adds the value of the position just coded.
    #[inline(always)]
    pub(crate) fn add(&mut self, v: i32) {
        self.nonzero += usize::from(v != 0);
        // At most 15 magnitudes of at most 2^31.
        self.magnitude += u64::from(v.unsigned_abs());
    }
}

/// Significance context of position `p` of `block` (only its earlier positions are read),
/// with `sums` over the earlier signals of its step: `(class * 2 + run_end) * 4 + min(3,
/// score)` with the neighbourhood score `n_step + 2 nz(prev) + 2 nz(parent) +
/// nz(parent_prev) + nz(parent_next)`, where `n_step` counts the nonzero earlier signals of
/// the same step. Below 128.
#[inline(always)]
pub(crate) fn sig_context(block: &[i32], p: &Pos, sums: &StepSums) -> usize {
    let [prev, parent, parent_prev, parent_next] =
        p.links.map(|j| usize::from(value_at(block, j) != 0));
    let score = sums.nonzero + 2 * prev + 2 * parent + parent_prev + parent_next;
    usize::from(p.sig_base) + score.min(3)
}

/// Which positions of a block of at most 255 values (so every link, the
/// block length included, is below 256) are nonzero so far, for
/// [`sig_context`] without bounds checks.
#[derive(Debug, Clone)]
pub(crate) struct SigBits([u8; SIG_BITS]);

/// Positions [`SigBits`] holds: a block of 64 frames of 3 signals and one
/// past it.
const SIG_BITS: usize = 256;

impl SigBits {
    /// Flags for a block buffer of `len` values (the positions and one past
    /// them), if short enough.
    #[inline(always)]
    pub(crate) fn new(len: usize) -> Option<Self> {
        (len <= SIG_BITS).then_some(Self([0; SIG_BITS]))
    }

    /// Marks position `i` nonzero.
    #[inline(always)]
    pub(crate) fn set(&mut self, i: usize) {
        self.0[i & (SIG_BITS - 1)] = 1;
    }

    /// [`sig_context`] of `p`, for a block whose nonzero earlier positions
    /// are the flags set.
    #[inline(always)]
    pub(crate) fn context(&self, p: &Pos, sums: &StepSums) -> usize {
        // Links are below `SIG_BITS` here, so the mask changes nothing.
        let [prev, parent, parent_prev, parent_next] =
            p.links.map(|j| usize::from(self.0[j & (SIG_BITS - 1)]));
        let score = sums.nonzero + 2 * prev + 2 * parent + parent_prev + parent_next;
        usize::from(p.sig_base) + score.min(3)
    }
}

/// Magnitude and sign contexts of a nonzero position `p` of `block` (only its earlier
/// positions are read), with `sums` over the earlier signals of its step:
///
/// * magnitude: `has_parent * 4 + bucket(|prev| + |parent| + floor(sum_step / 2))` with the
///   bucket edges 2, 6, 16 and `sum_step` the sum of the earlier signals' magnitudes;
/// * sign: `3 * s(prev) + s(parent)` with `s` 0 for none or zero, 1 positive, 2 negative.
#[inline(always)]
pub(crate) fn value_contexts(block: &[i32], p: &Pos, sums: &StepSums) -> (usize, usize) {
    let [prev, parent, ..] = p.links.map(|j| value_at(block, j));
    let nbm =
        u64::from(prev.unsigned_abs()) + u64::from(parent.unsigned_abs()) + sums.magnitude / 2;
    let bucket = MAG_BUCKETS.iter().take_while(|&&e| nbm >= e).count();
    let mag = usize::from(p.has_parent) * 4 + bucket;
    let sign = 3 * sign_state(prev) + sign_state(parent);
    (mag, sign)
}

/// The straightforward per-position definition of the geometry and the contexts, which
/// the fast forms above must match exactly.
#[cfg(test)]
mod reference {
    use super::MAG_BUCKETS;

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
        let score =
            n_step + 2 * nz(g.prev) + 2 * nz(g.parent) + nz(g.parent_prev) + nz(g.parent_next);
        let sig = (usize::from(g.class) * 2 + usize::from(g.run_end)) * 4 + score.min(3);
        let sum_step: u64 = same.iter().map(|v| u64::from(v.unsigned_abs())).sum();
        let nbm = u64::from(prev.unsigned_abs()) + u64::from(parent.unsigned_abs()) + sum_step / 2;
        let bucket = MAG_BUCKETS.iter().take_while(|&&e| nbm >= e).count();
        let mag = usize::from(g.parent.is_some()) * 4 + bucket;
        let sign = 3 * sign_state(prev) + sign_state(parent);
        Contexts { sig, mag, sign }
    }
}

#[cfg(test)]
mod tests {
    use super::reference::{contexts, Geometry, Walker};
    use super::*;

    fn geometry(classes: &[u8], stride: u8) -> Vec<Geometry> {
        let mut w = Walker::new(classes, stride);
        (0..classes.len()).map(|i| w.at(i)).collect()
    }

    /// The reference geometry in the form of [`Pos`].
    fn as_pos(g: &Geometry, i: usize, n: usize) -> Pos {
        Pos {
            links: [g.prev, g.parent, g.parent_prev, g.parent_next].map(|j| j.unwrap_or(n)),
            sig_base: (g.class * 2 + u8::from(g.run_end)) * 4,
            step_off: (i - g.step) as u8,
            has_parent: g.parent.is_some(),
        }
    }

    struct XorShift(u64);

    impl XorShift {
        fn below(&mut self, n: u64) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0 % n.max(1)
        }
    }

    /// Classes of one of several shapes: random, runs of random lengths (often not a
    /// multiple of the stride), or growing runs of frames.
    fn random_classes(rng: &mut XorShift, n: usize, classes: u8, stride: u8) -> Vec<u8> {
        let shape = rng.below(3);
        let mut out = Vec::with_capacity(n);
        let mut len = 1 + rng.below(3) as usize;
        let mut c = 0u8;
        while out.len() < n {
            let run = match shape {
                0 => {
                    c = rng.below(u64::from(classes)) as u8;
                    1
                }
                1 => {
                    c = rng.below(u64::from(classes)) as u8;
                    1 + rng.below(3 * u64::from(stride) + 4) as usize
                }
                _ => {
                    let run = len * usize::from(stride);
                    len *= 2;
                    c = (c + 1).min(classes - 1);
                    run
                }
            };
            out.extend(std::iter::repeat(c).take(run.min(n - out.len())));
        }
        out
    }

    #[test]
    fn fast_geometry_and_contexts_match_the_reference() {
        let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
        let mut cache = GeometryCache::default();
        for _ in 0..3000 {
            let stride = 1 + rng.below(16) as u8;
            let classes = 1 + rng.below(16) as u8;
            let n = match rng.below(4) {
                0 => rng.below(8) as usize,
                // The codec's blocks: 32 and 64 frames of 3 signals.
                1 => [96, 192][rng.below(2) as usize],
                _ => rng.below(400) as usize,
            };
            let cls = random_classes(&mut rng, n, classes, stride);
            let values: Vec<i32> = (0..n)
                .map(|_| match rng.below(6) {
                    0 => [i32::MIN, i32::MAX, -20, 7, 1, -1][rng.below(6) as usize],
                    1 | 2 => rng.below(5) as i32 - 2,
                    _ => 0,
                })
                .collect();
            let reference = geometry(&cls, stride);
            let fast: Vec<Pos> = Positions::new(&cls, stride).collect();
            let mut dividing = Positions::new(&cls, stride);
            dividing.always_divide = true;
            assert_eq!(dividing.collect::<Vec<_>>(), fast);
            match cache.lookup(&cls, stride) {
                Layout::Known(known) => assert_eq!(known, fast),
                Layout::Record(rec) => rec.extend(Positions::new(&cls, stride)),
                Layout::Walk => panic!("{n} positions"),
            }
            assert!(matches!(cache.lookup(&cls, stride), Layout::Known(k) if k == fast));
            assert_eq!(fast.len(), n);
            let mut sums = StepSums::default();
            // The decoder's flags of the nonzero earlier values, for blocks short enough.
            let mut flags = SigBits::new(n + 1);
            for (i, (g, p)) in reference.iter().zip(&fast).enumerate() {
                assert_eq!(
                    as_pos(g, i, n),
                    *p,
                    "position {i} of {cls:?}, stride {stride}"
                );
                let c = contexts(&values[..i], g);
                sums.enter(p);
                // Only the earlier values may matter.
                let mut later = values.clone();
                later[i..].iter_mut().for_each(|v| *v = 99);
                assert_eq!(sig_context(&later, p, &sums), c.sig);
                if let Some(f) = &mut flags {
                    assert_eq!(f.context(p, &sums), c.sig, "position {i}, flags");
                    if values[i] != 0 {
                        f.set(i);
                    }
                }
                assert_eq!(value_contexts(&later, p, &sums), (c.mag, c.sign));
                sums.add(values[i]);
            }
        }
    }

    #[test]
    fn cache_keeps_recent_layouts_and_skips_long_blocks() {
        let mut cache = GeometryCache::default();
        let walk = |cls: &[u8], stride| Positions::new(cls, stride).collect::<Vec<_>>();
        let layouts: Vec<Vec<u8>> = (1..=6u8).map(|k| vec![0; usize::from(k) * 5]).collect();
        for (k, cls) in layouts.iter().enumerate() {
            match cache.lookup(cls, 3) {
                Layout::Record(rec) => {
                    assert!(rec.is_empty());
                    rec.extend(walk(cls, 3));
                }
                other => panic!("{other:?}"),
            }
            assert_eq!(cache.entries.len(), (k + 1).min(CACHE_ENTRIES));
            assert!(matches!(cache.lookup(cls, 3), Layout::Known(p) if p == walk(cls, 3)));
        }
        // The oldest layouts were evicted, the newest kept.
        assert!(matches!(cache.lookup(&layouts[0], 3), Layout::Record(_)));
        assert!(matches!(cache.lookup(&layouts[5], 3), Layout::Known(_)));
        // The same classes under another stride are another layout.
        assert!(matches!(cache.lookup(&layouts[5], 2), Layout::Record(_)));
        // An unfinished recording is recorded again.
        match cache.lookup(&layouts[5], 2) {
            Layout::Record(rec) => rec.extend(walk(&layouts[5], 2)),
            other => panic!("{other:?}"),
        }
        assert!(
            matches!(cache.lookup(&layouts[5], 2), Layout::Known(p) if p == walk(&layouts[5], 2))
        );
        assert!(matches!(
            cache.lookup(&vec![0; CACHE_MAX_LEN + 1], 3),
            Layout::Walk
        ));
        assert!(matches!(cache.lookup(&[], 3), Layout::Known([])));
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
