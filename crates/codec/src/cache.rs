//! Database primitives resampled to a segment length, computed once and
//! shared by any number of decoders (and encoders).
//!
//! A primitive predictor stretches a 16-frame primitive to the segment's
//! length by SLERP on every use; with fixed runs almost every segment has
//! `S_M` frames, so the stretched primitive can be kept. The cache fills
//! lazily (thread-safe) and holds at most one copy per primitive: 637
//! primitives x 64 frames x 32 B = 1.3 MB for the default database at the
//! containers' `S_M = 64` (650 KB at the streams' 32), shared, instead of
//! per stream.

use std::sync::OnceLock;

use glam::DQuat;
use mocap_primitives::Database;

use crate::error::Result;

/// Primitives of one database resampled to `len` frames.
#[derive(Debug)]
pub struct PrimitiveCache {
    fingerprint: u64,
    len: usize,
    joints: Vec<Vec<OnceLock<Vec<DQuat>>>>,
}

impl PrimitiveCache {
    /// An empty cache for `db` and segments of `len` frames.
    pub fn new(db: &Database, len: usize) -> Self {
        let joints = (0..db.joint_count())
            .map(|k| {
                let n = db.joint(k).map_or(0, |j| j.primitive_count());
                (0..n).map(|_| OnceLock::new()).collect()
            })
            .collect();
        PrimitiveCache {
            fingerprint: db.fingerprint(),
            len,
            joints,
        }
    }

    /// Segment length it serves.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when it serves no primitive at all.
    pub fn is_empty(&self) -> bool {
        self.joints.iter().all(Vec::is_empty)
    }

    /// Whether it was built for this database.
    pub fn serves(&self, db: &Database) -> bool {
        self.fingerprint == db.fingerprint()
    }

    /// Primitive `id` of database joint `k` resampled to [`len`](Self::len)
    /// frames, exactly as `mocap_segment::resample` gives it; `None` if the
    /// database has no such primitive.
    pub fn get(&self, db: &Database, k: usize, id: usize) -> Result<Option<&[DQuat]>> {
        let Some(slot) = self.joints.get(k).and_then(|j| j.get(id)) else {
            return Ok(None);
        };
        if let Some(v) = slot.get() {
            return Ok(Some(v));
        }
        let Some(raw) = db.primitive(k, id) else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(self.len);
        mocap_segment::resample(raw, self.len, &mut out)?;
        Ok(Some(slot.get_or_init(|| out)))
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.joints
            .iter()
            .flatten()
            .filter_map(OnceLock::get)
            .map(|v| v.capacity() * std::mem::size_of::<DQuat>())
            .sum()
    }
}
