//! What a stream decoder does about lost packets: marking (period, group)
//! slots lost, concealing them once the next packet of the group (or the
//! end) is known, bounding an outage, and releasing finished periods.

use std::collections::VecDeque;
use std::ops::Range;

use glam::{DQuat, DVec3};

use crate::core::keep_tail;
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

/// Conceals every lost period of group `g` still pending, in order: towards
/// `next` (per group joint: the first rotation / translation of the packet
/// that follows) by interpolation, or by holding when `next` is `None`.
pub(super) fn conceal_group(
    a: &mut Active<'_>,
    g: usize,
    next: Option<&[(Option<DQuat>, Option<DVec3>)]>,
) -> Result<()> {
    let range = a.groups.get(g).cloned().unwrap_or(0..0);
    let s_m = a.header.s_m;
    let lost: Vec<usize> = a
        .pending
        .iter()
        .enumerate()
        .filter(|(_, pb)| pb.groups.get(g) == Some(&GroupState::Lost))
        .map(|(i, _)| i)
        .collect();
    if lost.is_empty() {
        return Ok(());
    }
    // Frames to fill, across the run of lost periods (they are consecutive
    // for this group: later ones only exist when nothing arrived between).
    let total: usize = lost
        .iter()
        .map(|&i| a.pending[i].frames.unwrap_or(s_m))
        .sum();
    let mut done = 0usize;
    for &i in &lost {
        let frames = a.pending[i].frames.unwrap_or(s_m);
        for (k, j) in range.clone().enumerate() {
            let target = next.and_then(|n| n.get(k)).copied();
            let has_rot = a.clip.joints.get(j).is_some_and(|jp| jp.rot.is_some());
            let has_trans = a.clip.joints.get(j).is_some_and(|jp| jp.translation);
            if !has_rot && !has_trans {
                continue; // no channels: nothing to conceal
            }
            let mut r = Vec::new();
            if has_rot {
                let from = a.last_rot[j].last().copied().unwrap_or(DQuat::IDENTITY);
                for f in 0..frames {
                    let q = match target.and_then(|t| t.0) {
                        Some(to) => {
                            let t = (done + f + 1) as f64 / (total + 1) as f64;
                            let to = if to.dot(from) < 0.0 { -to } else { to };
                            from.slerp(to, t).normalize()
                        }
                        None => from,
                    };
                    r.push(q);
                }
            }
            let mut t = Vec::new();
            if has_trans {
                let from = a.last_trans[j].last().copied().unwrap_or(DVec3::ZERO);
                for f in 0..frames {
                    let v = match target.and_then(|t| t.1) {
                        Some(to) => {
                            let w = (done + f + 1) as f64 / (total + 1) as f64;
                            from.lerp(to, w)
                        }
                        None => from,
                    };
                    t.push(v);
                }
            }
            keep_tail(&mut a.last_rot[j], &r);
            keep_tail(&mut a.last_trans[j], &t);
            let pb = &mut a.pending[i];
            pb.rot[j] = r;
            pb.trans[j] = t;
            pb.status[j] = JointStatus::Concealed;
            a.tainted[j] = true;
        }
        a.pending[i].groups[g] = GroupState::Concealed;
        done += frames;
    }
    Ok(())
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
