//! Cross-joint coefficient contexts (see
//! [`Settings::joint_contexts`](crate::Settings::joint_contexts)): whether a
//! joint's reference joints, its parent and its mirror, are nonzero at the
//! same position of the same segment, and whether the joint itself was in
//! one of its two segments before, predicts whether it is. Both sides keep
//! the nonzero positions of every segment as they code them, in joint
//! order, so a reference is always coded first.

use mocap_io::Skeleton;

/// Reference states of a position: bit 0 the parent's coefficient nonzero,
/// bit 1 the mirror's, bit 2 the joint's own in one of its two segments
/// before.
pub(crate) const REF_STATES: u8 = 8;

/// Reference states of a stream packet's positions: parent and mirror
/// only (a packet holds one segment of each of its joints).
pub(crate) const PACKET_REF_STATES: u8 = 4;

/// The reference joints of every joint and the nonzero positions of the
/// rotation segments coded so far.
#[derive(Debug, Clone)]
pub(crate) struct JointRefs {
    /// Per joint: parent and mirror, each coded before the joint.
    refs: Vec<[Option<usize>; 2]>,
    /// Per joint, per rotation segment: its range in `words` (empty for a
    /// segment without coefficients).
    segments: Vec<Vec<std::ops::Range<usize>>>,
    /// Nonzero flags of the kept segments' positions, 64 to a word.
    words: Vec<u64>,
}

impl JointRefs {
    /// The references of `skel`'s joints; `rotates(j)` says whether joint
    /// `j` has rotation DOFs (only those have coefficients).
    pub(crate) fn new(skel: &Skeleton, rotates: impl Fn(usize) -> bool) -> Self {
        let n = skel.joints.len();
        let mut refs = vec![[None, None]; n];
        for (j, joint) in skel.joints.iter().enumerate() {
            if !rotates(j) {
                continue;
            }
            // The nearest ancestor with rotation DOFs; the walk is bounded,
            // whatever the parent links say.
            let mut p = joint.parent;
            for _ in 0..n {
                match p {
                    Some(k) if k < n && !rotates(k) => p = skel.joints[k].parent,
                    _ => break,
                }
            }
            let parent = p.filter(|&k| k < j && rotates(k));
            let mirror = crate::skeleton::mirrored(&joint.name).and_then(|m| {
                skel.joints[..j]
                    .iter()
                    .position(|k| k.name == m)
                    .filter(|&k| rotates(k))
            });
            refs[j] = [parent, mirror];
        }
        JointRefs {
            refs,
            segments: vec![Vec::new(); n],
            words: Vec::new(),
        }
    }

    /// These references with those outside `joints` dropped (a stream
    /// packet's joint group holds only its own), and nothing kept.
    pub(crate) fn within(&self, joints: std::ops::Range<usize>) -> Self {
        let refs = self
            .refs
            .iter()
            .map(|r| r.map(|x| x.filter(|k| joints.contains(k))))
            .collect();
        JointRefs {
            refs,
            segments: vec![Vec::new(); self.segments.len()],
            words: Vec::new(),
        }
    }

    /// The (parent, mirror) references of joint `j`.
    #[cfg(test)]
    pub(crate) fn of(&self, j: usize) -> [Option<usize>; 2] {
        self.refs.get(j).copied().unwrap_or([None, None])
    }

    /// The nonzero flags of rotation segment `segment` of joint `j` (empty
    /// where nothing was kept).
    fn flags(&self, j: Option<usize>, segment: Option<usize>) -> &[u64] {
        j.zip(segment)
            .and_then(|(j, s)| self.segments.get(j)?.get(s).cloned())
            .and_then(|r| self.words.get(r))
            .unwrap_or(&[])
    }

    /// Writes to `out` the reference states of the `n` positions of
    /// rotation segment `segment` of joint `j`.
    pub(crate) fn states(&self, j: usize, segment: usize, n: usize, out: &mut Vec<u8>) {
        let [parent, mirror] = self.refs.get(j).copied().unwrap_or([None, None]);
        let parent = self.flags(parent, Some(segment));
        let mirror = self.flags(mirror, Some(segment));
        // The joint's own two segments before: what is coded at a position
        // tends to be coded there again.
        let own = [
            self.flags(Some(j), segment.checked_sub(1)),
            self.flags(Some(j), segment.checked_sub(2)),
        ];
        out.clear();
        let word = |f: &[u64], w: usize| f.get(w).copied().unwrap_or(0);
        for w in 0..n.div_ceil(64) {
            let bits = (n - 64 * w).min(64);
            let (p, m) = (word(parent, w), word(mirror, w));
            let o = word(own[0], w) | word(own[1], w);
            if p | m | o == 0 {
                // Most words of most blocks: no reference nonzero.
                out.resize(out.len() + bits, 0);
                continue;
            }
            // Eight states at a time: each flag byte spread to one bit of
            // eight bytes.
            for k in 0..bits.div_ceil(8) {
                let byte = |x: u64| SPREAD[((x >> (8 * k)) & 0xFF) as usize];
                let eight = byte(p) | (byte(m) << 1) | (byte(o) << 2);
                let take = (bits - 8 * k).min(8);
                out.extend_from_slice(&eight.to_le_bytes()[..take]);
            }
        }
    }

    /// The encoder's side of both: writes to `out` the states of the
    /// positions of `q`, rotation segment `segment` of joint `j`, then keeps
    /// `q`.
    pub(crate) fn code(&mut self, j: usize, segment: usize, q: &[i32], out: &mut Vec<u8>) {
        self.states(j, segment, q.len(), out);
        self.keep(j, segment, q);
    }

    /// Records the coefficients `q` of rotation segment `segment` of joint
    /// `j` (segments without coefficients need no call; only joints with
    /// rotation DOFs have any).
    pub(crate) fn keep(&mut self, j: usize, segment: usize, q: &[i32]) {
        let Some(segs) = self.segments.get_mut(j) else {
            return;
        };
        let start = self.words.len();
        // Most positions past the last nonzero are zero: only those before
        // it are looked at.
        let used = q.iter().rposition(|v| *v != 0).map_or(0, |i| i + 1);
        self.words.extend(q[..used].chunks(64).map(|c| {
            c.iter()
                .enumerate()
                .fold(0u64, |w, (b, v)| w | (u64::from(*v != 0) << b))
        }));
        if segs.len() <= segment {
            segs.resize(segment + 1, 0..0);
        }
        segs[segment] = start..self.words.len();
    }
}

/// Byte `b` of `SPREAD[x]` is bit `b` of `x`.
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut x = 0;
    while x < 256 {
        let mut b = 0;
        while b < 8 {
            t[x] |= (((x >> b) & 1) as u64) << (8 * b);
            b += 1;
        }
        x += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmu_joints_take_their_parent_and_the_other_side() {
        let clip = crate::test_clip();
        let skel = &clip.skeleton;
        let rotates = |j: usize| skel.joints[j].rotation_dofs() > 0;
        let refs = JointRefs::new(skel, rotates);
        let index = |name: &str| skel.joints.iter().position(|j| j.name == name).unwrap();
        // lhipjoint has no DOFs: lfemur's parent reference is the root.
        assert_eq!(refs.of(index("lfemur")), [Some(index("root")), None]);
        assert_eq!(
            refs.of(index("rtibia")),
            [Some(index("rfemur")), Some(index("ltibia"))]
        );
        assert_eq!(refs.of(index("root")), [None, None]);
        // Every reference is coded first.
        for j in 0..skel.joints.len() {
            for r in refs.of(j).into_iter().flatten() {
                assert!(r < j);
            }
        }
        let mut refs = refs;
        let (tibia, femur, ltibia) = (index("rtibia"), index("rfemur"), index("ltibia"));
        refs.keep(femur, 1, &[0, 3, 0, -1]);
        refs.keep(ltibia, 1, &[2, 3, 0, 0]);
        let mut out = Vec::new();
        refs.states(tibia, 1, 5, &mut out);
        assert_eq!(out, [2, 3, 0, 1, 0]);
        // Another segment: nothing kept there.
        refs.states(tibia, 0, 3, &mut out);
        assert_eq!(out, [0, 0, 0]);
        // The joint's own segments one and two before.
        refs.keep(tibia, 0, &[0, 0, 5]);
        refs.keep(tibia, 1, &[1, 0, 0]);
        refs.states(tibia, 2, 4, &mut out);
        assert_eq!(out, [4, 0, 4, 0]);
        refs.states(tibia, 3, 4, &mut out);
        assert_eq!(out, [4, 0, 0, 0]);
        refs.states(tibia, 4, 4, &mut out);
        assert_eq!(out, [0, 0, 0, 0]);
        // A packet of the right leg alone keeps the parent, not the mirror.
        let leg = refs.within(index("rhipjoint")..index("rtoes") + 1);
        assert_eq!(leg.of(tibia), [Some(femur), None]);
        assert_eq!(leg.of(index("rfemur")), [None, None]);
    }
}
