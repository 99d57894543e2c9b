//! The primitive database: per-joint primitives, usage counts and matching.

use glam::DQuat;

use crate::distance::{check_finite, check_unit, segment_dist2_bounded};
use crate::format;
use crate::kmeans::round_f32;
use crate::train::{validate_joints, validate_k, JointSpec, MAX_FRAMES};
use crate::{Error, Limits, Result};

/// Tolerance on `| |q| - 1 |` for stored primitives (after rounding to f32).
pub const STORED_UNIT_TOLERANCE: f64 = 1e-5;

/// The parameters a database was trained with, stored in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainParams {
    /// Frames per segment and per primitive (N).
    pub frames: usize,
    /// First K tried.
    pub k_min: usize,
    /// Largest K tried.
    pub k_max: usize,
    /// Clustering-error threshold of the K search.
    pub err_threshold: f64,
    /// Random seed.
    pub seed: u64,
    /// Cap on Lloyd assignment steps per K.
    pub max_iterations: usize,
    /// Minimum training segments for a joint to get primitives.
    pub min_segments: usize,
    /// Names of the training clips.
    pub clip_names: Vec<String>,
}

/// One joint's content, as given to [`Database::from_parts`].
#[derive(Debug, Clone, PartialEq)]
pub struct JointParts {
    /// Name and rotational DOFs.
    pub spec: JointSpec,
    /// Primitives, each `frames` unit quaternions.
    pub primitives: Vec<Vec<DQuat>>,
    /// Training segments assigned to each primitive.
    pub usage: Vec<u32>,
    /// Clustering error (mean segment distance to the assigned primitive); `None` exactly
    /// when there are no primitives.
    pub training_error: Option<f64>,
}

/// One joint's primitives inside a [`Database`].
#[derive(Debug, Clone, PartialEq)]
pub struct JointPrimitives {
    spec: JointSpec,
    frames: usize,
    /// Primitive `k` is `quats[k * frames..(k + 1) * frames]`; values are f32-exact.
    quats: Vec<DQuat>,
    usage: Vec<u32>,
    training_error: Option<f64>,
}

impl JointPrimitives {
    /// Name and rotational DOFs.
    pub fn spec(&self) -> &JointSpec {
        &self.spec
    }

    /// Number of primitives (K chosen by the search; 0 for a joint without primitives).
    pub fn primitive_count(&self) -> usize {
        self.usage.len()
    }

    /// Primitive `id` (`frames` quaternions, the exact stored values widened to f64).
    pub fn primitive(&self, id: usize) -> Option<&[DQuat]> {
        let start = id.checked_mul(self.frames)?;
        self.quats.get(start..start.checked_add(self.frames)?)
    }

    /// Iterates over the primitives in id order.
    pub fn primitives(&self) -> impl Iterator<Item = &[DQuat]> {
        self.quats.chunks_exact(self.frames.max(1))
    }

    /// Training segments assigned to each primitive (for the entropy model).
    pub fn usage(&self) -> &[u32] {
        &self.usage
    }

    /// Clustering error of this joint (`None` without primitives).
    pub fn training_error(&self) -> Option<f64> {
        self.training_error
    }

    /// This joint as editable parts.
    pub fn to_parts(&self) -> JointParts {
        JointParts {
            spec: self.spec.clone(),
            primitives: self.primitives().map(<[DQuat]>::to_vec).collect(),
            usage: self.usage.clone(),
            training_error: self.training_error,
        }
    }
}

/// A per-joint motion-primitive database. Immutable; built by [`train`](crate::train),
/// [`Database::from_parts`] or [`Database::from_bytes`].
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    params: TrainParams,
    joints: Vec<JointPrimitives>,
    /// Canonical serialized body, kept so that `to_bytes` is infallible and cheap.
    body: Vec<u8>,
    fingerprint: u64,
}

impl Database {
    /// Builds a database from its contents. Primitive components are rounded to f32 (the
    /// stored precision), so the in-memory values equal what a decoder loads from the file.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for inconsistent parameters or joints (see
    /// [`TrainConfig::validate`](crate::TrainConfig::validate); dof > 3; duplicate names;
    /// usage and primitive counts differing; a joint with 0 DOFs having primitives;
    /// `training_error` present without primitives or absent with them, or negative);
    /// [`Error::SegmentLength`], [`Error::NonFinite`], [`Error::NotUnit`] for a bad
    /// primitive (unit tolerance [`STORED_UNIT_TOLERANCE`] after rounding).
    pub fn from_parts(params: TrainParams, joints: Vec<JointParts>) -> Result<Database> {
        let n = params.frames;
        if n == 0 || n > MAX_FRAMES {
            return Err(Error::InvalidArgument(format!(
                "frames must be in 1..={MAX_FRAMES}, got {n}"
            )));
        }
        validate_k(
            params.k_min,
            params.k_max,
            params.err_threshold,
            params.max_iterations,
            params.min_segments,
        )?;
        if params.clip_names.len() > u32::MAX as usize {
            return Err(Error::InvalidArgument("more than u32::MAX clips".into()));
        }
        let specs: Vec<JointSpec> = joints.iter().map(|j| j.spec.clone()).collect();
        validate_joints(&specs)?;

        let mut out = Vec::with_capacity(joints.len());
        for parts in joints {
            let k = parts.primitives.len();
            let name = &parts.spec.name;
            if parts.usage.len() != k {
                return Err(Error::InvalidArgument(format!(
                    "joint {name:?}: {k} primitives but {} usage counts",
                    parts.usage.len()
                )));
            }
            if k > u32::MAX as usize {
                return Err(Error::InvalidArgument(format!(
                    "joint {name:?}: too many primitives"
                )));
            }
            if parts.spec.dof == 0 && k > 0 {
                return Err(Error::InvalidArgument(format!(
                    "joint {name:?} has no rotational DOFs but {k} primitives"
                )));
            }
            match parts.training_error {
                None if k > 0 => {
                    return Err(Error::InvalidArgument(format!(
                        "joint {name:?}: primitives without a training error"
                    )))
                }
                Some(_) if k == 0 => {
                    return Err(Error::InvalidArgument(format!(
                        "joint {name:?}: training error without primitives"
                    )))
                }
                Some(e) if !(e.is_finite() && e >= 0.0) => {
                    return Err(Error::InvalidArgument(format!(
                        "joint {name:?}: training error {e} is not finite and >= 0"
                    )))
                }
                _ => {}
            }
            let mut quats = Vec::with_capacity(k.saturating_mul(n));
            for prim in &parts.primitives {
                if prim.len() != n {
                    return Err(Error::SegmentLength {
                        expected: n,
                        found: prim.len(),
                    });
                }
                check_finite(prim)?;
                let start = quats.len();
                quats.extend(prim.iter().map(|&q| round_f32(q)));
                check_unit(&quats[start..], STORED_UNIT_TOLERANCE)?;
            }
            out.push(JointPrimitives {
                spec: parts.spec,
                frames: n,
                quats,
                usage: parts.usage,
                training_error: parts.training_error,
            });
        }
        let body = format::encode_body(&params, &out)?;
        if body.len() > u32::MAX as usize {
            return Err(Error::InvalidArgument(format!(
                "encoded database of {} bytes exceeds the format's 4 GiB",
                body.len()
            )));
        }
        let fingerprint = format::fingerprint(format::FORMAT_VERSION, &body);
        Ok(Database {
            params,
            joints: out,
            body,
            fingerprint,
        })
    }

    /// Training parameters (including N and the training clip names).
    pub fn params(&self) -> &TrainParams {
        &self.params
    }

    /// Frames per primitive (N).
    pub fn frames_per_primitive(&self) -> usize {
        self.params.frames
    }

    /// Number of joints in the skeleton family.
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// All joints in skeleton order.
    pub fn joints(&self) -> &[JointPrimitives] {
        &self.joints
    }

    /// Joint `joint`, if it exists.
    pub fn joint(&self, joint: usize) -> Option<&JointPrimitives> {
        self.joints.get(joint)
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.spec.name == name)
    }

    /// Whether `joints` is exactly this database's skeleton family (names and DOFs, in
    /// order).
    pub fn is_compatible(&self, joints: &[JointSpec]) -> bool {
        self.joints.len() == joints.len()
            && self.joints.iter().zip(joints).all(|(a, b)| a.spec == *b)
    }

    /// Primitive `id` of `joint`.
    pub fn primitive(&self, joint: usize, id: usize) -> Option<&[DQuat]> {
        self.joints.get(joint)?.primitive(id)
    }

    /// 64-bit fingerprint of the serialized body (stable across platforms and versions of
    /// this crate for the same format version). A stream encoded against this database can
    /// carry it so that a decoder detects a database mismatch.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// The nearest primitive of `joint` to `segment` under the paper's segment distance, as
    /// `(primitive id, distance)`. Exhaustive, with each candidate abandoned as soon as its
    /// running maximum reaches the best so far; ties go to the lowest id.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`], [`Error::SegmentLength`], [`Error::NonFinite`], or
    /// [`Error::NoPrimitives`] for a joint without primitives.
    pub fn best_match(&self, joint: usize, segment: &[DQuat]) -> Result<(usize, f64)> {
        let j = self.joints.get(joint).ok_or(Error::UnknownJoint {
            joint,
            joints: self.joints.len(),
        })?;
        let n = self.params.frames;
        if segment.len() != n {
            return Err(Error::SegmentLength {
                expected: n,
                found: segment.len(),
            });
        }
        if j.usage.is_empty() {
            return Err(Error::NoPrimitives { joint });
        }
        check_finite(segment)?;
        let mut best = f64::INFINITY;
        let mut id = 0;
        for (k, prim) in j.quats.chunks_exact(n).enumerate() {
            let d = segment_dist2_bounded(segment, prim, best);
            if d < best {
                best = d;
                id = k;
            }
        }
        Ok((id, best.sqrt()))
    }

    /// The file bytes: header (magic, version, fingerprint, body length) and body.
    pub fn to_bytes(&self) -> Vec<u8> {
        format::frame(self.fingerprint, &self.body)
    }

    /// Size of [`to_bytes`](Self::to_bytes) in bytes.
    pub fn encoded_len(&self) -> usize {
        format::HEADER_LEN + self.body.len()
    }

    /// Parses and validates a database file. Checks, in order: total size against
    /// `limits.max_bytes`, magic, version, body length, fingerprint, then every count
    /// against `limits` and the remaining input before anything is allocated for it, every
    /// value, and finally that the body is canonical (re-encodes to the same bytes).
    ///
    /// # Errors
    /// [`Error::LimitExceeded`], [`Error::BadMagic`], [`Error::UnsupportedVersion`],
    /// [`Error::Truncated`], [`Error::FingerprintMismatch`], [`Error::Malformed`],
    /// [`Error::NonCanonical`]. Never panics.
    pub fn from_bytes(bytes: &[u8], limits: &Limits) -> Result<Database> {
        let body = format::unframe(bytes, limits)?;
        let (params, joints) = format::decode_body(body, limits)?;
        let db = Database::from_parts(params, joints).map_err(|e| Error::Malformed {
            what: "database contents",
            detail: e.to_string(),
        })?;
        if db.body != body {
            return Err(Error::NonCanonical);
        }
        Ok(db)
    }
}

impl JointPrimitives {
    pub(crate) fn quats(&self) -> &[DQuat] {
        &self.quats
    }
}
