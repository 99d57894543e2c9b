//! Perceptually motivated real-time compression of motion-capture data: the
//! facade that wires the stages together.
//!
//! The method follows Firouzmanesh, Cheng and Basu: each joint's rotation
//! track is cut into segments of at most `S_M` frames (fixed runs by default;
//! the paper's zero-crossings of angular acceleration, [`segment`], as an
//! option); each segment is predicted — by holding or extrapolating the
//! last decoded frame, or by the closest primitive of a per-joint database
//! ([`primitives`]) — and where the prediction misses the joint's threshold
//! the residual is coded with a CDF 9/7 lifting wavelet whose quantizer is
//! searched so the *decoded* segment meets the threshold ([`residual`]);
//! everything goes into one ANS stream ([`entropy`]) inside a versioned,
//! CRC-checked container, coded with entropy tables trained offline where
//! they serve the clip and with its own where they do not
//! ([`Settings::trained_tables`]). Root translation follows the same wavelet
//! path with a bound in centimetres.
//!
//! For live capture, [`stream`] codes the same way period by period: frames
//! go in one at a time and leave in self-contained, CRC-checked packets at
//! most `S_M - 1` frames later; a decoder survives lost and damaged packets
//! and otherwise reproduces batch decoding bit for bit.
//!
//! **The guarantee:** after decoding and back-conversion to each joint's own
//! DOFs, every joint on every frame is within its threshold `t_j` (quaternion
//! distance `min(|q1 - q2|, |q1 + q2|)`; `t_L` lower body, `t_U` upper body)
//! and every translation within `t_pos_cm`, unless the paper's fixed
//! coefficient rule ([`ResidualMode::Paper`]) is chosen.
//!
//! ```
//! use mocap_codec::{Decoder, Encoder, Settings};
//! use mocap_io::{asf, amc, Limits};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/asf-amc");
//! let skel = asf::read(format!("{dir}/tiny.asf").as_ref(), &Limits::default())?;
//! let motion = amc::read(format!("{dir}/tiny.amc").as_ref(), &skel, 30.0, &Limits::default())?;
//!
//! let enc = Encoder::new(None, Settings::default().with_t_l(0.01))?.encode(&skel, &motion)?;
//! println!("{} raw bytes -> {} bytes", enc.report.raw_bytes, enc.report.total_bytes);
//!
//! let dec = Decoder::new(None).decode(&enc.bytes, None)?;
//! assert_eq!(dec.motion.frame_count(), motion.frame_count());
//! assert_eq!(dec.tracks, enc.decoded);
//! # Ok(())
//! # }
//! ```

//! # Layout
//!
//! The shared per-segment coder lives in a private core (parameters derived
//! from the header, prediction, the residual configuration, segment coding
//! and decoding, symbol streams); the batch path ([`Encoder`], [`Decoder`],
//! [`container`]) and the streaming path ([`stream`]) each build on it and
//! not on each other. [`kernels`] exposes the core's building blocks for
//! benchmarks and for embedding one step elsewhere.

mod batch;
mod bytes;
pub mod cache;
pub mod container;
mod core;
pub mod error;
pub mod kernels;
mod limits;
pub mod settings;
pub mod skeleton;
pub mod stream;
pub mod train;

pub use crate::core::params::ClipInfo;
pub use crate::core::report::{JointReport, JointStats, WorstErrors};
pub use crate::core::symbols::database_map;
pub use crate::core::tally::SymbolKind;
pub use batch::decoder::{Decoded, DecodedTracks, Decoder};
pub use batch::encoder::{Encoded, Encoder, Report};
pub use batch::sampler::{SampledPose, Sampler};
pub use cache::PrimitiveCache;
pub use error::{Error, Result};
pub use limits::Limits;
pub use settings::{
    BodyGroup, BodyMap, RefineOrder, ResidualMode, Search, Segmentation, Settings, DEFAULT_S_M,
    MAX_COMPENSATION, PAPER_S_M,
};
pub use stream::{Frame, JointStatus, StreamDecoder, StreamEncoder};
pub use train::{train_database, TrainingClip};

pub use mocap_entropy as entropy;
pub use mocap_io as io;
pub use mocap_primitives as primitives;
pub use mocap_residual as residual;
pub use mocap_segment as segment;

/// The default primitive database, trained by `cargo xtask train-default-db`
/// from the CMU clips 61_04, 02_02 and 05_20 with the default settings.
pub const DEFAULT_DATABASE_BYTES: &[u8] = include_bytes!("../assets/default.mcdb");

/// Parses the embedded default database.
pub fn default_database() -> Result<primitives::Database> {
    Ok(primitives::Database::from_bytes(
        DEFAULT_DATABASE_BYTES,
        &Limits::default().primitives,
    )?)
}

/// The bundled CMU clip (02_02) for unit tests.
#[cfg(test)]
pub(crate) fn test_clip() -> mocap_io::clip::Clip {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/cmu/");
    mocap_io::clip::load(
        std::path::Path::new(&format!("{dir}02_02.amc")),
        None,
        None,
        &mocap_io::Limits::default(),
    )
    .expect("fixture")
}
