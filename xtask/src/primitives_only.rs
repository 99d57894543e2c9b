//! The "primitives only" ablation: every rotation segment replaced by its
//! closest database primitive, no residual. The codec has no such mode, so
//! it is rebuilt here from the codec's own stages: the encoder's
//! segmentation (fixed runs or zero-crossings, as the settings say), SLERP
//! normalisation to the database's primitive
//! length, `Database::best_match`, and the primitive stretched back to the
//! segment length and projected onto the joint's DOFs.
//!
//! Its size is estimated, not coded: primitive ids cost `-log2 p` under the
//! database's usage frequencies (the model the codec's stream uses for
//! them), segment lengths (zero-crossing segmentation only; fixed runs
//! imply them) their empirical zero-order entropy over the clip (the codec's
//! lengths are a data-adaptive model too; its table is not counted), and root translation is taken as the codec codes it (its
//! reconstruction and its estimated bits from the full encoding at the same
//! settings). Joints the database lacks keep the codec's output and bits.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use glam::DQuat;
use mocap_codec::database_map;
use mocap_codec::kernels::Dofs;
use mocap_codec::SymbolKind as Kind;
use mocap_codec::{Encoded, Segmentation, Settings};
use mocap_io::tracks::Tracks;
use mocap_primitives::Database;

/// Result of the ablation.
#[derive(Debug, Clone)]
pub struct PrimitivesOnly {
    /// Reconstructed tracks.
    pub tracks: Tracks,
    /// Rotation segments matched.
    pub segments: usize,
    /// Estimated bits of the primitive ids.
    pub id_bits: f64,
    /// Estimated bits of the segment lengths.
    pub length_bits: f64,
    /// Bits of the root translation, as the codec codes it.
    pub translation_bits: f64,
    /// Bits of joints without primitives (coded as the codec codes them).
    pub other_bits: f64,
    /// Joints without primitives in the database.
    pub unmapped: Vec<String>,
}

impl PrimitivesOnly {
    /// Estimated size in bytes.
    pub fn bytes(&self) -> usize {
        let bits = self.id_bits + self.length_bits + self.translation_bits + self.other_bits;
        (bits / 8.0).ceil() as usize
    }
}

fn kind_index(k: Kind) -> usize {
    Kind::ALL.iter().position(|x| *x == k).unwrap_or(0)
}

/// Builds the ablation for a clip. `full` is the codec's encoding of the
/// same clip with `settings` (translation and unmapped joints come from it).
pub fn reconstruct(
    clip: &crate::measure::Loaded,
    db: &Database,
    settings: &Settings,
    full: &Encoded,
) -> Result<PrimitivesOnly> {
    let skel = &clip.skeleton;
    let map = database_map(skel, Some(db));
    let n = db.frames_per_primitive();
    let mut out = full.decoded.clone();
    let mut lengths: BTreeMap<usize, u64> = BTreeMap::new();
    let (mut id_bits, mut other_bits, mut segments) = (0.0f64, 0.0f64, 0usize);
    let mut unmapped = Vec::new();
    let (mut norm, mut back) = (Vec::with_capacity(n), Vec::new());
    let translation_kinds = [Kind::TranslationSide, Kind::TranslationCoeffs];
    let translation_bits: f64 = full
        .report
        .joints
        .iter()
        .map(|j| {
            translation_kinds
                .iter()
                .map(|k| j.estimated_bits[kind_index(*k)])
                .sum::<f64>()
        })
        .sum();
    for (j, joint) in skel.joints.iter().enumerate() {
        let track = &clip.tracks.rotations[j];
        if track.is_empty() {
            continue;
        }
        let Some(k) = map.get(j).copied().flatten() else {
            unmapped.push(joint.name.clone());
            if let Some(r) = full.report.joints.get(j) {
                other_bits += r
                    .estimated_bits
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !translation_kinds.iter().any(|k| kind_index(*k) == *i))
                    .map(|(_, b)| *b)
                    .sum::<f64>();
            }
            continue;
        };
        let jp = db
            .joint(k)
            .with_context(|| format!("database joint {k} missing"))?;
        let usage: Vec<f64> = jp.usage().iter().map(|u| f64::from((*u).max(1))).collect();
        let total: f64 = usage.iter().sum();
        let dofs = Dofs::new(joint.rotation_axes(), skel.convention);
        let mut rot: Vec<DQuat> = Vec::with_capacity(track.len());
        for s in crate::measure::segments(track, settings)? {
            let part = track
                .get(s.range())
                .with_context(|| format!("segment {:?} of joint {}", s.range(), joint.name))?;
            mocap_segment::resample(part, n, &mut norm)?;
            let (id, _) = db.best_match(k, &norm)?;
            let prim = db
                .primitive(k, id)
                .with_context(|| format!("primitive {id} of joint {}", joint.name))?;
            mocap_segment::resample(prim, s.len(), &mut back)?;
            rot.extend(back.iter().map(|q| dofs.project(*q)));
            let p = usage.get(id).copied().unwrap_or(1.0) / total;
            id_bits -= p.log2();
            *lengths.entry(s.len()).or_default() += 1;
            segments += 1;
        }
        out.rotations[j] = rot;
    }
    let count: u64 = lengths.values().sum();
    let length_bits: f64 = match settings.segments.rule {
        Segmentation::Fixed => 0.0,
        Segmentation::ZeroCrossing => lengths
            .values()
            .map(|&c| -(c as f64) * (c as f64 / count as f64).log2())
            .sum(),
    };
    Ok(PrimitivesOnly {
        tracks: out,
        segments,
        id_bits,
        length_bits,
        translation_bits,
        other_bits,
        unmapped,
    })
}
