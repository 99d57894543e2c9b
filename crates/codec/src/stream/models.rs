//! Static entropy models of stream packets, trained offline.
//!
//! A packet must decode without any other packet, so it cannot carry the
//! histograms a clip's single stream builds from its own data (they would
//! cost more than the packet's payload). Every symbol kind instead has a
//! model trained from real motion and known to both sides; the stream header
//! pins them by fingerprint.
//!
//! Joints differ in their statistics by what the skeleton says of them, so
//! rotation modes and rotation coefficients have a model per joint class
//! ([`JointClass`]: rotation DOFs, children and body group for modes; DOFs
//! and body group for coefficients), which both sides derive from the
//! skeleton and the header's body groups. The classes' statistics summed
//! give a pooled mode and a pooled coefficient model too: every packet says
//! in its first symbol which of the two sets codes it, so a skeleton unlike
//! the training clips' is not held to classes that do not fit it.
//!
//! Serialized form (little-endian):
//!
//! ```text
//! magic "MCSM" | version u8 (2)
//! mode class count u8 | mode models | pooled mode model | step, tmode, tstep:
//!   categorical models (mocap-entropy `CategoricalModel::write_to`)
//! rotation class count u8 | rotation models | pooled rotation model | trans:
//!   context-channel models (mocap-entropy `CtxModelSet::write_to`)
//! ```
//!
//! Version 1 (streams of earlier releases) has one mode and one rotation
//! model, no counts and no pooled models.

use std::collections::BTreeMap;

use mocap_entropy::{CategoricalModel, CtxChannel, CtxModelSet, CtxTrainer, ModelId};

use crate::core::predict::{MODES, TMODES};
use crate::core::residual::{CLASSES, GRID_LEN};
use crate::error::{Error, Result};
use crate::settings::BodyGroup;

/// Magic bytes of serialized stream models.
pub const MAGIC: [u8; 4] = *b"MCSM";
/// Format version of serialized stream models.
pub const VERSION: u8 = 2;

/// Rotation mode classes: rotation DOFs (1, 2, 3) x children (none, one,
/// more) x body group (lower, upper).
pub const MODE_CLASSES: usize = 18;
/// Rotation coefficient classes: rotation DOFs (1, 2, 3) x body group.
pub const ROT_CLASSES: usize = 6;

/// The model classes of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JointClass {
    /// Index of its rotation mode model (`< MODE_CLASSES`).
    pub mode: usize,
    /// Index of its rotation coefficient model (`< ROT_CLASSES`).
    pub rot: usize,
}

/// The classes of every joint of `skel` whose body groups are `groups`
/// (per joint, as the container header has them; a missing one reads as
/// lower body).
pub fn joint_classes(skel: &mocap_io::Skeleton, groups: &[BodyGroup]) -> Vec<JointClass> {
    let mut children = vec![0usize; skel.joints.len()];
    for j in &skel.joints {
        if let Some(c) = j.parent.and_then(|p| children.get_mut(p)) {
            *c += 1;
        }
    }
    skel.joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let dof = j.rotation_dofs().clamp(1, 3) - 1;
            let upper = usize::from(groups.get(i) == Some(&BodyGroup::Upper));
            let kids = children.get(i).copied().unwrap_or(0).min(2);
            JointClass {
                mode: (dof * 3 + kids) * 2 + upper,
                rot: dof * 2 + upper,
            }
        })
        .collect()
}

/// The trained models every packet is coded with.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamModels {
    /// Rotation segment modes, per mode class of [`JointClass`] (one model
    /// serves every joint in version-1 models).
    pub mode: Vec<CategoricalModel>,
    /// Rotation segment modes of every class pooled: a packet may choose
    /// the pooled models over the class models (`None` in version 1).
    pub mode_pooled: Option<CategoricalModel>,
    /// Rotation quantizer step indices.
    pub step: CategoricalModel,
    /// Translation segment modes.
    pub tmode: CategoricalModel,
    /// Translation quantizer step indices.
    pub tstep: CategoricalModel,
    /// Rotation residual coefficients, per rotation class of [`JointClass`]
    /// (likewise).
    pub rot: Vec<CtxModelSet>,
    /// Rotation residual coefficients of every class pooled (likewise).
    pub rot_pooled: Option<CtxModelSet>,
    /// Translation residual coefficients.
    pub trans: CtxModelSet,
}

impl StreamModels {
    /// Models trained on nothing: every symbol equally likely within its
    /// context. Valid, but larger packets than trained models give.
    pub fn untrained() -> Result<Self> {
        Recorder::default().build()
    }

    /// A stable 64-bit fingerprint of all models.
    pub fn fingerprint(&self) -> u64 {
        let mut b = Vec::new();
        self.write_to(&mut b);
        crate::container::fnv1a(&b)
    }

    /// Appends the serialized form.
    pub fn write_to(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&MAGIC);
        // Models without classes are written as version 1, so the earlier
        // models keep their bytes and fingerprint.
        let v1 = self.mode_pooled.is_none() || self.rot_pooled.is_none();
        out.push(if v1 { 1 } else { VERSION });
        if !v1 {
            out.push(self.mode.len() as u8);
        }
        let pooled = self.mode_pooled.as_ref().filter(|_| !v1);
        for m in self.mode.iter().chain(pooled) {
            m.write_to(out);
        }
        for m in [&self.step, &self.tmode, &self.tstep] {
            m.write_to(out);
        }
        if !v1 {
            out.push(self.rot.len() as u8);
        }
        let pooled = self.rot_pooled.as_ref().filter(|_| !v1);
        for m in self.rot.iter().chain(pooled) {
            m.write_to(out);
        }
        self.trans.write_to(out);
    }

    /// The serialized form.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        self.write_to(&mut b);
        b
    }

    /// Parses the serialized form; the whole input must be used.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        if bytes.len() < 5 || bytes[..4] != MAGIC {
            return Err(Error::malformed("not stream models (bad magic)"));
        }
        let version = bytes[4];
        if version != 1 && version != VERSION {
            return Err(Error::Unsupported(format!(
                "stream models version {version} (this build reads 1 and {VERSION})"
            )));
        }
        let limits = mocap_entropy::Limits::default();
        let mut pos = 5;
        // Version 2 states its class counts (bounded by the classes there are).
        let count = |pos: &mut usize, max: usize, what: &'static str| -> Result<usize> {
            if version == 1 {
                return Ok(1);
            }
            let n = usize::from(*bytes.get(*pos).ok_or(Error::malformed(what))?);
            *pos += 1;
            if n == 0 || n > max {
                return Err(Error::malformed_at(
                    what,
                    format!("{n} stream model classes (1 to {max})"),
                ));
            }
            Ok(n)
        };
        let cat = |pos: &mut usize, want: u32| -> Result<CategoricalModel> {
            let rest = bytes.get(*pos..).unwrap_or(&[]);
            let (m, used) = CategoricalModel::read_from(rest, &limits)?;
            if m.alphabet_size() != want {
                return Err(Error::malformed_at(
                    "stream model of the wrong alphabet",
                    format!(
                        "stream model alphabet {} (expected {want})",
                        m.alphabet_size()
                    ),
                ));
            }
            *pos += used;
            Ok(m)
        };
        let modes = count(&mut pos, MODE_CLASSES, "stream mode class count")?;
        let mode = (0..modes)
            .map(|_| cat(&mut pos, MODES))
            .collect::<Result<Vec<_>>>()?;
        let mode_pooled = match version {
            1 => None,
            _ => Some(cat(&mut pos, MODES)?),
        };
        let step = cat(&mut pos, GRID_LEN)?;
        let tmode = cat(&mut pos, TMODES)?;
        let tstep = cat(&mut pos, GRID_LEN)?;
        let ctx = |pos: &mut usize| -> Result<CtxModelSet> {
            let rest = bytes.get(*pos..).unwrap_or(&[]);
            let (m, used) = CtxModelSet::read_from(rest, &limits)?;
            if m.classes() != CLASSES || m.stride() != 3 {
                return Err(Error::malformed(
                    "stream coefficient models of another shape",
                ));
            }
            *pos += used;
            Ok(m)
        };
        let rots = count(&mut pos, ROT_CLASSES, "stream rotation class count")?;
        let rot = (0..rots)
            .map(|_| ctx(&mut pos))
            .collect::<Result<Vec<_>>>()?;
        let rot_pooled = match version {
            1 => None,
            _ => Some(ctx(&mut pos)?),
        };
        let trans = ctx(&mut pos)?;
        if pos != bytes.len() {
            return Err(Error::malformed_at(
                "bytes after the stream models",
                format!("{} bytes after the stream models", bytes.len() - pos),
            ));
        }
        Ok(StreamModels {
            mode,
            mode_pooled,
            step,
            tmode,
            tstep,
            rot,
            rot_pooled,
            trans,
        })
    }
}

/// The default stream models, trained by `cargo xtask train-default-db` from
/// the same clips as the default database (CMU 61_04, 02_02, 05_20) with the
/// default settings and `intra_period = 1`.
pub const DEFAULT_STREAM_MODELS_BYTES: &[u8] = include_bytes!("../../assets/default.mcsm");

/// Parses the embedded default stream models.
pub fn default_stream_models() -> Result<StreamModels> {
    StreamModels::from_bytes(DEFAULT_STREAM_MODELS_BYTES)
}

/// Earlier default stream models, by fingerprint, so streams written with
/// them still decode: those of the codec before intra seams were blended,
/// those before joint classes, and those trained on the encoder before its
/// search changed (`Search::EARLIER` is its).
const LEGACY_STREAM_MODELS: &[(u64, &[u8])] = &[
    (
        0x31ba_5f8e_79dd_208b,
        include_bytes!("../../assets/stream-models-31ba5f8e79dd208b.mcsm"),
    ),
    (
        0x1218_eb8d_eafe_88d5,
        include_bytes!("../../assets/stream-models-1218eb8deafe88d5.mcsm"),
    ),
    (
        0xfa17_22ef_f771_f6a4,
        include_bytes!("../../assets/stream-models-fa1722eff771f6a4.mcsm"),
    ),
    // Before packets were coded in cross-joint contexts.
    (
        0xd6d7_8491_96d8_fa89,
        include_bytes!("../../assets/stream-models-d6d7849196d8fa89.mcsm"),
    ),
];

/// The earlier default stream models with fingerprint `fingerprint`, if
/// there were such (see [`default_stream_models`] for today's).
pub fn legacy_stream_models(fingerprint: u64) -> Option<StreamModels> {
    LEGACY_STREAM_MODELS
        .iter()
        .find(|(fp, _)| *fp == fingerprint)
        .and_then(|(_, bytes)| StreamModels::from_bytes(bytes).ok())
        .filter(|m| m.fingerprint() == fingerprint)
}

/// The default payload models of containers: trained by `cargo xtask
/// train-default-db` from the same clips as the default database, with the
/// default settings, on what the batch encoder codes (see
/// [`Settings::trained_tables`](crate::Settings::trained_tables)). The same
/// form as stream models; a container names them by fingerprint
/// ([`crate::container::PayloadModels`]).
pub const DEFAULT_PAYLOAD_MODELS_BYTES: &[u8] = include_bytes!("../../assets/default.mcpm");

/// Parses the embedded default payload models (parsed once).
pub fn default_payload_models() -> Result<&'static StreamModels> {
    static MODELS: std::sync::OnceLock<std::result::Result<StreamModels, String>> =
        std::sync::OnceLock::new();
    MODELS
        .get_or_init(|| {
            StreamModels::from_bytes(DEFAULT_PAYLOAD_MODELS_BYTES).map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|_| Error::Internal("the built-in payload models do not parse"))
}

/// The other payload models, by fingerprint: those trained on the encoder
/// before its search changed (`Search::EARLIER` is its), those without
/// cross-joint contexts (which encoders with
/// [`Settings::joint_contexts`](crate::Settings::joint_contexts) off still
/// use) and the short-window ones.
const LEGACY_PAYLOAD_MODELS: &[(u64, &[u8])] = &[
    (
        crate::container::BUILTIN_PAYLOAD_MODELS_V1,
        include_bytes!("../../assets/payload-models-e17f7a90296e028e.mcpm"),
    ),
    (
        crate::container::BUILTIN_PAYLOAD_MODELS_V2,
        include_bytes!("../../assets/payload-models-567181aaf5943c86.mcpm"),
    ),
    (
        crate::container::BUILTIN_PAYLOAD_MODELS_V3,
        SHORT_WINDOW_PAYLOAD_MODELS_BYTES,
    ),
];

/// The payload models with cross-joint contexts trained at the paper's
/// `S_M` (32): what encoders with short windows code containers with.
pub const SHORT_WINDOW_PAYLOAD_MODELS_BYTES: &[u8] =
    include_bytes!("../../assets/default-s32.mcpm");

/// Windows from which an encoder codes with the default payload models
/// (trained at `S_M` 64) rather than the short-window ones (trained at 32):
/// each set codes windows near its own length smaller.
const LONG_WINDOW_FROM: usize = 48;

/// The payload models an encoder of windows of `s_m` frames codes
/// containers with: with cross-joint contexts, the default ones or the
/// short-window ones by `s_m`; without, those of version-2 containers.
pub(crate) fn payload_models_for(
    joint_contexts: bool,
    s_m: usize,
) -> Result<&'static StreamModels> {
    let fingerprint = match (joint_contexts, s_m >= LONG_WINDOW_FROM) {
        (true, true) => return default_payload_models(),
        (true, false) => crate::container::BUILTIN_PAYLOAD_MODELS_V3,
        (false, _) => crate::container::BUILTIN_PAYLOAD_MODELS_V2,
    };
    payload_models(fingerprint).ok_or(Error::Internal("the built-in payload models do not parse"))
}

/// The payload models with fingerprint `fingerprint` this build knows, if
/// any: the default ones and the earlier defaults. Models replaced by
/// retraining must stay here (as [`legacy_stream_models`] keeps earlier
/// stream models), or the containers coded with them no longer decode.
pub fn payload_models(fingerprint: u64) -> Option<&'static StreamModels> {
    if let Some(m) = default_payload_models()
        .ok()
        .filter(|m| m.fingerprint() == fingerprint)
    {
        return Some(m);
    }
    // Parsed once, on first use (old containers are rare); a set that does
    // not parse to its fingerprint is left out.
    static LEGACY: std::sync::OnceLock<Vec<(u64, StreamModels)>> = std::sync::OnceLock::new();
    LEGACY
        .get_or_init(|| {
            LEGACY_PAYLOAD_MODELS
                .iter()
                .filter_map(|&(fp, bytes)| {
                    let m = StreamModels::from_bytes(bytes).ok()?;
                    (m.fingerprint() == fp).then_some((fp, m))
                })
                .collect()
        })
        .iter()
        .find(|(fp, _)| *fp == fingerprint)
        .map(|(_, m)| m)
}

/// Symbol statistics gathered while encoding, to train [`StreamModels`].
///
/// Keys are the ids of the layout of packets coded with models of every
/// class ([`StreamModels::untrained`]; `register_static` of the core
/// symbols): models `0..MODE_CLASSES` are the mode classes, then the pooled
/// mode model, step, tmode, tstep; context channels `0..ROT_CLASSES` are the
/// rotation classes, then the pooled one and translation coefficients. The
/// class models' symbols are recorded (training codes every packet with
/// them); the pooled models are built from their sums. Primitive ids keep the database's own
/// frequencies and are not recorded.
#[derive(Debug, Clone)]
pub struct Recorder {
    counts: BTreeMap<u16, Vec<u64>>,
    rot: Vec<CtxTrainer>,
    trans: CtxTrainer,
    /// Reference states of the rotation channels (1: none).
    refs: u8,
}

impl Default for Recorder {
    /// A recorder of stream models: rotation channels with the packet
    /// reference states.
    fn default() -> Self {
        Self::with_refs(crate::core::refs::PACKET_REF_STATES)
    }
}

impl Recorder {
    /// A recorder whose rotation channels have `refs` (1,
    /// [`PACKET_REF_STATES`](crate::core::refs::PACKET_REF_STATES) or
    /// [`REF_STATES`](crate::core::refs::REF_STATES)) reference states.
    pub(crate) fn with_refs(refs: u8) -> Self {
        // Every constructor argument is in range, so these cannot fail.
        let t = |refs| CtxTrainer::with_refs(CLASSES, 3, refs).unwrap_or_else(|_| unreachable!());
        Recorder {
            counts: BTreeMap::new(),
            rot: (0..ROT_CLASSES).map(|_| t(refs)).collect(),
            trans: t(1),
            refs,
        }
    }
}

/// Model ids of the step, tmode and tstep models after the mode classes and
/// the pooled mode model.
const STEP_ID: u16 = MODE_CLASSES as u16 + 1;

impl Recorder {
    pub(crate) fn symbol(&mut self, model: ModelId, symbol: u32) {
        let alphabet = match model.0 {
            m if m < MODE_CLASSES as u16 => MODES,
            STEP_ID => GRID_LEN,
            m if m == STEP_ID + 1 => TMODES,
            m if m == STEP_ID + 2 => GRID_LEN,
            _ => return,
        };
        let c = self
            .counts
            .entry(model.0)
            .or_insert_with(|| vec![0; alphabet as usize]);
        if let Some(x) = c.get_mut(symbol as usize) {
            *x += 1;
        }
    }

    pub(crate) fn block(
        &mut self,
        ch: CtxChannel,
        values: &[i32],
        classes: &[u8],
        refs: &[u8],
    ) -> Result<()> {
        // Channels: the rotation classes, the pooled rotation channel (not
        // recorded: its statistics are the classes'), translations.
        let k = usize::from(ch.0);
        if let Some(t) = self.rot.get_mut(k) {
            t.observe_refs(values, classes, refs)?;
        } else if k == ROT_CLASSES + 1 {
            self.trans.observe(values, classes)?;
        }
        Ok(())
    }

    /// Records the symbols a batch encoder logged for joint `j` of class
    /// `class` with symbols `own`, as the class models would code them, the
    /// rotation coefficients in `refs`' cross-joint contexts where given
    /// (joints recorded in order).
    pub(crate) fn record_joint(
        &mut self,
        class: JointClass,
        own: &crate::core::symbols::Symbols,
        j: usize,
        events: &[crate::core::encode::Event],
        mut refs: Option<&mut crate::core::refs::JointRefs>,
    ) -> Result<()> {
        let mut states = Vec::new();
        use crate::core::encode::Event;
        for e in events {
            match e {
                Event::Symbol(_, m, symbol) => {
                    let id = if *m == own.mode_of(j) {
                        class.mode as u16
                    } else if *m == own.step {
                        STEP_ID
                    } else if *m == own.tmode {
                        STEP_ID + 1
                    } else if *m == own.tstep {
                        STEP_ID + 2
                    } else {
                        continue;
                    };
                    self.symbol(ModelId(id), *symbol);
                }
                Event::Coeffs(_, ch, values, classes, segment) => {
                    let k = if *ch == own.rot_of(j) {
                        states.clear();
                        if let Some(r) = refs.as_deref_mut() {
                            r.code(j, *segment, values, &mut states);
                        }
                        class.rot
                    } else if *ch == own.trans {
                        states.clear();
                        ROT_CLASSES + 1
                    } else {
                        continue;
                    };
                    self.block(CtxChannel(k as u16), values, classes, &states)?;
                }
            }
        }
        Ok(())
    }

    /// Adds another recorder's statistics.
    pub fn merge(&mut self, other: &Recorder) -> Result<()> {
        for (k, v) in &other.counts {
            let c = self.counts.entry(*k).or_insert_with(|| vec![0; v.len()]);
            for (a, b) in c.iter_mut().zip(v) {
                *a += b;
            }
        }
        for (a, b) in self.rot.iter_mut().zip(&other.rot) {
            a.merge(b)?;
        }
        self.trans.merge(&other.trans)?;
        Ok(())
    }

    /// Builds models: every symbol gets its count plus one, so anything can
    /// be coded.
    pub fn build(&self) -> Result<StreamModels> {
        let cat = |id: u16, alphabet: u32| -> Result<CategoricalModel> {
            let mut f: Vec<u64> = vec![1; alphabet as usize];
            if let Some(c) = self.counts.get(&id) {
                for (a, b) in f.iter_mut().zip(c) {
                    *a += b;
                }
            }
            Ok(CategoricalModel::from_frequencies(&f)?)
        };
        // The pooled models count every class's symbols.
        let mut pooled_modes = vec![1u64; MODES as usize];
        for k in 0..MODE_CLASSES as u16 {
            if let Some(c) = self.counts.get(&k) {
                for (a, b) in pooled_modes.iter_mut().zip(c) {
                    *a += b;
                }
            }
        }
        let mut pooled_rot = CtxTrainer::with_refs(CLASSES, 3, self.refs)?;
        for t in &self.rot {
            pooled_rot.merge(t)?;
        }
        Ok(StreamModels {
            mode: (0..MODE_CLASSES as u16)
                .map(|k| cat(k, MODES))
                .collect::<Result<Vec<_>>>()?,
            mode_pooled: Some(CategoricalModel::from_frequencies(&pooled_modes)?),
            step: cat(STEP_ID, GRID_LEN)?,
            tmode: cat(STEP_ID + 1, TMODES)?,
            tstep: cat(STEP_ID + 2, GRID_LEN)?,
            rot: self
                .rot
                .iter()
                .map(|t| t.build().map_err(Error::from))
                .collect::<Result<Vec<_>>>()?,
            rot_pooled: Some(pooled_rot.build()?),
            trans: self.trans.build()?,
        })
    }
}

/// Trains stream models: every clip is streamed with `settings` (untrained
/// models, symbol statistics recorded) and the statistics of all clips are
/// pooled. Deterministic for given clips and settings.
pub fn train_stream_models(
    clips: &[crate::TrainingClip<'_>],
    settings: &crate::Settings,
    db: Option<&mocap_primitives::Database>,
) -> Result<StreamModels> {
    let untrained = StreamModels::untrained()?;
    let mut all = Recorder::default();
    for c in clips {
        let mut enc = super::StreamEncoder::with_options(
            db,
            settings.clone(),
            c.skeleton,
            super::StreamInfo::of(c.motion),
            super::StreamConfig::default(),
            &untrained,
        )?;
        enc.record();
        for f in 0..c.motion.frame_count() {
            enc.push_frame(c.motion.frame(f).unwrap_or(&[]))?;
        }
        enc.finish()?;
        if let Some(r) = enc.take_recorder() {
            all.merge(&r)?;
        }
    }
    all.build()
}

/// Trains payload models of containers: every clip is encoded with
/// `settings` (the container's own tables) and the symbols of all clips are
/// pooled per joint class. Deterministic for given clips and settings.
pub fn train_payload_models(
    clips: &[crate::TrainingClip<'_>],
    settings: &crate::Settings,
    db: Option<&mocap_primitives::Database>,
) -> Result<StreamModels> {
    let enc = crate::Encoder::new(db, settings.clone().with_trained_tables(false))?;
    let refs = if settings.joint_contexts {
        crate::core::refs::REF_STATES
    } else {
        1
    };
    let mut all = Recorder::with_refs(refs);
    for c in clips {
        enc.encode_recorded(c.skeleton, c.motion, Some(&mut all))?;
    }
    all.build()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_classes_follow_dofs_children_and_group() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/asf-amc");
        let skel = mocap_io::asf::read(
            format!("{dir}/tiny.asf").as_ref(),
            &mocap_io::Limits::default(),
        )
        .expect("tiny skeleton");
        let groups: Vec<BodyGroup> = skel
            .joints
            .iter()
            .map(|j| {
                if j.name == "spine" {
                    BodyGroup::Upper
                } else {
                    BodyGroup::Lower
                }
            })
            .collect();
        let classes = joint_classes(&skel, &groups);
        let of = |name: &str| {
            let i = skel.joints.iter().position(|j| j.name == name).unwrap();
            (classes[i].mode, classes[i].rot)
        };
        // (DOFs - 1) * 3 + children (at most 2), then the group; coefficients
        // by (DOFs - 1) and the group.
        assert_eq!(of("root"), ((2 * 3 + 2) * 2, 2 * 2));
        assert_eq!(of("thigh"), ((2 * 3 + 1) * 2, 2 * 2));
        assert_eq!(of("shin"), (2, 0));
        assert_eq!(of("foot"), (3 * 2, 2));
        assert_eq!(of("spine"), (3 * 2 + 1, 2 + 1));
        assert!(classes
            .iter()
            .all(|c| c.mode < MODE_CLASSES && c.rot < ROT_CLASSES));
    }

    #[test]
    fn class_models_round_trip_and_bad_counts_are_errors() {
        let now = default_stream_models().expect("default models");
        assert_eq!(now.mode.len(), MODE_CLASSES);
        assert_eq!(now.rot.len(), ROT_CLASSES);
        assert!(now.mode_pooled.is_some() && now.rot_pooled.is_some());
        let bytes = now.to_bytes();
        assert_eq!(bytes[4], VERSION);
        assert_eq!(StreamModels::from_bytes(&bytes).unwrap(), now);
        // The mode class count is the byte after the version.
        for bad in [0u8, MODE_CLASSES as u8 + 1] {
            let mut b = bytes.clone();
            b[5] = bad;
            assert!(StreamModels::from_bytes(&b).is_err(), "{bad}");
        }
        for cut in [5, 6, bytes.len() / 2, bytes.len() - 1] {
            assert!(StreamModels::from_bytes(&bytes[..cut]).is_err(), "{cut}");
        }
        let mut b = bytes.clone();
        b[4] = 3;
        assert!(matches!(
            StreamModels::from_bytes(&b),
            Err(Error::Unsupported(_))
        ));
    }

    #[test]
    fn earlier_models_are_found_by_fingerprint() {
        let now = default_stream_models().expect("default models");
        for &(fp, _) in LEGACY_STREAM_MODELS {
            let m = legacy_stream_models(fp).expect("embedded legacy models parse");
            assert_eq!(m.fingerprint(), fp);
            assert_ne!(fp, now.fingerprint(), "today's models are not legacy");
        }
        assert!(legacy_stream_models(now.fingerprint()).is_none());
        assert!(legacy_stream_models(0).is_none());
    }
}
