//! glTF 2.0 output and input for the skeleton/motion model of `mocap-io`.
//!
//! [`write_glb`] turns a skeleton and motion (either convention) into a
//! binary glTF: the joints as a node hierarchy (rest offsets as node
//! translations, in metres), a skin over them, one animation with a LINEAR
//! rotation channel per joint that has rotation DOFs and a translation
//! channel per joint that has translation DOFs, keyed at the clip's frame
//! times, and a mesh of one octahedral bone per segment skinned rigidly to
//! its joint, so ordinary viewers show the motion. Bone end points (ASF bone
//! ends of leaves, BVH `End Site`s) become extra leaf nodes named
//! `<joint>_end`. The node world positions equal `mocap_io::fk` positions
//! (scaled to metres) up to `f32` rounding. The bytes depend only on the
//! input.
//!
//! [`read_glb`] reads the skinned skeleton and one animation of a glTF file
//! back into a BVH-convention skeleton (lengths in centimetres, rotations as
//! `Zrotation Yrotation Xrotation` channels) and its motion. What it refuses
//! is listed on [`read_glb`].

mod glb;
mod read;
mod write;

use std::path::{Path, PathBuf};

pub use read::{read_glb, read_gltf_json, AnimationChoice, GltfClip, ReadOptions};
pub use write::{write_glb, WriteOptions};

/// Every error this crate returns.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input is not valid glTF (or GLB) as this reader understands it.
    #[error("malformed glTF: {0}")]
    Malformed(String),
    /// The input is valid glTF but uses a feature this crate does not handle.
    #[error("unsupported glTF: {0}")]
    Unsupported(String),
    /// A size found in the input exceeds a [`Limits`] bound.
    #[error("glTF limit exceeded: {what} is {found}, limit {limit}")]
    LimitExceeded {
        /// What was counted.
        what: &'static str,
        /// The bound.
        limit: u64,
        /// The value found.
        found: u64,
    },
    /// The skeleton or motion given to the writer cannot be written.
    #[error("cannot write glTF: {0}")]
    InvalidInput(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Bounds checked before any allocation sized by input data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Maximum file size in bytes.
    pub max_bytes: u64,
    /// Maximum number of nodes.
    pub max_nodes: usize,
    /// Maximum number of frames of the motion read (after resampling).
    pub max_frames: usize,
    /// Maximum number of channel values (frames x channels) of the motion.
    pub max_values: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 1 << 30,
            max_nodes: 4096,
            max_frames: 10_000_000,
            max_values: 500_000_000,
        }
    }
}

impl Limits {
    pub(crate) fn check(what: &'static str, found: usize, limit: usize) -> Result<()> {
        if found > limit {
            Err(Error::LimitExceeded {
                what,
                limit: limit as u64,
                found: found as u64,
            })
        } else {
            Ok(())
        }
    }
}

/// True for the extensions this crate reads and writes: `.glb` (and `.gltf`
/// for reading).
pub fn is_gltf_path(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("glb" | "gltf")
    )
}

/// Reads a `.glb`, or a `.gltf` whose buffers are files next to it or
/// base64 `data:` URIs.
pub fn read_file(path: &Path, opts: &ReadOptions) -> Result<GltfClip> {
    let bytes = read_bytes(path, opts.limits.max_bytes)?;
    if bytes.starts_with(b"glTF") {
        read_glb(&bytes, opts)
    } else {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let max = opts.limits.max_bytes;
        read_gltf_json(&bytes, opts, &mut |uri: &str| {
            let p = dir.join(uri);
            // Only plain relative file names: no reaching outside the file's folder.
            if uri.contains("..") || Path::new(uri).is_absolute() || uri.contains(':') {
                return Err(Error::Unsupported(format!(
                    "buffer URI `{uri}` is not a plain relative file name"
                )));
            }
            read_bytes(&p, max)
        })
    }
}

/// Writes `write_glb`'s bytes to `path`.
pub fn write_file(
    path: &Path,
    skeleton: &mocap_io::Skeleton,
    motion: &mocap_io::Motion,
    opts: &WriteOptions,
) -> Result<()> {
    let bytes = write_glb(skeleton, motion, opts)?;
    std::fs::write(path, bytes).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

fn read_bytes(path: &Path, max: u64) -> Result<Vec<u8>> {
    mocap_core::io::read_limited(path, max).map_err(|e| match e {
        mocap_core::io::ReadLimitedError::TooLarge { limit, found } => Error::LimitExceeded {
            what: "file size",
            limit,
            found,
        },
        mocap_core::io::ReadLimitedError::Io(source) => Error::Io {
            path: path.to_path_buf(),
            source,
        },
    })
}
