//! Training input, parameters and the per-joint training driver.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::DQuat;

use crate::db::{Database, JointParts, TrainParams};
use crate::distance::check_unit;
use crate::kmeans::{cluster_joint, KParams};
use crate::rng::SplitMix64;
use crate::{Error, Result};

/// Largest K the trainer accepts (also bounds the frames per segment), so that every count
/// fits the file format comfortably.
pub const MAX_K: usize = 1 << 16;

/// Largest number of frames per segment the trainer accepts.
pub const MAX_FRAMES: usize = 1 << 16;

/// Tolerance on `| |q| - 1 |` for training segments.
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// One joint of the skeleton family a database is trained for.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct JointSpec {
    /// Joint name, unique within the skeleton.
    pub name: String,
    /// Number of rotational degrees of freedom (0 to 3). A joint with 0 gets no primitives.
    pub dof: u8,
}

impl JointSpec {
    /// A joint with `dof` rotational degrees of freedom.
    pub fn new(name: impl Into<String>, dof: u8) -> Self {
        JointSpec {
            name: name.into(),
            dof,
        }
    }
}

/// Clustering parameters. Defaults are the paper's: K from 5 up to 25, error threshold 0.01.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    /// First K tried.
    pub k_min: usize,
    /// Largest K tried.
    pub k_max: usize,
    /// The K search stops at the first K whose clustering error (mean over a joint's
    /// segments of the segment distance to its assigned primitive) is below this.
    pub err_threshold: f64,
    /// Random seed; each joint uses its own stream derived from (seed, joint index).
    pub seed: u64,
    /// Cap on Lloyd assignment steps per K.
    pub max_iterations: usize,
    /// A joint with fewer training segments than this gets no primitives.
    pub min_segments: usize,
    /// Worker threads (0: the machine's available parallelism). Does not affect the result.
    pub threads: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            k_min: 5,
            k_max: 25,
            err_threshold: 0.01,
            seed: 0,
            max_iterations: 50,
            min_segments: 1,
            threads: 0,
        }
    }
}

impl TrainConfig {
    /// Checks that the parameters are usable.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        validate_k(
            self.k_min,
            self.k_max,
            self.err_threshold,
            self.max_iterations,
            self.min_segments,
        )
    }
}

pub(crate) fn validate_k(
    k_min: usize,
    k_max: usize,
    err_threshold: f64,
    max_iterations: usize,
    min_segments: usize,
) -> Result<()> {
    let bad = |m: String| Err(Error::InvalidArgument(m));
    if k_min == 0 || k_min > k_max || k_max > MAX_K {
        return bad(format!(
            "need 1 <= k_min <= k_max <= {MAX_K}, got k_min {k_min}, k_max {k_max}"
        ));
    }
    if !(err_threshold.is_finite() && err_threshold >= 0.0) {
        return bad(format!(
            "err_threshold must be finite and >= 0, got {err_threshold}"
        ));
    }
    if max_iterations == 0 || max_iterations > u32::MAX as usize {
        return bad(format!(
            "max_iterations must be in 1..=u32::MAX, got {max_iterations}"
        ));
    }
    if min_segments == 0 || min_segments > u32::MAX as usize {
        return bad(format!(
            "min_segments must be in 1..=u32::MAX, got {min_segments}"
        ));
    }
    Ok(())
}

/// Normalised training segments per joint, plus the names of the clips they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSet {
    joints: Vec<JointSpec>,
    frames: usize,
    clip_names: Vec<String>,
    /// Per joint, segments stored flat (`count * frames` quaternions).
    segments: Vec<Vec<DQuat>>,
}

impl TrainingSet {
    /// An empty set for a skeleton family; every segment must have `frames` quaternions.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `frames` outside `1..=MAX_FRAMES`, a joint with more
    /// than 3 DOFs, duplicate joint names, or more than `u32::MAX` joints.
    pub fn new(joints: Vec<JointSpec>, frames: usize) -> Result<Self> {
        if frames == 0 || frames > MAX_FRAMES {
            return Err(Error::InvalidArgument(format!(
                "frames per segment must be in 1..={MAX_FRAMES}, got {frames}"
            )));
        }
        validate_joints(&joints)?;
        let segments = vec![Vec::new(); joints.len()];
        Ok(TrainingSet {
            joints,
            frames,
            clip_names: Vec::new(),
            segments,
        })
    }

    /// Records the name of a training clip (stored in the database for provenance only).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] beyond `u32::MAX` clips.
    pub fn add_clip(&mut self, name: impl Into<String>) -> Result<()> {
        if self.clip_names.len() >= u32::MAX as usize {
            return Err(Error::InvalidArgument("too many clip names".into()));
        }
        self.clip_names.push(name.into());
        Ok(())
    }

    /// Adds one normalised segment of `joint`.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`], [`Error::SegmentLength`], [`Error::NonFinite`] or
    /// [`Error::NotUnit`] (tolerance [`UNIT_TOLERANCE`]); [`Error::InvalidArgument`] beyond
    /// `u32::MAX` segments for one joint.
    pub fn add_segment(&mut self, joint: usize, segment: &[DQuat]) -> Result<()> {
        let joints = self.joints.len();
        let frames = self.frames;
        let store = self
            .segments
            .get_mut(joint)
            .ok_or(Error::UnknownJoint { joint, joints })?;
        if segment.len() != frames {
            return Err(Error::SegmentLength {
                expected: frames,
                found: segment.len(),
            });
        }
        check_unit(segment, UNIT_TOLERANCE)?;
        if store.len() / frames >= u32::MAX as usize {
            return Err(Error::InvalidArgument(format!(
                "too many segments for joint {joint}"
            )));
        }
        store.extend_from_slice(segment);
        Ok(())
    }

    /// The skeleton family.
    pub fn joints(&self) -> &[JointSpec] {
        &self.joints
    }

    /// Frames per segment (N).
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Names recorded with [`add_clip`](Self::add_clip).
    pub fn clip_names(&self) -> &[String] {
        &self.clip_names
    }

    /// Segment `index` of `joint`, in the order added.
    pub fn segment(&self, joint: usize, index: usize) -> Option<&[DQuat]> {
        let start = index.checked_mul(self.frames)?;
        self.segments
            .get(joint)?
            .get(start..start.checked_add(self.frames)?)
    }

    /// Number of segments added for `joint` (0 for an unknown joint).
    pub fn segment_count(&self, joint: usize) -> usize {
        self.segments
            .get(joint)
            .map_or(0, |s| s.len() / self.frames)
    }
}

pub(crate) fn validate_joints(joints: &[JointSpec]) -> Result<()> {
    if joints.len() > u32::MAX as usize {
        return Err(Error::InvalidArgument("more than u32::MAX joints".into()));
    }
    let mut names = std::collections::BTreeSet::new();
    for j in joints {
        if j.dof > 3 {
            return Err(Error::InvalidArgument(format!(
                "joint {:?} has {} rotational DOFs (max 3)",
                j.name, j.dof
            )));
        }
        if !names.insert(j.name.as_str()) {
            return Err(Error::InvalidArgument(format!(
                "duplicate joint name {:?}",
                j.name
            )));
        }
    }
    Ok(())
}

/// Trains a database: each joint's segments are clustered independently (see the crate
/// docs for the algorithm). The result is identical for a given set and config whatever
/// `threads` is.
///
/// # Errors
/// [`Error::InvalidArgument`] from [`TrainConfig::validate`]; [`Error::WorkerPanicked`]
/// should a worker thread fail.
pub fn train(set: &TrainingSet, config: &TrainConfig) -> Result<Database> {
    config.validate()?;
    let kp = KParams {
        k_min: config.k_min,
        k_max: config.k_max,
        err_threshold: config.err_threshold,
        max_iterations: config.max_iterations,
    };
    let n = set.frames;
    let job = |j: usize| -> JointParts {
        let spec = set.joints[j].clone();
        let segs = &set.segments[j];
        let m = segs.len() / n;
        if spec.dof == 0 || m == 0 || m < config.min_segments {
            return JointParts {
                spec,
                primitives: Vec::new(),
                usage: Vec::new(),
                training_error: None,
            };
        }
        let mut rng = SplitMix64::for_joint(config.seed, j);
        let c = cluster_joint(segs, n, &kp, &mut rng);
        JointParts {
            spec,
            primitives: c
                .primitives
                .chunks_exact(n)
                .map(<[DQuat]>::to_vec)
                .collect(),
            usage: c.usage,
            training_error: Some(c.error),
        }
    };

    let count = set.joints.len();
    let threads = match config.threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    }
    .min(count)
    .max(1);

    let joints: Vec<JointParts> = if threads == 1 {
        (0..count).map(job).collect()
    } else {
        // Work is handed out through a counter; each result is placed by joint index, so
        // scheduling cannot change the output.
        let next = AtomicUsize::new(0);
        let mut slots: Vec<Option<JointParts>> = vec![None; count];
        let results = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    s.spawn(|| {
                        let mut done = Vec::new();
                        loop {
                            let j = next.fetch_add(1, Ordering::Relaxed);
                            if j >= count {
                                break;
                            }
                            done.push((j, job(j)));
                        }
                        done
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().map_err(|_| Error::WorkerPanicked))
                .collect::<Result<Vec<_>>>()
        })?;
        for (j, parts) in results.into_iter().flatten() {
            if let Some(slot) = slots.get_mut(j) {
                *slot = Some(parts);
            }
        }
        slots
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or(Error::WorkerPanicked)?
    };

    let params = TrainParams {
        frames: n,
        k_min: config.k_min,
        k_max: config.k_max,
        err_threshold: config.err_threshold,
        seed: config.seed,
        max_iterations: config.max_iterations,
        min_segments: config.min_segments,
        clip_names: set.clip_names.clone(),
    };
    Database::from_parts(params, joints)
}
