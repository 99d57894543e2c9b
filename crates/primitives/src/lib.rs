//! Per-joint motion-primitive database: training by clustering, matching and a validated
//! file format.
//!
//! The input is already segmented and normalised motion: per joint, segments of exactly N
//! unit quaternions (N = 16 in the paper). Training clusters each joint's segments into
//! primitives; encoding replaces a segment by the id of its nearest primitive
//! ([`Database::best_match`]); the decoder looks the primitive up by id.
//!
//! # Distance
//!
//! `d(q1, q2) = min(|q1 - q2|, |q1 + q2|)` in R^4 ([`quat_distance`], sign-invariant), and
//! for segments `D(A, B) = max_i d(A_i, B_i)` ([`segment_distance`]), as in the paper.
//!
//! # Training ([`train`])
//!
//! Joints are independent. For each joint with at least one rotational DOF and at least
//! [`TrainConfig::min_segments`] segments:
//!
//! 1. **Seeding**: k-means++ (Arthur & Vassilvitskii 2007): the first centre uniformly at
//!    random, each further one with probability proportional to `D^2` to the nearest centre
//!    chosen so far.
//! 2. **Lloyd iterations** (at most [`TrainConfig::max_iterations`] assignment steps, stopping
//!    early when no assignment changes): assign each segment to the nearest centre under `D`
//!    (ties to the lowest index), then recompute each centre frame by frame as a quaternion
//!    mean: every member is sign-aligned to the current centre frame (`q` or `-q`, whichever
//!    has a non-negative dot product), the aligned members are summed and the sum is
//!    normalised. This is the chordal L2 mean, not the minimiser of the max-over-frames
//!    metric, so it is a heuristic for `D`; the iterate with the lowest clustering error is
//!    kept, which makes a non-monotone step harmless. An emptied cluster is re-seeded with
//!    the segment farthest from its centre.
//! 3. **K search**: start at K = `k_min` and add one centre at a time (the previous K's
//!    centres plus one more `D^2`-sampled centre, i.e. the k-means++ seeding continued,
//!    then Lloyd again) until the clustering error is below `err_threshold` or K reaches
//!    `min(k_max, distinct segments)`. With fewer distinct segments than `k_min`, K is the
//!    number of distinct segments (and the error is then zero up to rounding).
//!
//! **Clustering error** = the mean over the joint's segments of `D(segment, nearest stored
//! primitive)`. The mean rather than the maximum: the maximum is set by the single worst
//! segment, so on real motion it almost never falls below 0.01 with K <= 25 and the search
//! would always end at `k_max`; the mean measures how well the primitives cover the typical
//! segment, which is what decides how often the encoder must send a residual.
//!
//! Finally each centre is normalised, its sign fixed (first frame with `w >= 0`, later frames
//! continuous with the previous one, so primitives are smooth for residual coding), rounded
//! to f32 (the stored precision), and every training segment is assigned to these stored
//! values to give the error and the **usage counts** (training segments per primitive, for
//! the entropy model). Primitives no segment uses are dropped, so trained counts are >= 1.
//!
//! **Determinism**: each joint draws from its own SplitMix64 stream seeded from
//! (seed, joint index); loops run in index order with fixed tie-breaking and use only
//! IEEE-754 basic operations and `sqrt`. Results are placed by joint index, so the database
//! bytes are identical for any [`TrainConfig::threads`].
//!
//! # Joints without primitives
//!
//! A joint with 0 rotational DOFs, or with fewer than `min_segments` training segments, has
//! no primitives ([`JointPrimitives::primitive_count`] is 0) and [`Database::best_match`]
//! returns [`Error::NoPrimitives`] for it. Encoder and decoder both read this from the
//! database, so an encoder sends no primitive id for such a joint: a 0-DOF joint is constant
//! (nothing to send) and any other joint's segments must be coded without a reference (for
//! example as a residual against the identity rotation).
//!
//! # Stored precision
//!
//! Primitives are stored as f32 (16 bytes per quaternion instead of 32). The database keeps
//! exactly the stored values in memory (widened to f64), so an encoder that trained the
//! database and a decoder that loaded it from bytes match and reconstruct against identical
//! primitives; the rounding (relative 6e-8) is far below any perceptual threshold. Measured
//! size for 30 joints x 25 primitives x 16 frames: 193,884 bytes with f32, 385,884 bytes
//! with f64 (the paper's database is about 280 KB).
//!
//! # File format
//!
//! See [`mod@format`]: magic, version, 64-bit fingerprint, body length and a postcard body.
//! [`Database::from_bytes`] validates everything against [`Limits`] and returns typed errors;
//! it never panics and never allocates from a count before checking it against the limits
//! and the bytes left.
//!
//! # Example
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use mocap_primitives::{train, Database, JointSpec, Limits, TrainConfig, TrainingSet};
//!
//! // Two joints; the second has no rotational DOFs and gets no primitives.
//! let joints = vec![JointSpec::new("lfemur", 3), JointSpec::new("lhand_end", 0)];
//! let mut set = TrainingSet::new(joints, 16)?;
//! set.add_clip("02_02")?;
//! // Segments: rotations about one of three axes, each with a small per-segment offset.
//! for i in 0..30 {
//!     let axis = [DVec3::X, DVec3::Y, DVec3::Z][i % 3];
//!     let seg: Vec<DQuat> = (0..16)
//!         .map(|f| DQuat::from_axis_angle(axis, 0.05 * f as f64 + 0.001 * i as f64))
//!         .collect();
//!     set.add_segment(0, &seg)?;
//! }
//! let config = TrainConfig { k_min: 2, ..TrainConfig::default() };
//! let db = train(&set, &config)?;
//! assert_eq!(db.joint(0).map(|j| j.primitive_count()), Some(3));
//! assert_eq!(db.joint(1).map(|j| j.primitive_count()), Some(0));
//!
//! // Matching a new segment.
//! let probe: Vec<DQuat> = (0..16).map(|f| DQuat::from_rotation_y(0.05 * f as f64)).collect();
//! let (id, dist) = db.best_match(0, &probe)?;
//! assert!(dist < 0.02);
//! assert_eq!(db.joint(0).unwrap().usage()[id], 10);
//!
//! // File round trip.
//! let bytes = db.to_bytes();
//! let back = Database::from_bytes(&bytes, &Limits::default())?;
//! assert_eq!(back, db);
//! assert_eq!(back.fingerprint(), db.fingerprint());
//! # Ok::<(), mocap_primitives::Error>(())
//! ```

mod db;
mod distance;
mod error;
pub mod format;
mod kmeans;
mod rng;
mod train;

pub use db::{Database, JointParts, JointPrimitives, TrainParams, STORED_UNIT_TOLERANCE};
pub use distance::{align_sign, quat_distance, segment_distance};
pub use error::{Error, Limits, Result};
pub use format::{FORMAT_VERSION, MAGIC};
pub use train::{train, JointSpec, TrainConfig, TrainingSet, MAX_FRAMES, MAX_K, UNIT_TOLERANCE};
