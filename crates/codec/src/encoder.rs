//! The batch encoder.

use glam::{DQuat, DVec3};
use mocap_entropy::{CtxChannel, MixedEncoder, ModelId};
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::{StepGrid, Workspace};
use mocap_segment::SegmentConfig;

use crate::container::{self, Header};
use crate::error::{Error, Result};
use crate::joint::{
    apply_rotation, band_weights, code_residual, coeff_classes, cost_estimate, decode_coeffs,
    grid_for, log, predict_rotation_with, predict_translation, refine_residual, Dofs, Predictor,
    PRIMITIVE_FRAMES,
};
use crate::settings::{BodyGroup, ResidualMode, Segmentation, Settings};
use crate::streams::{database_map, register, Streams};
use crate::tally::{Kind, Tally};

/// Slack kept below every bound so rounding in the output writer cannot
/// push a checked value over it.
pub(crate) const MARGIN: f64 = 1e-9;

/// Predictors whose residual is fully coded to compare their cost.
const CODED_CANDIDATES: usize = 4;

/// Estimated cost of a primitive id, added when comparing predictors.
const PRIMITIVE_BITS: f64 = 4.0;

/// Per-joint figures of an encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct JointReport {
    /// Joint name.
    pub name: String,
    /// Body group.
    pub group: BodyGroup,
    /// Threshold applied to its rotation.
    pub threshold: f64,
    /// Rotation segments.
    pub segments: usize,
    /// Segments that carry a residual.
    pub residual_segments: usize,
    /// Segments predicted by a database primitive.
    pub primitive_segments: usize,
    /// Residual coefficients sent (incl. zeros).
    pub coefficients: usize,
    /// Nonzero residual coefficients.
    pub nonzero: usize,
    /// Largest rotation error (quaternion distance) after projection to the DOFs.
    pub max_distance: f64,
    /// Largest translation error in centimetres (joints with translation channels).
    pub max_translation_cm: Option<f64>,
    /// Estimated bits by kind, in [`Kind::ALL`] order (see [`crate::tally`]).
    pub estimated_bits: [f64; 7],
}

impl JointReport {
    /// A joint's report before anything is coded.
    pub fn new(name: &str, group: BodyGroup, threshold: f64) -> Self {
        JointReport {
            name: name.to_string(),
            group,
            threshold,
            segments: 0,
            residual_segments: 0,
            primitive_segments: 0,
            coefficients: 0,
            nonzero: 0,
            max_distance: 0.0,
            max_translation_cm: None,
            estimated_bits: [0.0; 7],
        }
    }
}

/// Figures of an encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Frames coded.
    pub frames: usize,
    /// Raw size: DOF values x 4 bytes x frames.
    pub raw_bytes: u64,
    /// Whole container.
    pub total_bytes: usize,
    /// Entropy-coded motion payload.
    pub payload_bytes: usize,
    /// Embedded skeleton (deflated text plus its lengths), 0 when not embedded.
    pub skeleton_bytes: usize,
    /// Per joint.
    pub joints: Vec<JointReport>,
    /// Largest lower-body rotation error.
    pub max_distance_lower: f64,
    /// Largest upper-body rotation error.
    pub max_distance_upper: f64,
    /// Largest translation error (cm).
    pub max_translation_cm: f64,
}

impl Report {
    /// Raw size over the motion payload.
    pub fn payload_ratio(&self) -> f64 {
        self.raw_bytes as f64 / self.payload_bytes.max(1) as f64
    }
    /// Raw size over the whole container.
    pub fn total_ratio(&self) -> f64 {
        self.raw_bytes as f64 / self.total_bytes.max(1) as f64
    }
}

/// An encoded clip.
#[derive(Debug, Clone)]
pub struct Encoded {
    /// The container bytes.
    pub bytes: Vec<u8>,
    /// What was measured while encoding.
    pub report: Report,
    /// The decoded tracks, exactly as the decoder will reproduce them.
    pub decoded: Tracks,
}

/// Encodes clips with fixed settings and an optional primitive database.
#[derive(Debug, Clone)]
pub struct Encoder<'a> {
    db: Option<&'a Database>,
    settings: Settings,
}

/// The entropy encoder plus the tally of what went into it.
pub(crate) struct Sink {
    pub(crate) enc: MixedEncoder,
    /// Bit estimates for reports (batch only).
    pub(crate) tally: Option<Tally>,
    /// Symbol statistics for training stream models.
    pub(crate) rec: Option<crate::stream::models::Recorder>,
    pub(crate) joint: usize,
}

impl Sink {
    fn push(&mut self, kind: Kind, model: ModelId, symbol: u32) -> Result<()> {
        if let Some(t) = &mut self.tally {
            t.symbol(self.joint, kind, u32::from(model.0), symbol);
        }
        if let Some(r) = &mut self.rec {
            r.symbol(model, symbol);
        }
        Ok(self.enc.push(model, symbol)?)
    }
    fn coeffs(&mut self, kind: Kind, ch: CtxChannel, values: &[i32], classes: &[u8]) -> Result<()> {
        if let Some(t) = &mut self.tally {
            t.coeffs(self.joint, kind, u32::from(ch.0), values);
        }
        if let Some(r) = &mut self.rec {
            r.block(ch, values, classes)?;
        }
        Ok(self.enc.push_coeffs_ctx(ch, values, classes)?)
    }
}

/// Reusable buffers of the per-segment work.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    pred: Vec<DQuat>,
    best_pred: Vec<DQuat>,
    norm: Vec<DQuat>,
    pub(crate) out: Vec<DQuat>,
    res: Vec<f64>,
    dec: Vec<f64>,
    weights: Vec<f64>,
    /// Step index of the joint's previous rotation residual (search hint).
    pub(crate) last_step: Option<u32>,
    /// Same for translation residuals.
    pub(crate) last_tstep: Option<u32>,
    classes: Vec<u8>,
    tpred: Vec<DVec3>,
    ws: Workspace,
}

impl<'a> Encoder<'a> {
    /// An encoder. `db` is used when `settings.use_database` is set.
    pub fn new(db: Option<&'a Database>, settings: Settings) -> Result<Self> {
        settings.validate()?;
        Ok(Encoder { db, settings })
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Encodes a whole clip.
    pub fn encode(&self, skel: &Skeleton, motion: &Motion) -> Result<Encoded> {
        let st = &self.settings;
        check_motion_header(motion)?;
        let tracks = Tracks::from_motion(skel, motion)?;
        let db = if st.use_database { self.db } else { None };
        let map = database_map(skel, db);
        let cm = st
            .cm_per_unit
            .or_else(|| skel.units.cm_per_unit())
            .unwrap_or(1.0);
        let t_pos = st.t_pos_cm / cm;
        let groups: Vec<BodyGroup> = skel
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| st.body_map.group(i, &j.name))
            .collect();
        let mut enc = MixedEncoder::new();
        let streams = register(&mut enc, st.s_m, db, &map)?;
        let mut enc = Sink {
            enc,
            tally: Some(Tally::default()),
            rec: None,
            joint: 0,
        };
        let seg_cfg = SegmentConfig {
            s_min: st.s_min,
            s_max: st.s_m,
            ..SegmentConfig::default()
        };
        let mut decoded = Tracks {
            frames: tracks.frames,
            fps: tracks.fps,
            rotations: vec![Vec::new(); skel.joints.len()],
            translations: vec![Vec::new(); skel.joints.len()],
        };
        let mut reports = Vec::with_capacity(skel.joints.len());
        // Filled lazily, dropped with this call.
        let cache = db.map(|d| crate::cache::PrimitiveCache::new(d, st.s_m));
        let mut sc = Scratch::default();
        for (j, joint) in skel.joints.iter().enumerate() {
            enc.joint = j;
            sc.last_step = None;
            sc.last_tstep = None;
            let threshold = st.threshold(groups[j]);
            let mut rep = JointReport::new(&joint.name, groups[j], threshold);
            let track = &tracks.rotations[j];
            if !track.is_empty() {
                let dofs = Dofs::new(joint.rotation_axes(), skel.convention);
                let segs: Vec<mocap_segment::Segment> = match st.segmentation {
                    Segmentation::Fixed => mocap_segment::fixed(track.len(), st.s_m)?.collect(),
                    Segmentation::ZeroCrossing => mocap_segment::segment(track, &seg_cfg)?,
                };
                let ctx = RotCtx {
                    dofs: &dofs,
                    send_lengths: st.segmentation == Segmentation::ZeroCrossing,
                    bound: threshold - MARGIN,
                    db_joint: map[j].and_then(|k| Some((db?, k))),
                    cache: cache.as_ref(),
                    residual: st.residual,
                    grid: grid_for(threshold)?,
                };
                let out = &mut decoded.rotations[j];
                out.reserve_exact(track.len());
                for (si, s) in segs.into_iter().enumerate() {
                    let (prev, prev2) = if st.is_intra(si) {
                        (DQuat::IDENTITY, DQuat::IDENTITY)
                    } else {
                        last_two(out)
                    };
                    encode_rotation_segment(
                        &ctx,
                        &streams,
                        j,
                        &track[s.start..s.end],
                        prev,
                        prev2,
                        &mut enc,
                        &mut sc,
                        &mut rep,
                    )?;
                    out.extend_from_slice(&sc.out);
                }
                for (a, b) in track.iter().zip(out.iter()) {
                    rep.max_distance = rep.max_distance.max(distance(*a, *b));
                }
            }
            let ttrack = &tracks.translations[j];
            if !ttrack.is_empty() {
                let out = &mut decoded.translations[j];
                let grid = grid_for(t_pos)?;
                let mut start = 0;
                while start < ttrack.len() {
                    let end = (start + st.s_m).min(ttrack.len());
                    let (prev, prev2) = if st.is_intra(start / st.s_m) {
                        (DVec3::ZERO, DVec3::ZERO)
                    } else {
                        last_two_v(out)
                    };
                    encode_translation_segment(
                        &ttrack[start..end],
                        prev,
                        prev2,
                        t_pos - MARGIN * t_pos,
                        &grid,
                        st.residual,
                        &streams,
                        &mut enc,
                        &mut sc,
                        out,
                    )?;
                    start = end;
                }
                let worst = ttrack
                    .iter()
                    .zip(out.iter())
                    .map(|(a, b)| (*a - *b).length())
                    .fold(0.0, f64::max);
                rep.max_translation_cm = Some(worst * cm);
            }
            reports.push(rep);
        }
        let est = enc
            .tally
            .as_ref()
            .map(|t| t.bits(skel.joints.len()))
            .unwrap_or_default();
        for (r, b) in reports.iter_mut().zip(&est) {
            r.estimated_bits = *b;
        }
        let payload = enc.enc.finish()?;
        let header = Header {
            t_l: st.t_l,
            t_u_ratio: st.t_u_ratio,
            t_pos,
            s_m: st.s_m,
            s_min: st.s_min,
            residual: st.residual,
            segmentation: st.segmentation,
            intra_period: st.intra_period,
            database: db.map_or(0, Database::fingerprint),
            fps: motion.fps,
            frame_time: motion.frame_time,
            frames: tracks.frames,
            angle: motion.angle,
            first_frame_number: motion.first_frame_number,
            skeleton_fingerprint: 0,
            skeleton_embedded: st.embed_skeleton,
            skeleton_bytes: 0,
            amc_header: motion.amc_header.clone(),
            groups: groups.clone(),
        };
        let (bytes, skeleton_bytes) = container::write(&header, skel, &payload)?;
        let mut report = Report {
            frames: tracks.frames,
            raw_bytes: motion.raw_bytes(),
            total_bytes: bytes.len(),
            payload_bytes: payload.len(),
            skeleton_bytes,
            joints: reports,
            max_distance_lower: 0.0,
            max_distance_upper: 0.0,
            max_translation_cm: 0.0,
        };
        for r in &report.joints {
            match r.group {
                BodyGroup::Lower => {
                    report.max_distance_lower = report.max_distance_lower.max(r.max_distance)
                }
                BodyGroup::Upper => {
                    report.max_distance_upper = report.max_distance_upper.max(r.max_distance)
                }
            }
            if let Some(t) = r.max_translation_cm {
                report.max_translation_cm = report.max_translation_cm.max(t);
            }
        }
        Ok(Encoded {
            bytes,
            report,
            decoded,
        })
    }
}

/// Rejects motion metadata the container cannot carry (the decoder's limits).
pub(crate) fn check_motion_header(m: &Motion) -> Result<()> {
    let pos = |x: f64| x.is_finite() && x > 0.0;
    if !pos(m.fps) || !pos(m.frame_time) {
        return Err(Error::Mismatch(format!(
            "frame rate {} / frame time {} must be positive and finite",
            m.fps, m.frame_time
        )));
    }
    if m.amc_header.len() > crate::container::MAX_HEADER_LINES
        || m.amc_header
            .iter()
            .any(|l| l.len() > crate::container::MAX_HEADER_LINE_BYTES)
    {
        return Err(Error::Mismatch(format!(
            "AMC header exceeds {} lines of {} bytes",
            crate::container::MAX_HEADER_LINES,
            crate::container::MAX_HEADER_LINE_BYTES
        )));
    }
    Ok(())
}

/// The last two decoded rotations (identity before the start).
pub(crate) fn last_two(out: &[DQuat]) -> (DQuat, DQuat) {
    match out {
        [] => (DQuat::IDENTITY, DQuat::IDENTITY),
        [a] => (*a, *a),
        [.., b, a] => (*a, *b),
    }
}

/// The last two decoded translations (zero before the start).
pub(crate) fn last_two_v(out: &[DVec3]) -> (DVec3, DVec3) {
    match out {
        [] => (DVec3::ZERO, DVec3::ZERO),
        [a] => (*a, *a),
        [.., b, a] => (*a, *b),
    }
}

pub(crate) struct RotCtx<'c> {
    pub(crate) dofs: &'c Dofs,
    pub(crate) send_lengths: bool,
    pub(crate) bound: f64,
    pub(crate) db_joint: Option<(&'c Database, usize)>,
    pub(crate) cache: Option<&'c crate::cache::PrimitiveCache>,
    pub(crate) residual: ResidualMode,
    pub(crate) grid: StepGrid,
}

fn max_error(pred: &[DQuat], orig: &[DQuat], dofs: &Dofs, bound: f64) -> f64 {
    let mut worst = 0.0f64;
    for (p, q) in pred.iter().zip(orig) {
        let d = distance(dofs.project(*p), *q);
        worst = worst.max(d);
        if worst > bound * 64.0 {
            break; // far off: no need for the exact figure
        }
    }
    worst
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn encode_rotation_segment(
    ctx: &RotCtx<'_>,
    streams: &Streams,
    joint: usize,
    seg: &[DQuat],
    prev: DQuat,
    prev2: DQuat,
    enc: &mut Sink,
    sc: &mut Scratch,
    rep: &mut JointReport,
) -> Result<()> {
    let len = seg.len();
    if ctx.send_lengths {
        let m = streams
            .len
            .ok_or_else(|| Error::Mismatch("segment lengths without a length model".into()))?;
        enc.push(Kind::Length, m, len as u32)?;
    }
    rep.segments += 1;
    // Candidate predictors, cheapest first.
    let mut cands = vec![Predictor::Hold];
    if prev != prev2 {
        cands.push(Predictor::Extrapolate);
    }
    if let Some((db, k)) = ctx.db_joint {
        mocap_segment::resample(seg, PRIMITIVE_FRAMES, &mut sc.norm)?;
        let (id, _) = db.best_match(k, &sc.norm)?;
        cands.push(Predictor::Primitive(id as u32));
        cands.push(Predictor::Anchored(id as u32));
    }
    let mut tried: Vec<(Predictor, Vec<DQuat>)> = Vec::with_capacity(cands.len());
    for &c in &cands {
        let prim = match c {
            Predictor::Primitive(id) | Predictor::Anchored(id) => ctx
                .db_joint
                .and_then(|(db, k)| db.primitive(k, id as usize)),
            _ => None,
        };
        let resampled = match (c, ctx.db_joint, ctx.cache) {
            (Predictor::Primitive(id) | Predictor::Anchored(id), Some((db, k)), Some(cache))
                if cache.len() == len =>
            {
                cache.get(db, k, id as usize)?
            }
            _ => None,
        };
        predict_rotation_with(c, prev, prev2, prim, resampled, len, &mut sc.pred)?;
        let err = max_error(&sc.pred, seg, ctx.dofs, ctx.bound);
        if err <= ctx.bound {
            enc.push(Kind::Mode, streams.mode, c.mode(false))?;
            if let Predictor::Primitive(id) | Predictor::Anchored(id) = c {
                push_prim(enc, streams, joint, id)?;
                rep.primitive_segments += 1;
            }
            sc.out.clear();
            sc.out.extend(sc.pred.iter().map(|p| ctx.dofs.project(*p)));
            return Ok(());
        }
        tried.push((c, sc.pred.clone()));
    }
    // Every predictor misses: code the residual of the most promising ones
    // (lowest residual energy) and keep the cheapest.
    let mut by_energy: Vec<(f64, usize)> = tried
        .iter()
        .enumerate()
        .map(|(i, (_, pred))| {
            let e: f64 = pred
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
    let mut best: Option<(f64, Predictor, u32, Vec<i32>, usize)> = None;
    for (ti, (c, pred)) in tried.iter().enumerate() {
        if !keep.contains(&ti) {
            continue;
        }
        sc.res.clear();
        for (p, q) in pred.iter().zip(seg) {
            let r = log(p.inverse() * *q);
            sc.res.extend_from_slice(&[r.x, r.y, r.z]);
        }
        let dofs = ctx.dofs;
        let bound = ctx.bound;
        let coded = code_residual(
            &sc.res,
            len,
            &ctx.grid,
            ctx.residual == ResidualMode::Paper,
            sc.last_step,
            &mut sc.ws,
            |f, r| rotation_frame_ok(dofs, pred, seg, bound, f, r),
        )?;
        if let Some((k, q)) = coded {
            let side = if matches!(c, Predictor::Primitive(_) | Predictor::Anchored(_)) {
                PRIMITIVE_BITS
            } else {
                0.0
            };
            let cost = cost_estimate(&q) + side;
            if best.as_ref().map_or(true, |b| cost < b.0) {
                best = Some((cost, *c, k, q, ti));
            }
        }
    }
    let (_, pred_kind, index, q, ti) = best.ok_or_else(|| {
        Error::BoundNotMet(format!(
            "joint `{}`: rotation bound {} unreachable",
            rep.name, ctx.bound
        ))
    })?;
    sc.best_pred.clear();
    sc.best_pred.extend_from_slice(&tried[ti].1);
    enc.push(Kind::Mode, streams.mode, pred_kind.mode(true))?;
    if let Predictor::Primitive(id) | Predictor::Anchored(id) = pred_kind {
        push_prim(enc, streams, joint, id)?;
        rep.primitive_segments += 1;
    }
    rep.residual_segments += 1;
    let mut q = q;
    if ctx.residual == ResidualMode::Bounded {
        let pred = &sc.best_pred;
        let dofs = ctx.dofs;
        let bound = ctx.bound;
        let step = ctx.grid.step(index).unwrap_or(1.0);
        refine_residual(&mut q, len, step, |f, r| {
            rotation_frame_ok(dofs, pred, seg, bound, f, r)
        })?;
    }
    enc.push(Kind::Step, streams.step, index)?;
    sc.last_step = Some(index);
    coeff_classes(len, &mut sc.classes);
    enc.coeffs(Kind::RotationCoeffs, streams.rot, &q, &sc.classes)?;
    rep.coefficients += q.len();
    rep.nonzero += q.iter().filter(|v| **v != 0).count();
    let step = ctx.grid.step(index).unwrap_or(1.0);
    band_weights(len, &mut sc.weights);
    decode_coeffs(&q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
    apply_rotation(&sc.best_pred, &sc.dec, ctx.dofs, &mut sc.out);
    Ok(())
}

/// Whether decoded rotation residual `r` (3 values) on frame `f` keeps the
/// DOF-projected rotation within `bound` of the input.
fn rotation_frame_ok(
    dofs: &Dofs,
    pred: &[DQuat],
    seg: &[DQuat],
    bound: f64,
    f: usize,
    r: &[f64],
) -> bool {
    let r = DVec3::new(r[0], r[1], r[2]);
    distance(dofs.project(pred[f] * crate::joint::exp(r)), seg[f]) <= bound
}

/// Whether decoded translation residual `r` on frame `f` is within `bound`.
fn translation_frame_ok(pred: &[DVec3], seg: &[DVec3], bound: f64, f: usize, r: &[f64]) -> bool {
    (pred[f] + DVec3::new(r[0], r[1], r[2]) - seg[f]).length() <= bound
}

fn push_prim(enc: &mut Sink, streams: &Streams, joint: usize, id: u32) -> Result<()> {
    match streams.prim.get(joint).copied().flatten() {
        Some(m) => enc.push(Kind::Primitive, m, id),
        None => Err(Error::Mismatch(
            "primitive predictor on a joint without primitives".into(),
        )),
    }
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn encode_translation_segment(
    seg: &[DVec3],
    prev: DVec3,
    prev2: DVec3,
    bound: f64,
    grid: &StepGrid,
    mode: ResidualMode,
    streams: &Streams,
    enc: &mut Sink,
    sc: &mut Scratch,
    out: &mut Vec<DVec3>,
) -> Result<()> {
    let len = seg.len();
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
            enc.push(Kind::TranslationSide, streams.tmode, c.mode(false))?;
            out.extend_from_slice(&sc.tpred);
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
    let (c, _) = best.ok_or_else(|| Error::BoundNotMet("no translation predictor".into()))?;
    predict_translation(c, prev, prev2, len, &mut sc.tpred);
    enc.push(Kind::TranslationSide, streams.tmode, c.mode(true))?;
    sc.res.clear();
    for (p, x) in sc.tpred.iter().zip(seg) {
        let r = *x - *p;
        sc.res.extend_from_slice(&[r.x, r.y, r.z]);
    }
    let (index, q) = code_residual(
        &sc.res,
        len,
        grid,
        mode == ResidualMode::Paper,
        sc.last_tstep,
        &mut sc.ws,
        |f, r| translation_frame_ok(&sc.tpred, seg, bound, f, r),
    )?
    .ok_or_else(|| Error::BoundNotMet(format!("translation bound {bound} unreachable")))?;
    let mut q = q;
    if mode == ResidualMode::Bounded {
        let step = grid.step(index).unwrap_or(1.0);
        let tpred = &sc.tpred;
        refine_residual(&mut q, len, step, |f, r| {
            translation_frame_ok(tpred, seg, bound, f, r)
        })?;
    }
    enc.push(Kind::TranslationSide, streams.tstep, index)?;
    sc.last_tstep = Some(index);
    coeff_classes(len, &mut sc.classes);
    enc.coeffs(Kind::TranslationCoeffs, streams.trans, &q, &sc.classes)?;
    let step = grid.step(index).unwrap_or(1.0);
    band_weights(len, &mut sc.weights);
    decode_coeffs(&q, len, step, &sc.weights, &mut sc.dec, &mut sc.ws)?;
    for (i, p) in sc.tpred.iter().enumerate() {
        out.push(*p + DVec3::new(sc.dec[3 * i], sc.dec[3 * i + 1], sc.dec[3 * i + 2]));
    }
    Ok(())
}
