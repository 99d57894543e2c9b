//! Encoder settings: the perceptual thresholds, the body-part map and the
//! stage parameters.

use std::collections::BTreeMap;

use crate::error::{Error, Result};

/// Which perceptual threshold a joint gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyGroup {
    /// Root orientation, hips, thighs, shins, feet, toes: threshold `t_L`.
    Lower,
    /// Every other joint: threshold `t_U = t_u_ratio * t_L`.
    Upper,
}

/// Maps joint names to body groups: built-in rules for CMU ASF names and the
/// usual BVH names, plus explicit overrides.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct BodyMap {
    /// Explicit assignments by exact joint name; they win over the rules.
    pub overrides: BTreeMap<String, BodyGroup>,
}

/// Name fragments (lower case, after any `prefix:`) that mark a lower-body joint.
const LOWER_WORDS: [&str; 14] = [
    "hip", "pelvis", "femur", "thigh", "upleg", "tibia", "shin", "knee", "leg", "calf", "foot",
    "ankle", "toe", "heel",
];

impl BodyMap {
    /// The group of a joint. The root (index 0) is always lower body: its
    /// orientation carries the whole figure.
    pub fn group(&self, joint_index: usize, name: &str) -> BodyGroup {
        if let Some(g) = self.overrides.get(name) {
            return *g;
        }
        if joint_index == 0 {
            return BodyGroup::Lower;
        }
        default_group(name)
    }
}

/// The built-in rule: CMU `lhipjoint`, `lfemur`, `ltibia`, `lfoot`, `ltoes`
/// and BVH `LeftUpLeg`, `LeftLeg`, `LeftFoot`, `LeftToeBase`, `Hips`, `lThigh`,
/// `LeftKnee`, ... are lower body; everything else is upper body.
pub fn default_group(name: &str) -> BodyGroup {
    let base = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
    if LOWER_WORDS.iter().any(|w| base.contains(w)) {
        BodyGroup::Lower
    } else {
        BodyGroup::Upper
    }
}

/// How residual wavelet coefficients are quantized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ResidualMode {
    /// The quantizer step is searched per segment so that the fully decoded
    /// segment meets its bound (the codec's guarantee).
    Bounded,
    /// The paper's fixed rule: zero the smallest 50 % of coefficients, then
    /// quantize to 10 bits. No error bound; kept to reproduce its tables.
    Paper,
}

/// How rotation tracks are cut into segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Segmentation {
    /// Runs of exactly `S_M` frames (the last may be shorter). Lengths are
    /// implied, and there is no look-ahead. Measured on the eight CMU clips
    /// with the default database at `t_L = 0.01`: 6 % smaller than
    /// zero-crossing segmentation, mostly the length symbols it saves.
    Fixed,
    /// The paper's rule: cuts at zero-crossings of the angular
    /// acceleration, segments of `s_min..=S_M` frames, lengths transmitted.
    ZeroCrossing,
}

/// Whether segment `index` of a track is intra under `intra_period` (see
/// [`Settings::intra_period`]).
pub fn is_intra(intra_period: usize, index: usize) -> bool {
    index == 0 || (intra_period > 0 && index % intra_period == 0)
}

/// Largest [`Settings::intra_period`] (beyond it, use 0).
pub const MAX_INTRA_PERIOD: usize = 1 << 20;

/// Default [`Settings::seam_blend`].
pub const DEFAULT_SEAM_BLEND: usize = 4;
/// Largest [`Settings::seam_blend`].
pub const MAX_SEAM_BLEND: usize = 1024;

/// Encoder settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Lower-body threshold `t_L` in quaternion distance (paper: 0.01).
    pub t_l: f64,
    /// `t_U / t_L` (paper: 2).
    pub t_u_ratio: f64,
    /// Bound on root (and any joint) translation error, in centimetres.
    pub t_pos_cm: f64,
    /// Centimetres per skeleton length unit. `None`: from the skeleton's
    /// units (ASF), else 1 (BVH files do not state a unit).
    pub cm_per_unit: Option<f64>,
    /// Longest segment `S_M` in frames (the delay bound).
    pub s_m: usize,
    /// Shortest segment a zero-crossing may close. Longer segments code
    /// residuals more efficiently (measured on the CMU clips at S_M = 32:
    /// 16 gives 7 % more compression than 8); it also sets the segmenter's
    /// look-ahead (`s_min - 1` frames).
    pub s_min: usize,
    /// Segmentation rule for rotation tracks (translations always use
    /// runs of `S_M` frames).
    pub segmentation: Segmentation,
    /// Body-part map.
    pub body_map: BodyMap,
    /// Residual quantization rule.
    pub residual: ResidualMode,
    /// Whether to use the primitive database (when one is given).
    pub use_database: bool,
    /// Embed the skeleton in the stream (else only its fingerprint).
    pub embed_skeleton: bool,
    /// Every `intra_period`-th segment of a track (counting from 0) is
    /// predicted without reference to earlier segments, as the first one
    /// is; 0 means only the first. With 1 every segment decodes on its own,
    /// so a lost stream packet costs only the frames it carries (see
    /// [`crate::stream`]); larger values let a loss drift into the following
    /// segments until the next intra segment. Measured on the CMU clips at
    /// `t_L = 0.01` with the default database: 1 costs 9 % (61_04) to 53 %
    /// (135_04, a slow motion that Hold predicts well) of the payload.
    pub intra_period: usize,
    /// Frames at the start of each rotation segment that has a previous one
    /// (not intra) which the decoder blends from the continuation of the
    /// previous segment's decoded motion towards the new segment; the
    /// encoder checks the bound on the blended frames. Removes the pop at
    /// segment seams; 0 turns it off. Not used with `intra_period = 1` (no
    /// previous segment) nor with [`ResidualMode::Paper`] (no bound to
    /// check the blended frames against). Measured on the CMU clips at
    /// `t_L = 0.01`: 4 frames take the mean largest error jump at seams
    /// from 4.5-7.6 times that inside segments to 1.2-1.6, at no cost in
    /// ratio; longer blends smooth more and cost more.
    pub seam_blend: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            t_l: 0.01,
            t_u_ratio: 2.0,
            t_pos_cm: 0.1,
            cm_per_unit: None,
            s_m: 32,
            s_min: 16,
            segmentation: Segmentation::Fixed,
            body_map: BodyMap::default(),
            residual: ResidualMode::Bounded,
            use_database: true,
            embed_skeleton: true,
            intra_period: 0,
            seam_blend: DEFAULT_SEAM_BLEND,
        }
    }
}

impl Settings {
    /// Default settings with another `t_L`.
    pub fn with_t_l(t_l: f64) -> Self {
        Settings {
            t_l,
            ..Settings::default()
        }
    }

    /// Default settings with another `S_M`; `s_min` follows as
    /// `min(16, (s_m + 1) / 2)`.
    pub fn with_s_m(self, s_m: usize) -> Self {
        Settings {
            s_m,
            s_min: 16.min(s_m.div_ceil(2)).max(1),
            ..self
        }
    }

    /// These settings with another [`intra_period`](Settings::intra_period).
    pub fn with_intra_period(self, intra_period: usize) -> Self {
        Settings {
            intra_period,
            ..self
        }
    }

    /// Whether segment `index` of a track is predicted without reference to
    /// earlier segments.
    pub fn is_intra(&self, index: usize) -> bool {
        is_intra(self.intra_period, index)
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.t_l) || !(1e-6..=1.0).contains(&self.t_l) {
            return Err(Error::InvalidSettings(format!(
                "t_l = {} not in [1e-6, 1]",
                self.t_l
            )));
        }
        if !pos(self.t_u_ratio) || self.t_l * self.t_u_ratio > 2.0 {
            return Err(Error::InvalidSettings(format!(
                "t_u_ratio = {} out of range",
                self.t_u_ratio
            )));
        }
        if !pos(self.t_pos_cm) {
            return Err(Error::InvalidSettings(format!(
                "t_pos_cm = {} not positive",
                self.t_pos_cm
            )));
        }
        if let Some(c) = self.cm_per_unit {
            if !pos(c) {
                return Err(Error::InvalidSettings(format!(
                    "cm_per_unit = {c} not positive"
                )));
            }
        }
        if !(2..=1024).contains(&self.s_m) {
            return Err(Error::InvalidSettings(format!(
                "s_m = {} not in 2..=1024",
                self.s_m
            )));
        }
        if self.intra_period > MAX_INTRA_PERIOD {
            return Err(Error::InvalidSettings(format!(
                "intra_period = {} above {MAX_INTRA_PERIOD}",
                self.intra_period
            )));
        }
        if self.seam_blend > MAX_SEAM_BLEND {
            return Err(Error::InvalidSettings(format!(
                "seam_blend = {} above {MAX_SEAM_BLEND}",
                self.seam_blend
            )));
        }
        if self.s_min == 0 || 2 * self.s_min > self.s_m + 1 {
            return Err(Error::InvalidSettings(format!(
                "s_min = {} must be in 1..=(s_m + 1) / 2",
                self.s_min
            )));
        }
        Ok(())
    }

    /// Threshold of a group.
    pub fn threshold(&self, g: BodyGroup) -> f64 {
        match g {
            BodyGroup::Lower => self.t_l,
            BodyGroup::Upper => self.t_l * self.t_u_ratio,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_groups() {
        for n in [
            "lfemur",
            "rtibia",
            "lfoot",
            "rtoes",
            "lhipjoint",
            "LeftUpLeg",
            "RightLeg",
            "LeftToeBase",
            "Hips",
            "lThigh",
            "rShin",
            "mixamorig:LeftFoot",
            "LeftKnee",
        ] {
            assert_eq!(default_group(n), BodyGroup::Lower, "{n}");
        }
        for n in [
            "lowerback",
            "thorax",
            "head",
            "lhumerus",
            "rwrist",
            "LeftArm",
            "Spine1",
            "RightHand",
            "Neck",
            "abdomen",
            "LThumb",
        ] {
            assert_eq!(default_group(n), BodyGroup::Upper, "{n}");
        }
        let mut m = BodyMap::default();
        assert_eq!(m.group(0, "whatever"), BodyGroup::Lower);
        m.overrides.insert("head".into(), BodyGroup::Lower);
        assert_eq!(m.group(5, "head"), BodyGroup::Lower);
    }

    #[test]
    fn validation() {
        assert!(Settings::default().validate().is_ok());
        assert!(Settings::with_t_l(0.0).validate().is_err());
        assert!(Settings::with_t_l(f64::NAN).validate().is_err());
        let s = Settings {
            s_m: 1,
            ..Settings::default()
        };
        assert!(s.validate().is_err());
        let s = Settings {
            s_m: 16,
            ..Settings::default()
        };
        assert!(s.validate().is_err(), "s_min 16 does not fit s_m 16");
        let s = Settings {
            seam_blend: MAX_SEAM_BLEND + 1,
            ..Settings::default()
        };
        assert!(s.validate().is_err());
        let s = Settings {
            seam_blend: 0,
            ..Settings::default()
        };
        assert!(s.validate().is_ok(), "0 turns the blend off");
        for s_m in [16, 32, 64] {
            assert!(
                Settings::default().with_s_m(s_m).validate().is_ok(),
                "{s_m}"
            );
        }
    }
}
