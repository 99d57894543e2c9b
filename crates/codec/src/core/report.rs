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
            coefficients: 0,
            nonzero: 0,
            max_distance: 0.0,
            max_translation_cm: None,
            estimated_bits: [0.0; 7],
        }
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
        self.nonzero += o.nonzero;
        self.translation_segments.0 += o.translation_segments.0;
        self.translation_segments.1 += o.translation_segments.1;
    }
}
