//! The symbol streams of a clip: the models and channels of its mixed
//! entropy stream, in the fixed registration order both sides use.

use mocap_entropy::{
    CategoricalModel, CtxChannel, CtxModelSet, MixedEncoder, MixedLayout, ModelId,
};
use mocap_io::Skeleton;
use mocap_primitives::Database;

use crate::core::predict::{MODES, TMODES};
use crate::core::refs::{PACKET_REF_STATES, REF_STATES};
use crate::core::residual::{CLASSES, GRID_LEN};
use crate::error::Result;

/// Something models and channels can be registered with.
pub trait Registry {
    /// Registers a model known to both sides.
    fn external(&mut self, m: CategoricalModel) -> ModelId;
    /// Registers a model built from the data.
    fn data(&mut self, alphabet: u32) -> Result<ModelId>;
    /// Registers a context-coded coefficient channel with `refs` reference
    /// states.
    fn ctx(&mut self, classes: u8, stride: u8, refs: u8) -> Result<CtxChannel>;
    /// Registers a context-coded coefficient channel with trained models.
    fn external_ctx(&mut self, m: CtxModelSet) -> Result<CtxChannel>;
    /// Registers a trained model a stream may replace by its own table.
    fn trained(&mut self, m: CategoricalModel) -> ModelId;
    /// Registers a trained context channel a stream may replace tables of.
    fn trained_ctx(&mut self, m: CtxModelSet) -> Result<CtxChannel>;
}

/// The encoder and the decoder's layout register the same way.
macro_rules! registry {
    ($t:ty) => {
        impl Registry for $t {
            fn external(&mut self, m: CategoricalModel) -> ModelId {
                self.add_external_model(m)
            }
            fn data(&mut self, alphabet: u32) -> Result<ModelId> {
                Ok(self.add_data_model(alphabet)?)
            }
            fn ctx(&mut self, classes: u8, stride: u8, refs: u8) -> Result<CtxChannel> {
                Ok(self.add_ctx_channel_with_refs(classes, stride, refs)?)
            }
            fn external_ctx(&mut self, m: CtxModelSet) -> Result<CtxChannel> {
                Ok(self.add_external_ctx_channel(m)?)
            }
            fn trained(&mut self, m: CategoricalModel) -> ModelId {
                self.add_trained_model(m)
            }
            fn trained_ctx(&mut self, m: CtxModelSet) -> Result<CtxChannel> {
                Ok(self.add_trained_ctx_channel(m)?)
            }
        }
    };
}

registry!(MixedEncoder);
registry!(MixedLayout);

/// Frequencies of the blend fallback flag (blended, unblended).
const BLEND_FREQUENCIES: [u64; 2] = [63, 1];

/// Frequencies of the filter flag (filtered, as decoded).
const FILTER_FREQUENCIES: [u64; 2] = [15, 1];

/// Handles of every model and channel.
#[derive(Debug, Clone)]
pub struct Symbols {
    /// Segment lengths (1..=s_m); only with zero-crossing segmentation.
    pub len: Option<ModelId>,
    /// Rotation segment modes.
    pub mode: ModelId,
    /// Rotation step indices.
    pub step: ModelId,
    /// Translation segment modes.
    pub tmode: ModelId,
    /// Translation step indices.
    pub tstep: ModelId,
    /// Primitive ids per skeleton joint (database frequencies).
    pub prim: Vec<Option<ModelId>>,
    /// Per blended rotation segment: 1 when it is coded unblended (see
    /// [`Settings::seam_blend`](crate::Settings::seam_blend)).
    pub blend: ModelId,
    /// Per rotation segment of a filtered clip: 1 when its frames are not
    /// filtered (registered only for such clips, so other streams keep
    /// their bytes).
    pub filter: Option<ModelId>,
    /// Rotation residual coefficients, context-coded by subband (see
    /// [`ResidualCoder::classes`](mocap_residual::ResidualCoder::classes)).
    pub rot: CtxChannel,
    /// Translation residual coefficients, likewise.
    pub trans: CtxChannel,
    /// Per skeleton joint, the model of its rotation modes where it is not
    /// `mode` (stream packets: one trained model per joint class).
    pub mode_by_joint: Vec<ModelId>,
    /// Per skeleton joint, its rotation coefficient channel where it is not
    /// `rot` (likewise).
    pub rot_by_joint: Vec<CtxChannel>,
    /// Stream packets whose models have a pooled alternative to the class
    /// models: the model of a packet's first symbol (0: its joints are coded
    /// with the class models, these symbols; 1: with the pooled ones) and the
    /// symbols of the pooled choice.
    pub pooled: Option<(ModelId, Box<Symbols>)>,
    /// Stream packets whose rotation coefficient models have reference
    /// states: coded in the cross-joint contexts of the packet's joints.
    pub packet_refs: bool,
}

impl Symbols {
    /// The rotation mode model of joint `j`.
    pub fn mode_of(&self, j: usize) -> ModelId {
        self.mode_by_joint.get(j).copied().unwrap_or(self.mode)
    }

    /// The rotation coefficient channel of joint `j`.
    pub fn rot_of(&self, j: usize) -> CtxChannel {
        self.rot_by_joint.get(j).copied().unwrap_or(self.rot)
    }
}

/// For each skeleton joint, the database joint whose primitives it uses:
/// same name, same rotation DOF count, at least one primitive.
pub fn database_map(skel: &Skeleton, db: Option<&Database>) -> Vec<Option<usize>> {
    skel.joints
        .iter()
        .map(|j| {
            let db = db?;
            let k = db.joint_index(&j.name)?;
            let jp = db.joint(k)?;
            (usize::from(jp.spec().dof) == j.rotation_dofs() && jp.primitive_count() > 0)
                .then_some(k)
        })
        .collect()
}

/// Registers everything of a clip's stream in the fixed order: models
/// built from the data, except the primitive ids; the filter flag's model
/// where `smoothing`; rotation coefficients with cross-joint contexts
/// where `joint_contexts`.
pub fn register<R: Registry>(
    r: &mut R,
    s_m: usize,
    db: Option<&Database>,
    map: &[Option<usize>],
    smoothing: bool,
    joint_contexts: bool,
) -> Result<Symbols> {
    let len = Some(r.data(s_m as u32 + 1)?);
    let mode = r.data(MODES)?;
    let step = r.data(GRID_LEN)?;
    let tmode = r.data(TMODES)?;
    let tstep = r.data(GRID_LEN)?;
    let refs = if joint_contexts { REF_STATES } else { 1 };
    let rot = r.ctx(CLASSES, 3, refs)?;
    let trans = r.ctx(CLASSES, 3, 1)?;
    let mut s = finish_register(r, db, map, len, [mode, step, tmode, tstep], rot, trans)?;
    if smoothing {
        s.filter = Some(r.external(CategoricalModel::from_frequencies(&FILTER_FREQUENCIES)?));
    }
    Ok(s)
}

/// Registers everything of a stream packet: trained models only (fixed-run
/// segmentation, so no lengths). `classes[j]` is skeleton joint `j`'s
/// [`JointClass`](crate::stream::models::JointClass), which picks its mode
/// and rotation coefficient models.
pub fn register_static<R: Registry>(
    r: &mut R,
    models: &crate::stream::StreamModels,
    db: Option<&Database>,
    map: &[Option<usize>],
    classes: &[crate::stream::models::JointClass],
) -> Result<Symbols> {
    let modes: Vec<ModelId> = models.mode.iter().map(|m| r.external(m.clone())).collect();
    let mode_pooled = models.mode_pooled.as_ref().map(|m| r.external(m.clone()));
    let step = r.external(models.step.clone());
    let tmode = r.external(models.tmode.clone());
    let tstep = r.external(models.tstep.clone());
    let mut rots = Vec::with_capacity(models.rot.len());
    for m in &models.rot {
        rots.push(r.external_ctx(m.clone())?);
    }
    let rot_pooled = match &models.rot_pooled {
        Some(m) => Some(r.external_ctx(m.clone())?),
        None => None,
    };
    let trans = r.external_ctx(models.trans.clone())?;
    let (Some(&mode), Some(&rot)) = (modes.first(), rots.first()) else {
        return Err(crate::error::Error::internal(
            "stream models without classes",
        ));
    };
    let mut s = finish_register(r, db, map, None, [mode, step, tmode, tstep], rot, trans)?;
    // Models trained with reference states code packets in the cross-joint
    // contexts (earlier stream models have none).
    s.packet_refs = models.rot.iter().all(|m| m.refs() == PACKET_REF_STATES);
    // Models of a single class serve every joint.
    s.mode_by_joint = classes
        .iter()
        .map(|c| modes.get(c.mode).copied().unwrap_or(mode))
        .collect();
    s.rot_by_joint = classes
        .iter()
        .map(|c| rots.get(c.rot).copied().unwrap_or(rot))
        .collect();
    if let (Some(pm), Some(pr)) = (mode_pooled, rot_pooled) {
        let flag = r.external(CategoricalModel::from_frequencies(&[1, 1])?);
        let mut p = s.clone();
        p.mode_by_joint = vec![pm; classes.len()];
        p.rot_by_joint = vec![pr; classes.len()];
        s.pooled = Some((flag, Box::new(p)));
    }
    Ok(s)
}

/// Registers everything of a clip's stream coded with trained payload models
/// whose tables the stream may replace by its own (see
/// [`PayloadModels`](crate::container::PayloadModels)): with `pooled`, one
/// mode and one rotation coefficient model for every joint, else a model
/// per joint class of `classes` (only the classes some joint has). Lengths
/// (zero-crossing segmentation) keep a data model; the filter flag's model
/// is registered where `smoothing`, as in [`register`].
#[allow(clippy::too_many_arguments)]
fn register_trained<R: Registry>(
    r: &mut R,
    models: &crate::stream::StreamModels,
    zero_crossing: Option<usize>,
    db: Option<&Database>,
    map: &[Option<usize>],
    classes: &[crate::stream::models::JointClass],
    pooled: bool,
    smoothing: bool,
) -> Result<Symbols> {
    let len = match zero_crossing {
        Some(s_m) => Some(r.data(s_m as u32 + 1)?),
        None => None,
    };
    let (mode_ids, mode) = class_ids(
        pooled,
        classes.iter().map(|c| c.mode),
        &models.mode,
        models.mode_pooled.as_ref(),
        |m| Ok(r.trained(m.clone())),
    )?;
    let step = r.trained(models.step.clone());
    let tmode = r.trained(models.tmode.clone());
    let tstep = r.trained(models.tstep.clone());
    let (rot_ids, rot) = class_ids(
        pooled,
        classes.iter().map(|c| c.rot),
        &models.rot,
        models.rot_pooled.as_ref(),
        |m| r.trained_ctx(m.clone()),
    )?;
    let trans = r.trained_ctx(models.trans.clone())?;
    let mut s = finish_register(r, db, map, len, [mode, step, tmode, tstep], rot, trans)?;
    if !pooled {
        s.mode_by_joint = by_joint(&mode_ids, mode, classes.iter().map(|c| c.mode));
        s.rot_by_joint = by_joint(&rot_ids, rot, classes.iter().map(|c| c.rot));
    }
    if smoothing {
        s.filter = Some(r.external(CategoricalModel::from_frequencies(&FILTER_FREQUENCIES)?));
    }
    Ok(s)
}

/// Per joint of class `k` (of `classes`), `ids[k]`, else `fallback`.
fn by_joint<T: Copy>(
    ids: &[Option<T>],
    fallback: T,
    classes: impl Iterator<Item = usize>,
) -> Vec<T> {
    classes
        .map(|k| ids.get(k).copied().flatten().unwrap_or(fallback))
        .collect()
}

/// Registers with `add`, unless `pooled`, `per_class[k]` once for every class
/// `k` of `used` in order of first use, and returns the ids by class (`None`:
/// a class no joint has) with the id that codes every joint when `pooled`
/// (`pooled_model`, registered), else the first class registered (any class,
/// for a skeleton without joints, which codes none of them).
fn class_ids<M, T: Copy>(
    pooled: bool,
    used: impl Iterator<Item = usize>,
    per_class: &[M],
    pooled_model: Option<&M>,
    mut add: impl FnMut(&M) -> Result<T>,
) -> Result<(Vec<Option<T>>, T)> {
    let missing = || crate::error::Error::internal("payload models without classes");
    if pooled {
        return Ok((Vec::new(), add(pooled_model.ok_or_else(missing)?)?));
    }
    let mut ids = vec![None; per_class.len()];
    for k in used {
        if let (Some(slot @ None), Some(m)) = (ids.get_mut(k), per_class.get(k)) {
            *slot = Some(add(m)?);
        }
    }
    let first = match ids.iter().flatten().next() {
        Some(&id) => id,
        None => add(per_class.first().ok_or_else(missing)?)?,
    };
    Ok((ids, first))
}

/// Registers what a container with header `h` codes its payload with: its
/// own tables ([`register`]) or the trained payload models it names
/// ([`register_trained`]); fails with [`Error::Unsupported`](crate::Error::Unsupported)
/// for payload models this build does not have.
pub fn register_container<R: Registry>(
    r: &mut R,
    h: &crate::container::Header,
    skel: &Skeleton,
    db: Option<&Database>,
    map: &[Option<usize>],
) -> Result<Symbols> {
    let Some(pm) = h.payload_models else {
        return register(r, h.s_m, db, map, h.smoothing, h.joint_contexts);
    };
    let models = crate::stream::models::payload_models(pm.fingerprint).ok_or_else(|| {
        crate::error::Error::Unsupported(format!(
            "payload models {:016x} (this build has {})",
            pm.fingerprint,
            crate::stream::models::default_payload_models().map_or_else(
                |_| "none".to_string(),
                |m| format!("{:016x}", m.fingerprint())
            )
        ))
    })?;
    // A version-3 container's rotation channels have reference states, a
    // version-2 one's none: models of the other kind cannot code it.
    let want = if h.joint_contexts { REF_STATES } else { 1 };
    if models
        .rot
        .iter()
        .chain(&models.rot_pooled)
        .any(|m| m.refs() != want)
    {
        return Err(crate::error::Error::malformed(
            "payload models of another container version",
        ));
    }
    let classes = crate::stream::models::joint_classes(skel, &h.groups);
    let zero_crossing =
        (h.segmentation == crate::settings::Segmentation::ZeroCrossing).then_some(h.s_m);
    register_trained(
        r,
        models,
        zero_crossing,
        db,
        map,
        &classes,
        pm.pooled,
        h.smoothing,
    )
}

impl Symbols {
    /// The model of `to` that codes, for joint `j`, what model `m` of these
    /// symbols codes (`None`: not one of them).
    pub(crate) fn model_in(&self, to: &Symbols, j: usize, m: ModelId) -> Option<ModelId> {
        if m == self.mode_of(j) {
            Some(to.mode_of(j))
        } else if m == self.step {
            Some(to.step)
        } else if m == self.tmode {
            Some(to.tmode)
        } else if m == self.tstep {
            Some(to.tstep)
        } else if m == self.blend {
            Some(to.blend)
        } else if Some(m) == self.len {
            to.len
        } else if Some(m) == self.filter {
            to.filter
        } else if Some(m) == self.prim.get(j).copied().flatten() {
            to.prim.get(j).copied().flatten()
        } else {
            None
        }
    }

    /// The channel of `to` that codes, for joint `j`, what channel `ch` of
    /// these symbols codes.
    pub(crate) fn channel_in(&self, to: &Symbols, j: usize, ch: CtxChannel) -> Option<CtxChannel> {
        if ch == self.rot_of(j) {
            Some(to.rot_of(j))
        } else if ch == self.trans {
            Some(to.trans)
        } else {
            None
        }
    }
}

fn finish_register<R: Registry>(
    r: &mut R,
    db: Option<&Database>,
    map: &[Option<usize>],
    len: Option<ModelId>,
    [mode, step, tmode, tstep]: [ModelId; 4],
    rot: CtxChannel,
    trans: CtxChannel,
) -> Result<Symbols> {
    let mut prim = Vec::with_capacity(map.len());
    for m in map {
        let id = match (db, m) {
            (Some(db), Some(k)) => {
                let usage: Vec<u64> = db
                    .joint(*k)
                    .map(|j| j.usage().iter().map(|&u| u64::from(u.max(1))).collect())
                    .unwrap_or_default();
                Some(r.external(CategoricalModel::from_frequencies(&usage)?))
            }
            _ => None,
        };
        prim.push(id);
    }
    // A fixed model known to both sides: fallbacks are rare, so an
    // unblended segment costs a few bits and a blended one almost none.
    let blend = r.external(CategoricalModel::from_frequencies(&BLEND_FREQUENCIES)?);
    Ok(Symbols {
        len,
        mode,
        step,
        tmode,
        tstep,
        prim,
        blend,
        filter: None,
        rot,
        trans,
        mode_by_joint: Vec::new(),
        rot_by_joint: Vec::new(),
        pooled: None,
        packet_refs: false,
    })
}
