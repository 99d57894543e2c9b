//! The batch decoder.

use glam::DVec3;
use mocap_entropy::{MixedDecoder, MixedLayout};
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::Workspace;

use crate::container::{self, Header};
use crate::encoder::{last_two, last_two_v};
use crate::error::{Error, Result};
use crate::joint::{
    apply_rotation, band_weights, coeff_classes, decode_coeffs, grid_for, predict_rotation,
    predict_translation, Dofs, Predictor,
};
use crate::settings::{BodyGroup, Segmentation};
use crate::streams::{database_map, register};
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
        let db = if h.database == 0 {
            None
        } else {
            match self.db {
                Some(db) if db.fingerprint() == h.database => Some(db),
                Some(db) => {
                    return Err(Error::DatabaseMismatch {
                        expected: h.database,
                        found: format!("{:016x}", db.fingerprint()),
                    })
                }
                None => {
                    return Err(Error::DatabaseMismatch {
                        expected: h.database,
                        found: "none".into(),
                    })
                }
            }
        };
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
        let mut ws = Workspace::new();
        let mut stats = vec![JointStats::default(); skel.joints.len()];
        let mut weights = Vec::new();
        let mut classes = Vec::new();
        let (mut pred, mut res, mut q, mut out, mut tpred) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (j, joint) in skel.joints.iter().enumerate() {
            let group = h.groups.get(j).copied().unwrap_or(BodyGroup::Upper);
            let bound = match group {
                BodyGroup::Lower => h.t_l,
                BodyGroup::Upper => h.t_l * h.t_u_ratio,
            };
            if joint.rotation_dofs() > 0 {
                let dofs = Dofs::new(joint.rotation_axes(), skel.convention);
                let grid = grid_for(bound)?;
                let track = &mut tracks.rotations[j];
                track.reserve_exact(n);
                while track.len() < n {
                    let len = match h.segmentation {
                        Segmentation::ZeroCrossing => dec.next(streams.len)? as usize,
                        Segmentation::Fixed => h.s_m.min(n - track.len()),
                    };
                    if len == 0 || len > n - track.len() {
                        return Err(Error::Malformed(format!(
                            "segment of {len} frames at frame {} of joint `{}`",
                            track.len(),
                            joint.name
                        )));
                    }
                    let mode = dec.next(streams.mode)?;
                    let kind = match mode / 2 {
                        0 => Predictor::Hold,
                        1 => Predictor::Extrapolate,
                        _ => {
                            let m = streams.prim[j].ok_or_else(|| {
                                Error::Malformed(format!(
                                    "primitive on joint `{}` without primitives",
                                    joint.name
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
                    let prim = match (kind, db, map[j]) {
                        (Predictor::Primitive(id) | Predictor::Anchored(id), Some(db), Some(k)) => {
                            Some(
                                db.primitive(k, id as usize).ok_or_else(|| {
                                    Error::Malformed(format!("primitive id {id}"))
                                })?,
                            )
                        }
                        _ => None,
                    };
                    let (prev, prev2) = last_two(track);
                    predict_rotation(kind, prev, prev2, prim, len, &mut pred)?;
                    let st = &mut stats[j];
                    st.segments += 1;
                    if prim.is_some() {
                        st.primitive_segments += 1;
                    }
                    if mode % 2 == 1 {
                        st.residual_segments += 1;
                        let k = dec.next(streams.step)?;
                        let step = grid
                            .step(k)
                            .ok_or_else(|| Error::Malformed(format!("step index {k}")))?;
                        q.clear();
                        coeff_classes(len, &mut classes);
                        dec.next_coeffs_ctx(streams.rot, &classes, &mut q)?;
                        stats[j].nonzero += q.iter().filter(|v| **v != 0).count();
                        band_weights(len, &mut weights);
                        decode_coeffs(&q, len, step, &weights, &mut res, &mut ws)?;
                        apply_rotation(&pred, &res, &dofs, &mut out);
                        track.extend_from_slice(&out);
                    } else {
                        track.extend(pred.iter().map(|p| dofs.project(*p)));
                    }
                }
            }
            if joint.has_translation() {
                let grid = grid_for(h.t_pos)?;
                let track = &mut tracks.translations[j];
                track.reserve_exact(n);
                while track.len() < n {
                    let len = h.s_m.min(n - track.len());
                    let mode = dec.next(streams.tmode)?;
                    let kind = if mode / 2 == 1 {
                        Predictor::Extrapolate
                    } else {
                        Predictor::Hold
                    };
                    let (prev, prev2) = last_two_v(track);
                    predict_translation(kind, prev, prev2, len, &mut tpred);
                    stats[j].translation_segments.0 += 1;
                    if mode % 2 == 1 {
                        stats[j].translation_segments.1 += 1;
                        let k = dec.next(streams.tstep)?;
                        let step = grid
                            .step(k)
                            .ok_or_else(|| Error::Malformed(format!("step index {k}")))?;
                        q.clear();
                        coeff_classes(len, &mut classes);
                        dec.next_coeffs_ctx(streams.trans, &classes, &mut q)?;
                        band_weights(len, &mut weights);
                        decode_coeffs(&q, len, step, &weights, &mut res, &mut ws)?;
                        for (i, p) in tpred.iter().enumerate() {
                            track.push(*p + DVec3::new(res[3 * i], res[3 * i + 1], res[3 * i + 2]));
                        }
                    } else {
                        track.extend_from_slice(&tpred);
                    }
                }
            }
        }
        dec.finish()?;
        let mut motion = tracks.to_motion(&skel, h.angle, None)?;
        motion.frame_time = h.frame_time;
        motion.fps = h.fps;
        motion.first_frame_number = h.first_frame_number;
        motion.amc_header = h.amc_header.clone();
        Ok(Decoded {
            header: h,
            skeleton: skel,
            tracks,
            motion,
            joints: stats,
        })
    }
}
