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
use crate::core::decode::{RotHead, SegScratch, SegmentDecoder};
use crate::core::params::ClipParams;
use crate::core::symbols::{register, Symbols};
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

/// Random access into a container: see the [module docs](self). Made by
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
        let symbols = register(&mut layout, h.s_m, db, &clip.db_map)?;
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
        // Blend flags depend on the last two decoded frames: only then is
        // anything reconstructed here.
        let track_tail = seg.clip.seam_blend > 0;
        let mut tail: Vec<DQuat> = Vec::new();
        let mut frames: Vec<DQuat> = Vec::new();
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
                    let head =
                        seg.rotation_head(dec, j, seg.clip.blend_frames(si), || prev.0 == prev.1)?;
                    let c0 = coeffs.len();
                    if let Some(step) = head.step {
                        seg.read_coefficients(dec, seg.symbols.rot, len, sc)?;
                        store(coeffs, sc.coefficients_mut());
                        if track_tail {
                            seg.dequantize(len, step, sc)?;
                        }
                    }
                    if track_tail {
                        frames.clear();
                        let want = len.saturating_sub(2)..len;
                        seg.rotation_frames(j, &head, len, prev, want, sc, &mut frames)?;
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
        for j in 0..count {
            if !self.joints[j].rot.is_empty() {
                pose.rotations[j] = self.rotation_at(j, frame)?;
            }
            if !self.joints[j].trans.is_empty() {
                pose.translations[j] = self.translation_at(j, frame)?;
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

    /// The first segment of the chain that decodes segment `si` of a track
    /// with these segments: the nearest intra segment at or before it whose
    /// last two frames are its own (a 1-frame segment's state also holds
    /// the frame before it).
    fn chain_start(&self, segs: &[SegCode], si: usize) -> usize {
        let p = self.clip.intra_period;
        let intra_at_or_before = |i: usize| if p == 0 { 0 } else { i - i % p };
        let mut b = intra_at_or_before(si);
        while b > 0 && b < si && segs[b].len < 2 {
            b = intra_at_or_before(b - 1);
        }
        b
    }

    /// Joint `j`'s rotation at `frame`.
    fn rotation_at(&mut self, j: usize, frame: usize) -> Result<DQuat> {
        let segs = std::mem::take(&mut self.joints[j].rot);
        let out = self.rotation_in(j, &segs, frame);
        self.joints[j].rot = segs;
        out
    }

    fn rotation_in(&mut self, j: usize, segs: &[SegCode], frame: usize) -> Result<DQuat> {
        let si = segs.partition_point(|s| s.start + s.len <= frame);
        let Some(target) = segs.get(si) else {
            return Err(Error::Internal("frame outside the segments"));
        };
        let mut tail = std::mem::take(&mut self.joints[j].rot_tail);
        let mut first = self.chain_start(segs, si);
        match tail.after {
            Some(c) if c >= first && c < si => first = c + 1,
            _ => tail = Tail::default(),
        }
        let seg = SegmentDecoder {
            clip: &self.clip,
            cache: self.cache.get(),
            symbols: &self.symbols,
        };
        let mut result = Ok(DQuat::IDENTITY);
        for (i, s) in segs.iter().enumerate().take(si + 1).skip(first) {
            let prev = if seg.clip.is_intra(i) {
                (DQuat::IDENTITY, DQuat::IDENTITY)
            } else {
                last_two(&tail.frames, DQuat::IDENTITY)
            };
            let want = if i == si {
                let f = frame - target.start;
                f..f + 1
            } else {
                s.len.saturating_sub(2)..s.len
            };
            self.tmp_rot.clear();
            let channels = seg.clip.coder.channels();
            let done = expand(&self.coeffs[s.coeffs.clone()], s, channels, &mut self.sc)
                .and_then(|step| match step {
                    Some(step) => seg.dequantize(s.len, step, &mut self.sc),
                    None => Ok(()),
                })
                .and_then(|()| {
                    let (sc, out) = (&mut self.sc, &mut self.tmp_rot);
                    seg.rotation_frames(j, &s.head, s.len, prev, want, sc, out)
                });
            if let Err(e) = done {
                result = Err(e);
                tail = Tail::default();
                break;
            }
            if i == si {
                result = match self.tmp_rot.first() {
                    Some(x) => Ok(*x),
                    None => Err(Error::Internal("sampled frame not decoded")),
                };
            } else {
                keep_tail(&mut tail.frames, &self.tmp_rot);
                tail.after = Some(i);
            }
        }
        self.joints[j].rot_tail = tail;
        result
    }

    /// Joint `j`'s translation at `frame`.
    fn translation_at(&mut self, j: usize, frame: usize) -> Result<DVec3> {
        let segs = std::mem::take(&mut self.joints[j].trans);
        let out = self.translation_in(j, &segs, frame);
        self.joints[j].trans = segs;
        out
    }

    fn translation_in(&mut self, j: usize, segs: &[SegCode], frame: usize) -> Result<DVec3> {
        let si = segs.partition_point(|s| s.start + s.len <= frame);
        let Some(target) = segs.get(si) else {
            return Err(Error::Internal("frame outside the segments"));
        };
        let mut tail = std::mem::take(&mut self.joints[j].trans_tail);
        let mut first = self.chain_start(segs, si);
        match tail.after {
            Some(c) if c >= first && c < si => first = c + 1,
            _ => tail = Tail::default(),
        }
        let seg = SegmentDecoder {
            clip: &self.clip,
            cache: self.cache.get(),
            symbols: &self.symbols,
        };
        let mut result = Ok(DVec3::ZERO);
        for (i, s) in segs.iter().enumerate().take(si + 1).skip(first) {
            let prev = if seg.clip.is_intra(i) {
                (DVec3::ZERO, DVec3::ZERO)
            } else {
                last_two(&tail.frames, DVec3::ZERO)
            };
            let want = if i == si {
                let f = frame - target.start;
                f..f + 1
            } else {
                s.len.saturating_sub(2)..s.len
            };
            self.tmp_trans.clear();
            let channels = seg.clip.coder.channels();
            let done = expand(&self.coeffs[s.coeffs.clone()], s, channels, &mut self.sc).and_then(
                |step| match step {
                    Some(step) => seg.dequantize(s.len, step, &mut self.sc),
                    None => Ok(()),
                },
            );
            if let Err(e) = done {
                result = Err(e);
                tail = Tail::default();
                break;
            }
            seg.translation_frames(
                &s.head,
                s.len,
                prev,
                want,
                &mut self.sc,
                &mut self.tmp_trans,
            );
            if i == si {
                result = match self.tmp_trans.first() {
                    Some(x) => Ok(*x),
                    None => Err(Error::Internal("sampled frame not decoded")),
                };
            } else {
                keep_tail(&mut tail.frames, &self.tmp_trans);
                tail.after = Some(i);
            }
        }
        self.joints[j].trans_tail = tail;
        result
    }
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
