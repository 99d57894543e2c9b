//! Training a primitive database from clips, as the encoder segments them.

use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::{train, Database, JointSpec, TrainConfig, TrainingSet};
use mocap_segment::SegmentConfig;

use crate::core::predict::PRIMITIVE_FRAMES;
use crate::error::{Error, Result};
use crate::settings::Settings;

/// A training clip.
#[derive(Debug, Clone, Copy)]
pub struct TrainingClip<'c> {
    /// Name recorded in the database.
    pub name: &'c str,
    /// Its skeleton.
    pub skeleton: &'c Skeleton,
    /// Its motion.
    pub motion: &'c Motion,
}

/// Trains a database for the skeleton family of the first clip (its joint
/// names and rotation DOFs). Every clip's rotation tracks are segmented as
/// the encoder segments them (`settings.s_min`, `settings.s_m`), each segment
/// resampled to 16 frames, and clustered per joint. Joints of later clips are
/// matched by name and DOF count; others are skipped.
pub fn train_database(
    clips: &[TrainingClip<'_>],
    settings: &Settings,
    config: &TrainConfig,
) -> Result<Database> {
    let first = clips
        .first()
        .ok_or_else(|| Error::InvalidSettings("no training clips".into()))?;
    let specs: Vec<JointSpec> = first
        .skeleton
        .joints
        .iter()
        .map(|j| JointSpec::new(j.name.clone(), j.rotation_dofs() as u8))
        .collect();
    let mut set = TrainingSet::new(specs.clone(), PRIMITIVE_FRAMES)?;
    let seg_cfg = SegmentConfig {
        s_min: settings.segments.s_min(),
        s_max: settings.segments.s_m,
        ..SegmentConfig::default()
    };
    let mut norm = Vec::with_capacity(PRIMITIVE_FRAMES);
    for c in clips {
        set.add_clip(c.name)?;
        let tracks = Tracks::from_motion(c.skeleton, c.motion)?;
        for (k, spec) in specs.iter().enumerate() {
            if spec.dof == 0 {
                continue;
            }
            let Some(j) = c.skeleton.joint_index(&spec.name) else {
                continue;
            };
            if c.skeleton.joints[j].rotation_dofs() != usize::from(spec.dof) {
                continue;
            }
            let track = &tracks.rotations[j];
            for s in mocap_segment::segment(track, &seg_cfg)? {
                mocap_segment::resample(&track[s.start..s.end], PRIMITIVE_FRAMES, &mut norm)?;
                set.add_segment(k, &norm)?;
            }
        }
    }
    Ok(train(&set, config)?)
}
