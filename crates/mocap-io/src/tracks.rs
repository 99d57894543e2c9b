//! Per-joint rotation tracks (unit quaternions) and translation tracks: the
//! representation the codec stages consume.
//!
//! A joint's rotation is `M`, the rotation made by its own rotation channels
//! (for ASF without the `axis` frame `C`; [`crate::fk`] applies `C * M * C^-1`).
//! Storage is `f64` (`DQuat`): the codec's error bounds are of order 1e-3 in
//! quaternion distance and its arithmetic must not add error of its own; the
//! memory cost (32 bytes per joint-frame) is small for clip-sized data.
//!
//! Consecutive quaternions of a track are kept in the same hemisphere
//! (`dot >= 0`), so a track is continuous in R^4.

use glam::{DQuat, DVec3};

use crate::error::{Error, Result};
use crate::model::{AngleUnit, Axis, Channel, Motion, Skeleton};
use crate::rotation::{euler_to_quat, quat_to_euler};

/// Rotation and translation tracks of a whole motion, joint-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracks {
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
    /// `rotations[joint][frame]`; empty for joints without rotation channels.
    pub rotations: Vec<Vec<DQuat>>,
    /// `translations[joint][frame]` in skeleton units; empty for joints
    /// without translation channels. Axes without a channel hold 0.
    pub translations: Vec<Vec<DVec3>>,
}

/// How each joint's channels map into a frame, precomputed once.
#[derive(Debug, Clone)]
struct Layout {
    rot_axes: Vec<Axis>,
    rot_idx: Vec<usize>,
    trans: Vec<(Axis, usize)>,
}

fn layouts(skel: &Skeleton) -> Vec<Layout> {
    let offs = skel.channel_offsets();
    skel.joints
        .iter()
        .zip(offs)
        .map(|(j, o)| {
            let mut l = Layout {
                rot_axes: Vec::new(),
                rot_idx: Vec::new(),
                trans: Vec::new(),
            };
            for (k, c) in j.channels.iter().enumerate() {
                match c {
                    Channel::Rotation(a) => {
                        l.rot_axes.push(*a);
                        l.rot_idx.push(o + k);
                    }
                    Channel::Translation(a) => l.trans.push((*a, o + k)),
                }
            }
            l
        })
        .collect()
}

impl Tracks {
    /// Converts a motion to tracks.
    pub fn from_motion(skel: &Skeleton, motion: &Motion) -> Result<Tracks> {
        motion.check_fits(skel)?;
        skel.validate()?;
        let n = motion.frame_count();
        let lay = layouts(skel);
        let mut rotations = Vec::with_capacity(lay.len());
        let mut translations = Vec::with_capacity(lay.len());
        let mut ang = [0.0f64; 3];
        for l in &lay {
            let mut rot = Vec::new();
            if !l.rot_axes.is_empty() {
                rot.reserve_exact(n);
                let mut prev = DQuat::IDENTITY;
                for f in 0..n {
                    let fr = motion.frame(f).unwrap_or(&[]);
                    for (t, &i) in l.rot_idx.iter().enumerate() {
                        ang[t] = motion.angle.to_radians(fr.get(i).copied().unwrap_or(0.0));
                    }
                    let mut q = euler_to_quat(&l.rot_axes, &ang, skel.convention);
                    if f > 0 && q.dot(prev) < 0.0 {
                        q = -q;
                    }
                    prev = q;
                    rot.push(q);
                }
            }
            let mut tr = Vec::new();
            if !l.trans.is_empty() {
                tr.reserve_exact(n);
                for f in 0..n {
                    let fr = motion.frame(f).unwrap_or(&[]);
                    let mut v = DVec3::ZERO;
                    for &(a, i) in &l.trans {
                        v[a.index()] = fr.get(i).copied().unwrap_or(0.0);
                    }
                    tr.push(v);
                }
            }
            rotations.push(rot);
            translations.push(tr);
        }
        Ok(Tracks {
            frames: n,
            fps: motion.fps,
            rotations,
            translations,
        })
    }

    /// Checks the track shapes against a skeleton.
    pub fn check_fits(&self, skel: &Skeleton) -> Result<()> {
        if self.rotations.len() != skel.joints.len() || self.translations.len() != skel.joints.len()
        {
            return Err(Error::Mismatch(format!(
                "tracks have {} joints, skeleton {}",
                self.rotations.len(),
                skel.joints.len()
            )));
        }
        for (j, joint) in skel.joints.iter().enumerate() {
            let want_r = if joint.rotation_dofs() > 0 {
                self.frames
            } else {
                0
            };
            let want_t = if joint.has_translation() {
                self.frames
            } else {
                0
            };
            if self.rotations[j].len() != want_r || self.translations[j].len() != want_t {
                return Err(Error::Mismatch(format!(
                    "track lengths of joint `{}` do not match {} frames",
                    joint.name, self.frames
                )));
            }
        }
        Ok(())
    }

    /// Converts back to channel values in each joint's own DOFs.
    ///
    /// With `reference` (a motion of the same shape, e.g. the original), each
    /// frame's angles are chosen closest to the reference frame's; otherwise
    /// closest to the previous output frame, so angle curves stay continuous.
    pub fn to_motion(
        &self,
        skel: &Skeleton,
        angle: AngleUnit,
        reference: Option<&Motion>,
    ) -> Result<Motion> {
        self.check_fits(skel)?;
        if let Some(r) = reference {
            r.check_fits(skel)?;
            if r.frame_count() != self.frames {
                return Err(Error::Mismatch(
                    "reference motion has another frame count".into(),
                ));
            }
        }
        let lay = layouts(skel);
        let c = skel.channel_count();
        let mut m = Motion::new(c, self.fps, angle);
        m.values = vec![0.0; c * self.frames];
        let mut hint = [0.0f64; 3];
        let mut out = [0.0f64; 3];
        for (j, l) in lay.iter().enumerate() {
            for f in 0..self.frames {
                if let Some(&q) = self.rotations[j].get(f) {
                    let n = l.rot_axes.len();
                    let have_hint = match reference {
                        Some(r) => {
                            let fr = r.frame(f).unwrap_or(&[]);
                            for (t, &i) in l.rot_idx.iter().enumerate() {
                                hint[t] = r.angle.to_radians(fr.get(i).copied().unwrap_or(0.0));
                            }
                            true
                        }
                        None if f > 0 => {
                            let base = (f - 1) * c;
                            for (t, &i) in l.rot_idx.iter().enumerate() {
                                hint[t] = angle.to_radians(m.values[base + i]);
                            }
                            true
                        }
                        None => false,
                    };
                    let h = if have_hint { Some(&hint[..n]) } else { None };
                    if !quat_to_euler(q, &l.rot_axes, skel.convention, h, &mut out[..n]) {
                        return Err(Error::Mismatch(format!(
                            "joint `{}` has an unsupported rotation channel set",
                            skel.joints[j].name
                        )));
                    }
                    for (t, &i) in l.rot_idx.iter().enumerate() {
                        m.values[f * c + i] = angle.from_radians(out[t]);
                    }
                }
                if let Some(&v) = self.translations[j].get(f) {
                    for &(a, i) in &l.trans {
                        m.values[f * c + i] = v[a.index()];
                    }
                }
            }
        }
        Ok(m)
    }
}
