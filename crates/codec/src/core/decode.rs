//! Decoding one segment of one joint, shared by the batch and the stream
//! decoder: the mirror of [`encode`](crate::core::encode).

use glam::{DQuat, DVec3};
use mocap_entropy::MixedDecoder;
use mocap_residual::Workspace;

use crate::cache::PrimitiveCache;
use crate::core::params::{ClipParams, RotParams};
use crate::core::predict::{
    apply_rotation, predict_rotation_with, predict_translation, Predictor, SeamBlend,
};
use crate::core::report::JointStats;
use crate::core::symbols::Symbols;
use crate::error::{Error, Result};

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

/// Decodes segments of a clip: its constants, the primitive cache, the
/// symbol handles.
pub(crate) struct SegmentDecoder<'a, 'd> {
    pub(crate) clip: &'a ClipParams<'d>,
    pub(crate) cache: Option<&'a PrimitiveCache>,
    pub(crate) symbols: &'a Symbols,
}

impl SegmentDecoder<'_, '_> {
    /// Decodes rotation segment of `len` frames of joint `j` predicted from
    /// the last two decoded frames, its first `blend` frames blended from
    /// their motion, and appends it to `track`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rotation(
        &self,
        dec: &mut MixedDecoder<'_>,
        j: usize,
        len: usize,
        (prev, prev2): (DQuat, DQuat),
        blend: usize,
        sc: &mut SegScratch,
        st: &mut JointStats,
        track: &mut Vec<DQuat>,
    ) -> Result<()> {
        let (name, rot) = match self.clip.joints.get(j) {
            Some(p) => (&p.name, p.rot.as_ref()),
            None => (&String::new(), None),
        };
        let rot: &RotParams = rot.ok_or_else(|| {
            Error::malformed_at(
                "rotation segment of a joint without rotation DOFs",
                format!("rotation segment of a joint without rotation DOFs: joint {j}"),
            )
        })?;
        let mode = dec.next(self.symbols.mode)?;
        let kind = match mode / 2 {
            0 => Predictor::Hold,
            1 => Predictor::Extrapolate,
            _ => {
                let m = self.symbols.prim.get(j).copied().flatten().ok_or_else(|| {
                    Error::malformed_at(
                        "primitive predictor on a joint without primitives",
                        format!(
                            "primitive predictor on a joint without primitives: joint `{name}`"
                        ),
                    )
                })?;
                let id = dec.next(m)?;
                if mode / 2 == 2 {
                    Predictor::Primitive(id)
                } else {
                    Predictor::Anchored(id)
                }
            }
        };
        // The mirror of the encoder: a hold after a hold is unblended and
        // sends no flag; any other blended segment says whether it is.
        let mut blend = SeamBlend::new(blend, prev, prev2);
        let still_hold = prev == prev2 && mode == Predictor::Hold.mode(false);
        if blend.frames() > 0 && (still_hold || dec.next(self.symbols.blend)? == 1) {
            blend = SeamBlend::new(0, prev, prev2);
        }
        let db_joint = self.clip.db_joint(rot);
        let prim = match (kind, db_joint) {
            (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k))) => {
                Some(db.primitive(k, id as usize).ok_or_else(|| {
                    Error::malformed_at(
                        "primitive id out of range",
                        format!("primitive id out of range: id {id} on joint `{name}`"),
                    )
                })?)
            }
            _ => None,
        };
        let resampled = match (kind, db_joint, self.cache) {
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
            let k = dec.next(self.symbols.step)?;
            let step = rot.grid.step(k).ok_or_else(|| {
                Error::malformed_at(
                    "step index outside the grid",
                    format!("step index outside the grid: index {k}"),
                )
            })?;
            self.coefficients(dec, self.symbols.rot, len, step, sc)?;
            st.nonzero += sc.q.iter().filter(|v| **v != 0).count();
            apply_rotation(&sc.pred, &sc.res, &rot.dofs, &mut sc.out);
        } else {
            sc.out.clear();
            sc.out.extend(sc.pred.iter().map(|p| rot.dofs.project(*p)));
        }
        blend.apply_all(&mut sc.out, &rot.dofs);
        track.extend_from_slice(&sc.out);
        Ok(())
    }

    /// Reads a block of coefficients into `sc.q` and decodes it into `sc.res`.
    fn coefficients(
        &self,
        dec: &mut MixedDecoder<'_>,
        ch: mocap_entropy::CtxChannel,
        len: usize,
        step: f64,
        sc: &mut SegScratch,
    ) -> Result<()> {
        let coder = &self.clip.coder;
        sc.q.clear();
        coder.classes(len, &mut sc.classes);
        dec.next_coeffs_ctx(ch, &sc.classes, &mut sc.q)?;
        coder.weights(len, &mut sc.weights);
        coder.decode(&sc.q, len, step, &sc.weights, &mut sc.res, &mut sc.ws)?;
        Ok(())
    }

    /// Decodes one translation segment and appends it to `track`.
    pub(crate) fn translation(
        &self,
        dec: &mut MixedDecoder<'_>,
        len: usize,
        (prev, prev2): (DVec3, DVec3),
        sc: &mut SegScratch,
        st: &mut JointStats,
        track: &mut Vec<DVec3>,
    ) -> Result<()> {
        let mode = dec.next(self.symbols.tmode)?;
        let kind = if mode / 2 == 1 {
            Predictor::Extrapolate
        } else {
            Predictor::Hold
        };
        predict_translation(kind, prev, prev2, len, &mut sc.tpred);
        st.translation_segments.0 += 1;
        if mode % 2 == 1 {
            st.translation_segments.1 += 1;
            let k = dec.next(self.symbols.tstep)?;
            let step = self.clip.trans_grid.step(k).ok_or_else(|| {
                Error::malformed_at(
                    "step index outside the grid",
                    format!("step index outside the grid: index {k}"),
                )
            })?;
            self.coefficients(dec, self.symbols.trans, len, step, sc)?;
            for (i, p) in sc.tpred.iter().enumerate() {
                track.push(*p + DVec3::new(sc.res[3 * i], sc.res[3 * i + 1], sc.res[3 * i + 2]));
            }
        } else {
            track.extend_from_slice(&sc.tpred);
        }
        Ok(())
    }
}
