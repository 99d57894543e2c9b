//! Forward kinematics: world positions of every joint, per frame, for both
//! formats.
//!
//! For joint `j` with parent `p`: `L_j = C_j * M_j * C_j^-1` (`C` is the ASF
//! `axis` frame, identity for BVH; `M` from the channels), `G_j = G_p * L_j`,
//! `origin_j = origin_p + G_p * t_j` where `t_j` is the rest offset with any
//! axis that has a translation channel replaced by the channel value (for the
//! root the parent terms vanish), and `tip_j = origin_j + G_j * tip`.
//! For ASF this is the Acclaim rule: a bone ends at its start plus its global
//! rotation applied to `direction * length`.

use glam::{DQuat, DVec3};

use crate::error::Result;
use crate::model::{Channel, Motion, Skeleton};
use crate::rotation::euler_to_quat;
use crate::tracks::Tracks;

/// World-space pose of a skeleton at one frame, in skeleton units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pose {
    /// Origin (ASF: bone start) of every joint.
    pub origins: Vec<DVec3>,
    /// End point of joints that have a tip (ASF: bone end; BVH: End Site).
    pub tips: Vec<Option<DVec3>>,
    /// Global rotation `G_j` of every joint.
    pub rotations: Vec<DQuat>,
}

impl Pose {
    /// All points: origins then existing tips, in joint order.
    pub fn points(&self) -> Vec<DVec3> {
        let mut v = self.origins.clone();
        v.extend(self.tips.iter().flatten());
        v
    }
}

/// Computes a pose from one frame of channel values (`frame.len()` must be
/// the skeleton's channel count). Reuses `pose`'s buffers.
pub fn pose_from_values(
    skel: &Skeleton,
    frame: &[f64],
    angle: crate::model::AngleUnit,
    pose: &mut Pose,
) -> Result<()> {
    if frame.len() != skel.channel_count() {
        return Err(crate::Error::Mismatch(format!(
            "frame has {} values, skeleton {} channels",
            frame.len(),
            skel.channel_count()
        )));
    }
    let n = skel.joints.len();
    pose.origins.clear();
    pose.tips.clear();
    pose.rotations.clear();
    let mut off = 0;
    let mut axes = Vec::with_capacity(3);
    let mut ang = Vec::with_capacity(3);
    for j in 0..n {
        let joint = &skel.joints[j];
        axes.clear();
        ang.clear();
        let mut t = joint.offset;
        for (k, c) in joint.channels.iter().enumerate() {
            let v = frame[off + k];
            match c {
                Channel::Rotation(a) => {
                    axes.push(*a);
                    ang.push(angle.to_radians(v));
                }
                Channel::Translation(a) => t[a.index()] = v,
            }
        }
        off += joint.channels.len();
        let m = euler_to_quat(&axes, &ang, skel.convention);
        push_joint(skel, j, m, t, pose);
    }
    Ok(())
}

fn push_joint(skel: &Skeleton, j: usize, m: DQuat, t: DVec3, pose: &mut Pose) {
    let joint = &skel.joints[j];
    let local = joint.axis * m * joint.axis.inverse();
    let (g, o) = match joint
        .parent
        .and_then(|p| Some((*pose.rotations.get(p)?, *pose.origins.get(p)?)))
    {
        Some((gp, op)) => (gp * local, op + gp * t),
        None => (local, t),
    };
    pose.rotations.push(g);
    pose.origins.push(o);
    pose.tips.push(joint.tip.map(|tip| o + g * tip));
}

/// Computes a pose from rotation/translation tracks at frame `f`.
pub fn pose_from_tracks(skel: &Skeleton, tracks: &Tracks, f: usize, pose: &mut Pose) -> Result<()> {
    tracks.check_fits(skel)?;
    if f >= tracks.frames {
        return Err(crate::Error::InvalidArgument(format!(
            "frame {f} out of range ({} frames)",
            tracks.frames
        )));
    }
    pose.origins.clear();
    pose.tips.clear();
    pose.rotations.clear();
    for (j, joint) in skel.joints.iter().enumerate() {
        let m = tracks.rotations[j]
            .get(f)
            .copied()
            .unwrap_or(DQuat::IDENTITY);
        let mut t = joint.offset;
        if let Some(v) = tracks.translations[j].get(f) {
            for c in &joint.channels {
                if let Channel::Translation(a) = c {
                    t[a.index()] = v[a.index()];
                }
            }
        }
        push_joint(skel, j, m, t, pose);
    }
    Ok(())
}

/// Poses of every frame of a motion.
pub fn poses(skel: &Skeleton, motion: &Motion) -> Result<Vec<Pose>> {
    motion.check_fits(skel)?;
    let mut out = Vec::with_capacity(motion.frame_count());
    for f in 0..motion.frame_count() {
        let mut p = Pose::default();
        pose_from_values(skel, motion.frame(f).unwrap_or(&[]), motion.angle, &mut p)?;
        out.push(p);
    }
    Ok(out)
}
