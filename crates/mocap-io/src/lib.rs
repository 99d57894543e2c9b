//! Acclaim ASF/AMC and BVH motion-capture I/O for the mocap codec.
//!
//! One in-memory model serves both formats: a [`Skeleton`] of [`Joint`]s and
//! a [`Motion`] of frame-major channel values. [`tracks`] converts a motion to
//! per-joint unit-quaternion rotation tracks plus translations (the
//! representation the codec stages consume) and back to each joint's own
//! DOFs; [`fk`] computes world positions of every joint.

pub mod amc;
pub mod asf;
pub mod bvh;
pub mod clip;
pub mod convert;
pub mod error;
pub mod fk;
pub mod model;
pub mod rotation;
pub mod smoothness;
pub mod text;
pub mod tracks;

pub use error::{Error, Format, Limits, ParseError, Result, Warning};
pub use model::{
    AngleUnit, AsfBone, AsfInfo, Axis, Channel, Convention, Joint, Motion, Skeleton, Units,
};
