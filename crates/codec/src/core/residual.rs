//! The codec's configuration of the residual stage: one step grid per error
//! bound and the measured [`ResidualCoder`].

use mocap_residual::{ResidualCoder, StepGrid};

use crate::error::Result;

/// Steps in a residual grid (4 per octave: 2^16 range).
pub const GRID_LEN: u32 = 64;
/// Smallest grid step relative to the error bound.
pub const GRID_MIN_REL: f64 = 1.0 / 64.0;

/// The step grid for an error bound: encoder and decoder both derive it
/// from the bound the header carries, never from a stored step.
pub fn grid_for(bound: f64) -> Result<StepGrid> {
    Ok(StepGrid::new(bound * GRID_MIN_REL, GRID_LEN)?)
}

/// The residual coder every segment uses (CDF 9/7, 4 levels, 3 channels,
/// the measured band weights and dead-zone ratios).
pub fn residual_coder() -> ResidualCoder {
    ResidualCoder::default()
}

/// Detail step weights (approximation first, then the finest level up) of
/// clips whose rotation frames are filtered in the loop: retuned with the
/// filter (`docs/design.md`). Tied to the container flag, so containers
/// and streams without it decode as they always did.
pub const FILTERED_BAND_WEIGHTS: [f64; 5] = [1.0, 2.5, 2.0, 1.75, 1.5];

/// The residual coder of a clip: [`residual_coder`], with
/// [`FILTERED_BAND_WEIGHTS`] where the rotation frames are filtered.
pub fn residual_coder_for(smoothing: bool) -> Result<ResidualCoder> {
    if smoothing {
        Ok(ResidualCoder::default().with_band_weights(&FILTERED_BAND_WEIGHTS)?)
    } else {
        Ok(residual_coder())
    }
}

/// Coefficient context classes of [`residual_coder`]: the approximation
/// band and each detail level.
pub const CLASSES: u8 = 5;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_match_the_coder() {
        assert_eq!(residual_coder().class_count(), CLASSES);
    }
}
