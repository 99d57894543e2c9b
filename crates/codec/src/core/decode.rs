//! Decoding one segment of one joint, shared by the batch and the stream
//! decoder: the mirror of [`encode`](crate::core::encode).

use glam::{DQuat, DVec3};
use mocap_entropy::MixedDecoder;
use mocap_residual::Workspace;

use crate::cache::PrimitiveCache;
use crate::core::params::{ClipParams, RotParams};
use crate::core::predict::{
    compose, predict_rotation_with, predict_translation, Predictor, SeamBlend,
};
use crate::core::refs::JointRefs;
use crate::core::report::JointStats;
use crate::core::symbols::Symbols;
use crate::error::{Error, Result};

/// Reusable buffers of segment decoding.
#[derive(Debug, Default)]
pub(crate) struct SegScratch {
    ws: Workspace,
    /// Segment length `weights` and `classes` were computed for: they depend
    /// only on it and on the clip's band weights (`band_weights`), and
    /// almost every segment has `S_M` frames.
    band_len: Option<usize>,
    band_weights: Vec<f64>,
    weights: Vec<f64>,
    classes: Vec<u8>,
    pred: Vec<DQuat>,
    res: Vec<f64>,
    q: Vec<i32>,
    /// Cross-joint reference states of the block being read.
    states: Vec<u8>,
    tpred: Vec<DVec3>,
}

impl SegScratch {
    /// Makes `classes` and `weights` those of a `len`-frame segment.
    fn bands(&mut self, coder: &mocap_residual::ResidualCoder, len: usize) {
        if self.band_len != Some(len) || self.band_weights != coder.band_weights() {
            coder.classes(len, &mut self.classes);
            coder.weights(len, &mut self.weights);
            self.band_len = Some(len);
            self.band_weights.clear();
            self.band_weights.extend_from_slice(coder.band_weights());
        }
    }

    /// Mutable access to the quantized coefficients (for a caller that
    /// stores them and decodes them later).
    pub(crate) fn coefficients_mut(&mut self) -> &mut Vec<i32> {
        &mut self.q
    }
}

/// Decodes segments of a clip: its constants, the primitive cache, the
/// symbol handles.
pub(crate) struct SegmentDecoder<'a, 'd> {
    pub(crate) clip: &'a ClipParams<'d>,
    pub(crate) cache: Option<&'a PrimitiveCache>,
    pub(crate) symbols: &'a Symbols,
}

/// What a rotation segment's seam blend continues.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum BlendFrom {
    /// The prediction state (a segment predicted from the previous one).
    Prediction,
    /// These decoded frames before the segment (newest first): an intra
    /// segment's blended seam ([`ClipParams::intra_blended`]).
    Frames(DQuat, DQuat),
    /// An intra segment's blended seam whose previous frames the decoder
    /// lacks (a lost packet, a late join): its blend flag is read, its
    /// first frames are left unblended for the caller to conceal.
    Unknown,
}

impl BlendFrom {
    /// The blend of rotation segment `index` of a track whose last two
    /// decoded frames are `last` (`None`: unknown).
    pub(crate) fn of(clip: &ClipParams<'_>, index: usize, last: Option<(DQuat, DQuat)>) -> Self {
        match (clip.intra_blended(index), last) {
            (false, _) => BlendFrom::Prediction,
            (true, Some((a, b))) => BlendFrom::Frames(a, b),
            (true, None) => BlendFrom::Unknown,
        }
    }

    /// Whether prediction state `prev` reads as a hold after a hold: two
    /// equal frames, and not an intra segment's blended seam (the encoder's
    /// rule).
    pub(crate) fn equal(self, prev: (DQuat, DQuat)) -> bool {
        self == BlendFrom::Prediction && prev.0 == prev.1
    }
}

/// The head of a segment as the stream states it: predictor, whether the
/// seam blend applies (rotations only) and the residual's quantizer step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RotHead {
    /// The predictor.
    pub(crate) kind: Predictor,
    /// Seam blend frames applied (0 where the stream turned it off).
    pub(crate) blend: usize,
    /// Quantizer step when a residual follows.
    pub(crate) step: Option<f64>,
    /// The segment's frames are filtered (see [`crate::core::filter`]).
    pub(crate) filtered: bool,
}

impl SegmentDecoder<'_, '_> {
    /// Decodes rotation segment of `len` frames of joint `j` predicted from
    /// prediction state `prev` (the last two decoded frames, or an intra
    /// segment's), its first `blend` frames blended from the motion `from`
    /// says, and appends it to `track`. Returns the segment's head (whether
    /// it is filtered, how many frames are blended). With `refs`, the
    /// coefficients are read in cross-joint contexts, as segment `segment`,
    /// and kept for the joints that refer to this one.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rotation(
        &self,
        dec: &mut MixedDecoder<'_>,
        j: usize,
        len: usize,
        prev: (DQuat, DQuat),
        blend: usize,
        from: BlendFrom,
        refs: Option<(&mut JointRefs, usize)>,
        sc: &mut SegScratch,
        st: &mut JointStats,
        track: &mut Vec<DQuat>,
    ) -> Result<RotHead> {
        let head = self.rotation_head(dec, j, blend, || from.equal(prev))?;
        if let Some(step) = head.step {
            st.residual_segments += 1;
            let ch = self.symbols.rot_of(j);
            match refs {
                Some((refs, segment)) => {
                    self.read_referenced(dec, ch, len, (refs, j, segment), sc)?;
                }
                None => self.read_coefficients(dec, ch, len, sc)?,
            }
            st.nonzero += sc.q.iter().filter(|v| **v != 0).count();
            self.dequantize(len, step, sc)?;
        }
        st.segments += 1;
        st.filtered_segments += usize::from(head.filtered);
        if matches!(head.kind, Predictor::Primitive(_) | Predictor::Anchored(_)) {
            st.primitive_segments += 1;
        }
        self.rotation_frames(j, &head, len, prev, from, 0..len, sc, track)?;
        Ok(head)
    }

    /// The rotation parameters of joint `j` (an error for a joint without
    /// rotation DOFs).
    fn rot_params(&self, j: usize) -> Result<(&str, &RotParams)> {
        match self.clip.joints.get(j) {
            Some(p) => match p.rot.as_ref() {
                Some(r) => Ok((&p.name, r)),
                None => Err(Error::malformed_at(
                    "rotation segment of a joint without rotation DOFs",
                    format!("rotation segment of a joint without rotation DOFs: joint {j}"),
                )),
            },
            None => Err(Error::malformed_at(
                "rotation segment of a joint without rotation DOFs",
                format!("rotation segment of a joint without rotation DOFs: joint {j}"),
            )),
        }
    }

    /// Reads the head of a rotation segment of joint `j` (mode, primitive
    /// id, blend flag, step index), `blend` frames blended unless the stream
    /// says otherwise; `prev_equal` (whether the last two decoded frames are
    /// equal) is asked only where a blend flag may follow.
    pub(crate) fn rotation_head(
        &self,
        dec: &mut MixedDecoder<'_>,
        j: usize,
        blend: usize,
        prev_equal: impl FnOnce() -> bool,
    ) -> Result<RotHead> {
        let (name, rot) = self.rot_params(j)?;
        let mode = dec.next(self.symbols.mode_of(j))?;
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
        let mut blend = blend;
        let hold_plain = mode == Predictor::Hold.mode(false);
        let still = hold_plain && (blend > 0 || self.clip.smoothing) && prev_equal();
        if blend > 0 && (still || dec.next(self.symbols.blend)? == 1) {
            blend = 0;
        }
        // A hold after a hold reads as filtered and sends no flag.
        let filtered = match (self.clip.smoothing, self.symbols.filter) {
            (false, _) => false,
            (true, _) if still => true,
            (true, Some(m)) => dec.next(m)? == 0,
            (true, None) => return Err(Error::internal("filter flag without a model")),
        };
        if let (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k))) =
            (kind, self.clip.db_joint(rot))
        {
            if db.primitive(k, id as usize).is_none() {
                return Err(Error::malformed_at(
                    "primitive id out of range",
                    format!("primitive id out of range: id {id} on joint `{name}`"),
                ));
            }
        }
        let step = if mode % 2 == 1 {
            let k = dec.next(self.symbols.step)?;
            Some(rot.grid.step(k).ok_or_else(|| {
                Error::malformed_at(
                    "step index outside the grid",
                    format!("step index outside the grid: index {k}"),
                )
            })?)
        } else {
            None
        };
        Ok(RotHead {
            kind,
            blend,
            step,
            filtered,
        })
    }

    /// Appends frames `want` of the rotation segment of `len` frames of joint
    /// `j` with head `head`, predicted from prediction state `prev`, blended
    /// from what `from` says; a residual must be in `sc.res` (see
    /// [`dequantize`](Self::dequantize)). Frames are computed one by one, so
    /// any subrange has the bits of the whole segment.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rotation_frames(
        &self,
        j: usize,
        head: &RotHead,
        len: usize,
        (prev, prev2): (DQuat, DQuat),
        from: BlendFrom,
        want: std::ops::Range<usize>,
        sc: &mut SegScratch,
        track: &mut Vec<DQuat>,
    ) -> Result<()> {
        let (_, rot) = self.rot_params(j)?;
        let kind = head.kind;
        let db_joint = self.clip.db_joint(rot);
        let prim = match (kind, db_joint) {
            (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k))) => {
                db.primitive(k, id as usize)
            }
            _ => None,
        };
        // A hold predicts `prev` on every frame: no prediction buffer.
        let hold = kind == Predictor::Hold;
        let want = want.start.min(len)..want.end.min(len);
        if !hold {
            let resampled = match (kind, db_joint, self.cache) {
                (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k)), Some(c))
                    if c.len() == len =>
                {
                    c.get(db, k, id as usize)?
                }
                _ => None,
            };
            // Only the frames rebuilt: `sc.pred[i]` is frame `want.start + i`.
            predict_rotation_with(
                kind,
                prev,
                prev2,
                prim,
                resampled,
                len,
                want.clone(),
                &mut sc.pred,
            )?;
        }
        let dofs = &rot.dofs;
        // Decoded straight into the track; the blend then rewrites its first
        // frames in place.
        let start = track.len();
        if head.step.is_some() {
            // The arithmetic of `apply_rotation`.
            let res = sc.res.get(3 * want.start..3 * want.end).unwrap_or(&[]);
            if hold {
                compose(|_| prev, res, track);
            } else {
                let pred = &sc.pred[..];
                let res = res.get(..3 * pred.len()).unwrap_or(res);
                compose(|i| pred[i], res, track);
            }
            dofs.project_slice(&mut track[start..]);
        } else if hold {
            // Every frame is the same projection: computed once.
            let q = dofs.project(prev);
            track.extend(std::iter::repeat(q).take(want.len()));
        } else {
            track.extend_from_slice(&sc.pred);
            dofs.project_slice(&mut track[start..]);
        }
        let blend_from = match from {
            BlendFrom::Prediction => Some((prev, prev2)),
            BlendFrom::Frames(a, b) => Some((a, b)),
            BlendFrom::Unknown => None,
        };
        if let (true, Some((b, b2))) = (head.blend > want.start, blend_from) {
            SeamBlend::new(head.blend, b, b2).apply_from(want.start, &mut track[start..], dofs);
        }
        Ok(())
    }

    /// Reads a block of coefficients of a `len`-frame segment into `sc.q`.
    pub(crate) fn read_coefficients(
        &self,
        dec: &mut MixedDecoder<'_>,
        ch: mocap_entropy::CtxChannel,
        len: usize,
        sc: &mut SegScratch,
    ) -> Result<()> {
        sc.q.clear();
        sc.bands(&self.clip.coder, len);
        dec.next_coeffs_ctx(ch, &sc.classes, &mut sc.q)?;
        Ok(())
    }

    /// Reads the rotation coefficients of segment `segment` of joint `j`, of
    /// `len` frames, into `sc.q`, in the cross-joint contexts of `refs`,
    /// and keeps them there for the joints that refer to `j`.
    pub(crate) fn read_referenced(
        &self,
        dec: &mut MixedDecoder<'_>,
        ch: mocap_entropy::CtxChannel,
        len: usize,
        (refs, j, segment): (&mut JointRefs, usize, usize),
        sc: &mut SegScratch,
    ) -> Result<()> {
        sc.q.clear();
        sc.bands(&self.clip.coder, len);
        refs.states(j, segment, sc.classes.len(), &mut sc.states);
        dec.next_coeffs_ctx_refs(ch, &sc.classes, &sc.states, &mut sc.q)?;
        refs.keep(j, segment, &sc.q);
        Ok(())
    }

    /// Decodes the coefficients in `sc.q` of a `len`-frame segment into the
    /// residual `sc.res`.
    pub(crate) fn dequantize(&self, len: usize, step: f64, sc: &mut SegScratch) -> Result<()> {
        let coder = &self.clip.coder;
        sc.bands(coder, len);
        coder.decode(&sc.q, len, step, &sc.weights, &mut sc.res, &mut sc.ws)?;
        Ok(())
    }

    /// [`dequantize`](Self::dequantize) for frames `frames` of the segment
    /// alone: their residual values are those `dequantize` gives, bit for
    /// bit, the other frames' are unspecified (random access, which
    /// rebuilds a few frames of a segment).
    pub(crate) fn dequantize_frames(
        &self,
        len: usize,
        step: f64,
        frames: std::ops::Range<usize>,
        sc: &mut SegScratch,
    ) -> Result<()> {
        let coder = &self.clip.coder;
        sc.bands(coder, len);
        let frames = frames.start.min(len)..frames.end.min(len);
        coder.decode_frames(
            &sc.q,
            len,
            step,
            &sc.weights,
            frames,
            &mut sc.res,
            &mut sc.ws,
        )?;
        Ok(())
    }

    /// Decodes one translation segment and appends it to `track`.
    pub(crate) fn translation(
        &self,
        dec: &mut MixedDecoder<'_>,
        len: usize,
        prev: (DVec3, DVec3),
        sc: &mut SegScratch,
        st: &mut JointStats,
        track: &mut Vec<DVec3>,
    ) -> Result<()> {
        let head = self.translation_head(dec)?;
        st.translation_segments.0 += 1;
        if let Some(step) = head.step {
            st.translation_segments.1 += 1;
            self.read_coefficients(dec, self.symbols.trans, len, sc)?;
            self.dequantize(len, step, sc)?;
        }
        self.translation_frames(&head, len, prev, 0..len, sc, track);
        Ok(())
    }

    /// Reads the head of a translation segment: mode and step.
    pub(crate) fn translation_head(&self, dec: &mut MixedDecoder<'_>) -> Result<RotHead> {
        let mode = dec.next(self.symbols.tmode)?;
        let kind = if mode / 2 == 1 {
            Predictor::Extrapolate
        } else {
            Predictor::Hold
        };
        let step = if mode % 2 == 1 {
            let k = dec.next(self.symbols.tstep)?;
            Some(self.clip.trans_grid.step(k).ok_or_else(|| {
                Error::malformed_at(
                    "step index outside the grid",
                    format!("step index outside the grid: index {k}"),
                )
            })?)
        } else {
            None
        };
        Ok(RotHead {
            kind,
            blend: 0,
            step,
            filtered: false,
        })
    }

    /// Appends frames `want` of a translation segment of `len` frames with
    /// head `head` predicted from `prev`; a residual must be in `sc.res`.
    pub(crate) fn translation_frames(
        &self,
        head: &RotHead,
        len: usize,
        (prev, prev2): (DVec3, DVec3),
        want: std::ops::Range<usize>,
        sc: &mut SegScratch,
        track: &mut Vec<DVec3>,
    ) {
        predict_translation(head.kind, prev, prev2, len, &mut sc.tpred);
        let want = want.start.min(len)..want.end.min(len);
        let pred = sc.tpred.get(want.clone()).unwrap_or(&[]);
        if head.step.is_some() {
            let res = sc.res.get(3 * want.start..).unwrap_or(&[]).chunks_exact(3);
            track.extend(
                pred.iter()
                    .zip(res)
                    .map(|(p, r)| *p + DVec3::new(r[0], r[1], r[2])),
            );
        } else {
            track.extend_from_slice(pred);
        }
    }
}
