//! Shared pieces of the mocap-codec stages, defined once in the lowest crate
//! that needs them: the quaternion distance of the paper, deterministic
//! transcendental functions for every value that reaches a bitstream,
//! FNV-1a fingerprints, bounded byte cursors with varints, and size-limited
//! file reading.

pub mod bytes;
pub mod detmath;
pub mod hash;
pub mod io;
pub mod quat;
