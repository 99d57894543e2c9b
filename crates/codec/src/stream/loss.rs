//! What a stream decoder does about lost packets: marking (period, group)
//! slots lost, concealing them once the next packet of the group (or the
//! end) is known, bounding an outage, and releasing finished periods.

use std::collections::VecDeque;
use std::ops::Range;

use glam::{DQuat, DVec3, DVec4};

use crate::error::Result;
use crate::Limits;

use super::decoder::{Active, Event, GroupState, JointStatus, PeriodBuf};

/// Adds empty period buffers up to period `p`.
pub(super) fn ensure_period(a: &mut Active<'_>, p: usize) -> Result<()> {
    let n = a.skeleton.joints.len();
    // Callers bound `p` to a few periods past the pending ones (see
    // `max_gap_periods`), so a forged frame number cannot allocate much.
    while a.base + a.pending.len() <= p {
        let period = a.base + a.pending.len();
        a.pending.push_back(PeriodBuf {
            period,
            frames: None,
            groups: vec![GroupState::Waiting; a.groups.len()],
            rot: vec![Vec::new(); n],
            trans: vec![Vec::new(); n],
            status: vec![JointStatus::Decoded; n],
            head: vec![(0, JointStatus::Decoded); n],
        });
    }
    Ok(())
}

/// Periods a lost group may hold back before it is concealed by holding.
const MAX_PENDING_PERIODS: usize = 4;

/// Joint-frames a decoder conceals at most in one outage (about 1 MB of
/// rotations): bounds the state a single forged packet can cause, whatever
/// the skeleton size.
const MAX_CONCEALED_JOINT_FRAMES: usize = 32_768;

/// Longest run of missing periods concealed frame by frame; after a longer
/// outage the decoder resumes at the new period (frame indices jump).
pub(super) fn max_gap_periods(limits: &Limits, s_m: usize, groups: &[Range<usize>]) -> usize {
    let joints: usize = groups.iter().map(|g| g.len()).sum::<usize>().max(1);
    let frames = limits
        .max_gap_frames
        .min(MAX_CONCEALED_JOINT_FRAMES / joints);
    (frames / s_m.max(1)).max(1)
}

/// Marks every (period, group) from the expected one through `last` as lost.
pub(super) fn mark_lost_through(
    a: &mut Active<'_>,
    last: (usize, usize),
    events: &mut VecDeque<Event>,
) -> Result<()> {
    if last < a.next {
        return Ok(());
    }
    // A long outage: conceal by holding without keeping every period.
    ensure_period(a, last.0)?;
    let groups = a.groups.len();
    let mut cur = a.next;
    while cur <= last {
        let (p, g) = cur;
        if let Some(pb) = a.pending.get_mut(p - a.base) {
            if pb.groups[g] == GroupState::Waiting {
                pb.groups[g] = GroupState::Lost;
                let s_m = a.header.s_m;
                let frames = pb.frames.unwrap_or(s_m);
                events.push_back(Event::Lost {
                    frames: p * s_m..p * s_m + frames,
                    joints: a.groups[g].clone(),
                });
            }
        }
        cur = if g + 1 < groups {
            (p, g + 1)
        } else {
            (p + 1, 0)
        };
    }
    a.next = cur;
    // Lost groups far behind the newest period are concealed by holding now
    // so frames keep flowing.
    let newest = a.base + a.pending.len();
    for g in 0..groups {
        let oldest_lost = a
            .pending
            .iter()
            .find(|pb| pb.groups[g] == GroupState::Lost)
            .map(|pb| pb.period);
        if let Some(q) = oldest_lost {
            if newest - q > MAX_PENDING_PERIODS {
                conceal_group(a, g, None)?;
            }
        }
    }
    Ok(())
}

/// Frames of each joint's track the decoder keeps for concealment (the
/// last two are also the prediction state).
pub(super) const HISTORY: usize = TANGENT_SPAN + 1;

/// Keeps in `keep` its last [`HISTORY`] items followed by `new`.
pub(super) fn keep_history<T: Copy>(keep: &mut Vec<T>, new: &[T]) {
    keep.extend_from_slice(&new[new.len().saturating_sub(HISTORY)..]);
    let n = keep.len();
    if n > HISTORY {
        keep.drain(..n - HISTORY);
    }
}

/// Frames over which a velocity is estimated at either side of a gap: long
/// enough to average out the quantization noise of single frames (a
/// one-frame difference of two frames each within `t_L` is mostly noise),
/// short enough to follow the motion.
const TANGENT_SPAN: usize = 4;

/// Per frame, the factor by which an extrapolated velocity decays when
/// nothing after the gap is known: the motion coasts to a hold instead of
/// running away (the total drift is at most `DAMPING / (1 - DAMPING)` =
/// 4 frames of the last velocity).
const DAMPING: f64 = 0.8;

/// A value concealment can interpolate: quaternions as 4-vectors (kept in
/// one hemisphere, normalized after), translations as 3-vectors.
trait Track: Copy + PartialEq {
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn scale(self, k: f64) -> Self;
    /// `self`, or its equivalent nearest `to` (the other sign of a
    /// quaternion).
    fn near(self, to: Self) -> Self;
    fn finish(self) -> Self;
}

impl Track for DQuat {
    fn add(self, o: Self) -> Self {
        DQuat::from_vec4(DVec4::from(self) + DVec4::from(o))
    }
    fn sub(self, o: Self) -> Self {
        DQuat::from_vec4(DVec4::from(self) - DVec4::from(o))
    }
    fn scale(self, k: f64) -> Self {
        DQuat::from_vec4(DVec4::from(self) * k)
    }
    fn near(self, to: Self) -> Self {
        if self.dot(to) < 0.0 {
            -self
        } else {
            self
        }
    }
    fn finish(self) -> Self {
        let l = DVec4::from(self).length();
        if l > 1e-9 && l.is_finite() {
            self.scale(1.0 / l)
        } else {
            DQuat::IDENTITY
        }
    }
}

impl Track for DVec3 {
    fn add(self, o: Self) -> Self {
        self + o
    }
    fn sub(self, o: Self) -> Self {
        self - o
    }
    fn scale(self, k: f64) -> Self {
        self * k
    }
    fn near(self, _: Self) -> Self {
        self
    }
    fn finish(self) -> Self {
        self
    }
}

/// The value at the end of `h` (newest last) and its velocity per frame,
/// pointing away from the end (`forward`: towards later frames).
fn end_tangent<T: Track>(h: &[T], forward: bool) -> Option<(T, T)> {
    let n = h.len();
    let at = |i: usize| if forward { h[n - 1 - i] } else { h[i] };
    if n == 0 {
        return None;
    }
    let p0 = at(0);
    let k = TANGENT_SPAN.min(n - 1);
    if k == 0 {
        return Some((p0, p0.scale(0.0)));
    }
    let pk = at(k).near(p0);
    Some((p0, p0.sub(pk).scale(1.0 / k as f64)))
}

/// Fills `out` with `frames` values continuing the track `before` (newest
/// last) into the track `after` (its first value is the frame right after
/// the gap): a cubic Hermite curve matching value and velocity at both
/// ends, so the concealed frames leave and join the decoded motion without
/// a step. With one side unknown, the known side's motion is extrapolated
/// with a damped velocity (coasting to a hold); with neither, `zero` is
/// held.
fn conceal_track<T: Track>(before: &[T], after: &[T], frames: usize, zero: T, out: &mut Vec<T>) {
    out.clear();
    let a = end_tangent(before, true);
    let b = end_tangent(after, false).map(|(p, v)| match a {
        // Both ends in one hemisphere: the value and its velocity flip
        // together.
        Some((p0, _)) if p.near(p0) != p => (p.scale(-1.0), v.scale(-1.0)),
        _ => (p, v),
    });
    match (a, b) {
        (Some((p0, m0)), Some((p1, m1))) => {
            // The tangent at the far end points backwards in time.
            let m1 = m1.scale(-1.0);
            let t = (frames + 1) as f64;
            for f in 1..=frames {
                let s = f as f64 / t;
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = 3.0 * s2 - 2.0 * s3;
                let h11 = s3 - s2;
                let v = p0
                    .scale(h00)
                    .add(m0.scale(h10 * t))
                    .add(p1.scale(h01))
                    .add(m1.scale(h11 * t));
                out.push(v.finish());
            }
        }
        (Some((p, v)), None) => {
            let (mut x, mut step) = (p, v);
            for _ in 0..frames {
                step = step.scale(DAMPING);
                x = x.add(step);
                out.push(x.finish());
            }
        }
        (None, Some((p, v))) => {
            // Backwards from the first frame after the gap.
            let (mut x, mut step) = (p, v);
            for _ in 0..frames {
                step = step.scale(DAMPING);
                x = x.add(step);
                out.push(x.finish());
            }
            out.reverse();
        }
        (None, None) => out.resize(frames, zero),
    }
}

/// The packet after a gap, per joint of its group.
#[derive(Clone, Copy)]
pub(super) struct After<'a> {
    /// Decoded rotations.
    pub(super) rot: &'a [Vec<DQuat>],
    /// Decoded translations.
    pub(super) trans: &'a [Vec<DVec3>],
    /// Rotation frames at its start concealed with the gap (a blended
    /// intra seam whose previous frames were lost, left unblended).
    pub(super) heads: &'a [usize],
}

/// Conceals every lost period of group `g` still pending, in order, across
/// the run of lost periods: towards `next` (the packet that follows) or,
/// when `next` is `None`, by damped extrapolation of the motion before.
/// Returns, per joint of the group, the concealed frames of `next`'s heads
/// (empty where there are none).
pub(super) fn conceal_group(
    a: &mut Active<'_>,
    g: usize,
    next: Option<After<'_>>,
) -> Result<Vec<Vec<DQuat>>> {
    let range = a.groups.get(g).cloned().unwrap_or(0..0);
    let s_m = a.header.s_m;
    let lost: Vec<usize> = a
        .pending
        .iter()
        .enumerate()
        .filter(|(_, pb)| pb.groups.get(g) == Some(&GroupState::Lost))
        .map(|(i, _)| i)
        .collect();
    let mut heads = vec![Vec::new(); range.len()];
    if lost.is_empty() {
        return Ok(heads);
    }
    // Frames to fill, across the run of lost periods (they are consecutive
    // for this group: later ones only exist when nothing arrived between).
    let total: usize = lost
        .iter()
        .map(|&i| a.pending[i].frames.unwrap_or(s_m))
        .sum();
    let (mut r, mut t) = (Vec::new(), Vec::new());
    for (k, j) in range.clone().enumerate() {
        let Some(jp) = a.clip.joints.get(j).filter(|jp| jp.coded()) else {
            continue; // no channels: nothing to conceal
        };
        let (has_rot, has_trans) = (jp.rot.is_some(), jp.translation);
        let after_r = next.and_then(|n| n.rot.get(k)).map_or(&[][..], |v| &v[..]);
        let after_t = next
            .and_then(|n| n.trans.get(k))
            .map_or(&[][..], |v| &v[..]);
        let head = next
            .and_then(|n| n.heads.get(k))
            .map_or(0, |h| (*h).min(after_r.len()));
        r.clear();
        t.clear();
        if has_rot {
            let after = &after_r[head..];
            conceal_track(&a.last_rot[j], after, total + head, DQuat::IDENTITY, &mut r);
            if let Some(h) = heads.get_mut(k) {
                h.extend_from_slice(r.get(total..).unwrap_or(&[]));
            }
            r.truncate(total);
        }
        if has_trans {
            conceal_track(&a.last_trans[j], after_t, total, DVec3::ZERO, &mut t);
        }
        keep_history(&mut a.last_rot[j], &r);
        keep_history(&mut a.last_trans[j], &t);
        let mut done = 0usize;
        for &i in &lost {
            let frames = a.pending[i].frames.unwrap_or(s_m);
            let pb = &mut a.pending[i];
            pb.rot[j] = r
                .get(done..done + frames)
                .map_or_else(Vec::new, <[_]>::to_vec);
            pb.trans[j] = t
                .get(done..done + frames)
                .map_or_else(Vec::new, <[_]>::to_vec);
            pb.status[j] = JointStatus::Concealed;
            done += frames;
        }
        a.tainted[j] = true;
    }
    for &i in &lost {
        a.pending[i].groups[g] = GroupState::Concealed;
    }
    Ok(heads)
}

/// Conceals the first `head` frames of a decoded rotation track `after`
/// (a blended intra seam left unblended) from the history `before`, as a
/// gap of that many frames: returns them.
pub(super) fn conceal_head(before: &[DQuat], after: &[DQuat], head: usize) -> Vec<DQuat> {
    let head = head.min(after.len());
    let mut out = Vec::with_capacity(head);
    conceal_track(before, &after[head..], head, DQuat::IDENTITY, &mut out);
    out
}

/// Releases complete periods from the front (with `all`, incomplete ones
/// are dropped).
pub(super) fn emit(a: &mut Active<'_>, ready: &mut VecDeque<PeriodBuf>, all: bool) {
    while let Some(pb) = a.pending.front() {
        let complete = pb
            .groups
            .iter()
            .all(|g| matches!(g, GroupState::Decoded | GroupState::Concealed));
        if !complete && !all {
            break;
        }
        let Some(pb) = a.pending.pop_front() else {
            break;
        };
        a.base += 1;
        if complete {
            ready.push_back(pb);
        }
    }
}
