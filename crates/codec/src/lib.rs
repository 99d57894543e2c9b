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
//! CRC-checked container. Root translation follows the same wavelet path with
//! a bound in centimetres.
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
//! let enc = Encoder::new(None, Settings::with_t_l(0.01))?.encode(&skel, &motion)?;
//! println!("{} raw bytes -> {} bytes", enc.report.raw_bytes, enc.report.total_bytes);
//!
//! let dec = Decoder::new(None).decode(&enc.bytes, None)?;
//! assert_eq!(dec.motion.frame_count(), motion.frame_count());
//! assert_eq!(dec.tracks, enc.decoded);
//! # Ok(())
//! # }
//! ```

pub mod bytes;
pub mod cache;
pub mod container;
pub mod decoder;
pub mod encoder;
pub mod error;
pub mod joint;
pub mod settings;
pub mod stream;
pub mod streams;
pub mod tally;
pub mod train;

pub use cache::PrimitiveCache;
pub use decoder::{Decoded, Decoder, JointStats};
pub use encoder::{Encoded, Encoder, JointReport, Report};
pub use error::{Error, Result};
pub use settings::{BodyGroup, BodyMap, ResidualMode, Segmentation, Settings};
pub use stream::{Frame, JointStatus, StreamDecoder, StreamEncoder};
pub use train::{train_database, TrainingClip};

pub use mocap_entropy as entropy;
pub use mocap_io as io;
pub use mocap_primitives as primitives;
pub use mocap_residual as residual;
pub use mocap_segment as segment;

/// Bounds a decoder applies to untrusted streams before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest container accepted.
    pub max_stream_bytes: u64,
    /// Largest frame count.
    pub max_frames: usize,
    /// Largest frames x channels.
    pub max_values: usize,
    /// Largest joint count of an embedded skeleton.
    pub max_joints: usize,
    /// Largest embedded skeleton text (inflated).
    pub max_skeleton_bytes: u64,
    /// Largest `S_M`.
    pub max_segment: usize,
    /// Largest stream packet.
    pub max_packet_bytes: usize,
    /// Longest outage (frames) a stream decoder conceals frame by frame;
    /// after a longer one it resumes at the new packet.
    pub max_gap_frames: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_stream_bytes: 1 << 30,
            max_frames: 10_000_000,
            max_values: 200_000_000,
            max_joints: 4096,
            max_skeleton_bytes: 16 << 20,
            max_segment: 1024,
            max_packet_bytes: 1 << 20,
            max_gap_frames: 4096,
        }
    }
}

/// The default primitive database, trained by `cargo xtask train-default-db`
/// from the CMU clips 61_04, 02_02 and 05_20 with the default settings.
pub const DEFAULT_DATABASE_BYTES: &[u8] = include_bytes!("../assets/default.mcdb");

/// Parses the embedded default database.
pub fn default_database() -> Result<primitives::Database> {
    Ok(primitives::Database::from_bytes(
        DEFAULT_DATABASE_BYTES,
        &primitives::Limits::default(),
    )?)
}
