//! What every encoder and decoder derives from the header, the skeleton and
//! the database, derived in one place so both sides agree by construction:
//! per-joint thresholds, bounds, step grids, DOFs and database joints, and
//! the clip's translation bound. The header an encoder writes is built here
//! too.

use mocap_io::{AngleUnit, Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::{ResidualCoder, StepGrid};

use crate::container::{Header, MAX_HEADER_LINES, MAX_HEADER_LINE_BYTES};
use crate::core::predict::Dofs;
use crate::core::refs::JointRefs;
use crate::core::residual::{grid_for, residual_coder_for};
use crate::core::symbols::database_map;
use crate::error::{Error, Result};
use crate::settings::{is_intra, BodyGroup, ResidualMode, Segmentation, Settings};

/// Slack kept below every bound so rounding in the output writer cannot
/// push a checked value over it.
pub(crate) const MARGIN: f64 = 1e-9;

/// Frame rate and the metadata a decoded file should carry.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipInfo {
    /// Frames per second.
    pub fps: f64,
    /// Seconds per frame as the source states it.
    pub frame_time: f64,
    /// Angle unit of the channel values.
    pub angle: AngleUnit,
    /// First AMC frame number.
    pub first_frame_number: u64,
    /// AMC header lines.
    pub amc_header: Vec<String>,
}

impl ClipInfo {
    /// The metadata of a motion (its frames are not used).
    pub fn of(m: &Motion) -> Self {
        ClipInfo {
            fps: m.fps,
            frame_time: m.frame_time,
            angle: m.angle,
            first_frame_number: m.first_frame_number,
            amc_header: m.amc_header.clone(),
        }
    }

    /// Plain metadata: `fps`, degrees, AMC frame numbers from 1.
    pub fn with_fps(fps: f64) -> Self {
        ClipInfo {
            fps,
            frame_time: 1.0 / fps,
            angle: AngleUnit::Degrees,
            first_frame_number: 1,
            amc_header: Vec::new(),
        }
    }

    /// Rejects metadata the container cannot carry (the decoder's limits).
    pub(crate) fn check(&self) -> Result<()> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.fps) || !pos(self.frame_time) {
            return Err(Error::Mismatch(format!(
                "frame rate {} / frame time {} must be positive and finite",
                self.fps, self.frame_time
            )));
        }
        if self.amc_header.len() > MAX_HEADER_LINES
            || self
                .amc_header
                .iter()
                .any(|l| l.len() > MAX_HEADER_LINE_BYTES)
        {
            return Err(Error::Mismatch(format!(
                "AMC header exceeds {MAX_HEADER_LINES} lines of {MAX_HEADER_LINE_BYTES} bytes"
            )));
        }
        Ok(())
    }
}

/// Whether `settings` blend intra seams (see [`Settings::intra_blend`]):
/// only where the blend leaves a run's last two frames alone, which the
/// next blend continues, so that a loss stops at the next packet.
fn intra_blend(settings: &Settings) -> bool {
    settings.intra_blend
        && settings.intra_period > 0
        && settings.seam_blend > 0
        && settings.seam_blend + 2 <= settings.segments.s_m
        && settings.residual == ResidualMode::Bounded
}

/// Centimetres per skeleton unit: the setting, else the skeleton's units
/// (ASF), else 1 (BVH files state none).
pub(crate) fn cm_per_unit(settings: &Settings, skel: &Skeleton) -> f64 {
    settings
        .thresholds
        .cm_per_unit
        .or_else(|| skel.units.cm_per_unit())
        .unwrap_or(1.0)
}

/// The header an encoder writes for `frames` frames (0 for a stream).
pub(crate) fn encoder_header(
    settings: &Settings,
    skel: &Skeleton,
    db: Option<&Database>,
    info: &ClipInfo,
    frames: usize,
) -> Header {
    let intra_blended = intra_blend(settings);
    Header {
        t_l: settings.thresholds.t_l,
        t_u_ratio: settings.thresholds.t_u_ratio,
        t_pos: settings.thresholds.t_pos_cm / cm_per_unit(settings, skel),
        s_m: settings.segments.s_m,
        s_min: settings.segments.s_min(),
        residual: settings.residual,
        segmentation: settings.segments.rule,
        intra_period: settings.intra_period,
        // With every segment intra and intra seams not blended nothing is
        // blended: say so, which keeps such streams as they were before
        // blending existed. The paper's residual rule checks no bound, so
        // nothing would keep the blended frames (or the residual targets
        // moved for them) near the input.
        seam_blend: if (settings.intra_period == 1 && !intra_blended)
            || settings.residual == ResidualMode::Paper
        {
            0
        } else {
            settings.seam_blend
        },
        intra_blend: intra_blended,
        // The same: no bound would hold the filtered frames.
        smoothing: settings.smoothing && settings.residual != ResidualMode::Paper,
        database: db.map_or(0, Database::fingerprint),
        fps: info.fps,
        frame_time: info.frame_time,
        frames,
        angle: info.angle,
        first_frame_number: info.first_frame_number,
        skeleton_fingerprint: 0,
        skeleton_embedded: settings.embed_skeleton,
        skeleton_bytes: 0,
        amc_header: info.amc_header.clone(),
        groups: skel
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| settings.thresholds.body_map.group(i, &j.name))
            .collect(),
        // The batch encoder names them where they code the payload smaller.
        payload_models: None,
        // Reference joints' segments coincide only on fixed runs.
        joint_contexts: settings.joint_contexts && settings.segments.rule == Segmentation::Fixed,
    }
}

/// A joint with rotation DOFs.
#[derive(Debug, Clone)]
pub(crate) struct RotParams {
    /// Its DOFs (decoded rotations are projected onto them).
    pub(crate) dofs: Dofs,
    /// The bound every decoded frame meets: threshold less [`MARGIN`].
    pub(crate) bound: f64,
    /// Quantizer steps of its residuals.
    pub(crate) grid: StepGrid,
    /// Database joint whose primitives it uses.
    pub(crate) db_joint: Option<usize>,
}

/// One joint's constants.
#[derive(Debug, Clone)]
pub(crate) struct JointParams {
    /// Joint name (for messages and reports).
    pub(crate) name: String,
    /// Body group.
    pub(crate) group: BodyGroup,
    /// Rotation threshold `t_j`.
    pub(crate) threshold: f64,
    /// Present when the joint has rotation DOFs.
    pub(crate) rot: Option<RotParams>,
    /// Whether the joint has translation channels.
    pub(crate) translation: bool,
}

impl JointParams {
    /// Whether the joint has any channels (anything is coded for it).
    pub(crate) fn coded(&self) -> bool {
        self.rot.is_some() || self.translation
    }
}

/// A clip's constants, on both sides.
#[derive(Debug, Clone)]
pub(crate) struct ClipParams<'d> {
    /// Per skeleton joint.
    pub(crate) joints: Vec<JointParams>,
    /// The database the stream uses.
    pub(crate) db: Option<&'d Database>,
    /// For each skeleton joint, its database joint.
    pub(crate) db_map: Vec<Option<usize>>,
    /// Translation bound in skeleton units, less the margin.
    pub(crate) trans_bound: f64,
    /// Quantizer steps of translation residuals.
    pub(crate) trans_grid: StepGrid,
    /// `S_M`.
    pub(crate) s_m: usize,
    /// See [`Settings::intra_period`].
    pub(crate) intra_period: usize,
    /// See [`Settings::seam_blend`].
    pub(crate) seam_blend: usize,
    /// Segmentation rule of rotation tracks.
    pub(crate) segmentation: Segmentation,
    /// Residual rule.
    pub(crate) residual: ResidualMode,
    /// The residual coder.
    pub(crate) coder: ResidualCoder,
    /// The in-loop filter of rotation tracks (see [`crate::core::filter`];
    /// containers only).
    pub(crate) smoothing: bool,
    /// See [`Settings::intra_blend`].
    pub(crate) intra_blend: bool,
    /// See [`Search::primitive_bits`](crate::Search::primitive_bits)
    /// (encoders only).
    pub(crate) primitive_bits: f64,
    /// Rotation coefficients in cross-joint contexts (see
    /// [`Settings::joint_contexts`]; containers only).
    pub(crate) joint_contexts: bool,
}

impl<'d> ClipParams<'d> {
    /// The constants of a stream with header `h` over `skel`, using `db`
    /// (the database `h` names, already resolved).
    pub(crate) fn new(h: &Header, skel: &Skeleton, db: Option<&'d Database>) -> Result<Self> {
        let db_map = database_map(skel, db);
        let mut joints = Vec::with_capacity(skel.joints.len());
        for (j, joint) in skel.joints.iter().enumerate() {
            let group = h.groups.get(j).copied().unwrap_or(BodyGroup::Upper);
            let threshold = match group {
                BodyGroup::Lower => h.t_l,
                BodyGroup::Upper => h.t_l * h.t_u_ratio,
            };
            let rot = if joint.rotation_dofs() > 0 {
                Some(RotParams {
                    dofs: Dofs::new(joint.rotation_axes(), skel.convention),
                    bound: threshold - MARGIN,
                    grid: grid_for(threshold)?,
                    db_joint: db_map.get(j).copied().flatten(),
                })
            } else {
                None
            };
            joints.push(JointParams {
                name: joint.name.clone(),
                group,
                threshold,
                rot,
                translation: joint.has_translation(),
            });
        }
        Ok(ClipParams {
            joints,
            db,
            db_map,
            trans_bound: h.t_pos - MARGIN * h.t_pos,
            trans_grid: grid_for(h.t_pos)?,
            s_m: h.s_m,
            intra_period: h.intra_period,
            seam_blend: h.seam_blend,
            segmentation: h.segmentation,
            residual: h.residual,
            coder: residual_coder_for(h.smoothing)?,
            smoothing: h.smoothing,
            intra_blend: h.intra_blend,
            primitive_bits: crate::settings::Search::default().primitive_bits,
            joint_contexts: h.joint_contexts,
        })
    }

    /// The cross-joint references of `skel`'s joints (see
    /// [`crate::core::refs`]) where the clip codes with them.
    pub(crate) fn joint_refs(&self, skel: &Skeleton) -> Option<JointRefs> {
        self.joint_contexts.then(|| self.all_joint_refs(skel))
    }

    /// The cross-joint references of `skel`'s joints, whatever the header
    /// says (stream packets: their models say).
    pub(crate) fn all_joint_refs(&self, skel: &Skeleton) -> JointRefs {
        JointRefs::new(skel, |j| {
            self.joints.get(j).is_some_and(|p| p.rot.is_some())
        })
    }

    /// These constants with the encoder's search choices (which the header
    /// does not carry).
    pub(crate) fn searching(mut self, search: crate::settings::Search) -> Self {
        self.coder = self.coder.with_refine_order(search.refine_order);
        self.primitive_bits = search.primitive_bits;
        self
    }

    /// Whether segment `index` of a track is predicted without reference to
    /// earlier segments.
    pub(crate) fn is_intra(&self, index: usize) -> bool {
        is_intra(self.intra_period, index)
    }

    /// Seam blend frames of rotation segment `index` of a track: none on
    /// the first segment (no previous motion to continue), nor on other
    /// intra segments unless they are blended.
    pub(crate) fn blend_frames(&self, index: usize) -> usize {
        if index == 0 || (self.is_intra(index) && !self.intra_blend) {
            0
        } else {
            self.seam_blend
        }
    }

    /// Whether rotation segment `index` is intra with its first frames
    /// blended from the previous segment's decoded ones (see
    /// [`Settings::intra_blend`]).
    pub(crate) fn intra_blended(&self, index: usize) -> bool {
        self.intra_blend && index > 0 && self.is_intra(index)
    }

    /// Whether the filter may run across the seam before segment `index`
    /// of a track.
    pub(crate) fn filter_seam(&self, index: usize) -> bool {
        self.smoothing && index > 0 && !self.is_intra(index)
    }

    /// The database and database joint of a rotation joint.
    pub(crate) fn db_joint(&self, rot: &RotParams) -> Option<(&'d Database, usize)> {
        self.db.zip(rot.db_joint)
    }
}
