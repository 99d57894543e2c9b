//! One segment packet through the stream decoder: validated against the
//! stream so far, decoded without touching state, the losses before it
//! accounted for, then committed.

use std::collections::VecDeque;

use glam::{DQuat, DVec3};
use mocap_entropy::MixedDecoder;

use crate::core::decode::{BlendFrom, SegmentDecoder};
use crate::core::last_two;
use crate::core::params::{ClipParams, JointParams};
use crate::core::report::JointStats;
use crate::error::{Error, Result};
use crate::Limits;

use super::decoder::{Active, Event, GroupState, JointStatus, PeriodBuf};
use super::loss::{
    conceal_group, conceal_head, emit, ensure_period, keep_history, mark_lost_through,
    max_gap_periods, After,
};
use super::packet::SegmentBody;

/// The (period, group) a segment body covers: its frames fit `S_M`, its
/// joints are a packet group.
fn slot_of(a: &Active<'_>, b: &SegmentBody<'_>) -> Result<(usize, usize)> {
    let s_m = a.header.s_m;
    if b.first_frame % s_m != 0 || b.frames == 0 || b.frames > s_m {
        return Err(Error::malformed_at(
            "segment packet frames do not fit S_M",
            format!(
                "segment packet frames {}+{} do not fit S_M = {s_m}",
                b.first_frame, b.frames
            ),
        ));
    }
    let range = b.first_joint..b.first_joint + b.joints;
    let g = a.groups.iter().position(|r| *r == range).ok_or_else(|| {
        Error::malformed_at(
            "segment joints are not a packet group",
            format!("joints {range:?} are not a packet group"),
        )
    })?;
    Ok((b.first_frame / s_m, g))
}

/// Checks a segment packet against the stream so far: its frames fit `S_M`
/// and every earlier packet, its joints are a packet group. Returns its
/// (period, group), or `None` for a late packet (reported, ignored).
pub(super) fn validate_segment(
    a: &Active<'_>,
    b: &SegmentBody<'_>,
    events: &mut VecDeque<Event>,
) -> Result<Option<(usize, usize)>> {
    let s_m = a.header.s_m;
    let (p, g) = slot_of(a, b)?;
    if (p, g) < a.next {
        events.push_back(Event::Late {
            frame: b.first_frame,
        });
        return Ok(None);
    }
    if let Some(end) = a.end_frames {
        // The end packet fixes every period's frame count.
        if b.first_frame >= end || b.frames != s_m.min(end - b.first_frame) {
            return Err(Error::malformed_at(
                "segment beyond the end packet frame count",
                format!(
                    "segment of frames {}+{} in a stream of {end} frames",
                    b.first_frame, b.frames
                ),
            ));
        }
    }
    // Only the last period may be short, and a period has one frame count.
    if let Some(q) = a.short_period {
        if p > q || (p == q && b.frames != a.short_frames) {
            return Err(Error::malformed_at(
                "segment after the short last period",
                format!("segment of period {p} after the short last period {q}"),
            ));
        }
    }
    if b.frames < s_m && p < a.newest {
        return Err(Error::malformed_at(
            "short segment before the last period",
            format!("short segment in period {p} before period {}", a.newest),
        ));
    }
    if let Some(f) = p
        .checked_sub(a.base)
        .and_then(|i| a.pending.get(i))
        .and_then(|pb| pb.frames)
    {
        if f != b.frames {
            return Err(Error::malformed_at(
                "packets of one period disagree on its frames",
                format!("period {p} has {f} and {} frames in two packets", b.frames),
            ));
        }
    }
    Ok(Some((p, g)))
}

/// What one segment packet decoded to, before it is committed.
pub(super) struct DecodedSegment {
    /// Per joint of the group: rotations, translations, counts.
    rot: Vec<Vec<DQuat>>,
    trans: Vec<Vec<DVec3>>,
    stats: Vec<JointStats>,
    intra: bool,
    /// Per joint of the group: rotation frames at the start blended from
    /// the previous period's (a blended intra seam), and whether they were
    /// left unblended because those frames were unknown.
    heads: Vec<(usize, bool)>,
}

/// Whether group `g`'s period before `p` is final (decoded or concealed,
/// or already released), so its frames are the prediction state.
fn prev_final(a: &Active<'_>, p: usize, g: usize) -> bool {
    p == 0
        || p - 1 < a.base
        || p.checked_sub(1 + a.base)
            .and_then(|i| a.pending.get(i))
            .is_some_and(|q| {
                matches!(
                    q.groups.get(g),
                    Some(GroupState::Decoded | GroupState::Concealed)
                )
            })
}

/// Whether the packet at hand is the first of a receiver that joined late
/// (nothing before it is known).
fn late_start(a: &Active<'_>) -> bool {
    !a.started && a.late_join
}

/// Whether joint `j`'s last frames are the encoder's: its group's previous
/// period final (`prev_final`), not a late join's first period, nothing
/// concealed, recovered or drifted since.
fn exact_before(a: &Active<'_>, prev_final: bool, j: usize) -> bool {
    prev_final && !late_start(a) && a.tainted.get(j) == Some(&false)
}

/// Decodes a validated segment packet without touching any state: a packet
/// that fails (damaged payload with a valid CRC, forged fields) must leave
/// the decoder as it was. The prediction state is what it will be once the
/// periods before this one are final: a lost previous period is held.
/// `coarse`: the constants of a redundant copy instead of the stream's.
pub(super) fn decode_segment(
    a: &mut Active<'_>,
    b: &SegmentBody<'_>,
    p: usize,
    g: usize,
    limits: &Limits,
    coarse: Option<&ClipParams<'_>>,
) -> Result<DecodedSegment> {
    let s_m = a.header.s_m;
    let range = b.first_joint..b.first_joint + b.joints;
    let clip = coarse.unwrap_or(&a.clip);
    let intra = clip.is_intra(p);
    let prev_final = prev_final(a, p, g);
    let late_start = late_start(a);
    let el = limits.packet_entropy(s_m);
    let mut dec = if b.payload_to_end {
        MixedDecoder::new_bare_unsized(b.payload, &a.layout, &el)?
    } else {
        MixedDecoder::new_bare(b.payload, &a.layout, &el)?
    };
    // The packet's first symbol chooses the class or the pooled models.
    let symbols = match &a.symbols.pooled {
        Some((flag, pooled)) if dec.next(*flag)? == 1 => &**pooled,
        _ => &a.symbols,
    };
    let seg = SegmentDecoder {
        clip,
        // Primitives stretched for the stream's constants serve the copies
        // too (they depend on the database and `S_M` alone).
        cache: a.cache,
        symbols,
    };
    let mut rot: Vec<Vec<DQuat>> = Vec::with_capacity(range.len());
    let mut trans: Vec<Vec<DVec3>> = Vec::with_capacity(range.len());
    let mut stats: Vec<JointStats> = Vec::with_capacity(range.len());
    let mut heads: Vec<(usize, bool)> = Vec::with_capacity(range.len());
    // Cross-joint contexts within the packet, where its models have them.
    let mut refs = a.packet_refs.as_ref().map(|r| r.within(range.clone()));
    for j in range.clone() {
        let jp = seg
            .clip
            .joints
            .get(j)
            .ok_or_else(|| Error::malformed("joint index"))?;
        let mut st = JointStats::default();
        let mut r = Vec::new();
        let mut head_of_joint = (0, false);
        if jp.rot.is_some() {
            let last = &a.last_rot[j];
            let pr = if intra {
                (DQuat::IDENTITY, DQuat::IDENTITY)
            } else if prev_final && !late_start {
                last_two(last, DQuat::IDENTITY)
            } else {
                let q = last.last().copied().unwrap_or(DQuat::IDENTITY);
                (q, q)
            };
            r.reserve_exact(b.frames);
            let blend = seg.clip.blend_frames(p);
            // A blend from concealed frames would mix their error into
            // frames coded against the true ones (which may lie far beyond
            // the bound unblended): only exact frames are blended from.
            let known = exact_before(a, prev_final, j).then(|| last_two(last, DQuat::IDENTITY));
            let from = BlendFrom::of(seg.clip, p, known);
            let r_of = refs.as_mut().map(|x| (x, 0));
            let head = seg.rotation(
                &mut dec, j, b.frames, pr, blend, from, r_of, &mut a.sc, &mut st, &mut r,
            )?;
            if seg.clip.intra_blended(p) {
                head_of_joint = (head.blend, from == BlendFrom::Unknown);
            }
        }
        let mut t = Vec::new();
        if jp.translation {
            let last = &a.last_trans[j];
            let pr = if intra {
                (DVec3::ZERO, DVec3::ZERO)
            } else if prev_final && !late_start {
                last_two(last, DVec3::ZERO)
            } else {
                let v = last.last().copied().unwrap_or(DVec3::ZERO);
                (v, v)
            };
            t.reserve_exact(b.frames);
            seg.translation(&mut dec, b.frames, pr, &mut a.sc, &mut st, &mut t)?;
        }
        rot.push(r);
        trans.push(t);
        stats.push(st);
        heads.push(head_of_joint);
    }

    dec.finish()?;
    Ok(DecodedSegment {
        rot,
        trans,
        stats,
        intra,
        heads,
    })
}

/// Accounts for what was lost before packet (period `p`, group `g`): a late
/// join starts here, a long outage releases what is pending and resumes
/// here, skipped (period, group) slots are marked lost.
pub(super) fn account_losses(
    a: &mut Active<'_>,
    p: usize,
    g: usize,
    limits: &Limits,
    events: &mut VecDeque<Event>,
    ready: &mut VecDeque<PeriodBuf>,
) -> Result<()> {
    let s_m = a.header.s_m;
    let intra = a.clip.is_intra(p);
    if !a.started {
        // A receiver that joined late starts at the first packet it sees.
        a.started = true;
        if a.late_join {
            a.base = p;
            a.next = (p, 0);
            // Nothing before this period is known: neither predictions nor
            // blended seams may continue it.
            if !intra || a.clip.intra_blend {
                a.tainted.iter_mut().for_each(|t| *t = true);
            }
        }
    }
    let have = a.base + a.pending.len();
    if p > have + max_gap_periods(limits, s_m, &a.groups) {
        // A long outage: release what is pending (held), resume here.
        if have > 0 {
            let last = (have - 1, a.groups.len() - 1);
            mark_lost_through(a, last, events)?;
        }
        for g in 0..a.groups.len() {
            conceal_group(a, g, None)?;
        }
        emit(a, ready, true);
        events.push_back(Event::Lost {
            frames: have * s_m..p * s_m,
            joints: 0..a.skeleton.joints.len(),
        });
        a.base = p;
        a.next = (p, 0);
        a.tainted.iter_mut().for_each(|t| *t = true);
    }
    // Everything between the expected packet and this one was lost.
    if (p, g) > a.next {
        let before = if g == 0 {
            (p - 1, a.groups.len() - 1)
        } else {
            (p, g - 1)
        };
        mark_lost_through(a, before, events)?;
    }
    Ok(())
}

/// Commits a decoded packet: conceals the group's lost previous period
/// towards it, stores its frames and the prediction state, advances.
pub(super) fn commit_segment(
    a: &mut Active<'_>,
    b: &SegmentBody<'_>,
    p: usize,
    g: usize,
    decoded: DecodedSegment,
) -> Result<()> {
    let range = b.first_joint..b.first_joint + b.joints;
    let DecodedSegment {
        mut rot,
        mut trans,
        stats,
        intra,
        heads,
    } = decoded;
    ensure_period(a, p)?;
    let idx = p - a.base;
    let prev_lost = idx > 0
        && a.pending
            .get(idx - 1)
            .is_some_and(|q| q.groups.get(g) == Some(&GroupState::Lost));
    // Frames of a blended intra seam left unblended are concealed: with
    // the lost period before them, or alone (a late join).
    // (A short last period may hold fewer frames than the blend.)
    let unblended: Vec<usize> = heads
        .iter()
        .zip(&rot)
        .map(|(&(n, u), r)| if u { n.min(r.len()) } else { 0 })
        .collect();
    let mut concealed_heads = if prev_lost {
        // Interpolate the lost frames into this packet's: the curve joins
        // what is shown next, intra or drifted alike.
        conceal_group(
            a,
            g,
            Some(After {
                rot: &rot,
                trans: &trans,
                heads: &unblended,
            }),
        )?
    } else {
        Vec::new()
    };
    for (k, j) in range.clone().enumerate() {
        let n = unblended.get(k).copied().unwrap_or(0);
        if n == 0 {
            continue;
        }
        let fill = match concealed_heads.get_mut(k) {
            Some(h) if h.len() == n => std::mem::take(h),
            _ => conceal_head(&a.last_rot[j], &rot[k], n),
        };
        rot[k][..n].copy_from_slice(&fill);
    }
    let pb = a
        .pending
        .get_mut(idx)
        .ok_or_else(|| Error::malformed("period buffer"))?;
    pb.frames = Some(b.frames);
    for (k, j) in range.clone().enumerate() {
        let status = if intra || !a.tainted[j] {
            a.tainted[j] = false;
            JointStatus::Decoded
        } else {
            JointStatus::Drifted
        };
        pb.status[j] = status;
        // A blended intra seam's first frames left unblended are concealed;
        // where they reach the period's last two frames (a blend as long as
        // the period), what continues from them is not exact either.
        pb.head[j] = match unblended.get(k).copied().unwrap_or(0) {
            0 => (0, JointStatus::Decoded),
            n => {
                if n + 2 > rot[k].len() {
                    a.tainted[j] = true;
                }
                (n, JointStatus::Concealed)
            }
        };
        let r = std::mem::take(&mut rot[k]);
        let t = std::mem::take(&mut trans[k]);
        keep_history(&mut a.last_rot[j], &r);
        keep_history(&mut a.last_trans[j], &t);
        pb.rot[j] = r;
        pb.trans[j] = t;
        a.stats[j].add(&stats[k]);
    }
    pb.groups[g] = GroupState::Decoded;
    note_period(a, p, b.frames);
    a.next = if g + 1 < a.groups.len() {
        (p, g + 1)
    } else {
        (p + 1, 0)
    };
    Ok(())
}

/// Records that period `p` has `frames` frames: the newest period seen,
/// and the short last one.
fn note_period(a: &mut Active<'_>, p: usize, frames: usize) {
    a.newest = a.newest.max(p);
    if frames < a.header.s_m {
        a.short_period = Some(p);
        a.short_frames = frames;
    }
}

/// Decodes a redundant copy (factor `factor`, see
/// `StreamConfig::redundancy`) into its period and group where that slot's
/// segment packet was lost; returns whether it was used. A copy of a slot
/// decoded, concealed or already released is ignored.
pub(super) fn recover_segment(
    a: &mut Active<'_>,
    b: &SegmentBody<'_>,
    factor: u32,
    limits: &Limits,
    events: &mut VecDeque<Event>,
    ready: &mut VecDeque<PeriodBuf>,
) -> Result<bool> {
    let (p, g) = slot_of(a, b)?;
    if (p, g) < a.next {
        // Before the next expected slot: only a slot still lost.
        let lost = p
            .checked_sub(a.base)
            .and_then(|i| a.pending.get(i))
            .is_some_and(|q| q.groups.get(g) == Some(&GroupState::Lost));
        if !lost {
            return Ok(false);
        }
    } else {
        // Not yet accounted for: the checks of a segment packet.
        validate_segment(a, b, &mut VecDeque::new())?;
    }
    // The copy is predicted from the frames before it: usable only where
    // they are the encoder's.
    let range = b.first_joint..b.first_joint + b.joints;
    let before = prev_final(a, p, g);
    if !range.clone().all(|j| exact_before(a, before, j)) {
        return Ok(false);
    }
    if a.coarse.as_ref().map(|(k, _)| *k) != Some(factor) {
        let h = super::redundant_header(&a.header, factor);
        a.coarse = Some((factor, ClipParams::new(&h, &a.skeleton, a.clip.db)?));
    }
    let coarse = a.coarse.take();
    let decoded = decode_segment(a, b, p, g, limits, coarse.as_ref().map(|(_, c)| c));
    a.coarse = coarse;
    let decoded = decoded?;
    if (p, g) >= a.next {
        // Its segment packet, and everything before it, never came.
        account_losses(a, p, g, limits, events, ready)?;
        mark_lost_through(a, (p, g), events)?;
        // After an outage the frames the copy continues are gone.
        if range.clone().any(|j| a.tainted.get(j) != Some(&false)) {
            return Ok(false);
        }
    }
    ensure_period(a, p)?;
    let idx = p - a.base;
    let pb = a
        .pending
        .get_mut(idx)
        .ok_or_else(|| Error::malformed("period buffer"))?;
    if pb.groups.get(g) != Some(&GroupState::Lost) {
        return Ok(false);
    }
    if pb.frames.is_some_and(|f| f != b.frames) {
        return Err(Error::malformed_at(
            "packets of one period disagree on its frames",
            format!("a redundant copy of {} frames in period {p}", b.frames),
        ));
    }
    pb.frames = Some(b.frames);
    let DecodedSegment { rot, trans, .. } = decoded;
    for ((j, r), t) in range.clone().zip(rot).zip(trans) {
        if !a.clip.joints.get(j).is_some_and(JointParams::coded) {
            continue; // no channels: nothing was lost
        }
        pb.status[j] = JointStatus::Recovered;
        pb.head[j] = (0, JointStatus::Recovered);
        keep_history(&mut a.last_rot[j], &r);
        keep_history(&mut a.last_trans[j], &t);
        pb.rot[j] = r;
        pb.trans[j] = t;
        // Not the encoder's frames: what is predicted or blended from
        // them is not exact either.
        a.tainted[j] = true;
    }
    pb.groups[g] = GroupState::Concealed;
    note_period(a, p, b.frames);
    events.push_back(Event::Recovered {
        frames: b.first_frame..b.first_frame + b.frames,
        joints: range,
    });
    emit(a, ready, false);
    Ok(true)
}
