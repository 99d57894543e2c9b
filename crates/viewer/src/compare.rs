//! Per-joint, per-frame error between two clips of one skeleton: the
//! codec's own measure (quaternion distance of each joint's rotation) and
//! the world-position error in centimetres.

use mocap_io::clip::Clip;
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;

use crate::error::{Error, Result};
use crate::scene::{pose_clip, Figure};
use crate::Limits;

/// Errors of clip B against clip A.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Frames compared (the shorter clip's count).
    pub frames: usize,
    /// Frame rate of A.
    pub fps: f64,
    /// The figure (of A).
    pub figure: Figure,
    /// `rotation[joint][frame]`: quaternion distance
    /// `min(|q1 - q2|, |q1 + q2|)` of the joint's rotation; 0 for joints
    /// without rotation channels.
    pub rotation: Vec<Vec<f64>>,
    /// `position_cm[joint][frame]`: distance of the joint's origin (or its
    /// tip, whichever moved more) in centimetres.
    pub position_cm: Vec<Vec<f64>>,
}

impl Comparison {
    /// Per frame, the largest rotation error over the lower-body (`true`)
    /// or upper-body (`false`) joints.
    pub fn max_rotation(&self, lower: bool) -> Vec<f64> {
        let mut out = vec![0.0f64; self.frames];
        for (j, track) in self.rotation.iter().enumerate() {
            if self.figure.lower.get(j).copied() != Some(lower) {
                continue;
            }
            for (o, v) in out.iter_mut().zip(track) {
                *o = f64::max(*o, *v);
            }
        }
        out
    }

    /// Per frame, the largest position error over all joints (cm).
    pub fn max_position_cm(&self) -> Vec<f64> {
        let mut out = vec![0.0f64; self.frames];
        for track in &self.position_cm {
            for (o, v) in out.iter_mut().zip(track) {
                *o = f64::max(*o, *v);
            }
        }
        out
    }

    /// Largest value of a per-frame series.
    pub fn peak(series: &[f64]) -> f64 {
        series.iter().copied().fold(0.0, f64::max)
    }
}

/// Checks that B's skeleton has A's joints, in order, with the same channels.
pub fn same_structure(a: &Clip, b: &Clip) -> Result<()> {
    let (ja, jb) = (&a.skeleton.joints, &b.skeleton.joints);
    if ja.len() != jb.len() {
        return Err(Error::Mismatch(format!(
            "{} joints against {}",
            ja.len(),
            jb.len()
        )));
    }
    for (x, y) in ja.iter().zip(jb) {
        if x.name != y.name || x.channels != y.channels || x.parent != y.parent {
            return Err(Error::Mismatch(format!(
                "joint `{}` against `{}` (names, parents and channels must agree)",
                x.name, y.name
            )));
        }
    }
    Ok(())
}

/// Compares B against A.
pub fn compare(a: &Clip, b: &Clip, limits: &Limits) -> Result<Comparison> {
    same_structure(a, b)?;
    let ta = Tracks::from_motion(&a.skeleton, &a.motion)?;
    let tb = Tracks::from_motion(&b.skeleton, &b.motion)?;
    let (fig, pa) = pose_clip(a, limits)?;
    let (_, pb) = pose_clip(b, limits)?;
    let frames = ta.frames.min(tb.frames);
    let joints = fig.joints.len();
    let mut rotation = Vec::with_capacity(joints);
    for (ra, rb) in ta.rotations.iter().zip(&tb.rotations) {
        let mut v = vec![0.0; frames];
        for ((o, qa), qb) in v.iter_mut().zip(ra).zip(rb) {
            *o = distance(*qa, *qb);
        }
        rotation.push(v);
    }
    let mut position_cm = vec![vec![0.0; frames]; joints];
    for f in 0..frames {
        for p in 0..fig.points {
            let (Some(x), Some(y)) = (pa.get(f, p), pb.get(f, p)) else {
                continue;
            };
            let j = if p < joints {
                p
            } else {
                match fig.tip_of.get(p - joints) {
                    Some(j) => *j,
                    None => continue,
                }
            };
            if let Some(slot) = position_cm.get_mut(j).and_then(|t| t.get_mut(f)) {
                *slot = f64::max(*slot, x.distance(y));
            }
        }
    }
    Ok(Comparison {
        frames,
        fps: a.motion.fps,
        figure: fig,
        rotation,
        position_cm,
    })
}
