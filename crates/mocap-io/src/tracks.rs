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
use crate::rotation::{euler_to_quat, EulerAxes};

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

/// Converts frames of channel values to joint rotations and translations,
/// one frame at a time, exactly as [`Tracks::from_motion`] does for a whole
/// motion (for callers that receive frames as they are captured).
#[derive(Debug, Clone)]
pub struct FrameConverter {
    layouts: Vec<Layout>,
    convention: crate::model::Convention,
    angle: AngleUnit,
    /// Previous rotation per joint: consecutive quaternions stay in one
    /// hemisphere.
    prev: Vec<Option<DQuat>>,
}

impl FrameConverter {
    /// A converter for `skel`'s channels with angles in `angle`.
    pub fn new(skel: &Skeleton, angle: AngleUnit) -> Self {
        let layouts = layouts(skel);
        FrameConverter {
            prev: vec![None; layouts.len()],
            layouts,
            convention: skel.convention,
            angle,
        }
    }

    /// Whether joint `j` has rotation channels.
    pub fn has_rotation(&self, j: usize) -> bool {
        self.layouts.get(j).is_some_and(|l| !l.rot_axes.is_empty())
    }

    /// Whether joint `j` has translation channels.
    pub fn has_translation(&self, j: usize) -> bool {
        self.layouts.get(j).is_some_and(|l| !l.trans.is_empty())
    }

    /// Joint `j`'s rotation in `frame` (`None` for a joint without rotation
    /// channels), sign-aligned with the rotation this converter last gave
    /// for the joint. Missing values count as 0.
    pub fn rotation(&mut self, j: usize, frame: &[f64]) -> Option<DQuat> {
        let l = self.layouts.get(j)?;
        if l.rot_axes.is_empty() {
            return None;
        }
        let mut ang = [0.0f64; 3];
        for (t, &i) in l.rot_idx.iter().enumerate().take(3) {
            ang[t] = self.angle.to_radians(frame.get(i).copied().unwrap_or(0.0));
        }
        let n = l.rot_axes.len().min(3);
        let mut q = euler_to_quat(&l.rot_axes, &ang[..n], self.convention);
        let prev = self.prev.get_mut(j)?;
        if prev.is_some_and(|p| q.dot(p) < 0.0) {
            q = -q;
        }
        *prev = Some(q);
        Some(q)
    }

    /// Joint `j`'s translation in `frame` (`None` without translation
    /// channels); axes without a channel hold 0.
    pub fn translation(&self, j: usize, frame: &[f64]) -> Option<DVec3> {
        let l = self.layouts.get(j)?;
        if l.trans.is_empty() {
            return None;
        }
        let mut v = DVec3::ZERO;
        for &(a, i) in &l.trans {
            v[a.index()] = frame.get(i).copied().unwrap_or(0.0);
        }
        Some(v)
    }
}

impl Tracks {
    /// Converts a motion to tracks.
    pub fn from_motion(skel: &Skeleton, motion: &Motion) -> Result<Tracks> {
        motion.check_fits(skel)?;
        skel.validate()?;
        let n = motion.frame_count();
        let mut conv = FrameConverter::new(skel, motion.angle);
        let joints = skel.joints.len();
        let mut rotations = Vec::with_capacity(joints);
        let mut translations = Vec::with_capacity(joints);
        for j in 0..joints {
            let mut rot = Vec::new();
            if conv.has_rotation(j) {
                rot.reserve_exact(n);
                for f in 0..n {
                    rot.extend(conv.rotation(j, motion.frame(f).unwrap_or(&[])));
                }
            }
            let mut tr = Vec::new();
            if conv.has_translation(j) {
                tr.reserve_exact(n);
                for f in 0..n {
                    tr.extend(conv.translation(j, motion.frame(f).unwrap_or(&[])));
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
            // Checked once per joint, not per frame (the bits of `quat_to_euler`).
            let euler = EulerAxes::new(&l.rot_axes, skel.convention);
            let track = &self.rotations[j];
            // Two-axis fits, four frames at once (they need no hint).
            let two_axes = euler.filter(|e| e.len() == 2 && !track.is_empty());
            let mut fits = None;
            for f in 0..self.frames {
                if let (0, Some(e)) = (f % 4, two_axes) {
                    let four: [DQuat; 4] = std::array::from_fn(|i| {
                        track.get(f + i).copied().unwrap_or(DQuat::IDENTITY)
                    });
                    fits = e.fit2_angles_4(&four);
                }
                if let Some(&q) = track.get(f) {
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
                    let Some(e) = euler else {
                        return Err(Error::Mismatch(format!(
                            "joint `{}` has an unsupported rotation channel set",
                            skel.joints[j].name
                        )));
                    };
                    match fits {
                        Some(xy) => e.convert_fit2(xy[f % 4], h, &mut out[..n]),
                        None => e.convert(q, h, &mut out[..n]),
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
