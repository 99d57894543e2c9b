//! Random access into a container: the pose at any frame, decoding only the
//! segments that frame needs.
//!
//! A container holds one entropy stream, so opening reads every symbol once
//! (modes, steps and the nonzero coefficients, kept compactly); no segment
//! is reconstructed then, except the last two frames of each where the
//! stream has seam-blend flags, which depend on them. Sampling a frame then
//! reconstructs, per joint, the segment holding it and, where that segment
//! is predicted from earlier ones, the segments back to the nearest intra
//! segment ([`Settings::intra_period`](crate::Settings::intra_period)): with
//! intra period 1 one segment per joint, and only the frame asked for goes
//! through the rotation exponential and the projection. The last chain is
//! remembered, so playing frames in order costs one segment per joint.
//! Every value equals the batch decoder's bit for bit.

use glam::{DQuat, DVec3};
use mocap_entropy::{MixedDecoder, MixedLayout};
use mocap_io::Skeleton;
use mocap_primitives::Database;

use crate::batch::decoder::resolve_database;
use crate::cache::PrimitiveCache;
use crate::container::{self, Header};
use crate::core::decode::{BlendFrom, RotHead, SegScratch, SegmentDecoder};
use crate::core::params::ClipParams;
use crate::core::symbols::{register_container, Symbols};
use crate::core::{keep_tail, last_two};
use crate::error::{Error, Result};
use crate::settings::Segmentation;
use crate::Limits;

/// The pose of one frame: a rotation and a translation per skeleton joint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampledPose {
    /// Frame index.
    pub frame: usize,
    /// Rotation of every skeleton joint (identity for joints without
    /// rotation channels), equal to the decoded track's value.
    pub rotations: Vec<DQuat>,
    /// Translation of every joint in skeleton units (zero for joints without
    /// translation channels).
    pub translations: Vec<DVec3>,
}

/// One segment as read from the stream.
#[derive(Debug, Clone)]
struct SegCode {
    /// First frame.
    start: usize,
    /// Frames.
    len: usize,
    head: RotHead,
    /// Its nonzero coefficients in [`Sampler::coeffs`].
    coeffs: std::ops::Range<usize>,
}

/// The prediction state after a segment: the track's last two frames.
#[derive(Debug, Clone, Default)]
struct Tail<T> {
    /// Segment the state follows.
    after: Option<usize>,
    frames: Vec<T>,
}

#[derive(Debug, Clone, Default)]
struct JointIndex {
    rot: Vec<SegCode>,
    trans: Vec<SegCode>,
    rot_tail: Tail<DQuat>,
    trans_tail: Tail<DVec3>,
}

enum CacheSlot<'a> {
    Own(PrimitiveCache),
    Shared(&'a PrimitiveCache),
    None,
}

impl CacheSlot<'_> {
    fn get(&self) -> Option<&PrimitiveCache> {
        match self {
            CacheSlot::Own(c) => Some(c),
            CacheSlot::Shared(c) => Some(c),
            CacheSlot::None => None,
        }
    }
}

/// Random access into a container: the pose at any frame, decoding only the
/// segments that frame needs (opening reads every symbol once; sampling
/// reconstructs, per joint, the segment holding the frame and those it is
/// predicted from back to the nearest intra segment). Made by
/// [`Decoder::sampler`](crate::Decoder::sampler).
pub struct Sampler<'a> {
    header: Header,
    skeleton: Skeleton,
    clip: ClipParams<'a>,
    symbols: Symbols,
    cache: CacheSlot<'a>,
    joints: Vec<JointIndex>,
    /// Nonzero coefficients of every segment: (index in the segment, value).
    coeffs: Vec<(u32, i32)>,
    sc: SegScratch,
    tmp_rot: Vec<DQuat>,
    tmp_trans: Vec<DVec3>,
}

impl std::fmt::Debug for Sampler<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sampler")
            .field("frames", &self.header.frames)
            .field("joints", &self.joints.len())
            .field("coefficients", &self.coeffs.len())
            .finish_non_exhaustive()
    }
}

impl<'a> Sampler<'a> {
    /// Reads the container's symbols (see the module docs).
    pub(crate) fn open(
        bytes: &[u8],
        skeleton: Option<&Skeleton>,
        db: Option<&'a Database>,
        cache: Option<&'a PrimitiveCache>,
        limits: &Limits,
    ) -> Result<Self> {
        let parsed = container::read(bytes, skeleton, limits)?;
        let h = parsed.header;
        let skel = parsed.skeleton;
        let db = resolve_database(h.database, db)?;
        let n = h.frames;
        let values = n.saturating_mul(skel.channel_count());
        if values > limits.max_values {
            return Err(Error::LimitExceeded {
                what: "frames x channels",
                limit: limits.max_values as u64,
                found: values as u64,
            });
        }
        let clip = ClipParams::new(&h, &skel, db)?;
        let mut layout = MixedLayout::new();
        let symbols = register_container(&mut layout, &h, &skel, db, &clip.db_map)?;
        let cache = match (db, cache) {
            (Some(d), Some(c)) if c.serves(d) && c.len() == h.s_m => CacheSlot::Shared(c),
            (Some(d), _) => CacheSlot::Own(PrimitiveCache::new(d, h.s_m)),
            (None, _) => CacheSlot::None,
        };
        let mut s = Sampler {
            header: h,
            skeleton: skel,
            clip,
            symbols,
            cache,
            joints: Vec::new(),
            coeffs: Vec::new(),
            sc: SegScratch::default(),
            tmp_rot: Vec::new(),
            tmp_trans: Vec::new(),
        };
        let entropy_limits = limits.container_entropy(values);
        let mut dec = MixedDecoder::new(parsed.payload, &layout, &entropy_limits)?;
        s.read_all(&mut dec)?;
        dec.finish()?;
        Ok(s)
    }

    /// Reads every segment of every joint, in the stream's order.
    fn read_all(&mut self, dec: &mut MixedDecoder<'_>) -> Result<()> {
        let n = self.header.frames;
        let seg = SegmentDecoder {
            clip: &self.clip,
            cache: self.cache.get(),
            symbols: &self.symbols,
        };
        let sc = &mut self.sc;
        let coeffs = &mut self.coeffs;
        let mut joints = vec![JointIndex::default(); self.clip.joints.len()];
        // Blend and filter flags depend on the last two decoded frames: only
        // then is anything reconstructed here.
        let track_tail = seg.clip.seam_blend > 0 || seg.clip.smoothing;
        let mut tail: Vec<DQuat> = Vec::new();
        let mut frames: Vec<DQuat> = Vec::new();
        let mut refs = seg.clip.joint_refs(&self.skeleton);
        for (j, jp) in seg.clip.joints.iter().enumerate() {
            let ji = &mut joints[j];
            if jp.rot.is_some() {
                tail.clear();
                let (mut start, mut si) = (0, 0);
                while start < n {
                    let len = match seg.clip.segmentation {
                        Segmentation::ZeroCrossing => {
                            let m = seg.symbols.len.ok_or_else(|| {
                                Error::malformed("segment lengths without a model")
                            })?;
                            dec.next(m)? as usize
                        }
                        Segmentation::Fixed => seg.clip.s_m.min(n - start),
                    };
                    if len == 0 || len > n - start {
                        return Err(Error::malformed_at(
                            "segment length outside the track",
                            format!(
                                "segment of {len} frames at frame {start} of joint `{}`",
                                jp.name
                            ),
                        ));
                    }
                    let prev = if seg.clip.is_intra(si) {
                        (DQuat::IDENTITY, DQuat::IDENTITY)
                    } else {
                        last_two(&tail, DQuat::IDENTITY)
                    };
                    let from = BlendFrom::of(seg.clip, si, Some(last_two(&tail, DQuat::IDENTITY)));
                    let head =
                        seg.rotation_head(dec, j, seg.clip.blend_frames(si), || from.equal(prev))?;
                    let c0 = coeffs.len();
                    if let Some(step) = head.step {
                        let ch = seg.symbols.rot_of(j);
                        match refs.as_mut() {
                            Some(r) => seg.read_referenced(dec, ch, len, (r, j, si), sc)?,
                            None => seg.read_coefficients(dec, ch, len, sc)?,
                        }
                        store(coeffs, sc.coefficients_mut());
                        if track_tail {
                            // Only the last two frames are kept.
                            seg.dequantize_frames(len, step, len.saturating_sub(2)..len, sc)?;
                        }
                    }
                    if track_tail {
                        frames.clear();
                        let want = len.saturating_sub(2)..len;
                        seg.rotation_frames(j, &head, len, prev, from, want, sc, &mut frames)?;
                        keep_tail(&mut tail, &frames);
                    }
                    ji.rot.push(SegCode {
                        start,
                        len,
                        head,
                        coeffs: c0..coeffs.len(),
                    });
                    start += len;
                    si += 1;
                }
            }
            if jp.translation {
                let mut start = 0;
                while start < n {
                    let len = seg.clip.s_m.min(n - start);
                    let head = seg.translation_head(dec)?;
                    let c0 = coeffs.len();
                    if head.step.is_some() {
                        seg.read_coefficients(dec, seg.symbols.trans, len, sc)?;
                        store(coeffs, sc.coefficients_mut());
                    }
                    ji.trans.push(SegCode {
                        start,
                        len,
                        head,
                        coeffs: c0..coeffs.len(),
                    });
                    start += len;
                }
            }
        }
        self.joints = joints;
        Ok(())
    }

    /// The container header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Frames in the clip.
    pub fn frames(&self) -> usize {
        self.header.frames
    }

    /// Bytes held for the symbols (coefficients and segment heads).
    pub fn index_bytes(&self) -> usize {
        let segs: usize = self
            .joints
            .iter()
            .map(|j| j.rot.len() + j.trans.len())
            .sum();
        self.coeffs.len() * std::mem::size_of::<(u32, i32)>()
            + segs * std::mem::size_of::<SegCode>()
    }

    /// The pose at `frame`, written into `pose` (its vectors are reused).
    ///
    /// # Errors
    /// [`Error::FrameOutOfRange`] for a frame at or past
    /// [`frames`](Self::frames);
    /// stage errors only for a damaged stream.
    pub fn sample_into(&mut self, frame: usize, pose: &mut SampledPose) -> Result<()> {
        if frame >= self.header.frames {
            return Err(Error::FrameOutOfRange {
                frame,
                frames: self.header.frames,
            });
        }
        let count = self.joints.len();
        pose.frame = frame;
        pose.rotations.clear();
        pose.rotations.resize(count, DQuat::IDENTITY);
        pose.translations.clear();
        pose.translations.resize(count, DVec3::ZERO);
        let seg = SegmentDecoder {
            clip: &self.clip,
            cache: self.cache.get(),
            symbols: &self.symbols,
        };
        for (j, ji) in self.joints.iter_mut().enumerate().take(count) {
            if !ji.rot.is_empty() {
                let chain = Chain {
                    seg: &seg,
                    coeffs: &self.coeffs,
                    segs: &ji.rot,
                    zero: DQuat::IDENTITY,
                };
                let rebuild = |i: usize,
                               s: &SegCode,
                               prev,
                               before: (DQuat, DQuat),
                               want,
                               sc: &mut SegScratch,
                               out: &mut Vec<DQuat>| {
                    let from = BlendFrom::of(seg.clip, i, Some(before));
                    seg.rotation_frames(j, &s.head, s.len, prev, from, want, sc, out)
                };
                pose.rotations[j] = if seg.clip.smoothing {
                    filtered_frame(
                        &chain,
                        j,
                        frame,
                        &mut ji.rot_tail,
                        &mut self.sc,
                        &mut self.tmp_rot,
                        rebuild,
                    )?
                } else {
                    chain.sample(
                        frame,
                        &mut ji.rot_tail,
                        &mut self.sc,
                        &mut self.tmp_rot,
                        rebuild,
                    )?
                };
            }
            if !ji.trans.is_empty() {
                let chain = Chain {
                    seg: &seg,
                    coeffs: &self.coeffs,
                    segs: &ji.trans,
                    zero: DVec3::ZERO,
                };
                pose.translations[j] = chain.sample(
                    frame,
                    &mut ji.trans_tail,
                    &mut self.sc,
                    &mut self.tmp_trans,
                    |_, s, prev, _, want, sc, out| {
                        seg.translation_frames(&s.head, s.len, prev, want, sc, out);
                        Ok(())
                    },
                )?;
            }
        }
        Ok(())
    }

    /// The pose at `frame`, as [`sample_into`](Self::sample_into).
    ///
    /// # Errors
    /// As [`sample_into`](Self::sample_into).
    pub fn sample(&mut self, frame: usize) -> Result<SampledPose> {
        let mut pose = SampledPose::default();
        self.sample_into(frame, &mut pose)?;
        Ok(pose)
    }
}

/// Rebuilds frames `want` of segment `i` from its prediction state and the
/// track's last two frames before it (what a blended intra seam continues)
/// into the output (the rotation or the translation path of
/// [`SegmentDecoder`]).
trait Rebuild<T>:
    FnMut(
    usize,
    &SegCode,
    (T, T),
    (T, T),
    std::ops::Range<usize>,
    &mut SegScratch,
    &mut Vec<T>,
) -> Result<()>
{
}

impl<T, F> Rebuild<T> for F where
    F: FnMut(
        usize,
        &SegCode,
        (T, T),
        (T, T),
        std::ops::Range<usize>,
        &mut SegScratch,
        &mut Vec<T>,
    ) -> Result<()>
{
}

/// The segments of one track and what decoding them needs; rotation and
/// translation tracks differ only in the value type and in how a segment's
/// frames are rebuilt.
struct Chain<'c, T> {
    seg: &'c SegmentDecoder<'c, 'c>,
    coeffs: &'c [(u32, i32)],
    segs: &'c [SegCode],
    /// The prediction state of an intra segment.
    zero: T,
}

impl<T: Copy + Default> Chain<'_, T> {
    /// The first segment of the chain that decodes segment `si` from its
    /// frame `from` on: the nearest intra segment at or before it whose
    /// frames the chain needs are its own (a 1-frame segment's state also
    /// holds the frame before it; a blended intra seam's first frames
    /// continue the segment before).
    fn start(&self, si: usize, from: usize) -> usize {
        let p = self.seg.clip.intra_period;
        let intra_at_or_before = |i: usize| if p == 0 { 0 } else { i - i % p };
        let mut b = intra_at_or_before(si);
        loop {
            let s = &self.segs[b];
            // The chain needs `b`'s frames from `first` on.
            let first = if b == si {
                from
            } else {
                s.len.saturating_sub(2)
            };
            let short = b < si && s.len < 2;
            let blended = self.seg.clip.intra_blended(b) && first < s.head.blend;
            if b == 0 || !(short || blended) {
                return b;
            }
            b = intra_at_or_before(b - 1);
        }
    }

    /// The track's value at `frame`: the segments from the chain's start
    /// (or from `tail`, the state the previous call left, where it is on the
    /// chain) up to the one holding `frame`, only the last two frames of
    /// each rebuilt by `frames` and only `frame` itself of the last one.
    fn sample(
        &self,
        frame: usize,
        tail: &mut Tail<T>,
        sc: &mut SegScratch,
        tmp: &mut Vec<T>,
        frames: impl Rebuild<T>,
    ) -> Result<T> {
        self.sample_window(frame, 0, tail, sc, tmp, frames)?;
        tmp.first()
            .copied()
            .ok_or(Error::Internal("sampled frame not decoded"))
    }

    /// As [`sample`](Self::sample), with up to `w` frames either side of
    /// `frame` inside its segment: leaves them in `tmp` and returns the
    /// segment's index, the position of `frame` in `tmp` and the segment's
    /// prediction state (the track's last two frames before it).
    fn sample_window(
        &self,
        frame: usize,
        w: usize,
        tail: &mut Tail<T>,
        sc: &mut SegScratch,
        tmp: &mut Vec<T>,
        mut frames: impl Rebuild<T>,
    ) -> Result<(usize, usize, (T, T))> {
        let si = self.segs.partition_point(|s| s.start + s.len <= frame);
        let Some(target) = self.segs.get(si) else {
            return Err(Error::Internal("frame outside the segments"));
        };
        let f = frame - target.start;
        let mut first = self.start(si, f.saturating_sub(w));
        match tail.after {
            Some(c) if c >= first && c < si => first = c + 1,
            _ => *tail = Tail::default(),
        }
        let channels = self.seg.clip.coder.channels();
        for (i, s) in self.segs.iter().enumerate().take(si + 1).skip(first) {
            let before = last_two(&tail.frames, self.zero);
            let prev = if self.seg.clip.is_intra(i) {
                (self.zero, self.zero)
            } else {
                before
            };
            let want = if i == si {
                f.saturating_sub(w)..(f + w + 1).min(s.len)
            } else {
                s.len.saturating_sub(2)..s.len
            };
            tmp.clear();
            let done = expand(&self.coeffs[s.coeffs.clone()], s, channels, sc)
                .and_then(|step| match step {
                    // Only the frames rebuilt.
                    Some(step) => self.seg.dequantize_frames(s.len, step, want.clone(), sc),
                    None => Ok(()),
                })
                .and_then(|()| frames(i, s, prev, before, want, sc, tmp));
            if let Err(e) = done {
                *tail = Tail::default();
                return Err(e);
            }
            if i == si {
                return Ok((si, f - f.saturating_sub(w), prev));
            }
            keep_tail(&mut tail.frames, tmp);
            tail.after = Some(i);
        }
        Err(Error::Internal("sampled frame not decoded"))
    }
}

/// The filtered rotation of joint `j` at `frame` (see
/// [`crate::core::filter`]): the frame and, where it is filtered, its two
/// neighbours, the right one from the next segment at a segment's end.
fn filtered_frame(
    chain: &Chain<'_, DQuat>,
    j: usize,
    frame: usize,
    tail: &mut Tail<DQuat>,
    sc: &mut SegScratch,
    tmp: &mut Vec<DQuat>,
    mut rebuild: impl Rebuild<DQuat>,
) -> Result<DQuat> {
    let (si, k, prev) = chain.sample_window(frame, 1, tail, sc, tmp, &mut rebuild)?;
    let segs = chain.segs;
    let clip = chain.seg.clip;
    let s = &segs[si];
    let x = *tmp
        .get(k)
        .ok_or(Error::Internal("sampled frame not decoded"))?;
    // The seam before segment `i` is open.
    let open = |i: usize| {
        (1..segs.len()).contains(&i)
            && crate::core::filter::seam_open(
                clip.filter_seam(i),
                segs[i - 1].head.filtered,
                segs[i].head.filtered,
            )
    };
    let local = frame - s.start;
    let has_left = local > 0 || open(si);
    let has_right = local + 1 < s.len || open(si + 1);
    if !(s.head.filtered && has_left && has_right) {
        return Ok(x);
    }
    let a = if local > 0 { tmp[k - 1] } else { prev.0 };
    let c = if local + 1 < s.len {
        tmp[k + 1]
    } else {
        chain.sample(frame + 1, tail, sc, tmp, rebuild)?
    };
    let dofs = &clip.joints[j]
        .rot
        .as_ref()
        .ok_or(Error::Internal("rotation track without rotation DOFs"))?
        .dofs;
    Ok(crate::core::filter::smooth(a, x, c, dofs))
}

/// Appends the nonzero values of `q` to `coeffs` with their indices.
fn store(coeffs: &mut Vec<(u32, i32)>, q: &[i32]) {
    coeffs.extend(
        q.iter()
            .enumerate()
            .filter(|(_, v)| **v != 0)
            .map(|(i, v)| (i as u32, *v)),
    );
}

/// Puts segment `s`'s coefficients back into the scratch's dense block;
/// returns its step (`None`: no residual).
fn expand(
    nonzero: &[(u32, i32)],
    s: &SegCode,
    channels: usize,
    sc: &mut SegScratch,
) -> Result<Option<f64>> {
    let Some(step) = s.head.step else {
        return Ok(None);
    };
    let q = sc.coefficients_mut();
    q.clear();
    q.resize(s.len * channels, 0);
    for &(i, v) in nonzero {
        match q.get_mut(i as usize) {
            Some(slot) => *slot = v,
            None => return Err(Error::Internal("coefficient outside its segment")),
        }
    }
    Ok(Some(step))
}
