//! Conversion between the Acclaim (ASF/AMC) and BVH skeleton models, keeping
//! forward-kinematics positions identical.
//!
//! Acclaim -> BVH: every joint keeps its place and offset; the local rotation
//! `C * M * C^-1` of a joint with rotation DOFs becomes three BVH channels
//! `Zrotation Yrotation Xrotation` (a 1-DOF ASF knee rotates about `C * x`,
//! which is generally not a coordinate axis, so BVH needs all three); joints
//! without rotation DOFs get no channels; the root gets
//! `Xposition Yposition Zposition` plus its rotations. Bone tips of leaf bones
//! become `End Site`s (tips of inner bones coincide with their children's
//! origins).
//!
//! BVH -> Acclaim: each BVH joint becomes a bone with `axis 0 0 0` and its
//! rotation channels listed in reverse (the Acclaim listing is the order of
//! application), so the AMC values are the BVH numbers reordered. A bone
//! points at its only child or its `End Site`; a joint with several children
//! becomes a zero-length bone, and each child with a non-zero offset hangs off
//! an added zero-DOF bone named `<parent>-<child>` that spans the offset
//! (ASF bones all start at their parent's end). The root is renamed `root`. Translation channels on
//! non-root joints have no Acclaim equivalent and are an error.

use glam::{DQuat, DVec3};

use crate::error::{Error, Format, Result};
use crate::model::{
    AngleUnit, AsfBone, AsfInfo, Axis, Channel, Convention, Joint, Motion, Skeleton, Units,
};
use crate::rotation::{euler_to_quat, quat_to_euler};

const ZYX: [Axis; 3] = [Axis::Z, Axis::Y, Axis::X];

/// Converts an Acclaim skeleton and motion to BVH form.
pub fn acclaim_to_bvh(skel: &Skeleton, motion: &Motion) -> Result<(Skeleton, Motion)> {
    if skel.convention != Convention::Acclaim {
        return Err(Error::InvalidArgument(
            "skeleton is not in the Acclaim convention".into(),
        ));
    }
    skel.validate()?;
    motion.check_fits(skel)?;
    let children = skel.children();
    let mut joints = Vec::with_capacity(skel.joints.len());
    for (j, src) in skel.joints.iter().enumerate() {
        let mut channels = Vec::new();
        if j == 0 {
            for a in [Axis::X, Axis::Y, Axis::Z] {
                channels.push(Channel::Translation(a));
            }
        }
        if src.rotation_dofs() > 0 || (j == 0 && src.axis != DQuat::IDENTITY) {
            channels.extend(ZYX.iter().map(|a| Channel::Rotation(*a)));
        }
        // Inner bones' tips equal their children's origins; only leaves keep one.
        let tip = if children[j].is_empty() {
            src.tip
        } else {
            None
        };
        joints.push(Joint {
            name: src.name.clone(),
            parent: src.parent,
            offset: src.offset,
            channels,
            axis: DQuat::IDENTITY,
            tip,
            asf: None,
        });
    }
    let out_skel = Skeleton {
        name: skel.name.clone(),
        convention: Convention::Bvh,
        units: Units {
            angle: AngleUnit::Degrees,
            length: skel.units.length,
            mass: None,
        },
        joints,
        asf: None,
    };
    let cin = skel.channel_offsets();
    let cout = out_skel.channel_offsets();
    let nc = out_skel.channel_count();
    let mut m = Motion::new(nc, motion.fps, AngleUnit::Degrees);
    m.frame_time = motion.frame_time;
    let frames = motion.frame_count();
    m.values = vec![0.0; nc * frames];
    let mut axes = Vec::with_capacity(3);
    let mut ang = Vec::with_capacity(3);
    for f in 0..frames {
        let fr = motion.frame(f).unwrap_or(&[]);
        for (j, src) in skel.joints.iter().enumerate() {
            axes.clear();
            ang.clear();
            let mut t = src.offset;
            for (k, c) in src.channels.iter().enumerate() {
                let v = fr.get(cin[j] + k).copied().unwrap_or(0.0);
                match c {
                    Channel::Rotation(a) => {
                        axes.push(*a);
                        ang.push(motion.angle.to_radians(v));
                    }
                    Channel::Translation(a) => t[a.index()] = v,
                }
            }
            let dst = &out_skel.joints[j];
            let mut o = cout[j];
            if j == 0 {
                for a in 0..3 {
                    m.values[f * nc + o + a] = t[a];
                }
                o += 3;
            }
            if dst.rotation_dofs() == 3 {
                let local =
                    src.axis * euler_to_quat(&axes, &ang, Convention::Acclaim) * src.axis.inverse();
                let mut out = [0.0; 3];
                let hint: Option<[f64; 3]> = (f > 0).then(|| {
                    let b = (f - 1) * nc + o;
                    [
                        m.values[b].to_radians(),
                        m.values[b + 1].to_radians(),
                        m.values[b + 2].to_radians(),
                    ]
                });
                quat_to_euler(
                    local,
                    &ZYX,
                    Convention::Bvh,
                    hint.as_ref().map(|h| &h[..]),
                    &mut out,
                );
                let base = f * nc + o;
                for (dst, v) in m.values[base..base + 3].iter_mut().zip(out) {
                    *dst = v.to_degrees();
                }
            }
        }
    }
    Ok((out_skel, m))
}

/// Converts a BVH skeleton and motion to Acclaim form.
pub fn bvh_to_acclaim(skel: &Skeleton, motion: &Motion) -> Result<(Skeleton, Motion)> {
    if skel.convention != Convention::Bvh {
        return Err(Error::InvalidArgument(
            "skeleton is not in the BVH convention".into(),
        ));
    }
    skel.validate()?;
    motion.check_fits(skel)?;
    for j in skel.joints.iter().skip(1) {
        if j.name == "root" {
            return Err(Error::Unsupported {
                format: Format::Asf,
                message: "a non-root joint is named `root`".into(),
            });
        }
        if j.has_translation() {
            return Err(Error::Unsupported {
                format: Format::Asf,
                message: format!("translation channels on non-root joint `{}`", j.name),
            });
        }
    }
    let children = skel.children();
    // new_index[j]: index of the bone for BVH joint j in the output.
    let mut joints: Vec<Joint> = Vec::new();
    let mut new_index = vec![0usize; skel.joints.len()];
    let mut names: std::collections::BTreeSet<String> =
        skel.joints.iter().map(|j| j.name.clone()).collect();
    let bone =
        |name: String, parent: Option<usize>, offset: DVec3, dir_len: DVec3, ch: Vec<Channel>| {
            let len = dir_len.length();
            let direction = if len > 0.0 { dir_len / len } else { DVec3::Y };
            Joint {
                name,
                parent,
                offset,
                channels: ch,
                axis: DQuat::IDENTITY,
                tip: if parent.is_some() {
                    Some(direction * len)
                } else {
                    None
                },
                asf: parent.map(|_| AsfBone {
                    id: None,
                    direction,
                    length: len,
                    axis_angles: [0.0; 3],
                    axis_order: [Axis::X, Axis::Y, Axis::Z],
                    limits: Vec::new(),
                    bodymass: None,
                    cofmass: None,
                }),
            }
        };
    // Tip vector (in rest frame) of the bone for BVH joint j.
    let tip_of = |j: usize| -> DVec3 {
        match children[j].as_slice() {
            [c] => skel.joints[*c].offset,
            [] => skel.joints[j].tip.unwrap_or(DVec3::ZERO),
            _ => DVec3::ZERO,
        }
    };
    let acclaim_channels = |j: &Joint| -> Vec<Channel> {
        // Translations first (root), then rotations reversed.
        let mut v: Vec<Channel> = j
            .channels
            .iter()
            .filter(|c| !c.is_rotation())
            .copied()
            .collect();
        v.extend(j.channels.iter().rev().filter(|c| c.is_rotation()).copied());
        v
    };
    for (j, src) in skel.joints.iter().enumerate() {
        let parent_bone = src.parent.map(|p| new_index[p]);
        let (parent, offset) = match (src.parent, parent_bone) {
            (Some(p), Some(pb)) => {
                let needs_dummy =
                    j > 0 && (p == 0 || children[p].len() > 1) && src.offset != DVec3::ZERO;
                if needs_dummy {
                    let mut name = format!("{}-{}", skel.joints[p].name, src.name);
                    while names.contains(&name) {
                        name.push('_');
                    }
                    names.insert(name.clone());
                    let start = joints[pb].tip.unwrap_or(DVec3::ZERO);
                    joints.push(bone(name, Some(pb), start, src.offset, Vec::new()));
                    let d = joints.len() - 1;
                    // ASF offsets are exactly the parent's direction * length.
                    (Some(d), joints[d].tip.unwrap_or(DVec3::ZERO))
                } else {
                    (Some(pb), joints[pb].tip.unwrap_or(DVec3::ZERO))
                }
            }
            _ => (None, src.offset),
        };
        let mut b = bone(
            src.name.clone(),
            parent,
            offset,
            tip_of(j),
            acclaim_channels(src),
        );
        if j == 0 {
            // The Acclaim root is always called `root`.
            b.name = "root".into();
            b.offset = src.offset;
        }
        joints.push(b);
        new_index[j] = joints.len() - 1;
    }
    for (i, j) in joints.iter_mut().enumerate() {
        if let Some(a) = j.asf.as_mut() {
            a.id = Some(i.to_string());
        }
    }
    let out_skel = Skeleton {
        name: skel.name.clone().or_else(|| Some("mocap-codec".into())),
        convention: Convention::Acclaim,
        units: Units {
            angle: AngleUnit::Degrees,
            length: skel.units.length.or(Some(1.0)),
            mass: Some(1.0),
        },
        asf: Some(AsfInfo {
            version: Some("1.10".into()),
            documentation: Vec::new(),
            root_axis_order: Some([Axis::X, Axis::Y, Axis::Z]),
            root_position: skel.joints[0].offset,
            root_orientation: [0.0; 3],
        }),
        joints,
    };
    // Channel values: same numbers, rotations reversed per joint.
    let cin = skel.channel_offsets();
    let cout = out_skel.channel_offsets();
    let nc = out_skel.channel_count();
    let frames = motion.frame_count();
    let mut m = Motion::new(nc, motion.fps, motion.angle);
    m.frame_time = motion.frame_time;
    m.values = vec![0.0; nc * frames];
    for f in 0..frames {
        let fr = motion.frame(f).unwrap_or(&[]);
        for (j, src) in skel.joints.iter().enumerate() {
            let mut vals: Vec<f64> = Vec::with_capacity(src.channels.len());
            for (k, c) in src.channels.iter().enumerate() {
                if !c.is_rotation() {
                    vals.push(fr.get(cin[j] + k).copied().unwrap_or(0.0));
                }
            }
            for (k, c) in src.channels.iter().enumerate().rev() {
                if c.is_rotation() {
                    vals.push(fr.get(cin[j] + k).copied().unwrap_or(0.0));
                }
            }
            let o = cout[new_index[j]];
            m.values[f * nc + o..f * nc + o + vals.len()].copy_from_slice(&vals);
        }
    }
    out_skel.validate()?;
    Ok((out_skel, m))
}
