//! Segmentation of one joint's rotation track and SLERP resampling, after
//! section 2 of Firouzmanesh, Cheng and Basu, "Perceptually Motivated
//! Real-Time Compression of Motion Data Enhanced by Incremental Encoding and
//! Parameter Tuning".
//!
//! A track is a slice of unit quaternions (`glam::DQuat`, one per frame).
//! The motion of each joint is cut where its angular acceleration crosses
//! zero (Kim, Park and Shin 2003), with segment lengths kept within
//! `[s_min, s_max]`; see [`segment`](mod@segment) for the exact definition.
//! [`segment()`] cuts a whole track; [`IncrementalSegmenter`] gives the same
//! segments while frames stream in, each as soon as it is final.
//! [`resample`] normalizes a segment to a fixed number of frames (16 in the
//! paper) and stretches it back. [`fixed`] gives the fixed-length runs used
//! for the root translation.
//!
//! Inputs are validated: a quaternion that is not finite, or whose norm is
//! off 1 by more than [`NORM_TOLERANCE`], is an [`Error`] naming its index;
//! nothing panics on any input. Results are bit-reproducible across runs
//! and platforms: the arithmetic is IEEE-754 basic operations and `sqrt` in
//! a fixed order, with `sin` and `atan2` from [`mocap_core::detmath`]
//! rather than the platform's C library.
//!
//! ```
//! use glam::DQuat;
//! use mocap_segment::{distance, resample, segment, SegmentConfig};
//!
//! // A joint swinging back and forth about its x axis.
//! let track: Vec<DQuat> = (0..300)
//!     .map(|f| DQuat::from_rotation_x(0.8 * (f as f64 * 0.1).sin()))
//!     .collect();
//! let cfg = SegmentConfig::default();
//! let segs = segment(&track, &cfg)?;
//!
//! // The segments partition the track, within the length bounds.
//! assert_eq!(segs[0].start, 0);
//! assert_eq!(segs.last().map(|s| s.end), Some(track.len()));
//! assert!(segs.windows(2).all(|p| p[0].end == p[1].start));
//! assert!(segs.iter().all(|s| (cfg.s_min..=cfg.s_max).contains(&s.len())));
//!
//! // Normalize the first segment to 16 frames and stretch it back.
//! let first = &track[segs[0].range()];
//! let (mut norm, mut back) = (Vec::new(), Vec::new());
//! resample(first, 16, &mut norm)?;
//! resample(&norm, first.len(), &mut back)?;
//! assert_eq!(norm.len(), 16);
//! assert!(first.iter().zip(&back).all(|(a, b)| distance(*a, *b) < 1e-2));
//! # Ok::<(), mocap_segment::Error>(())
//! ```

mod error;
mod quat;
mod resample;
pub mod segment;

pub use error::{Error, Result};
pub use quat::{angular_speed, check_unit, distance, slerp, NORM_TOLERANCE};
pub use resample::resample;
pub use segment::{
    binomial_kernel, crossings, fixed, segment, FixedRuns, IncrementalSegmenter, Segment,
    SegmentConfig, MAX_SMOOTHING_RADIUS,
};
