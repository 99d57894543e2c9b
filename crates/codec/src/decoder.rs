//! The batch decoder.

use glam::{DQuat, DVec3};
use mocap_entropy::{MixedDecoder, MixedLayout};
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::{StepGrid, Workspace};

use crate::cache::PrimitiveCache;
use crate::container::{self, Header};
use crate::encoder::{last_two, last_two_v};
use crate::error::{Error, Result};
use crate::joint::{
    apply_rotation, band_weights, coeff_classes, decode_coeffs, grid_for, predict_rotation_with,
    predict_translation, Dofs, Predictor,
};
use crate::settings::{is_intra, BodyGroup, Segmentation};
use crate::streams::{database_map, register, Streams};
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

/// Per-joint counts found while decoding (what `mocap inspect` reports).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct JointStats {
    /// Rotation segments.
    pub segments: usize,
    /// Rotation segments with a residual.
    pub residual_segments: usize,
    /// Rotation segments predicted by a primitive.
    pub primitive_segments: usize,
    /// Nonzero rotation residual coefficients.
    pub nonzero: usize,
    /// Translation segments, and those with a residual.
    pub translation_segments: (usize, usize),
}

impl JointStats {
    /// Adds another count of the same joint.
    pub fn add(&mut self, o: &JointStats) {
        self.segments += o.segments;
        self.residual_segments += o.residual_segments;
        self.primitive_segments += o.primitive_segments;
        self.nonzero += o.nonzero;
        self.translation_segments.0 += o.translation_segments.0;
        self.translation_segments.1 += o.translation_segments.1;
    }
}

/// Decodes containers written by [`Encoder`](crate::Encoder).
#[derive(Debug, Clone)]
pub struct Decoder<'a> {
    db: Option<&'a Database>,
    limits: Limits,
}

impl<'a> Decoder<'a> {
    /// A decoder with the database streams may refer to.
    pub fn new(db: Option<&'a Database>) -> Self {
        Decoder {
            db,
            limits: Limits::default(),
        }
    }

    /// Sets the limits applied to untrusted streams.
    #[must_use]
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    /// Decodes a container. `skeleton` is needed only for streams that do
    /// not embed theirs.
    pub fn decode(&self, bytes: &[u8], skeleton: Option<&Skeleton>) -> Result<Decoded> {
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
        let map = database_map(&skel, db);
        let mut layout = MixedLayout::new();
        let streams = register(&mut layout, h.s_m, db, &map)?;
        let entropy_limits = mocap_entropy::Limits {
            max_symbols: (values as u64).saturating_mul(4).saturating_add(1 << 16),
            ..mocap_entropy::Limits::default()
        };
        let mut dec = MixedDecoder::new(parsed.payload, &layout, &entropy_limits)?;
        let mut tracks = Tracks {
            frames: n,
            fps: h.fps,
            rotations: vec![Vec::new(); skel.joints.len()],
            translations: vec![Vec::new(); skel.joints.len()],
        };
        let mut sc = SegScratch::default();
        // Filled lazily, dropped with this call.
        let cache = db.map(|d| PrimitiveCache::new(d, h.s_m));
        let mut stats = vec![JointStats::default(); skel.joints.len()];
        for (j, joint) in skel.joints.iter().enumerate() {
            let mut jc = JointCtx::new(&skel, j, &h, db, map[j])?;
            jc.cache = cache.as_ref();
            if let Some(rot) = &jc.rot {
                let track = &mut tracks.rotations[j];
                track.reserve_exact(n);
                let mut si = 0;
                while track.len() < n {
                    let len = match h.segmentation {
                        Segmentation::ZeroCrossing => {
                            let m = streams.len.ok_or_else(|| {
                                Error::Malformed("segment lengths without a model".into())
                            })?;
                            dec.next(m)? as usize
                        }
                        Segmentation::Fixed => h.s_m.min(n - track.len()),
                    };
                    if len == 0 || len > n - track.len() {
                        return Err(Error::Malformed(format!(
                            "segment of {len} frames at frame {} of joint `{}`",
                            track.len(),
                            joint.name
                        )));
                    }
                    let (prev, prev2) = if is_intra(h.intra_period, si) {
                        (DQuat::IDENTITY, DQuat::IDENTITY)
                    } else {
                        last_two(track)
                    };
                    decode_rotation_segment(
                        &mut dec,
                        &streams,
                        &jc,
                        rot,
                        len,
                        (prev, prev2),
                        &mut sc,
                        &mut stats[j],
                        track,
                    )?;
                    si += 1;
                }
            }
            if joint.has_translation() {
                let grid = grid_for(h.t_pos)?;
                let track = &mut tracks.translations[j];
                track.reserve_exact(n);
                while track.len() < n {
                    let len = h.s_m.min(n - track.len());
                    let (prev, prev2) = if is_intra(h.intra_period, track.len() / h.s_m) {
                        (DVec3::ZERO, DVec3::ZERO)
                    } else {
                        last_two_v(track)
                    };
                    decode_translation_segment(
                        &mut dec,
                        &streams,
                        &grid,
                        len,
                        (prev, prev2),
                        &mut sc,
                        &mut stats[j],
                        track,
                    )?;
                }
            }
        }
        dec.finish()?;
        let motion = h.motion(&skel, &tracks, 0)?;
        Ok(Decoded {
            header: h,
            skeleton: skel,
            tracks,
            motion,
            joints: stats,
        })
    }
}

/// Reusable buffers of segment decoding.
#[derive(Debug, Default)]
pub(crate) struct SegScratch {
    ws: Workspace,
    weights: Vec<f64>,
    classes: Vec<u8>,
    pred: Vec<DQuat>,
    res: Vec<f64>,
    q: Vec<i32>,
    out: Vec<DQuat>,
    tpred: Vec<DVec3>,
}

/// Rotation constants of one joint.
#[derive(Debug, Clone)]
pub(crate) struct RotJoint {
    pub(crate) dofs: Dofs,
    pub(crate) grid: StepGrid,
}

/// What decoding a joint's segments needs besides the symbols.
#[derive(Debug, Clone)]
pub(crate) struct JointCtx<'d> {
    pub(crate) index: usize,
    pub(crate) name: String,
    /// Present when the joint has rotation DOFs.
    pub(crate) rot: Option<RotJoint>,
    pub(crate) db: Option<(&'d Database, usize)>,
    pub(crate) cache: Option<&'d PrimitiveCache>,
}

impl<'d> JointCtx<'d> {
    pub(crate) fn new(
        skel: &Skeleton,
        j: usize,
        h: &Header,
        db: Option<&'d Database>,
        db_joint: Option<usize>,
    ) -> Result<Self> {
        let joint = skel
            .joints
            .get(j)
            .ok_or_else(|| Error::Mismatch(format!("joint {j}")))?;
        let group = h.groups.get(j).copied().unwrap_or(BodyGroup::Upper);
        let bound = match group {
            BodyGroup::Lower => h.t_l,
            BodyGroup::Upper => h.t_l * h.t_u_ratio,
        };
        let rot = if joint.rotation_dofs() > 0 {
            Some(RotJoint {
                dofs: Dofs::new(joint.rotation_axes(), skel.convention),
                grid: grid_for(bound)?,
            })
        } else {
            None
        };
        Ok(JointCtx {
            index: j,
            name: joint.name.clone(),
            rot,
            db: db.zip(db_joint),
            cache: None,
        })
    }
}

/// Decodes one rotation segment of `len` frames predicted from `prev` and
/// appends it to `track`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn decode_rotation_segment(
    dec: &mut MixedDecoder<'_>,
    streams: &Streams,
    jc: &JointCtx<'_>,
    rot: &RotJoint,
    len: usize,
    (prev, prev2): (DQuat, DQuat),
    sc: &mut SegScratch,
    st: &mut JointStats,
    track: &mut Vec<DQuat>,
) -> Result<()> {
    let mode = dec.next(streams.mode)?;
    let kind = match mode / 2 {
        0 => Predictor::Hold,
        1 => Predictor::Extrapolate,
        _ => {
            let m = streams
                .prim
                .get(jc.index)
                .copied()
                .flatten()
                .ok_or_else(|| {
                    Error::Malformed(format!(
                        "primitive on joint `{}` without primitives",
                        jc.name
                    ))
                })?;
            let id = dec.next(m)?;
            if mode / 2 == 2 {
                Predictor::Primitive(id)
            } else {
                Predictor::Anchored(id)
            }
        }
    };
    let prim = match (kind, jc.db) {
        (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k))) => Some(
            db.primitive(k, id as usize)
                .ok_or_else(|| Error::Malformed(format!("primitive id {id}")))?,
        ),
        _ => None,
    };
    let resampled = match (kind, jc.db, jc.cache) {
        (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k)), Some(c))
            if c.len() == len =>
        {
            c.get(db, k, id as usize)?
        }
        _ => None,
    };
    predict_rotation_with(kind, prev, prev2, prim, resampled, len, &mut sc.pred)?;
    st.segments += 1;
    if prim.is_some() {
        st.primitive_segments += 1;
    }
    if mode % 2 == 1 {
        st.residual_segments += 1;
        let k = dec.next(streams.step)?;
        let step = rot
            .grid
            .step(k)
            .ok_or_else(|| Error::Malformed(format!("step index {k}")))?;
        sc.q.clear();
        coeff_classes(len, &mut sc.classes);
        dec.next_coeffs_ctx(streams.rot, &sc.classes, &mut sc.q)?;
        st.nonzero += sc.q.iter().filter(|v| **v != 0).count();
        band_weights(len, &mut sc.weights);
        decode_coeffs(&sc.q, len, step, &sc.weights, &mut sc.res, &mut sc.ws)?;
        apply_rotation(&sc.pred, &sc.res, &rot.dofs, &mut sc.out);
        track.extend_from_slice(&sc.out);
    } else {
        track.extend(sc.pred.iter().map(|p| rot.dofs.project(*p)));
    }
    Ok(())
}

/// Decodes one translation segment and appends it to `track`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn decode_translation_segment(
    dec: &mut MixedDecoder<'_>,
    streams: &Streams,
    grid: &StepGrid,
    len: usize,
    (prev, prev2): (DVec3, DVec3),
    sc: &mut SegScratch,
    st: &mut JointStats,
    track: &mut Vec<DVec3>,
) -> Result<()> {
    let mode = dec.next(streams.tmode)?;
    let kind = if mode / 2 == 1 {
        Predictor::Extrapolate
    } else {
        Predictor::Hold
    };
    predict_translation(kind, prev, prev2, len, &mut sc.tpred);
    st.translation_segments.0 += 1;
    if mode % 2 == 1 {
        st.translation_segments.1 += 1;
        let k = dec.next(streams.tstep)?;
        let step = grid
            .step(k)
            .ok_or_else(|| Error::Malformed(format!("step index {k}")))?;
        sc.q.clear();
        coeff_classes(len, &mut sc.classes);
        dec.next_coeffs_ctx(streams.trans, &sc.classes, &mut sc.q)?;
        band_weights(len, &mut sc.weights);
        decode_coeffs(&sc.q, len, step, &sc.weights, &mut sc.res, &mut sc.ws)?;
        for (i, p) in sc.tpred.iter().enumerate() {
            track.push(*p + DVec3::new(sc.res[3 * i], sc.res[3 * i + 1], sc.res[3 * i + 2]));
        }
    } else {
        track.extend_from_slice(&sc.tpred);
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
