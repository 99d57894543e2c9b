//! Static entropy models of stream packets, trained offline.
//!
//! A packet must decode without any other packet, so it cannot carry the
//! histograms a clip's single stream builds from its own data (they would
//! cost more than the packet's payload). Every symbol kind instead has a
//! model trained from real motion and known to both sides; the stream header
//! pins them by fingerprint.
//!
//! Serialized form (little-endian):
//!
//! ```text
//! magic "MCSM" | version u8 (1)
//! mode, step, tmode, tstep: categorical models (mocap-entropy `CategoricalModel::write_to`)
//! rot, trans: context-channel models (mocap-entropy `CtxModelSet::write_to`)
//! ```

use std::collections::BTreeMap;

use mocap_entropy::{CategoricalModel, CtxChannel, CtxModelSet, CtxTrainer, ModelId};

use crate::core::predict::{MODES, TMODES};
use crate::core::residual::{CLASSES, GRID_LEN};
use crate::error::{Error, Result};

/// Magic bytes of serialized stream models.
pub const MAGIC: [u8; 4] = *b"MCSM";
/// Format version of serialized stream models.
pub const VERSION: u8 = 1;

/// The trained models every packet is coded with.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamModels {
    /// Rotation segment modes.
    pub mode: CategoricalModel,
    /// Rotation quantizer step indices.
    pub step: CategoricalModel,
    /// Translation segment modes.
    pub tmode: CategoricalModel,
    /// Translation quantizer step indices.
    pub tstep: CategoricalModel,
    /// Rotation residual coefficients.
    pub rot: CtxModelSet,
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
        out.push(VERSION);
        for m in [&self.mode, &self.step, &self.tmode, &self.tstep] {
            m.write_to(out);
        }
        self.rot.write_to(out);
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
        if bytes[4] != VERSION {
            return Err(Error::Unsupported(format!(
                "stream models version {} (this build reads {VERSION})",
                bytes[4]
            )));
        }
        let limits = mocap_entropy::Limits::default();
        let mut pos = 5;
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
        let mode = cat(&mut pos, MODES)?;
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
        let rot = ctx(&mut pos)?;
        let trans = ctx(&mut pos)?;
        if pos != bytes.len() {
            return Err(Error::malformed_at(
                "bytes after the stream models",
                format!("{} bytes after the stream models", bytes.len() - pos),
            ));
        }
        Ok(StreamModels {
            mode,
            step,
            tmode,
            tstep,
            rot,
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
/// them still decode: those of the codec before intra seams were blended.
const LEGACY_STREAM_MODELS: &[(u64, &[u8])] = &[(
    0x31ba_5f8e_79dd_208b,
    include_bytes!("../../assets/stream-models-31ba5f8e79dd208b.mcsm"),
)];

/// The earlier default stream models with fingerprint `fingerprint`, if
/// there were such (see [`default_stream_models`] for today's).
pub fn legacy_stream_models(fingerprint: u64) -> Option<StreamModels> {
    LEGACY_STREAM_MODELS
        .iter()
        .find(|(fp, _)| *fp == fingerprint)
        .and_then(|(_, bytes)| StreamModels::from_bytes(bytes).ok())
        .filter(|m| m.fingerprint() == fingerprint)
}

/// Symbol statistics gathered while encoding, to train [`StreamModels`].
///
/// Keys are the ids of the packet layout (`register_static` of the core symbols):
/// models 0..4 are mode, step, tmode, tstep; context channels 0 and 1 are
/// rotation and translation coefficients. Primitive ids keep the database's
/// own frequencies and are not recorded.
#[derive(Debug, Clone)]
pub struct Recorder {
    counts: BTreeMap<u16, Vec<u64>>,
    rot: CtxTrainer,
    trans: CtxTrainer,
}

impl Default for Recorder {
    fn default() -> Self {
        // Both constructor arguments are in range, so these cannot fail.
        let t = || CtxTrainer::new(CLASSES, 3).unwrap_or_else(|_| unreachable!());
        Recorder {
            counts: BTreeMap::new(),
            rot: t(),
            trans: t(),
        }
    }
}

impl Recorder {
    pub(crate) fn symbol(&mut self, model: ModelId, symbol: u32) {
        let alphabet = match model.0 {
            0 => MODES,
            1 => GRID_LEN,
            2 => TMODES,
            3 => GRID_LEN,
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

    pub(crate) fn block(&mut self, ch: CtxChannel, values: &[i32], classes: &[u8]) -> Result<()> {
        match ch.0 {
            0 => self.rot.observe(values, classes)?,
            1 => self.trans.observe(values, classes)?,
            _ => {}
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
        self.rot.merge(&other.rot)?;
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
        Ok(StreamModels {
            mode: cat(0, MODES)?,
            step: cat(1, GRID_LEN)?,
            tmode: cat(2, TMODES)?,
            tstep: cat(3, GRID_LEN)?,
            rot: self.rot.build()?,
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

#[cfg(test)]
mod tests {
    use super::*;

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
