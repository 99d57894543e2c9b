//! The batch encoder: a whole clip into one container.

use glam::{DQuat, DVec3};
use mocap_entropy::MixedEncoder;
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;
use mocap_segment::SegmentConfig;

use crate::cache::PrimitiveCache;
use crate::container;
use crate::core::encode::{Event, FilterInput, Scratch, SegmentEncoder, Sink};
use crate::core::filter::{filter_track, FilterSpan};
use crate::core::last_two;
use crate::core::params::{cm_per_unit, encoder_header, ClipInfo, ClipParams};
use crate::core::report::{JointReport, WorstErrors};
use crate::core::symbols::{register, register_container};
use crate::core::tally::Tally;
use crate::error::Result;
use crate::settings::{ResidualMode, Segmentation, Settings};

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
        self.encode_recorded(skel, motion, None)
    }

    /// Encodes a whole clip; with `rec`, records its symbols as the payload
    /// models' classes would code them (training).
    pub(crate) fn encode_recorded(
        &self,
        skel: &Skeleton,
        motion: &Motion,
        rec: Option<&mut crate::stream::models::Recorder>,
    ) -> Result<Encoded> {
        let st = &self.settings;
        let info = ClipInfo::of(motion);
        info.check()?;
        let tracks = Tracks::from_motion(skel, motion)?;
        let db = if st.use_database { self.db } else { None };
        let header = encoder_header(st, skel, db, &info, tracks.frames);
        let clip = ClipParams::new(&header, skel, db)?.searching(st.search);
        let mut enc = MixedEncoder::new();
        let symbols = register(
            &mut enc,
            st.segments.s_m,
            db,
            &clip.db_map,
            clip.smoothing,
            clip.joint_contexts,
        )?;
        // The references of the skeleton's joints, nothing kept yet: a copy
        // serves each coding of the symbols.
        let refs = clip.joint_refs(skel);
        // With the trained payload models, a clip's own tables and the forms
        // without the contexts are coded only for small payloads (below): the
        // first replay only tallies. The paper's residual rule codes symbols
        // unlike those the models were trained on, and every form is tried
        // there (its own tables win at any size).
        let pruned = st.trained_tables && st.residual == ResidualMode::Bounded;
        let own_first = !pruned;
        // The own tables' encoder, kept for later where they do not come first.
        let (mut sink, mut own_later) = if own_first {
            (Sink::new(enc).with_refs(refs.clone()), None)
        } else {
            (Sink::observing(), Some(enc))
        };
        sink.tally = Some(Tally::default());
        // Filled lazily, dropped with this call.
        let cache = db.map(|d| PrimitiveCache::new(d, st.segments.s_m));
        let coder = SegmentEncoder {
            clip: &clip,
            cache: cache.as_ref(),
            symbols: &symbols,
        };
        let mut decoded = Tracks {
            frames: tracks.frames,
            fps: tracks.fps,
            rotations: vec![Vec::new(); skel.joints.len()],
            translations: vec![Vec::new(); skel.joints.len()],
        };
        let cm = cm_per_unit(st, skel);
        // Joints are coded independently (the search hints restart at each
        // joint; with compensation, parents before children), so they can
        // run on any number of threads; their symbols are replayed in joint
        // order, which keeps the bytes identical.
        let outs = if st.search.compensation > 0.0 {
            encode_compensated(&coder, st, skel, &tracks, cm)
        } else {
            let joint = |j: usize| encode_joint(&coder, st, j, &tracks, cm, None);
            for_each_joint(clip.joints.len(), joint)
        };
        let mut reports = Vec::with_capacity(skel.joints.len());
        let mut logs = Vec::with_capacity(skel.joints.len());
        for (j, out) in outs.into_iter().enumerate() {
            let out = out?;
            sink.replay(j, &out.events)?;
            decoded.rotations[j] = out.rotations;
            decoded.translations[j] = out.translations;
            reports.push(out.report);
            logs.push(out.events);
        }
        let est = sink
            .tally
            .as_ref()
            .map(|t| t.bits(skel.joints.len()))
            .unwrap_or_default();
        for (r, b) in reports.iter_mut().zip(&est) {
            r.estimated_bits = *b;
        }
        if let Some(rec) = rec {
            let classes = crate::stream::models::joint_classes(skel, &header.groups);
            let mut refs = refs.clone();
            for (j, (events, class)) in logs.iter().zip(&classes).enumerate() {
                rec.record_joint(*class, &symbols, j, events, refs.as_mut())?;
            }
        }
        let first = if own_first {
            Some(sink.enc.finish()?)
        } else {
            None
        };
        // The symbols do not depend on the models (the encoder's choices use
        // a model-free cost), so the same ones are coded with the trained
        // payload models too, and without the cross-joint contexts (which
        // cost a short clip's own tables more than they save), and the
        // smallest payload kept.
        let forms: &[bool] = if clip.joint_contexts {
            &[true, false]
        } else {
            &[false]
        };
        // Every candidate differs from the header of the clip's own tables in
        // its models and contexts alone.
        let base = header.clone();
        // The smallest payload so far and its header: the first of the
        // smallest in the order own tables, trained, pooled, then the forms
        // without the contexts in the same order.
        let mut best: Option<(Vec<u8>, container::Header)> = first.map(|p| (p, base.clone()));
        let size = |b: &Option<(Vec<u8>, container::Header)>| {
            b.as_ref().map_or(usize::MAX, |(p, _)| p.len())
        };
        for &joint_contexts in forms {
            // The forms without the contexts win only on tiny payloads (on the
            // shared clips, none above 1 KB): longer ones are not coded again.
            if pruned && clip.joint_contexts && !joint_contexts && size(&best) > NO_CONTEXTS_BELOW {
                break;
            }
            let mut candidates = Vec::new();
            if joint_contexts != clip.joint_contexts {
                candidates.push(container::Header {
                    joint_contexts,
                    ..base.clone()
                });
            }
            if st.trained_tables {
                let models = crate::stream::models::payload_models_for(joint_contexts, clip.s_m)?;
                for pooled in [false, true] {
                    candidates.push(container::Header {
                        payload_models: Some(container::PayloadModels {
                            fingerprint: models.fingerprint(),
                            pooled,
                        }),
                        joint_contexts,
                        ..base.clone()
                    });
                }
            }
            for candidate in candidates {
                // Registered as the decoder will, from the header naming them.
                let mut enc = MixedEncoder::new();
                let to = register_container(&mut enc, &candidate, skel, db, &clip.db_map)?;
                let refs = refs.clone().filter(|_| candidate.joint_contexts);
                let mut alt = Sink::new(enc).with_refs(refs);
                for (j, events) in logs.iter().enumerate() {
                    alt.replay_into(j, events, &symbols, &to)?;
                }
                let other = alt.enc.finish()?;
                if other.len() < size(&best) {
                    best = Some((other, candidate));
                }
            }
            // The clip's own tables, after the trained models of the form
            // they belong to and winning ties as when they came first; they
            // win only on tiny payloads (on the shared clips, one of 15 B).
            let own_enc = own_later.take_if(|_| {
                joint_contexts == clip.joint_contexts && size(&best) <= OWN_TABLES_BELOW
            });
            if let Some(own_enc) = own_enc {
                let mut own = Sink::new(own_enc).with_refs(refs.clone());
                for (j, events) in logs.iter().enumerate() {
                    own.replay(j, events)?;
                }
                let other = own.enc.finish()?;
                if other.len() <= size(&best) {
                    best = Some((other, base.clone()));
                }
            }
        }
        let (payload, header) = best.ok_or_else(|| crate::Error::internal("no payload coded"))?;
        let (bytes, skeleton_bytes) = container::write(&header, skel, &payload)?;
        let report = Report::new(
            motion,
            tracks.frames,
            &bytes,
            &payload,
            skeleton_bytes,
            reports,
        );
        Ok(Encoded {
            bytes,
            report,
            decoded,
        })
    }
}

/// Payload bytes (the smallest with the cross-joint contexts) above which
/// the forms without them are not tried (bounded residuals with the trained
/// models): on every shared clip they win only below 1 KB (by 4 B), and the
/// contexts' gain grows with a clip's length. The form codes the whole
/// payload again with three model sets (8 % of a long clip's encode).
const NO_CONTEXTS_BELOW: usize = 8192;

/// Payload bytes (the smallest with the trained models) above which a
/// clip's own tables are not coded (bounded residuals): on every shared clip
/// they win only on one of 15 B (a tie), their header costing more than the
/// trained models lose.
const OWN_TABLES_BELOW: usize = 1024;

/// What coding one joint gave.
struct JointOut {
    events: Vec<Event>,
    report: JointReport,
    rotations: Vec<DQuat>,
    translations: Vec<DVec3>,
}

/// Runs `f` on every joint index, in parallel with the `parallel` feature
/// (on the caller's rayon pool), results in joint order.
fn for_each_joint<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        (0..n).map(f).collect()
    }
}

/// Codes the joints parents first (in parallel within each depth of the
/// tree), each joint with a parent towards its input rotated against the
/// parent's decoded world error, that rotation clipped to
/// [`Search::compensation`](crate::Search::compensation) times the joint's
/// threshold: what the joint's subtree sees of its ancestors' errors is then
/// its own error alone, where the clip allows.
fn encode_compensated(
    coder: &SegmentEncoder<'_, '_>,
    st: &Settings,
    skel: &Skeleton,
    tracks: &Tracks,
    cm: f64,
) -> Vec<Result<JointOut>> {
    let n = skel.joints.len();
    let frames = tracks.frames;
    // Parents come before their children in a skeleton.
    let mut depth = vec![0usize; n];
    for (j, jt) in skel.joints.iter().enumerate() {
        depth[j] = jt.parent.and_then(|p| depth.get(p)).map_or(0, |d| d + 1);
    }
    // World rotations of the input and of the decoding, per joint and frame.
    let mut world_in: Vec<Vec<DQuat>> = vec![Vec::new(); n];
    let mut world_dec: Vec<Vec<DQuat>> = vec![Vec::new(); n];
    let mut outs: Vec<Option<Result<JointOut>>> = (0..n).map(|_| None).collect();
    for level in 0..=depth.iter().copied().max().unwrap_or(0) {
        let joints: Vec<usize> = (0..n).filter(|&j| depth[j] == level).collect();
        let targets: Vec<Option<Vec<DQuat>>> = joints
            .iter()
            .map(|&j| {
                let jt = &skel.joints[j];
                let (p, track) = (jt.parent?, &tracks.rotations[j]);
                // (A parent listed after its child has no world rotations yet.)
                let coded = |w: &'_ Vec<DQuat>| w.len() == frames;
                let win = world_in.get(p).filter(|w| coded(w))?;
                let wdec = world_dec.get(p).filter(|w| coded(w))?;
                let jp = &coder.clip.joints[j];
                let rot = jp.rot.as_ref().filter(|_| track.len() == frames)?;
                let limit = st.search.compensation * jp.threshold;
                let a = jt.axis;
                Some(
                    (0..frames)
                        .map(|f| {
                            // The parent's world error seen in the joint's frame.
                            let c = a.inverse() * wdec[f].inverse() * win[f] * a;
                            let d = distance(c, DQuat::IDENTITY);
                            let c = if d > limit {
                                DQuat::IDENTITY.slerp(c, limit / d)
                            } else {
                                c
                            };
                            rot.dofs.project((c * track[f]).normalize())
                        })
                        .collect(),
                )
            })
            .collect();
        let coded = for_each_joint(joints.len(), |i| {
            encode_joint(coder, st, joints[i], tracks, cm, targets[i].as_deref())
        });
        for (&j, out) in joints.iter().zip(coded) {
            let jt = &skel.joints[j];
            let decoded = out.as_ref().map_or(&[][..], |o| o.rotations.as_slice());
            let world = |local: &[DQuat], parent: Option<&Vec<DQuat>>| -> Vec<DQuat> {
                (0..frames)
                    .map(|f| {
                        let m = local.get(f).copied().unwrap_or(DQuat::IDENTITY);
                        let l = jt.axis * m * jt.axis.inverse();
                        parent.and_then(|w| w.get(f)).map_or(l, |g| *g * l)
                    })
                    .collect()
            };
            let parent = jt.parent;
            world_in[j] = world(&tracks.rotations[j], parent.map(|p| &world_in[p]));
            world_dec[j] = world(decoded, parent.map(|p| &world_dec[p]));
            outs[j] = Some(out);
        }
    }
    outs.into_iter()
        .map(|o| o.unwrap_or_else(|| Err(crate::Error::internal("joint not coded"))))
        .collect()
}

/// Codes joint `j`'s rotation and translation tracks into a logging sink.
fn encode_joint(
    coder: &SegmentEncoder<'_, '_>,
    st: &Settings,
    j: usize,
    tracks: &Tracks,
    cm: f64,
    target: Option<&[DQuat]>,
) -> Result<JointOut> {
    let jp = &coder.clip.joints[j];
    let mut sink = Sink::logging();
    sink.joint = j;
    let mut sc = Scratch::default();
    let mut report = JointReport::new(&jp.name, jp.group, jp.threshold);
    let (mut rotations, mut translations) = (Vec::new(), Vec::new());
    let track = &tracks.rotations[j];
    if jp.rot.is_some() && !track.is_empty() {
        encode_rotations(
            coder,
            st,
            j,
            (track, target),
            &mut sink,
            &mut sc,
            &mut report,
            &mut rotations,
        )?;
    }
    let ttrack = &tracks.translations[j];
    if jp.translation && !ttrack.is_empty() {
        encode_translations(coder, ttrack, &mut sink, &mut sc, &mut translations)?;
        let worst = ttrack
            .iter()
            .zip(translations.iter())
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max);
        report.max_translation_cm = Some(worst * cm);
    }
    Ok(JointOut {
        events: sink.into_log(),
        report,
        rotations,
        translations,
    })
}

/// Codes every rotation segment of joint `j`, appending the decoded frames
/// to `out` and the largest error to the report; each segment towards
/// `target` where one is given (see [`encode_compensated`]), within the
/// bound less its distance to `track`.
#[allow(clippy::too_many_arguments)]
fn encode_rotations(
    coder: &SegmentEncoder<'_, '_>,
    st: &Settings,
    j: usize,
    (track, target): (&[DQuat], Option<&[DQuat]>),
    sink: &mut Sink,
    sc: &mut Scratch,
    rep: &mut JointReport,
    out: &mut Vec<DQuat>,
) -> Result<()> {
    let segs: Vec<mocap_segment::Segment> = match st.segments.rule {
        Segmentation::Fixed => mocap_segment::fixed(track.len(), st.segments.s_m)?.collect(),
        Segmentation::ZeroCrossing => {
            let cfg = SegmentConfig {
                s_min: st.segments.s_min(),
                s_max: st.segments.s_m,
                ..SegmentConfig::default()
            };
            mocap_segment::segment(track, &cfg)?
        }
    };
    out.reserve_exact(track.len());
    let mut spans: Vec<FilterSpan> = Vec::with_capacity(segs.len());
    for (si, s) in segs.into_iter().enumerate() {
        let prev = if coder.clip.is_intra(si) {
            (DQuat::IDENTITY, DQuat::IDENTITY)
        } else {
            last_two(out, DQuat::IDENTITY)
        };
        let blend = coder.clip.blend_frames(si);
        let seam = coder.clip.filter_seam(si);
        let filt = FilterInput {
            prev: spans.last(),
            seam,
            orig_prev: s.start.checked_sub(1).map_or(DQuat::IDENTITY, |i| track[i]),
            blend_from: coder
                .clip
                .intra_blended(si)
                .then(|| last_two(out, DQuat::IDENTITY)),
        };
        let mut seg = &track[s.start..s.end];
        let mut orig_prev = filt.orig_prev;
        sc.bound_cut = 0.0;
        let aim = target.and_then(|t| Some((t.get(s.start.saturating_sub(1)..s.end)?, t)));
        if let (Some((window, t)), Some(rot)) = (aim, coder.clip.joints[j].rot.as_ref()) {
            // The target's largest distance to the input, the frame before
            // the segment included (its filtered value is checked with the
            // segment's first frame).
            let far = window
                .iter()
                .zip(&track[s.start.saturating_sub(1)..s.end])
                .map(|(a, b)| distance(*a, *b))
                .fold(0.0, f64::max);
            if far < rot.bound {
                seg = &t[s.start..s.end];
                orig_prev = s.start.checked_sub(1).map_or(DQuat::IDENTITY, |i| t[i]);
                sc.bound_cut = far;
            }
        }
        let filt = FilterInput { orig_prev, ..filt };
        sink.segment = si;
        let fl = coder.rotation(j, seg, prev, blend, &filt, sink, sc, rep)?;
        rep.filtered_segments += usize::from(fl.on);
        spans.push(FilterSpan::after(spans.last(), seg.len(), fl.on, seam));
        out.extend_from_slice(&sc.out);
    }
    sc.bound_cut = 0.0;
    if coder.clip.smoothing {
        if let Some(rot) = coder.clip.joints[j].rot.as_ref() {
            filter_track(out, &spans, &rot.dofs);
        }
    }
    for (a, b) in track.iter().zip(out.iter()) {
        rep.max_distance = rep.max_distance.max(distance(*a, *b));
    }
    Ok(())
}

/// Codes a translation track in runs of `S_M`, appending the decoded frames.
fn encode_translations(
    coder: &SegmentEncoder<'_, '_>,
    track: &[DVec3],
    sink: &mut Sink,
    sc: &mut Scratch,
    out: &mut Vec<DVec3>,
) -> Result<()> {
    let s_m = coder.clip.s_m;
    let mut start = 0;
    while start < track.len() {
        let end = (start + s_m).min(track.len());
        let prev = if coder.clip.is_intra(start / s_m) {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            last_two(out, DVec3::ZERO)
        };
        coder.translation(&track[start..end], prev, sink, sc)?;
        out.extend_from_slice(&sc.tout);
        start = end;
    }
    Ok(())
}

impl Report {
    fn new(
        motion: &Motion,
        frames: usize,
        bytes: &[u8],
        payload: &[u8],
        skeleton_bytes: usize,
        joints: Vec<JointReport>,
    ) -> Self {
        let worst = WorstErrors::of(&joints);
        Report {
            frames,
            raw_bytes: motion.raw_bytes(),
            total_bytes: bytes.len(),
            payload_bytes: payload.len(),
            skeleton_bytes,
            joints,
            max_distance_lower: worst.lower,
            max_distance_upper: worst.upper,
            max_translation_cm: worst.translation_cm.unwrap_or(0.0),
        }
    }
}
