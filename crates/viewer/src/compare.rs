//! Per-joint, per-frame error between two clips of one skeleton: the
//! codec's own measure (quaternion distance of each joint's rotation), the
//! world-position error in centimetres, and how suddenly that error changes
//! from frame to frame ([`mocap_io::smoothness`]).

use glam::DVec3;
use mocap_codec::Settings;
use mocap_io::clip::Clip;
use mocap_io::rotation::distance;
use mocap_io::smoothness::{self, Smoothness};
use mocap_io::tracks::Tracks;

use crate::error::{Error, Result};
use crate::scene::{cm_per_unit, pose_clip, Figure};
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
    /// `jump_cm[frame]`: the largest error jump `|e(f) - e(f-1)|` over every
    /// joint origin and tip (cm, `e` = B - A); 0 at frame 0.
    pub jump_cm: Vec<f64>,
    /// Acceleration and error-jump figures, seams every `smooth.s_m` frames.
    pub smooth: Smoothness,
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

/// Compares B against A, with seams of the smoothness figures every
/// `Settings::default().s_m` frames.
pub fn compare(a: &Clip, b: &Clip, limits: &Limits) -> Result<Comparison> {
    compare_with_seams(a, b, limits, Settings::default().segments.s_m)
}

/// Every joint origin and tip of the first `frames` frames in cm, as the
/// codec's position errors count them, so the figures here match `mocap
/// compare`, `mocap encode` and the ratio table.
fn all_points(clip: &Clip, frames: usize) -> Result<Vec<Vec<DVec3>>> {
    let mut p = smoothness::points(&clip.skeleton, &clip.motion, cm_per_unit(&clip.skeleton))?;
    p.truncate(frames);
    Ok(p)
}

/// The figure's points of the first `frames` frames, frame-major.
fn frame_points(pos: &crate::scene::Positions, frames: usize) -> Vec<Vec<DVec3>> {
    pos.values
        .chunks(pos.points.max(1))
        .take(frames)
        .map(<[DVec3]>::to_vec)
        .collect()
}

/// [`compare`] with seams every `s_m` frames (fixed runs; 0: none).
pub fn compare_with_seams(a: &Clip, b: &Clip, limits: &Limits, s_m: usize) -> Result<Comparison> {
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
    let (mut xa, mut xb) = (all_points(a, frames)?, all_points(b, frames)?);
    if xa.first().map(Vec::len) != xb.first().map(Vec::len) {
        // Tips differ (only names, parents and channels must agree): fall
        // back to the figure's points, which both clips have.
        (xa, xb) = (frame_points(&pa, frames), frame_points(&pb, frames));
    }
    let smooth = smoothness::measure(&xa, &xb, s_m)?;
    let mut jump_cm = vec![0.0];
    jump_cm.extend(smoothness::largest_jumps(&xa, &xb)?);
    jump_cm.truncate(frames);
    Ok(Comparison {
        frames,
        fps: a.motion.fps,
        figure: fig,
        rotation,
        position_cm,
        jump_cm,
        smooth,
    })
}
