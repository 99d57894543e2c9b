//! The in-memory model shared by both formats: a [`Skeleton`] (joints and
//! their channels) and a [`Motion`] (frames of channel values).
//!
//! Channel values are stored as `f64`, exactly as parsed: the text formats
//! carry up to 6-8 significant digits, which `f32` cannot always hold, and the
//! writers must reproduce what was read (parse -> write -> parse is identity).
//! The "raw size" convention of the codec (4 bytes per DOF value) is a
//! reporting unit, not this storage.

use glam::{DQuat, DVec3};

use crate::error::{Error, Result};

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// X axis.
    X,
    /// Y axis.
    Y,
    /// Z axis.
    Z,
}

impl Axis {
    /// Index 0, 1, 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Unit vector along the axis.
    pub fn unit(self) -> DVec3 {
        match self {
            Axis::X => DVec3::X,
            Axis::Y => DVec3::Y,
            Axis::Z => DVec3::Z,
        }
    }

    /// Upper-case letter.
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }

    /// Parses `x`/`X` etc.
    pub fn from_letter(c: char) -> Option<Axis> {
        match c.to_ascii_uppercase() {
            'X' => Some(Axis::X),
            'Y' => Some(Axis::Y),
            'Z' => Some(Axis::Z),
            _ => None,
        }
    }
}

/// What one channel (one DOF value per frame) drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along an axis, in skeleton length units.
    Translation(Axis),
    /// Rotation about an axis, in the motion's angle unit.
    Rotation(Axis),
}

impl Channel {
    /// True for rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Rotation(_))
    }

    /// The axis.
    pub fn axis(self) -> Axis {
        match self {
            Channel::Translation(a) | Channel::Rotation(a) => a,
        }
    }
}

/// Unit of angle values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AngleUnit {
    /// Degrees.
    Degrees,
    /// Radians.
    Radians,
}

impl AngleUnit {
    /// Converts a value in this unit to radians.
    pub fn to_radians(self, v: f64) -> f64 {
        match self {
            AngleUnit::Degrees => v.to_radians(),
            AngleUnit::Radians => v,
        }
    }

    /// Converts radians to this unit.
    pub fn from_radians(self, r: f64) -> f64 {
        match self {
            AngleUnit::Degrees => r.to_degrees(),
            AngleUnit::Radians => r,
        }
    }
}

/// How a joint's listed rotation channels compose into one rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Convention {
    /// Acclaim ASF/AMC: the listed order is the order of application to a
    /// vector, so `dof rx ry rz` gives `M = Rz * Ry * Rx`.
    Acclaim,
    /// BVH: the listed order is the order of matrix multiplication, so
    /// `Zrotation Xrotation Yrotation` gives `M = Rz * Rx * Ry`.
    Bvh,
}

/// Units of a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Units {
    /// Angle unit of the skeleton's own angles (ASF `axis`, `limits`).
    pub angle: AngleUnit,
    /// ASF `length` unit: one skeleton unit is `1 / length` inches. `None`
    /// when the file does not say (BVH).
    pub length: Option<f64>,
    /// ASF `mass` value, kept for rewriting.
    pub mass: Option<f64>,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            angle: AngleUnit::Degrees,
            length: None,
            mass: None,
        }
    }
}

impl Units {
    /// Centimetres per skeleton unit, when the file states its unit.
    pub fn cm_per_unit(&self) -> Option<f64> {
        self.length.filter(|l| *l > 0.0).map(|l| 2.54 / l)
    }
}

/// ASF-specific data of a bone, kept so the skeleton can be written back
/// exactly as read.
#[derive(Debug, Clone, PartialEq)]
pub struct AsfBone {
    /// The `id` field, verbatim.
    pub id: Option<String>,
    /// Unit direction of the bone in the global rest frame.
    pub direction: DVec3,
    /// Bone length in skeleton units.
    pub length: f64,
    /// `axis` angles, in the skeleton's angle unit.
    pub axis_angles: [f64; 3],
    /// `axis` order, the order in which the three rotations are applied.
    pub axis_order: [Axis; 3],
    /// `limits`, one `(min, max)` per DOF (may be empty).
    pub limits: Vec<(f64, f64)>,
    /// Optional `bodymass`.
    pub bodymass: Option<f64>,
    /// Optional `cofmass`.
    pub cofmass: Option<f64>,
}

/// ASF header data, kept so the skeleton can be written back exactly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AsfInfo {
    /// `:version`.
    pub version: Option<String>,
    /// `:documentation` lines, trimmed.
    pub documentation: Vec<String>,
    /// `:root axis` order.
    pub root_axis_order: Option<[Axis; 3]>,
    /// `:root position`.
    pub root_position: DVec3,
    /// `:root orientation`, in the skeleton's angle unit.
    pub root_orientation: [f64; 3],
}

/// One joint of a skeleton.
///
/// Geometry is unified across formats: `offset` goes from the parent's origin
/// to this joint's origin in the parent's rest frame (for ASF, the parent
/// bone's `direction * length`); `tip` is an end point in this joint's own
/// rest frame (ASF: the bone's `direction * length`; BVH: an `End Site`).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint (ASF bone) name.
    pub name: String,
    /// Index of the parent joint; `None` only for the root.
    pub parent: Option<usize>,
    /// Rest offset from the parent's origin, in skeleton units.
    pub offset: DVec3,
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// The ASF `axis` frame `C` as a rotation; identity for BVH. The joint's
    /// local rotation is `C * M * C^-1`, with `M` from the channels.
    pub axis: DQuat,
    /// End point in the joint's rest frame, when it has one.
    pub tip: Option<DVec3>,
    /// ASF-specific fields (for faithful rewriting).
    pub asf: Option<AsfBone>,
}

impl Joint {
    /// A joint with no channels, identity axis and no tip.
    pub fn new(name: impl Into<String>, parent: Option<usize>, offset: DVec3) -> Self {
        Joint {
            name: name.into(),
            parent,
            offset,
            channels: Vec::new(),
            axis: DQuat::IDENTITY,
            tip: None,
            asf: None,
        }
    }

    /// The rotation axes of the joint, in file order.
    pub fn rotation_axes(&self) -> Vec<Axis> {
        self.channels
            .iter()
            .filter_map(|c| match c {
                Channel::Rotation(a) => Some(*a),
                Channel::Translation(_) => None,
            })
            .collect()
    }

    /// Number of rotation channels (0..=3).
    pub fn rotation_dofs(&self) -> usize {
        self.channels.iter().filter(|c| c.is_rotation()).count()
    }

    /// True when the joint has any translation channel.
    pub fn has_translation(&self) -> bool {
        self.channels.iter().any(|c| !c.is_rotation())
    }
}

/// A skeleton: joints in an order where every parent precedes its children,
/// the root first.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Skeleton name (ASF `:name`, BVH root name is a joint name instead).
    pub name: Option<String>,
    /// How rotation channels compose.
    pub convention: Convention,
    /// Units.
    pub units: Units,
    /// Joints; `joints[0]` is the root.
    pub joints: Vec<Joint>,
    /// ASF header data when read from ASF.
    pub asf: Option<AsfInfo>,
}

impl Skeleton {
    /// Checks the structural invariants: a single root at index 0, parents
    /// before children, unique names, no repeated rotation axis per joint.
    pub fn validate(&self) -> Result<()> {
        if self.joints.is_empty() {
            return Err(Error::Mismatch("skeleton has no joints".into()));
        }
        for (i, j) in self.joints.iter().enumerate() {
            match (i, j.parent) {
                (0, None) => {}
                (0, Some(_)) => return Err(Error::Mismatch("root has a parent".into())),
                (_, None) => {
                    return Err(Error::Mismatch(format!("joint `{}` has no parent", j.name)))
                }
                (_, Some(p)) if p >= i => {
                    return Err(Error::Mismatch(format!(
                        "joint `{}` comes before its parent",
                        j.name
                    )))
                }
                _ => {}
            }
            let axes = j.rotation_axes();
            for (k, a) in axes.iter().enumerate() {
                if axes[..k].contains(a) {
                    return Err(Error::Mismatch(format!(
                        "joint `{}` repeats rotation axis {}",
                        j.name,
                        a.letter()
                    )));
                }
            }
            if self.joints[..i].iter().any(|o| o.name == j.name) {
                return Err(Error::Mismatch(format!(
                    "duplicate joint name `{}`",
                    j.name
                )));
            }
        }
        Ok(())
    }

    /// Index of the joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Total channel (DOF value) count per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of each joint's first channel within a frame.
    pub fn channel_offsets(&self) -> Vec<usize> {
        let mut acc = 0;
        self.joints
            .iter()
            .map(|j| {
                let o = acc;
                acc += j.channels.len();
                o
            })
            .collect()
    }

    /// Children of each joint, in joint order.
    pub fn children(&self) -> Vec<Vec<usize>> {
        let mut c = vec![Vec::new(); self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                if let Some(v) = c.get_mut(p) {
                    v.push(i);
                }
            }
        }
        c
    }
}

/// Frames of channel values for a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Frames per second.
    pub fps: f64,
    /// Seconds per frame as stated by the file (BVH `Frame Time`), or `1/fps`.
    pub frame_time: f64,
    /// Unit of rotation channel values.
    pub angle: AngleUnit,
    /// Values per frame.
    pub channels: usize,
    /// Frame-major values: `values[f * channels + c]`.
    pub values: Vec<f64>,
    /// Number of the first frame in an AMC file (usually 1); later frames
    /// must follow consecutively.
    pub first_frame_number: u64,
    /// AMC header lines before the first frame (comments and keywords other
    /// than the angle unit), verbatim, for faithful rewriting.
    pub amc_header: Vec<String>,
}

impl Motion {
    /// An empty motion with `channels` values per frame at `fps`.
    pub fn new(channels: usize, fps: f64, angle: AngleUnit) -> Self {
        Motion {
            fps,
            frame_time: 1.0 / fps,
            angle,
            channels,
            values: Vec::new(),
            first_frame_number: 1,
            amc_header: Vec::new(),
        }
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.values.len().checked_div(self.channels).unwrap_or(0)
    }

    /// Values of frame `f`, or `None` past the end.
    pub fn frame(&self, f: usize) -> Option<&[f64]> {
        let c = self.channels;
        self.values.get(f * c..(f + 1) * c)
    }

    /// Mutable values of frame `f`.
    pub fn frame_mut(&mut self, f: usize) -> Option<&mut [f64]> {
        let c = self.channels;
        self.values.get_mut(f * c..(f + 1) * c)
    }

    /// Appends one frame.
    pub fn push_frame(&mut self, frame: &[f64]) -> Result<()> {
        if frame.len() != self.channels {
            return Err(Error::Mismatch(format!(
                "frame has {} values, motion has {} channels",
                frame.len(),
                self.channels
            )));
        }
        self.values.extend_from_slice(frame);
        Ok(())
    }

    /// Duration in seconds (`frames / fps`).
    pub fn duration(&self) -> f64 {
        self.frame_count() as f64 / self.fps
    }

    /// Checks the motion fits the skeleton (same channel count, finite fps).
    pub fn check_fits(&self, skeleton: &Skeleton) -> Result<()> {
        if self.channels != skeleton.channel_count() {
            return Err(Error::Mismatch(format!(
                "motion has {} channels per frame, skeleton has {}",
                self.channels,
                skeleton.channel_count()
            )));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(Error::InvalidArgument(format!(
                "frame rate {} is not positive",
                self.fps
            )));
        }
        Ok(())
    }

    /// Raw size in bytes under the codec's reporting convention: every DOF
    /// value of every frame as a 4-byte float.
    pub fn raw_bytes(&self) -> u64 {
        self.values.len() as u64 * 4
    }
}
