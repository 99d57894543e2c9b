//! Coding one segment of one joint, shared by the batch and the stream
//! encoder: prediction candidates, the bounded residual search against the
//! decoded, DOF-projected result, refinement, symbols, and the
//! reconstruction the decoder will reproduce.

use glam::{DQuat, DVec3};
use mocap_entropy::{CtxChannel, MixedEncoder, ModelId};
use mocap_io::rotation::distance;
use mocap_residual::{cost_estimate, RefineScratch, StepChoice, Workspace};

use crate::cache::PrimitiveCache;
use crate::core::filter::{FilterSpan, SegFilter};
use crate::core::params::{ClipParams, RotParams};
use crate::core::predict::{
    apply_rotation, log, predict_rotation_with, predict_translation, Dofs, Predictor, SeamBlend,
    PRIMITIVE_FRAMES,
};
use crate::core::refs::JointRefs;
use crate::core::report::JointReport;
use crate::core::symbols::Symbols;
use crate::core::tally::{SymbolKind, Tally};
use crate::error::{Error, Result};
use crate::settings::{ResidualMode, Segmentation};

/// Predictors whose residual is fully coded to compare their cost.
const CODED_CANDIDATES: usize = 4;

/// The entropy encoder plus what observes the symbols going into it.
pub(crate) struct Sink {
    pub(crate) enc: MixedEncoder,
    /// Bit estimates for reports (batch only).
    pub(crate) tally: Option<Tally>,
    /// Symbol statistics for training stream models.
    pub(crate) rec: Option<crate::stream::models::Recorder>,
    /// Joint the symbols belong to (for the tally and the references).
    pub(crate) joint: usize,
    /// Rotation segment of the joint the symbols belong to (for the
    /// references).
    pub(crate) segment: usize,
    /// Where set, rotation coefficients are coded in the contexts of their
    /// reference joints' (containers with cross-joint contexts).
    pub(crate) refs: Option<JointRefs>,
    /// The reference states of the block being coded.
    states: Vec<u8>,
    /// When set, symbols are logged here instead of coded, so joints can be
    /// worked on in parallel and their symbols replayed in joint order.
    log: Option<Vec<Event>>,
    /// Unset, symbols reach the observers (tally, recorder) but not the
    /// encoder.
    code: bool,
}

/// A symbol a logging [`Sink`] held back.
#[derive(Debug, Clone)]
pub(crate) enum Event {
    Symbol(SymbolKind, ModelId, u32),
    /// A coefficient block: kind, channel, values, classes, and the
    /// rotation segment it was coded in.
    Coeffs(SymbolKind, CtxChannel, Vec<i32>, Vec<u8>, usize),
}

impl Sink {
    /// A sink around `enc` that observes nothing.
    pub(crate) fn new(enc: MixedEncoder) -> Self {
        Sink {
            enc,
            tally: None,
            rec: None,
            joint: 0,
            segment: 0,
            refs: None,
            states: Vec::new(),
            log: None,
            code: true,
        }
    }

    /// A sink whose symbols only reach its observers (set the tally after).
    pub(crate) fn observing() -> Self {
        Sink {
            code: false,
            ..Sink::new(MixedEncoder::new())
        }
    }

    /// This sink coding rotation coefficients with `refs`' cross-joint
    /// contexts where given.
    pub(crate) fn with_refs(mut self, refs: Option<JointRefs>) -> Self {
        self.refs = refs;
        self
    }

    /// A sink that logs symbols for a later [`Sink::replay`].
    pub(crate) fn logging() -> Self {
        Sink {
            log: Some(Vec::new()),
            ..Sink::new(MixedEncoder::new())
        }
    }

    /// The symbols a logging sink held back.
    pub(crate) fn into_log(self) -> Vec<Event> {
        self.log.unwrap_or_default()
    }

    /// Codes logged symbols as if they were pushed now, for joint `joint`.
    pub(crate) fn replay(&mut self, joint: usize, events: &[Event]) -> Result<()> {
        self.joint = joint;
        for e in events {
            match e {
                Event::Symbol(kind, model, symbol) => self.push(*kind, *model, *symbol)?,
                Event::Coeffs(kind, ch, values, classes, segment) => {
                    self.segment = *segment;
                    self.coeffs(*kind, *ch, values, classes)?
                }
            }
        }
        Ok(())
    }

    /// Codes symbols logged under `from` for joint `joint` with the models
    /// and channels of `to` that code the same things.
    pub(crate) fn replay_into(
        &mut self,
        joint: usize,
        events: &[Event],
        from: &Symbols,
        to: &Symbols,
    ) -> Result<()> {
        self.joint = joint;
        let unmapped = || Error::internal("a logged symbol has no model in the other layout");
        for e in events {
            match e {
                Event::Symbol(kind, model, symbol) => {
                    let m = from.model_in(to, joint, *model).ok_or_else(unmapped)?;
                    self.push(*kind, m, *symbol)?;
                }
                Event::Coeffs(kind, ch, values, classes, segment) => {
                    let c = from.channel_in(to, joint, *ch).ok_or_else(unmapped)?;
                    self.segment = *segment;
                    self.coeffs(*kind, c, values, classes)?;
                }
            }
        }
        Ok(())
    }

    pub(crate) fn push(&mut self, kind: SymbolKind, model: ModelId, symbol: u32) -> Result<()> {
        if let Some(log) = &mut self.log {
            log.push(Event::Symbol(kind, model, symbol));
            return Ok(());
        }
        if let Some(t) = &mut self.tally {
            t.symbol(self.joint, kind, u32::from(model.0), symbol);
        }
        if let Some(r) = &mut self.rec {
            r.symbol(model, symbol);
        }
        if !self.code {
            return Ok(());
        }
        Ok(self.enc.push(model, symbol)?)
    }

    fn coeffs(
        &mut self,
        kind: SymbolKind,
        ch: CtxChannel,
        values: &[i32],
        classes: &[u8],
    ) -> Result<()> {
        if let Some(log) = &mut self.log {
            log.push(Event::Coeffs(
                kind,
                ch,
                values.to_vec(),
                classes.to_vec(),
                self.segment,
            ));
            return Ok(());
        }
        if let Some(t) = &mut self.tally {
            t.coeffs(self.joint, kind, u32::from(ch.0), values);
        }
        if !self.code && self.rec.is_none() {
            return Ok(());
        }
        let states: &[u8] = match (&mut self.refs, kind) {
            (Some(refs), SymbolKind::RotationCoeffs) => {
                refs.code(self.joint, self.segment, values, &mut self.states);
                &self.states
            }
            _ => &[],
        };
        if let Some(r) = &mut self.rec {
            r.block(ch, values, classes, states)?;
        }
        if !self.code {
            return Ok(());
        }
        Ok(self.enc.push_coeffs_ctx_refs(ch, values, classes, states)?)
    }
}

/// Reusable buffers of the per-segment work, and the per-joint search hints.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    pred: Vec<DQuat>,
    norm: Vec<DQuat>,
    /// The decoded rotation segment after a call.
    pub(crate) out: Vec<DQuat>,
    /// The decoded translation segment after a call.
    pub(crate) tout: Vec<DVec3>,
    res: Vec<f64>,
    dec: Vec<f64>,
    weights: Vec<f64>,
    classes: Vec<u8>,
    tpred: Vec<DVec3>,
    /// Decoded frames of a prediction under test.
    x: Vec<DQuat>,
    memo: FrameMemo,
    near: NearTarget,
    /// The references of the search's choice, for its refinement.
    chosen: ChosenReferences,
    /// The refinement's moving reference.
    moving: MovingReference,
    ws: Workspace,
    refine: RefineScratch,
    /// Step index of the joint's previous rotation residual (search hint).
    pub(crate) last_step: Option<u32>,
    /// Same for translation residuals.
    pub(crate) last_tstep: Option<u32>,
    /// How much the bound of the segment being coded is cut: how far the
    /// target it is given strays from the input (parent compensation).
    pub(crate) bound_cut: f64,
}

/// A predictor that missed the bound, with its prediction.
struct Candidate {
    predictor: Predictor,
    pred: Vec<DQuat>,
}

/// How a segment is coded, before anything is sent.
struct Decision {
    plan: Plan,
    blend: SeamBlend,
    /// The blend fallback flag, where one is sent.
    flag: Option<u32>,
    /// A hold after a hold, unblended, sent as its mode alone.
    still: bool,
    /// The prediction state is a hold after a hold (two equal frames, not
    /// an intra segment's blended seam).
    equal: bool,
}

/// What one segment's seam sees of its track: the filter inputs (see
/// [`SegFilter::new`]) and what an intra segment's blend continues.
pub(crate) struct FilterInput<'a> {
    /// The track's previous segment.
    pub(crate) prev: Option<&'a FilterSpan>,
    /// Whether the seam before the segment may be open at all.
    pub(crate) seam: bool,
    /// The original frame before the segment.
    pub(crate) orig_prev: DQuat,
    /// For an intra segment whose first frames are blended
    /// ([`ClipParams::intra_blended`]), the last two decoded frames before
    /// it (newest first); its prediction state stays intra.
    pub(crate) blend_from: Option<(DQuat, DQuat)>,
}

/// How a segment is coded.
enum Plan {
    /// This prediction is within the bound unchanged.
    Hit(Predictor),
    /// This candidate's residual, quantized.
    Residual(Candidate, StepChoice),
}

/// A candidate whose residual met the bound.
struct CodedCandidate {
    /// Estimated bits (coefficients and side information).
    cost: f64,
    /// Index into the candidates.
    candidate: usize,
    choice: StepChoice,
}

/// Codes segments of a clip: its constants, the primitive cache, the symbol
/// handles.
pub(crate) struct SegmentEncoder<'a, 'd> {
    pub(crate) clip: &'a ClipParams<'d>,
    pub(crate) cache: Option<&'a PrimitiveCache>,
    pub(crate) symbols: &'a Symbols,
}

impl SegmentEncoder<'_, '_> {
    /// Codes rotation segment `seg` of joint `j` predicted from the last
    /// two decoded frames, its first `blend` frames blended from their
    /// motion, filtered where `filt` allows (see [`crate::core::filter`]);
    /// leaves the decoded segment (before the filter) in `sc.out` and
    /// returns the segment's filter. The bound is the joint's less
    /// `sc.bound_cut`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rotation(
        &self,
        j: usize,
        seg: &[DQuat],
        prevs: (DQuat, DQuat),
        blend: usize,
        filt: &FilterInput<'_>,
        sink: &mut Sink,
        sc: &mut Scratch,
        rep: &mut JointReport,
    ) -> Result<SegFilter> {
        let rot = self.clip.joints[j]
            .rot
            .as_ref()
            .ok_or_else(|| Error::Mismatch(format!("joint {j} has no rotation DOFs")))?;
        let cut;
        let rot = if sc.bound_cut > 0.0 {
            cut = RotParams {
                bound: rot.bound - sc.bound_cut,
                ..rot.clone()
            };
            &cut
        } else {
            rot
        };
        let len = seg.len();
        if self.clip.segmentation == Segmentation::ZeroCrossing {
            let m = self
                .symbols
                .len
                .ok_or_else(|| Error::internal("no length model"))?;
            sink.push(SymbolKind::Length, m, len as u32)?;
        }
        rep.segments += 1;
        // Filtered where the bound allows it, else as decoded (and said so).
        let attempts: &[bool] = if self.clip.smoothing {
            &[true, false]
        } else {
            &[false]
        };
        for &on in attempts {
            let fl = SegFilter::new(filt.prev, on, filt.seam, prevs, filt.orig_prev);
            // A hold after a hold reads as filtered without a flag, so it
            // is no choice of the unfiltered attempt.
            let exclude_still = self.clip.smoothing && !on;
            if let Some(d) = self.decide(
                rot,
                seg,
                prevs,
                blend,
                filt.blend_from,
                &fl,
                exclude_still,
                sc,
            )? {
                self.emit(j, rot, seg, d, &fl, sink, sc, rep)?;
                return Ok(fl);
            }
        }
        Err(Error::BoundNotMet(format!(
            "joint `{}`: rotation bound {} unreachable",
            rep.name, rot.bound
        )))
    }

    /// How a segment is coded under filter `fl`, or `None` when nothing
    /// meets the bound; `blend_from` as in [`FilterInput`].
    #[allow(clippy::too_many_arguments)]
    fn decide(
        &self,
        rot: &RotParams,
        seg: &[DQuat],
        (prev, prev2): (DQuat, DQuat),
        blend: usize,
        blend_from: Option<(DQuat, DQuat)>,
        fl: &SegFilter,
        exclude_still: bool,
        sc: &mut Scratch,
    ) -> Result<Option<Decision>> {
        let len = seg.len();
        let (b, b2) = blend_from.unwrap_or((prev, prev2));
        let mut blend = SeamBlend::new(blend, b, b2);
        // A hold after a hold needs no blend (it would only add rounding) and
        // sends no flag: the most common segment of slow motion stays free.
        // An intra segment's equal prediction state is no hold after a hold.
        let equal = prev == prev2 && blend_from.is_none();
        let still = blend.frames() > 0 && equal;
        if still && !exclude_still {
            let none = SeamBlend::new(0, prev, prev2);
            sc.pred.clear();
            sc.pred.resize(len, prev);
            if prediction_ok(&sc.pred, seg, &rot.dofs, &none, fl, rot.bound, &mut sc.x) {
                return Ok(Some(Decision {
                    plan: Plan::Hit(Predictor::Hold),
                    blend: none,
                    flag: None,
                    still: true,
                    equal,
                }));
            }
        }
        let no_still_hit = still || (exclude_still && equal);
        let mut plan = self.plan(rot, seg, (prev, prev2), &blend, no_still_hit, fl, sc)?;
        let mut flag = None;
        if blend.frames() > 0 {
            // Coded unblended (and said so) where the blended frames cannot
            // meet the bound, or where only the blend stops a prediction
            // from meeting it unchanged: continuing the previous segment's
            // last change can lead a hold astray (noise after a residual
            // segment), and a residual costs far more than the flag.
            let fallback = match plan {
                None => true,
                Some(Plan::Hit(_)) => false,
                Some(Plan::Residual(..)) => {
                    let none = SeamBlend::new(0, b, b2);
                    self.hit(rot, seg, (prev, prev2), &none, fl, sc)?.is_some()
                }
            };
            flag = Some(u32::from(fallback));
            if fallback {
                blend = SeamBlend::new(0, b, b2);
                plan = self.plan(rot, seg, (prev, prev2), &blend, no_still_hit, fl, sc)?;
            }
        }
        Ok(plan.map(|plan| Decision {
            plan,
            blend,
            flag,
            still: false,
            equal,
        }))
    }

    /// Sends decision `d` and leaves the decoded segment in `sc.out`.
    #[allow(clippy::too_many_arguments)]
    fn emit(
        &self,
        j: usize,
        rot: &RotParams,
        seg: &[DQuat],
        d: Decision,
        fl: &SegFilter,
        sink: &mut Sink,
        sc: &mut Scratch,
        rep: &mut JointReport,
    ) -> Result<()> {
        let len = seg.len();
        let Decision {
            plan,
            blend,
            flag,
            still,
            equal,
        } = d;
        if still {
            sink.push(
                SymbolKind::Mode,
                self.symbols.mode_of(j),
                Predictor::Hold.mode(false),
            )?;
            sc.out.clear();
            sc.out.extend_from_slice(&sc.pred);
            rot.dofs.project_slice(&mut sc.out);
            return Ok(());
        }
        // The filter flag, except on a hold after a hold (read as filtered).
        let filter_flag = |predictor: Predictor, residual: bool| {
            let implicit = predictor == Predictor::Hold && !residual && equal;
            (self.clip.smoothing && !implicit).then_some(u32::from(!fl.on))
        };
        let (predictor, pred, choice) = match plan {
            Plan::Hit(c) => {
                sink.push(SymbolKind::Mode, self.symbols.mode_of(j), c.mode(false))?;
                self.push_primitive(sink, j, c, rep)?;
                if let Some(f) = flag {
                    sink.push(SymbolKind::Mode, self.symbols.blend, f)?;
                }
                if let Some(f) = filter_flag(c, false) {
                    sink.push(SymbolKind::Mode, self.filter_model()?, f)?;
                }
                sc.out.clear();
                sc.out.extend_from_slice(&sc.pred);
                rot.dofs.project_slice(&mut sc.out);
                blend.apply_all(&mut sc.out, &rot.dofs);
                return Ok(());
            }
            Plan::Residual(c, choice) => (c.predictor, c.pred, choice),
        };
        let pred = &pred;
        sink.push(
            SymbolKind::Mode,
            self.symbols.mode_of(j),
            predictor.mode(true),
        )?;
        self.push_primitive(sink, j, predictor, rep)?;
        if let Some(f) = flag {
            sink.push(SymbolKind::Mode, self.symbols.blend, f)?;
        }
        if let Some(f) = filter_flag(predictor, true) {
            sink.push(SymbolKind::Mode, self.filter_model()?, f)?;
        }
        rep.residual_segments += 1;
        let StepChoice {
            index,
            quantized: mut q,
        } = choice;
        let step = rot.grid.step(index).unwrap_or(1.0);
        if self.clip.residual == ResidualMode::Bounded {
            let check = FrameCheck::new(rot, pred, seg, &blend, fl);
            // The refinement's trials are compared with the residual the
            // search coded (the target) and with the search's choice, whose
            // exact distances the search's check left (else computed here).
            if !sc.chosen.take_into(&mut sc.near, predictor, index, &q) {
                residual_target(pred, seg, &blend, rot.bound, &mut sc.res);
                sc.near.prepare(&sc.res, &check);
                self.clip.coder.weights(len, &mut sc.weights);
                self.clip
                    .coder
                    .decode(&q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
                sc.near.add(&sc.dec, &check);
            }
            let unrefined = q.clone();
            self.refine(&check, &mut q, step, sc)?;
            // The sufficient test passes only frames the exact test passes
            // near a joint's DOFs, not everywhere; the refined coefficients
            // are checked exactly, and should they fail, the search's choice
            // (checked exactly in `code_candidates`) is refined again with
            // exact tests alone.
            if !self.exactly_ok(&check, &q, step, sc)? {
                q.copy_from_slice(&unrefined);
                sc.near.clear();
                self.refine(&check, &mut q, step, sc)?;
            }
        }
        sink.push(SymbolKind::Step, self.symbols.step, index)?;
        sc.last_step = Some(index);
        self.clip.coder.classes(len, &mut sc.classes);
        sink.coeffs(
            SymbolKind::RotationCoeffs,
            self.symbols.rot_of(j),
            &q,
            &sc.classes,
        )?;
        rep.coefficients += q.len();
        rep.nonzero += q.iter().filter(|v| **v != 0).count();
        self.clip.coder.weights(len, &mut sc.weights);
        self.clip
            .coder
            .decode(&q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
        apply_rotation(pred, &sc.dec, &rot.dofs, &mut sc.out);
        blend.apply_all(&mut sc.out, &rot.dofs);
        Ok(())
    }

    /// Refines the coefficients `q` of a residual coded at `step` (see
    /// `ResidualCoder::refine_windowed_in`) against `check`, with the
    /// sufficient test `sc.near`.
    fn refine(
        &self,
        check: &FrameCheck<'_>,
        q: &mut [i32],
        step: f64,
        sc: &mut Scratch,
    ) -> Result<()> {
        let len = check.seg.len();
        let memo = &mut sc.memo;
        memo.reset(len);
        let near = &sc.near;
        let filtered = check.fl.on;
        // Starts at the search's choice (the second reference), when there
        // is one.
        sc.moving
            .start(near.refs.get(1).filter(|_| near.used == 2), len, filtered);
        let moving = std::cell::RefCell::new(&mut sc.moving);
        self.clip.coder.refine_windowed_observed(
            q,
            len,
            step,
            usize::from(filtered),
            &mut sc.refine,
            |f, r| {
                let mut m = moving.borrow_mut();
                let u = check.frame_bound(f, r, memo, near, &m);
                if let Some(p) = m.pending.get_mut(f) {
                    *p = u;
                }
                u <= check.bound
            },
            |frames, r| moving.borrow_mut().accept(frames, r),
        )?;
        Ok(())
    }

    /// The filter flag's model (registered for filtered clips).
    fn filter_model(&self) -> Result<ModelId> {
        self.symbols
            .filter
            .ok_or_else(|| Error::internal("filter flag without a model"))
    }

    /// The first candidate whose prediction is within the bound on every
    /// frame under `blend` (its prediction left in `sc.pred`).
    fn hit(
        &self,
        rot: &RotParams,
        seg: &[DQuat],
        (prev, prev2): (DQuat, DQuat),
        blend: &SeamBlend,
        fl: &SegFilter,
        sc: &mut Scratch,
    ) -> Result<Option<Predictor>> {
        for c in self.candidates(rot, seg, prev != prev2, sc)? {
            self.predict(rot, c, (prev, prev2), seg.len(), &mut sc.pred)?;
            if prediction_ok(&sc.pred, seg, &rot.dofs, blend, fl, rot.bound, &mut sc.x) {
                return Ok(Some(c));
            }
        }
        Ok(None)
    }

    /// How segment `seg` is coded under `blend`: a prediction within the
    /// bound on every frame (left in `sc.pred`), else the cheapest coded
    /// residual; `None` when no candidate meets the bound.
    ///
    /// `still`: a hold after a hold, which the decoder reads as unblended
    /// (the caller tried it unblended), so it is no hit here.
    #[allow(clippy::too_many_arguments)]
    fn plan(
        &self,
        rot: &RotParams,
        seg: &[DQuat],
        (prev, prev2): (DQuat, DQuat),
        blend: &SeamBlend,
        still: bool,
        fl: &SegFilter,
        sc: &mut Scratch,
    ) -> Result<Option<Plan>> {
        let len = seg.len();
        let cands = self.candidates(rot, seg, prev != prev2, sc)?;
        let mut tried: Vec<Candidate> = Vec::with_capacity(cands.len());
        for c in cands {
            self.predict(rot, c, (prev, prev2), len, &mut sc.pred)?;
            let hold_after_hold = still && c == Predictor::Hold;
            if !hold_after_hold
                && prediction_ok(&sc.pred, seg, &rot.dofs, blend, fl, rot.bound, &mut sc.x)
            {
                return Ok(Some(Plan::Hit(c)));
            }
            tried.push(Candidate {
                predictor: c,
                pred: sc.pred.clone(),
            });
        }
        let Some(best) = self.code_candidates(rot, seg, &tried, blend, fl, sc, false)? else {
            return Ok(None);
        };
        let c = tried.swap_remove(best.candidate);
        Ok(Some(Plan::Residual(c, best.choice)))
    }

    /// Candidate predictors, cheapest first: hold, extrapolate (when the
    /// history moves), the closest primitive absolute and anchored.
    fn candidates(
        &self,
        rot: &RotParams,
        seg: &[DQuat],
        moving: bool,
        sc: &mut Scratch,
    ) -> Result<Vec<Predictor>> {
        let mut cands = vec![Predictor::Hold];
        if moving {
            cands.push(Predictor::Extrapolate);
        }
        if let Some((db, k)) = self.clip.db_joint(rot) {
            mocap_segment::resample(seg, PRIMITIVE_FRAMES, &mut sc.norm)?;
            let (id, _) = db.best_match(k, &sc.norm)?;
            cands.push(Predictor::Primitive(id as u32));
            cands.push(Predictor::Anchored(id as u32));
        }
        Ok(cands)
    }

    /// The prediction of predictor `c` for `len` frames.
    fn predict(
        &self,
        rot: &RotParams,
        c: Predictor,
        (prev, prev2): (DQuat, DQuat),
        len: usize,
        out: &mut Vec<DQuat>,
    ) -> Result<()> {
        let (prim, resampled) = match (c, self.clip.db_joint(rot)) {
            (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k))) => {
                let resampled = match self.cache {
                    Some(cache) if cache.len() == len => cache.get(db, k, id as usize)?,
                    _ => None,
                };
                (db.primitive(k, id as usize), resampled)
            }
            _ => (None, None),
        };
        predict_rotation_with(c, prev, prev2, prim, resampled, len, 0..len, out)
    }

    /// Codes the residual of the most promising candidates (lowest residual
    /// energy) and returns the cheapest that meets the bound.
    ///
    /// The searches use the sufficient test unless `exact`; the choice is
    /// then checked exactly, and should it fail, every candidate is coded
    /// again with exact tests alone, so the bound never rests on the
    /// sufficient test.
    #[allow(clippy::too_many_arguments)]
    fn code_candidates(
        &self,
        rot: &RotParams,
        seg: &[DQuat],
        tried: &[Candidate],
        blend: &SeamBlend,
        fl: &SegFilter,
        sc: &mut Scratch,
        exact: bool,
    ) -> Result<Option<CodedCandidate>> {
        let len = seg.len();
        let mut by_energy: Vec<(f64, usize)> = tried
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let e: f64 = c
                    .pred
                    .iter()
                    .zip(seg)
                    .map(|(p, q)| log(p.inverse() * *q).length_squared())
                    .sum();
                (e, i)
            })
            .collect();
        by_energy.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let keep: Vec<usize> = by_energy
            .iter()
            .take(CODED_CANDIDATES)
            .map(|x| x.1)
            .collect();
        let mut best: Option<CodedCandidate> = None;
        sc.chosen.valid = false;
        for (ti, c) in tried.iter().enumerate() {
            if !keep.contains(&ti) {
                continue;
            }
            residual_target(&c.pred, seg, blend, rot.bound, &mut sc.res);
            let memo = &mut sc.memo;
            memo.reset(len);
            let check = FrameCheck::new(rot, &c.pred, seg, blend, fl);
            let choice = match self.clip.residual {
                ResidualMode::Paper => Some(
                    self.clip
                        .coder
                        .code_paper(&sc.res, len, &rot.grid, &mut sc.ws)?,
                ),
                ResidualMode::Bounded => {
                    let near = &mut sc.near;
                    if exact {
                        near.clear();
                    } else {
                        near.prepare(&sc.res, &check);
                    }
                    self.clip.coder.code_windowed(
                        &sc.res,
                        len,
                        &rot.grid,
                        sc.last_step,
                        &mut sc.ws,
                        |f, r| check.frame_ok(f, r, memo, near),
                    )?
                }
            };
            if let Some(choice) = choice {
                let side = if matches!(
                    c.predictor,
                    Predictor::Primitive(_) | Predictor::Anchored(_)
                ) {
                    self.clip.primitive_bits
                } else {
                    0.0
                };
                let cost = cost_estimate(&choice.quantized) + side;
                if best.as_ref().map_or(true, |b| cost < b.cost) {
                    // Keep this candidate's target distances for its
                    // refinement (the next candidate prepares anew).
                    sc.chosen.keep_target(&mut sc.near);
                    best = Some(CodedCandidate {
                        cost,
                        candidate: ti,
                        choice,
                    });
                }
            }
        }
        if let (Some(b), false, ResidualMode::Bounded) = (&best, exact, self.clip.residual) {
            let c = &tried[b.candidate];
            let check = FrameCheck::new(rot, &c.pred, seg, blend, fl);
            let step = rot.grid.step(b.choice.index).unwrap_or(1.0);
            let len = seg.len();
            self.clip.coder.weights(len, &mut sc.weights);
            self.clip.coder.decode(
                &b.choice.quantized,
                len,
                step,
                &sc.weights,
                &mut sc.dec,
                &mut sc.ws,
            )?;
            // The exact test of every frame, its distances kept as the
            // refinement's second reference.
            if !sc.chosen.choice.set(&sc.dec, &check, &mut sc.near.frames) {
                return self.code_candidates(rot, seg, tried, blend, fl, sc, true);
            }
            sc.chosen.valid = true;
            sc.chosen.predictor = Some(c.predictor);
            sc.chosen.index = b.choice.index;
            sc.chosen.quantized.clone_from(&b.choice.quantized);
        }
        Ok(best)
    }

    /// Whether coefficients `q` at `step` pass `check` on every frame, by
    /// the exact test alone.
    fn exactly_ok(
        &self,
        check: &FrameCheck<'_>,
        q: &[i32],
        step: f64,
        sc: &mut Scratch,
    ) -> Result<bool> {
        let len = check.seg.len();
        self.clip.coder.weights(len, &mut sc.weights);
        self.clip
            .coder
            .decode(q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
        sc.memo.reset(len);
        Ok((0..len).all(|f| check.exact(f, &sc.dec, &mut sc.memo)))
    }

    fn push_primitive(
        &self,
        sink: &mut Sink,
        joint: usize,
        c: Predictor,
        rep: &mut JointReport,
    ) -> Result<()> {
        if let Predictor::Primitive(id) | Predictor::Anchored(id) = c {
            let m = self
                .symbols
                .prim
                .get(joint)
                .copied()
                .flatten()
                .ok_or_else(|| {
                    Error::internal("primitive predictor on a joint without primitives")
                })?;
            sink.push(SymbolKind::Primitive, m, id)?;
            rep.primitive_segments += 1;
        }
        Ok(())
    }

    /// Codes translation segment `seg` predicted from the last two decoded
    /// frames; leaves the decoded segment in `sc.tout`.
    pub(crate) fn translation(
        &self,
        seg: &[DVec3],
        (prev, prev2): (DVec3, DVec3),
        sink: &mut Sink,
        sc: &mut Scratch,
    ) -> Result<()> {
        let len = seg.len();
        let bound = self.clip.trans_bound;
        let grid = &self.clip.trans_grid;
        let coder = &self.clip.coder;
        let symbols = self.symbols;
        sc.tout.clear();
        let mut best: Option<(Predictor, f64)> = None;
        let cands: &[Predictor] = if prev == prev2 {
            &[Predictor::Hold]
        } else {
            &[Predictor::Hold, Predictor::Extrapolate]
        };
        for &c in cands {
            predict_translation(c, prev, prev2, len, &mut sc.tpred);
            let worst = sc
                .tpred
                .iter()
                .zip(seg)
                .map(|(p, x)| (*p - *x).length())
                .fold(0.0, f64::max);
            if worst <= bound {
                sink.push(SymbolKind::TranslationSide, symbols.tmode, c.mode(false))?;
                sc.tout.extend_from_slice(&sc.tpred);
                return Ok(());
            }
            let energy: f64 = sc
                .tpred
                .iter()
                .zip(seg)
                .map(|(p, x)| (*p - *x).length_squared())
                .sum();
            if best.map_or(true, |(_, e)| energy < e) {
                best = Some((c, energy));
            }
        }
        let (c, _) = best.ok_or_else(|| Error::internal("no translation predictor"))?;
        predict_translation(c, prev, prev2, len, &mut sc.tpred);
        sink.push(SymbolKind::TranslationSide, symbols.tmode, c.mode(true))?;
        sc.res.clear();
        for (p, x) in sc.tpred.iter().zip(seg) {
            let r = *x - *p;
            sc.res.extend_from_slice(&[r.x, r.y, r.z]);
        }
        let tpred = &sc.tpred;
        let choice = match self.clip.residual {
            ResidualMode::Paper => Some(coder.code_paper(&sc.res, len, grid, &mut sc.ws)?),
            ResidualMode::Bounded => {
                coder.code(&sc.res, len, grid, sc.last_tstep, &mut sc.ws, |f, r| {
                    translation_frame_ok(tpred, seg, bound, f, r)
                })?
            }
        };
        let StepChoice {
            index,
            quantized: mut q,
        } = choice
            .ok_or_else(|| Error::BoundNotMet(format!("translation bound {bound} unreachable")))?;
        let step = grid.step(index).unwrap_or(1.0);
        if self.clip.residual == ResidualMode::Bounded {
            coder.refine_windowed_in(&mut q, len, step, 0, &mut sc.refine, |f, r| {
                translation_frame_ok(tpred, seg, bound, f, &r[3 * f..3 * f + 3])
            })?;
        }
        sink.push(SymbolKind::TranslationSide, symbols.tstep, index)?;
        sc.last_tstep = Some(index);
        coder.classes(len, &mut sc.classes);
        sink.coeffs(
            SymbolKind::TranslationCoeffs,
            symbols.trans,
            &q,
            &sc.classes,
        )?;
        coder.weights(len, &mut sc.weights);
        coder.decode(&q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
        for (i, p) in sc.tpred.iter().enumerate() {
            sc.tout
                .push(*p + DVec3::new(sc.dec[3 * i], sc.dec[3 * i + 1], sc.dec[3 * i + 2]));
        }
        Ok(())
    }
}

/// Whether a prediction, DOF-projected, blended and filtered, is within
/// `bound` on every frame (`x`: scratch).
#[allow(clippy::too_many_arguments)]
fn prediction_ok(
    pred: &[DQuat],
    orig: &[DQuat],
    dofs: &Dofs,
    blend: &SeamBlend,
    fl: &SegFilter,
    bound: f64,
    x: &mut Vec<DQuat>,
) -> bool {
    if !fl.on {
        // Stops at the first frame out of bound.
        return pred
            .iter()
            .zip(orig)
            .enumerate()
            .all(|(f, (p, q))| distance(blend.apply(f, dofs.project(*p), dofs), *q) <= bound);
    }
    // Every frame is read: projected and blended all at once.
    x.clear();
    x.extend_from_slice(pred);
    dofs.project_slice(x);
    blend.apply_all(x, dofs);
    fl.all_ok(x, orig, dofs, bound)
}

/// The residual coded for prediction `pred` of segment `seg` under
/// `blend` (3 values per frame, into `out`).
fn residual_target(
    pred: &[DQuat],
    seg: &[DQuat],
    blend: &SeamBlend,
    bound: f64,
    out: &mut Vec<f64>,
) {
    out.clear();
    for (f, (p, q)) in pred.iter().zip(seg).enumerate() {
        let r = log(p.inverse() * blend_target(blend, f, *q, bound));
        out.extend_from_slice(&[r.x, r.y, r.z]);
    }
}

/// What a rotation segment's frames are checked against: decoded residuals
/// are applied to the prediction, DOF-projected, blended and filtered, and
/// every output frame must be within `bound` of the input.
struct FrameCheck<'a> {
    dofs: &'a Dofs,
    pred: &'a [DQuat],
    seg: &'a [DQuat],
    blend: &'a SeamBlend,
    fl: &'a SegFilter,
    bound: f64,
}

impl<'a> FrameCheck<'a> {
    /// The check of a rotation segment `seg` of a joint with `rot`,
    /// predicted by `pred`.
    fn new(
        rot: &'a RotParams,
        pred: &'a [DQuat],
        seg: &'a [DQuat],
        blend: &'a SeamBlend,
        fl: &'a SegFilter,
    ) -> Self {
        FrameCheck {
            dofs: &rot.dofs,
            pred,
            seg,
            blend,
            fl,
            bound: rot.bound,
        }
    }

    /// Output frame `i` before the filter, for residual `r`.
    #[inline]
    fn decoded(&self, i: usize, r: [f64; 3]) -> DQuat {
        let r = DVec3::new(r[0], r[1], r[2]);
        self.blend.apply(
            i,
            self.dofs
                .project(self.pred[i] * crate::core::predict::exp(r)),
            self.dofs,
        )
    }

    /// Whether the decoded rotation residual `all` (3 values per frame)
    /// keeps output frame `f` within the bound: first by `near`'s sufficient
    /// test, else exactly.
    fn frame_ok(&self, f: usize, all: &[f64], memo: &mut FrameMemo, near: &NearTarget) -> bool {
        if near.proves(f, all, self.fl.on, self.bound) {
            return true;
        }
        self.exact(f, all, memo)
    }

    /// An upper bound of frame `f`'s distance that decides as
    /// [`frame_ok`](Self::frame_ok) does (at most the bound exactly when it
    /// passes): a proof's bound from `near` or `moving`, else the exact
    /// distance (infinite for NaN).
    fn frame_bound(
        &self,
        f: usize,
        all: &[f64],
        memo: &mut FrameMemo,
        near: &NearTarget,
        moving: &MovingReference,
    ) -> f64 {
        let filtered = self.fl.on;
        #[cfg(test)]
        if near.used > 0 && tests::ALWAYS_PROVEN.load(std::sync::atomic::Ordering::Relaxed) {
            return 0.0;
        }
        if moving.on {
            if let Some(u) = moving.reference.bound_of(f, all, filtered, self.bound) {
                return u;
            }
        }
        for r in near.refs.get(..near.used).unwrap_or(&[]) {
            if let Some(u) = r.bound_of(f, all, filtered, self.bound) {
                return u;
            }
        }
        self.exact_distance(f, all, memo)
    }

    /// The distance [`exact`](Self::exact) compares with the bound
    /// (infinite for NaN).
    fn exact_distance(&self, f: usize, all: &[f64], memo: &mut FrameMemo) -> f64 {
        let residual = |i: usize| [all[3 * i], all[3 * i + 1], all[3 * i + 2]];
        if !self.fl.on {
            // One frame, read once: nothing to keep.
            return self.distance_of(f, |i| self.decoded(i, residual(i)));
        }
        self.distance_of(f, |i| {
            let r = residual(i);
            memo.get(i, r, || self.decoded(i, r))
        })
    }

    /// The exact test of [`frame_ok`](Self::frame_ok) (NaN fails).
    fn exact(&self, f: usize, all: &[f64], memo: &mut FrameMemo) -> bool {
        self.exact_distance(f, all, memo) <= self.bound
    }

    /// The largest distance to the input that the test of frame `f` compares
    /// with the bound, for the decoded frames `frames` (infinite for NaN).
    fn distance(&self, f: usize, frames: &[DQuat]) -> f64 {
        self.distance_of(f, |i| frames[i])
    }

    /// The distance the test of frame `f` compares with the bound, for the
    /// decoded frames `x` gives (infinite for NaN).
    #[inline]
    fn distance_of(&self, f: usize, mut x: impl FnMut(usize) -> DQuat) -> f64 {
        let d = if self.fl.on {
            self.fl
                .frame_distance(f, self.seg.len(), x, self.seg, self.dofs)
        } else {
            distance(x(f), self.seg[f])
        };
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}

/// How far a change of the residual moves a checked output frame, per unit
/// of the change's largest length on the frames the check reads (the frame
/// and, filtered, its neighbours), in the quaternion distance: the
/// exponential moves a unit quaternion by at most half its argument's
/// change, multiplying by the prediction is an isometry, and the DOF
/// projection, the seam blend and the filter move frames near a joint's
/// DOFs by about as much as their input. One half, the exponential's own
/// constant: random segments break 0.45 and keep 0.5 (`tests`), and on
/// every clip of the golden manifest the bytes equal those of exact tests
/// alone. (0.6 proved fewer frames: 9 % slower on 61_04; 0.45 is slower
/// still, its wrong proofs failing the exact checks of the choice.) Far
/// from a joint's DOFs the projection can jump, so the choice never rests
/// on it (see [`NearTarget`]).
const NEAR_LIPSCHITZ: f64 = 0.5;

/// Absolute slack below the bound the sufficient test keeps (rounding).
const NEAR_SLACK: f64 = 1e-12;

/// A fast test of the bound for residuals near the one the search started
/// from (the target): a trial's frame passes when the target's distance on
/// it plus [`NEAR_LIPSCHITZ`] times the trial's largest residual change on
/// the frames its check reads stays below the bound; otherwise the exact
/// test decides. Most frames of a passing trial skip the exponential, the
/// projection and the filter. It only decides passes, and the encoder
/// checks the coefficients it keeps with the exact test (coding them again
/// without this test should they fail), so the bound holds whatever it
/// answers; where it answers as the exact test would, which is everywhere
/// on the shared clips, the bytes are those of the exact test.
#[derive(Debug, Default)]
pub(crate) struct NearTarget {
    /// The residuals trials are compared with; the first `used` hold.
    refs: [NearReference; 2],
    used: usize,
    /// Decoded reference frames (scratch).
    frames: Vec<DQuat>,
}

/// The search's choice and its target as references for its refinement
/// (see [`NearTarget`]), valid for the choice they were made for.
#[derive(Debug, Default)]
pub(crate) struct ChosenReferences {
    target: NearReference,
    choice: NearReference,
    /// Set when the search's choice was checked exactly.
    valid: bool,
    predictor: Option<Predictor>,
    index: u32,
    quantized: Vec<i32>,
}

impl ChosenReferences {
    /// Keeps `near`'s first reference (the target of the candidate that
    /// became the best) in exchange for a buffer.
    fn keep_target(&mut self, near: &mut NearTarget) {
        if near.used > 0 {
            if let Some(r) = near.refs.first_mut() {
                std::mem::swap(r, &mut self.target);
            }
        }
    }

    /// Makes both references `near`'s when they were made for this choice
    /// (predictor, step index, coefficients); `false` otherwise.
    fn take_into(
        &mut self,
        near: &mut NearTarget,
        predictor: Predictor,
        index: u32,
        q: &[i32],
    ) -> bool {
        if !(self.valid
            && self.predictor == Some(predictor)
            && self.index == index
            && self.quantized == q)
        {
            return false;
        }
        self.valid = false;
        let [a, b] = &mut near.refs;
        std::mem::swap(a, &mut self.target);
        std::mem::swap(b, &mut self.choice);
        near.used = 2;
        true
    }
}

/// The refinement's accepted state as a reference: its residual and an
/// upper bound of each frame's distance (exact where the exact test ran, a
/// proof's bound elsewhere), with the bounds the current trial's checks found.
#[derive(Debug, Default)]
pub(crate) struct MovingReference {
    reference: NearReference,
    pending: Vec<f64>,
    on: bool,
    /// Whether the check reads each frame's neighbours.
    filtered: bool,
}

impl MovingReference {
    /// Starts a refinement of `len` frames at `from` (off without it).
    fn start(&mut self, from: Option<&NearReference>, len: usize, filtered: bool) {
        self.on = false;
        if let Some(r) = from {
            self.reference.residual.clone_from(&r.residual);
            self.reference.dist.clone_from(&r.dist);
            self.pending.clear();
            self.pending.resize(len, f64::INFINITY);
            self.filtered = filtered;
            self.on = true;
        }
    }

    /// Takes a kept change: frames `frames` were checked for it (for an
    /// unfiltered check, only those whose residual changed), `all` is the
    /// residual after it.
    fn accept(&mut self, frames: std::ops::RangeInclusive<usize>, all: &[f64]) {
        if !self.on {
            return;
        }
        let r = &mut self.reference;
        for f in frames {
            let (Some(new), Some(old), Some(d), Some(p)) = (
                all.get(3 * f..3 * f + 3),
                r.residual.get_mut(3 * f..3 * f + 3),
                r.dist.get_mut(f),
                self.pending.get(f),
            ) else {
                // Out of step with the segment: prove nothing more.
                self.on = false;
                return;
            };
            // Unfiltered, a frame whose residual did not change was not
            // checked and keeps its distance.
            if self.filtered || new != old {
                old.copy_from_slice(new);
                *d = *p;
            }
        }
    }
}

/// A residual whose exact distances are known.
#[derive(Debug, Default)]
struct NearReference {
    /// The residual, 3 values per frame.
    residual: Vec<f64>,
    /// Per frame, the residual's largest distance the frame's test compares.
    dist: Vec<f64>,
}

impl NearTarget {
    /// Takes `target` as the one residual near which trials are tested.
    fn prepare(&mut self, target: &[f64], check: &FrameCheck<'_>) {
        self.used = 0;
        self.add(target, check);
    }

    /// Adds `residual` as a second reference (the refinement's start, whose
    /// trials are nearer to it than to the target); ignored when full.
    fn add(&mut self, residual: &[f64], check: &FrameCheck<'_>) {
        if let Some(r) = self.refs.get_mut(self.used) {
            r.set(residual, check, &mut self.frames);
            self.used += 1;
        }
    }

    /// Proves nothing until prepared again.
    fn clear(&mut self) {
        self.used = 0;
    }

    /// Whether frame `f` of residual `all` is proven within `bound`.
    #[inline]
    fn proves(&self, f: usize, all: &[f64], filtered: bool, bound: f64) -> bool {
        #[cfg(test)]
        if self.used > 0 && tests::ALWAYS_PROVEN.load(std::sync::atomic::Ordering::Relaxed) {
            return true;
        }
        self.test(f, all, filtered, bound)
    }

    /// The test of [`proves`](Self::proves): any reference proves it.
    #[inline]
    fn test(&self, f: usize, all: &[f64], filtered: bool, bound: f64) -> bool {
        self.refs
            .get(..self.used)
            .unwrap_or(&[])
            .iter()
            .any(|r| r.test(f, all, filtered, bound))
    }
}

impl NearReference {
    /// What a proof of frame `f` for residual `all` compares: the
    /// reference's distance, the squared change allowed, and the trial's and
    /// the reference's residuals on the frames the check reads; `None` when
    /// there is no slack (or a NaN) to prove anything with.
    #[inline]
    fn window<'s>(
        &'s self,
        f: usize,
        all: &'s [f64],
        filtered: bool,
        bound: f64,
    ) -> Option<(f64, f64, &'s [f64], &'s [f64])> {
        let &d = self.dist.get(f)?;
        let slack = (bound - NEAR_SLACK - d) / NEAR_LIPSCHITZ;
        // NaN slack (a NaN target distance is infinite) proves nothing either.
        if slack.is_nan() || slack <= 0.0 {
            return None;
        }
        let len = self.dist.len();
        let (lo, hi) = if filtered {
            (f.saturating_sub(1), (f + 1).min(len - 1))
        } else {
            (f, f)
        };
        let a = all.get(3 * lo..3 * hi + 3)?;
        let t = self.residual.get(3 * lo..3 * hi + 3)?;
        Some((d, slack * slack, a, t))
    }

    /// The upper bound of frame `f`'s distance this reference proves for
    /// residual `all`, when it proves one below the bound: its distance plus
    /// [`NEAR_LIPSCHITZ`] times the largest change on the frames read.
    #[inline]
    fn bound_of(&self, f: usize, all: &[f64], filtered: bool, bound: f64) -> Option<f64> {
        let (d, limit, a, t) = self.window(f, all, filtered, bound)?;
        let mut worst = 0.0f64;
        for (a, t) in a.chunks_exact(3).zip(t.chunks_exact(3)) {
            let (x, y, z) = (a[0] - t[0], a[1] - t[1], a[2] - t[2]);
            let c = x * x + y * y + z * z;
            // NaN proves nothing.
            if c.is_nan() || c > limit {
                return None;
            }
            worst = worst.max(c);
        }
        Some(d + NEAR_LIPSCHITZ * worst.sqrt())
    }

    /// Takes `residual` as the reference and computes its distances
    /// (`frames`: scratch); returns whether every frame passes the exact
    /// test (the distance comparison of [`FrameCheck::exact`]).
    fn set(&mut self, residual: &[f64], check: &FrameCheck<'_>, frames: &mut Vec<DQuat>) -> bool {
        let len = check.seg.len();
        self.residual.clear();
        self.residual.extend_from_slice(residual);
        frames.clear();
        frames.extend((0..len).map(|i| {
            check.decoded(
                i,
                [residual[3 * i], residual[3 * i + 1], residual[3 * i + 2]],
            )
        }));
        self.dist.clear();
        let mut ok = true;
        for f in 0..len {
            let d = check.distance(f, frames);
            ok &= d <= check.bound;
            self.dist.push(d);
        }
        ok
    }

    /// [`NearTarget::test`] against this reference alone.
    #[inline]
    fn test(&self, f: usize, all: &[f64], filtered: bool, bound: f64) -> bool {
        let Some((_, limit, a, t)) = self.window(f, all, filtered, bound) else {
            return false;
        };
        a.chunks_exact(3).zip(t.chunks_exact(3)).all(|(a, t)| {
            let (x, y, z) = (a[0] - t[0], a[1] - t[1], a[2] - t[2]);
            x * x + y * y + z * z <= limit
        })
    }
}

/// The decoded frames of the residual under test, each with the residual
/// it came from: a filtered check reads every frame three times, and a
/// refinement step changes only a few.
#[derive(Debug, Default)]
pub(crate) struct FrameMemo {
    /// Per frame: the residual it was computed from (NaN: none yet) and
    /// the frame.
    frames: Vec<([f64; 3], DQuat)>,
}

impl FrameMemo {
    /// Forgets everything; room for `len` frames.
    fn reset(&mut self, len: usize) {
        self.frames.clear();
        self.frames.resize(len, ([f64::NAN; 3], DQuat::IDENTITY));
    }

    /// Frame `i` of residual `r`, computed by `make` unless known.
    #[inline(always)]
    fn get(&mut self, i: usize, r: [f64; 3], make: impl FnOnce() -> DQuat) -> DQuat {
        let Some((k, x)) = self.frames.get_mut(i) else {
            return make();
        };
        // NaN keys never match, nor do NaN residuals (recomputed).
        if *k != r {
            *x = make();
            *k = r;
        }
        *x
    }
}

/// Share of the bound the blended output may keep of the continuation's
/// error before the residual target compensates (measured at 4 blended
/// frames: 0.5 codes smallest; 0.3 and 0.7 cost 0.1 % and 1 %).
const BLEND_KEEP: f64 = 0.5;

/// The residual target of input frame `q` on frame `f` under `blend`: `q`
/// itself while the blend of the continuation and `q` stays well within
/// the bound, else the frame whose blend lands at the continuation's error
/// clipped to [`BLEND_KEEP`] of the bound (so the error still follows the
/// previous segment's as far as it may).
fn blend_target(blend: &SeamBlend, f: usize, q: DQuat, bound: f64) -> DQuat {
    let Some((c, a)) = blend.at(f) else {
        return q;
    };
    // Rotation-vector length is about twice the quaternion distance.
    let limit = 2.0 * BLEND_KEEP * bound;
    let e = log(q.inverse() * c) * (1.0 - a);
    let n = e.length();
    if n <= limit {
        return q;
    }
    let want = q * crate::core::predict::exp(e * (limit / n));
    (c * crate::core::predict::exp(log(c.inverse() * want) / a)).normalize()
}

/// Whether decoded translation residual `r` on frame `f` is within `bound`.
fn translation_frame_ok(pred: &[DVec3], seg: &[DVec3], bound: f64, f: usize, r: &[f64]) -> bool {
    (pred[f] + DVec3::new(r[0], r[1], r[2]) - seg[f]).length() <= bound
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::predict::exp;
    use mocap_io::{Axis, Convention};
    use std::sync::atomic::{AtomicBool, Ordering};

    /// Makes every prepared sufficient test claim a pass (a wrong test), to
    /// exercise the exact check behind it. Other tests encoding meanwhile
    /// get the exact coder's bytes, which are theirs.
    pub(super) static ALWAYS_PROVEN: AtomicBool = AtomicBool::new(false);

    #[test]
    fn a_wrong_sufficient_test_cannot_break_the_bound() {
        let clip = crate::test_clip();
        let encode = || {
            crate::Encoder::new(None, crate::Settings::default())
                .and_then(|e| e.encode(&clip.skeleton, &clip.motion))
                .expect("encode")
        };
        let right = encode();
        ALWAYS_PROVEN.store(true, Ordering::Relaxed);
        let wrong = encode();
        ALWAYS_PROVEN.store(false, Ordering::Relaxed);
        // Every coded segment failed its exact check and was coded again exactly.
        assert_eq!(wrong.bytes, right.bytes);
        assert!(right.report.max_distance_lower <= 0.01);
    }

    /// Uniform in `[-1, 1)`, reproducibly.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }

        fn vec(&mut self, scale: f64) -> DVec3 {
            DVec3::new(self.next(), self.next(), self.next()) * scale
        }
    }

    #[test]
    fn the_sufficient_test_passes_only_frames_the_exact_test_passes() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let len = 32;
        let (mut proven, mut exact_only) = (0usize, 0usize);
        let axes_sets = [
            vec![Axis::X],
            vec![Axis::Z, Axis::X],
            vec![Axis::Y, Axis::X],
            vec![Axis::Z, Axis::Y, Axis::X],
        ];
        for case in 0..400 {
            let axes = axes_sets[case % 4].clone();
            let convention = if case % 8 < 4 {
                Convention::Acclaim
            } else {
                Convention::Bvh
            };
            let dofs = Dofs::new(axes, convention);
            let bound = if case % 3 == 0 { 0.02 } else { 0.01 };
            // A smooth input motion on the joint's DOFs and a prediction off it.
            let (start, speed) = (rng.vec(2.0), rng.vec(0.06));
            let seg: Vec<DQuat> = (0..len)
                .map(|f| dofs.project(exp(start + speed * f as f64)))
                .collect();
            let drift = rng.vec(0.3);
            let pred: Vec<DQuat> = (0..len)
                .map(|f| seg[f] * exp(drift * (f as f64 / len as f64) + rng.vec(0.01)))
                .collect();
            let (prev, prev2) = (
                dofs.project(exp(start - speed) * exp(rng.vec(0.01))),
                dofs.project(exp(start - speed * 2.0) * exp(rng.vec(0.01))),
            );
            let blend = SeamBlend::new(if case % 2 == 0 { 4 } else { 0 }, prev, prev2);
            let fl = SegFilter {
                on: case % 5 != 0,
                left: Some(prev),
                back: Some((prev2, exp(start - speed))),
            };
            let check = FrameCheck {
                dofs: &dofs,
                pred: &pred,
                seg: &seg,
                blend: &blend,
                fl: &fl,
                bound,
            };
            let mut target = Vec::new();
            residual_target(&pred, &seg, &blend, bound, &mut target);
            let mut near = NearTarget::default();
            near.prepare(&target, &check);
            let mut memo = FrameMemo::default();
            for trial in 0..20 {
                // Perturbations from far inside the bound to well past it.
                let scale = bound * 0.2 * f64::from(trial);
                let all: Vec<f64> = target
                    .chunks_exact(3)
                    .flat_map(|t| {
                        let d = rng.vec(scale);
                        [t[0] + d.x, t[1] + d.y, t[2] + d.z]
                    })
                    .collect();
                memo.reset(len);
                for f in 0..len {
                    let exact = check.exact(f, &all, &mut memo);
                    // The refinement's form of the test proves the same
                    // frames, with an upper bound of their distance.
                    let u = near.refs[0].bound_of(f, &all, fl.on, bound);
                    assert_eq!(u.is_some(), near.test(f, &all, fl.on, bound));
                    if let Some(u) = u {
                        assert!(exact, "case {case}, trial {trial}, frame {f}");
                        let d = check.exact_distance(f, &all, &mut memo);
                        assert!(d <= u + 1e-12, "case {case}, trial {trial}, frame {f}");
                        assert!(u <= bound, "case {case}, trial {trial}, frame {f}");
                        proven += 1;
                    } else if exact {
                        exact_only += 1;
                    }
                }
            }
        }
        // Both paths are exercised.
        assert!(
            proven > 10_000 && exact_only > 10_000,
            "{proven} / {exact_only}"
        );
    }
}
