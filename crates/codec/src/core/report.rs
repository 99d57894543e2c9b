//! Per-joint figures both sides produce: what the encoder measured, what a
//! decoder counted.

use crate::settings::BodyGroup;

/// Per-joint figures of an encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct JointReport {
    /// Joint name.
    pub name: String,
    /// Body group.
    pub group: BodyGroup,
    /// Threshold applied to its rotation.
    pub threshold: f64,
    /// Rotation segments.
    pub segments: usize,
    /// Segments that carry a residual.
    pub residual_segments: usize,
    /// Segments predicted by a database primitive.
    pub primitive_segments: usize,
    /// Segments whose frames the decoder filters (see
    /// [`Settings::smoothing`](crate::Settings::smoothing)).
    pub filtered_segments: usize,
    /// Residual coefficients sent (incl. zeros).
    pub coefficients: usize,
    /// Nonzero residual coefficients.
    pub nonzero: usize,
    /// Largest rotation error (quaternion distance) after projection to the DOFs.
    pub max_distance: f64,
    /// Largest translation error in centimetres (joints with translation channels).
    pub max_translation_cm: Option<f64>,
    /// Estimated bits by kind, in [`SymbolKind::ALL`](crate::SymbolKind::ALL) order.
    pub estimated_bits: [f64; 7],
}

impl JointReport {
    /// A joint's report before anything is coded.
    pub fn new(name: &str, group: BodyGroup, threshold: f64) -> Self {
        JointReport {
            name: name.to_string(),
            group,
            threshold,
            segments: 0,
            residual_segments: 0,
            primitive_segments: 0,
            filtered_segments: 0,
            coefficients: 0,
            nonzero: 0,
            max_distance: 0.0,
            max_translation_cm: None,
            estimated_bits: [0.0; 7],
        }
    }
}

/// The largest errors over a clip's joints, per body group: what the batch
/// report holds and what a stream encoder's joint reports sum to.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WorstErrors {
    /// Largest lower-body rotation error (quaternion distance).
    pub lower: f64,
    /// Largest upper-body rotation error.
    pub upper: f64,
    /// Largest translation error (cm); `None` when no joint translates.
    pub translation_cm: Option<f64>,
}

impl WorstErrors {
    /// The largest errors of `joints`.
    pub fn of(joints: &[JointReport]) -> Self {
        let mut w = WorstErrors::default();
        for j in joints {
            let slot = match j.group {
                BodyGroup::Lower => &mut w.lower,
                BodyGroup::Upper => &mut w.upper,
            };
            *slot = slot.max(j.max_distance);
            if let Some(t) = j.max_translation_cm {
                w.translation_cm = Some(w.translation_cm.map_or(t, |m| m.max(t)));
            }
        }
        w
    }
}

/// Per-joint counts found while decoding (what `mocap inspect` reports).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct JointStats {
    /// Rotation segments.
    pub segments: usize,
    /// Rotation segments with a residual.
    pub residual_segments: usize,
    /// Rotation segments predicted by a primitive.
    pub primitive_segments: usize,
    /// Rotation segments whose frames are filtered in the loop.
    pub filtered_segments: usize,
    /// Nonzero rotation residual coefficients.
    pub nonzero: usize,
    /// Translation segments, and those with a residual.
    pub translation_segments: (usize, usize),
}

impl JointStats {
    /// Adds another count of the same joint.
    pub fn add(&mut self, o: &JointStats) {
        self.segments += o.segments;
        self.residual_segments += o.residual_segments;
        self.primitive_segments += o.primitive_segments;
        self.filtered_segments += o.filtered_segments;
        self.nonzero += o.nonzero;
        self.translation_segments.0 += o.translation_segments.0;
        self.translation_segments.1 += o.translation_segments.1;
    }
}
