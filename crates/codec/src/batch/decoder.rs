//! The batch decoder: a container back into a clip.

use glam::{DQuat, DVec3};
use mocap_entropy::{MixedDecoder, MixedLayout};
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;

use crate::batch::sampler::Sampler;
use crate::cache::PrimitiveCache;
use crate::container::{self, Header};
use crate::core::decode::{BlendFrom, SegScratch, SegmentDecoder};
use crate::core::filter::{filter_track, FilterSpan};
use crate::core::last_two;
use crate::core::params::ClipParams;
use crate::core::refs::JointRefs;
use crate::core::report::JointStats;
use crate::core::symbols::register_container;
use crate::error::{Error, Result};
use crate::settings::Segmentation;
use crate::Limits;

/// A decoded clip.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The container header.
    pub header: Header,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Rotation and translation tracks as decoded.
    pub tracks: Tracks,
    /// The motion in the skeleton's own DOFs.
    pub motion: Motion,
    /// What each joint's stream held, in skeleton joint order.
    pub joints: Vec<JointStats>,
}

/// A clip decoded to quaternion tracks only: [`Decoded`] without the
/// conversion to Euler channel values, which costs more than the rest of
/// decoding and which a renderer does not need.
#[derive(Debug, Clone)]
pub struct DecodedTracks {
    /// The container header.
    pub header: Header,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Rotation and translation tracks as decoded (the same values as
    /// [`Decoded::tracks`]).
    pub tracks: Tracks,
    /// What each joint's stream held, in skeleton joint order.
    pub joints: Vec<JointStats>,
}

impl DecodedTracks {
    /// The motion in the skeleton's own DOFs (what [`Decoder::decode`]
    /// returns beside the tracks).
    ///
    /// # Errors
    /// When a joint's rotation channels cannot be converted back.
    pub fn motion(&self) -> Result<Motion> {
        self.header.motion(&self.skeleton, &self.tracks, 0)
    }
}

/// Decodes containers written by [`Encoder`](crate::Encoder).
#[derive(Debug, Clone)]
pub struct Decoder<'a> {
    db: Option<&'a Database>,
    cache: Option<&'a PrimitiveCache>,
    limits: Limits,
}

impl<'a> Decoder<'a> {
    /// A decoder with the database streams may refer to.
    pub fn new(db: Option<&'a Database>) -> Self {
        Decoder {
            db,
            cache: None,
            limits: Limits::default(),
        }
    }

    /// Uses `cache` for the database's primitives stretched to a segment
    /// length, so decoding many clips (or seeking in one) resamples each
    /// primitive once. Used only for streams with that database and `S_M`
    /// equal to its length; otherwise each decode fills a cache of its own.
    #[must_use]
    pub fn with_cache(mut self, cache: &'a PrimitiveCache) -> Self {
        self.cache = Some(cache);
        self
    }

    /// Sets the limits applied to untrusted streams.
    #[must_use]
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    /// Decodes a container to tracks and channel values. `skeleton` is
    /// needed only for streams that do not embed theirs.
    pub fn decode(&self, bytes: &[u8], skeleton: Option<&Skeleton>) -> Result<Decoded> {
        let d = self.decode_tracks(bytes, skeleton)?;
        let motion = d.motion()?;
        Ok(Decoded {
            header: d.header,
            skeleton: d.skeleton,
            tracks: d.tracks,
            motion,
            joints: d.joints,
        })
    }

    /// Opens a container for random access: [`Sampler::sample`] gives the
    /// pose at any frame, decoding only the segments it needs (one per
    /// joint with [`Settings::intra_period`](crate::Settings::intra_period)
    /// 1). Reads every symbol once; `skeleton` as for
    /// [`decode`](Self::decode).
    pub fn sampler(&self, bytes: &[u8], skeleton: Option<&Skeleton>) -> Result<Sampler<'a>> {
        Sampler::open(bytes, skeleton, self.db, self.cache, &self.limits)
    }

    /// Decodes a container to quaternion tracks only (no Euler channel
    /// values; see [`DecodedTracks`]). `skeleton` as for
    /// [`decode`](Self::decode).
    pub fn decode_tracks(
        &self,
        bytes: &[u8],
        skeleton: Option<&Skeleton>,
    ) -> Result<DecodedTracks> {
        let parsed = container::read(bytes, skeleton, &self.limits)?;
        let h = parsed.header;
        let skel = parsed.skeleton;
        let db = resolve_database(h.database, self.db)?;
        let n = h.frames;
        let values = n.saturating_mul(skel.channel_count());
        if values > self.limits.max_values {
            return Err(Error::LimitExceeded {
                what: "frames x channels",
                limit: self.limits.max_values as u64,
                found: values as u64,
            });
        }
        let clip = ClipParams::new(&h, &skel, db)?;
        let mut layout = MixedLayout::new();
        let symbols = register_container(&mut layout, &h, &skel, db, &clip.db_map)?;
        let entropy_limits = self.limits.container_entropy(values);
        let mut dec = MixedDecoder::new(parsed.payload, &layout, &entropy_limits)?;
        let mut tracks = Tracks {
            frames: n,
            fps: h.fps,
            rotations: vec![Vec::new(); skel.joints.len()],
            translations: vec![Vec::new(); skel.joints.len()],
        };
        let own;
        let cache = match (db, self.cache) {
            (Some(d), Some(c)) if c.serves(d) && c.len() == h.s_m => Some(c),
            (Some(d), _) => {
                // Filled lazily, dropped with this call.
                own = PrimitiveCache::new(d, h.s_m);
                Some(&own)
            }
            (None, _) => None,
        };
        let seg = SegmentDecoder {
            clip: &clip,
            cache,
            symbols: &symbols,
        };
        let mut sc = SegScratch::default();
        let mut stats = vec![JointStats::default(); skel.joints.len()];
        let mut refs = clip.joint_refs(&skel);
        for (j, jp) in clip.joints.iter().enumerate() {
            if jp.rot.is_some() {
                let track = &mut tracks.rotations[j];
                let st = &mut stats[j];
                decode_rotations(&seg, &mut dec, j, n, refs.as_mut(), &mut sc, st, track)?;
            }
            if jp.translation {
                let track = &mut tracks.translations[j];
                decode_translations(&seg, &mut dec, n, &mut sc, &mut stats[j], track)?;
            }
        }
        dec.finish()?;
        Ok(DecodedTracks {
            header: h,
            skeleton: skel,
            tracks,
            joints: stats,
        })
    }
}

/// Decodes every rotation segment of joint `j` (`n` frames in all), in the
/// cross-joint contexts of `refs` where given.
#[allow(clippy::too_many_arguments)]
fn decode_rotations(
    seg: &SegmentDecoder<'_, '_>,
    dec: &mut MixedDecoder<'_>,
    j: usize,
    n: usize,
    mut refs: Option<&mut JointRefs>,
    sc: &mut SegScratch,
    stats: &mut JointStats,
    track: &mut Vec<DQuat>,
) -> Result<()> {
    track.reserve_exact(n);
    let mut si = 0;
    let mut spans: Vec<FilterSpan> = Vec::new();
    while track.len() < n {
        let len = match seg.clip.segmentation {
            Segmentation::ZeroCrossing => {
                let m = seg
                    .symbols
                    .len
                    .ok_or_else(|| Error::malformed("segment lengths without a model"))?;
                dec.next(m)? as usize
            }
            Segmentation::Fixed => seg.clip.s_m.min(n - track.len()),
        };
        if len == 0 || len > n - track.len() {
            return Err(Error::malformed_at(
                "segment length outside the track",
                format!(
                    "segment of {len} frames at frame {} of joint `{}`",
                    track.len(),
                    seg.clip.joints[j].name
                ),
            ));
        }
        let prev = if seg.clip.is_intra(si) {
            (DQuat::IDENTITY, DQuat::IDENTITY)
        } else {
            last_two(track, DQuat::IDENTITY)
        };
        let blend = seg.clip.blend_frames(si);
        let from = BlendFrom::of(seg.clip, si, Some(last_two(track, DQuat::IDENTITY)));
        let r = refs.as_deref_mut().map(|r| (r, si));
        let on = seg
            .rotation(dec, j, len, prev, blend, from, r, sc, stats, track)?
            .filtered;
        if seg.clip.smoothing {
            spans.push(FilterSpan::after(
                spans.last(),
                len,
                on,
                seg.clip.filter_seam(si),
            ));
        }
        si += 1;
    }
    if let (true, Some(rot)) = (seg.clip.smoothing, seg.clip.joints[j].rot.as_ref()) {
        filter_track(track, &spans, &rot.dofs);
    }
    Ok(())
}

/// Decodes a translation track of `n` frames in runs of `S_M`.
fn decode_translations(
    seg: &SegmentDecoder<'_, '_>,
    dec: &mut MixedDecoder<'_>,
    n: usize,
    sc: &mut SegScratch,
    stats: &mut JointStats,
    track: &mut Vec<DVec3>,
) -> Result<()> {
    let s_m = seg.clip.s_m;
    track.reserve_exact(n);
    while track.len() < n {
        let len = s_m.min(n - track.len());
        let prev = if seg.clip.is_intra(track.len() / s_m) {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            last_two(track, DVec3::ZERO)
        };
        seg.translation(dec, len, prev, sc, stats, track)?;
    }
    Ok(())
}

/// The decoder's database if it is the one a stream names (fingerprint 0:
/// none needed).
pub(crate) fn resolve_database(wanted: u64, have: Option<&Database>) -> Result<Option<&Database>> {
    if wanted == 0 {
        return Ok(None);
    }
    match have {
        Some(db) if db.fingerprint() == wanted => Ok(Some(db)),
        Some(db) => Err(Error::DatabaseMismatch {
            expected: wanted,
            found: format!("{:016x}", db.fingerprint()),
        }),
        None => Err(Error::DatabaseMismatch {
            expected: wanted,
            found: "none".into(),
        }),
    }
}
