//! Encoder settings: the perceptual thresholds, the body-part map and the
//! stage parameters.

use std::collections::BTreeMap;

use crate::error::{Error, Result};
pub use mocap_residual::RefineOrder;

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

/// The error bounds: the one perceptual knob `t_L` and what follows from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Thresholds {
    /// Lower-body threshold `t_L` in quaternion distance (paper: 0.01).
    pub t_l: f64,
    /// `t_U / t_L` (paper: 2).
    pub t_u_ratio: f64,
    /// Bound on root (and any joint) translation error, in centimetres.
    pub t_pos_cm: f64,
    /// Centimetres per skeleton length unit. `None`: from the skeleton's
    /// units (ASF), else 1 (BVH files do not state a unit).
    pub cm_per_unit: Option<f64>,
    /// Which joints get `t_L` and which `t_U`.
    pub body_map: BodyMap,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            t_l: 0.01,
            t_u_ratio: 2.0,
            t_pos_cm: 0.1,
            cm_per_unit: None,
            body_map: BodyMap::default(),
        }
    }
}

impl Thresholds {
    /// Threshold of a group.
    pub fn threshold(&self, g: BodyGroup) -> f64 {
        match g {
            BodyGroup::Lower => self.t_l,
            BodyGroup::Upper => self.t_l * self.t_u_ratio,
        }
    }

    /// Checks ranges; the message names the field and the accepted range.
    pub fn validate(&self) -> Result<()> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.t_l) || !(1e-6..=1.0).contains(&self.t_l) {
            return Err(Error::InvalidSettings(format!(
                "thresholds.t_l = {} must be in [1e-6, 1] (the paper uses 0.01)",
                self.t_l
            )));
        }
        if !pos(self.t_u_ratio) || self.t_l * self.t_u_ratio > 2.0 {
            return Err(Error::InvalidSettings(format!(
                "thresholds.t_u_ratio = {} must be positive with t_l * t_u_ratio <= 2 \
                 (the largest quaternion distance)",
                self.t_u_ratio
            )));
        }
        if !pos(self.t_pos_cm) {
            return Err(Error::InvalidSettings(format!(
                "thresholds.t_pos_cm = {} must be positive and finite (default 0.1)",
                self.t_pos_cm
            )));
        }
        if let Some(c) = self.cm_per_unit {
            if !pos(c) {
                return Err(Error::InvalidSettings(format!(
                    "thresholds.cm_per_unit = {c} must be positive and finite, or None to \
                     take the skeleton's units"
                )));
            }
        }
        Ok(())
    }
}

/// Default `S_M` of containers: a file is coded whole, so no delay bounds
/// its windows, and 64-frame windows code CMU clips about 5 % smaller than
/// the paper's 32 (see `docs/design.md`, "Longer windows for files").
pub const DEFAULT_S_M: usize = 64;

/// The paper's `S_M`: the default of streams, whose delay it bounds
/// (`S_M - 1` frames, 0.26 s at 120 fps), and of the database's training.
pub const PAPER_S_M: usize = 32;

/// How rotation tracks are cut into segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segments {
    /// Segmentation rule for rotation tracks (translations always use
    /// runs of `S_M` frames).
    pub rule: Segmentation,
    /// Longest segment `S_M` in frames: the delay bound of a stream, and
    /// the longest transform window. Default [`DEFAULT_S_M`] (files, which
    /// have no delay to bound); streams take [`PAPER_S_M`]
    /// ([`Settings::stream`]).
    pub s_m: usize,
    /// Shortest segment a zero-crossing may close; `None`: `min(16, ceil(S_M
    /// / 2))`. Longer segments code residuals more efficiently (measured on
    /// the CMU clips at S_M = 32: 16 gives 7 % more compression than 8); it
    /// also sets the segmenter's look-ahead (`s_min - 1` frames). Unused by
    /// fixed runs.
    pub s_min: Option<usize>,
}

impl Default for Segments {
    fn default() -> Self {
        Segments {
            rule: Segmentation::Fixed,
            s_m: DEFAULT_S_M,
            s_min: None,
        }
    }
}

impl Segments {
    /// The shortest zero-crossing segment in effect.
    pub fn s_min(&self) -> usize {
        self.s_min
            .unwrap_or_else(|| 16.min(self.s_m.div_ceil(2)).max(1))
    }

    /// Checks ranges; the message names the field and the accepted range.
    pub fn validate(&self) -> Result<()> {
        if !(2..=1024).contains(&self.s_m) {
            return Err(Error::InvalidSettings(format!(
                "segments.s_m = {} must be in 2..=1024 (default 64, streams 32)",
                self.s_m
            )));
        }
        let s_min = self.s_min();
        if s_min == 0 || 2 * s_min > self.s_m + 1 {
            return Err(Error::InvalidSettings(format!(
                "segments.s_min = {s_min} must be in 1..={} for s_m = {} (or None for the \
                 default)",
                self.s_m.div_ceil(2),
                self.s_m
            )));
        }
        Ok(())
    }
}

/// Encoder settings, grouped: the error bounds, the segmentation, and the
/// choices of the residual rule, the database, the skeleton and the intra
/// period. Build them with the `with_*` methods on [`Settings::default`];
/// each sets exactly the field it names.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Error bounds.
    pub thresholds: Thresholds,
    /// Segmentation.
    pub segments: Segments,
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
    /// Frames at the start of each rotation segment after the first which
    /// the decoder blends from the continuation of the previous segment's
    /// decoded motion towards the new segment (at intra segments only with
    /// [`intra_blend`](Settings::intra_blend)); the encoder checks the
    /// bound on the blended frames. Removes the pop at segment seams; 0
    /// turns it off. Not used with [`ResidualMode::Paper`] (no bound to
    /// check the blended frames against). Measured on the CMU clips at
    /// `t_L = 0.01`: 4 frames take the mean largest error jump at seams
    /// from 4.5-7.6 times that inside segments to 1.2-1.6, at no cost in
    /// ratio; longer blends smooth more and cost more.
    pub seam_blend: usize,
    /// The decoder filters every rotation frame with its two neighbours
    /// (`[1, 2, 1] / 4`, projected onto the joint's DOFs) wherever the
    /// segment says so, across seams too, and the encoder checks the bound
    /// on the filtered frames, so the guarantee holds on what is decoded; a
    /// segment the filter would take out of bound is coded unfiltered (a
    /// flag, about 0.1 bit); such containers also use detail step weights
    /// retuned for the filter. Removes most of the frame-to-frame jitter
    /// the per-frame bound leaves free. Containers only (a filtered frame
    /// needs the next segment's first one, which a stream packet does not
    /// have), and not with [`ResidualMode::Paper`]. Measured on the eight
    /// CMU AMC clips at `t_L = 0.01`: accel p99 ratio 1.97-2.88 -> 1.18-2.17
    /// and error jump p99 1.06-1.97 -> 0.94-1.73 cm, the aggregate payload
    /// ratio 43.7 -> 43.9 (`docs/design.md`, "In-loop filter"). Off, the
    /// codec writes what it wrote before the filter existed.
    pub smoothing: bool,
    /// Intra segments after the first are blended too: their first
    /// [`seam_blend`](Settings::seam_blend) frames from the continuation of
    /// the previous segment's decoded motion, as at other seams, while
    /// their prediction stays intra (nothing else of the previous segment
    /// is used). Without it every intra seam pops, as every stream seam did
    /// (`intra_period = 1`). A decoder that lacks the previous segment (a
    /// lost stream packet, a receiver joining late) conceals those frames
    /// with the gap before them, so a loss touches `seam_blend` more frames
    /// and no more. Only with `intra_period` above 0, `seam_blend` above 0
    /// and at most `S_M - 2` (so no blend continues blended frames) and
    /// bounded residuals. Measured on the eight CMU AMC clips at
    /// `t_L = 0.01`, `intra_period = 1`, unfiltered: accel p99 ratio
    /// 3.39-7.26 -> 2.02-2.84, seam/inside ratio 4.74-8.19 -> 1.20-1.89,
    /// aggregate payload ratio 36.3 -> 36.8 (`docs/design.md`, "Blended
    /// intra seams"). Off, intra segments are coded as before.
    pub intra_blend: bool,
    /// Containers may code their payload with the built-in trained payload
    /// models (per joint class or pooled), replacing any of their tables by
    /// the container's own where that is smaller; the encoder keeps the
    /// smallest of that and the container's own tables alone. Off, every
    /// table is the container's own, as before the trained models existed.
    /// Streams always use their stream models.
    pub trained_tables: bool,
    /// Containers code each joint's rotation coefficients in contexts that
    /// also see, at the same position, its reference joints' coefficients
    /// in the same segment (the parent, the nearest ancestor with rotation
    /// DOFs, and for a joint of one side the other side's, its mirror by
    /// name, where coded before it) and its own in its two segments before.
    /// Only with fixed-run segmentation (the segments of all joints then
    /// coincide). Streams do not follow this setting: their models say
    /// whether packets use the parent's and mirror's contexts. Off,
    /// containers are written as before these contexts existed (container
    /// version 2).
    pub joint_contexts: bool,
    /// How the encoder searches for the cheapest coding within the bound:
    /// its choices alone, none of which a decoder needs to know.
    pub search: Search,
}

/// The encoder's search choices (see [`Settings::search`]): any of them
/// decodes the same way, so they can change between releases without a
/// format change. [`Search::EARLIER`] writes what earlier releases wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Search {
    /// The order in which the refinement after the step search tries the
    /// coefficients.
    pub refine_order: RefineOrder,
    /// The estimated cost of a primitive id, added to a primitive
    /// predictor's residual cost when the predictors are compared (in the
    /// units of `mocap_residual::cost_estimate`, about bits). Higher values
    /// choose primitives less often.
    pub primitive_bits: f64,
    /// Parent compensation, a share `kappa` of each joint's threshold (0,
    /// the default, turns it off; at most [`MAX_COMPENSATION`]). A joint's
    /// error is measured in its parent's frame, so every joint carries its
    /// ancestors' errors to its subtree, and the spine's reach the hands and
    /// the head. With compensation the joints are coded parents first, and
    /// each is coded towards its input rotated against its parent's decoded
    /// world error (that rotation clipped to `kappa` times the joint's
    /// threshold), within its bound less how far that target is from the
    /// input in the segment: the guarantee against the input holds (the
    /// triangle inequality), and the errors no longer pile up along a chain.
    /// It buys smoothness with bytes, at a better rate than a lower `t_L`.
    /// Measured on the eight CMU AMC clips at `t_L = 0.01`, 0.5 takes the
    /// accel p99 ratio from 1.11-2.14 to 0.95-1.41 and the error jump p99
    /// from 0.79-1.52 to 0.39-0.89 cm, for 50 % more payload (50.4 -> 33.7:1;
    /// `docs/design.md`, "Compensating the parent's error"). Containers with
    /// bounded residuals only; the decoder is the same.
    pub compensation: f64,
}

/// The largest [`Search::compensation`]: the bound it leaves is at least a
/// tenth of each joint's.
pub const MAX_COMPENSATION: f64 = 0.9;

impl Search {
    /// The choices of the releases before finest-first refinement: smallest
    /// coefficients first, primitive ids estimated at 4.
    pub const EARLIER: Search = Search {
        refine_order: RefineOrder::SmallestFirst,
        primitive_bits: 4.0,
        compensation: 0.0,
    };

    /// Whether the values are usable: a finite, non-negative primitive cost
    /// and a compensation in `0..=MAX_COMPENSATION`.
    pub fn is_valid(&self) -> bool {
        self.primitive_bits_valid() && self.compensation_valid()
    }

    fn primitive_bits_valid(&self) -> bool {
        self.primitive_bits.is_finite() && self.primitive_bits >= 0.0
    }

    fn compensation_valid(&self) -> bool {
        (0.0..=MAX_COMPENSATION).contains(&self.compensation)
    }
}

impl Default for Search {
    /// Finest band first; primitive ids at 8. Measured at `t_L = 0.01`
    /// against the release before it ([`Search::EARLIER`] and the models
    /// trained on it; `docs/design.md`, "Refinement order" and "Primitive
    /// id cost"): payload -1.0 % on the eight CMU AMC clips (-1.1 % on the
    /// four of subjects outside the database's training set), -1.9 % on
    /// seven held-out CMU BVH conversions.
    fn default() -> Self {
        Search {
            refine_order: RefineOrder::FinestFirst,
            primitive_bits: 8.0,
            compensation: 0.0,
        }
    }
}

impl Default for Settings {
    /// `t_L` 0.01, `t_U = 2 t_L`, 0.1 cm, fixed runs of 64 frames, bounded
    /// residuals, the database used when given, the skeleton embedded, only
    /// the first segment intra.
    fn default() -> Self {
        Settings {
            thresholds: Thresholds::default(),
            segments: Segments::default(),
            residual: ResidualMode::Bounded,
            use_database: true,
            embed_skeleton: true,
            intra_period: 0,
            seam_blend: DEFAULT_SEAM_BLEND,
            smoothing: true,
            intra_blend: true,
            trained_tables: true,
            joint_contexts: true,
            search: Search::default(),
        }
    }
}

impl Settings {
    /// The default settings of a stream: [`PAPER_S_M`] (the delay bound) and
    /// intra period 1 (a lost packet costs only its own frames), as `mocap
    /// encode --stream` and `mocap send` use them.
    #[must_use]
    pub fn stream() -> Self {
        Settings::default().with_s_m(PAPER_S_M).with_intra_period(1)
    }

    /// These settings with or without the trained payload models (see
    /// [`Settings::trained_tables`]).
    #[must_use]
    pub fn with_trained_tables(mut self, on: bool) -> Self {
        self.trained_tables = on;
        self
    }

    /// These settings with or without the cross-joint coefficient contexts
    /// (see [`Settings::joint_contexts`]).
    #[must_use]
    pub fn with_joint_contexts(mut self, on: bool) -> Self {
        self.joint_contexts = on;
        self
    }

    /// These settings with parent compensation `kappa` (see
    /// [`Search::compensation`]; 0 turns it off).
    #[must_use]
    pub fn with_compensation(mut self, kappa: f64) -> Self {
        self.search.compensation = kappa;
        self
    }

    /// These settings with the search choices `search` (see
    /// [`Settings::search`]).
    #[must_use]
    pub fn with_search(mut self, search: Search) -> Self {
        self.search = search;
        self
    }

    /// These settings with another `t_L`.
    #[must_use]
    pub fn with_t_l(mut self, t_l: f64) -> Self {
        self.thresholds.t_l = t_l;
        self
    }

    /// These settings with another `t_U / t_L`.
    #[must_use]
    pub fn with_t_u_ratio(mut self, ratio: f64) -> Self {
        self.thresholds.t_u_ratio = ratio;
        self
    }

    /// These settings with another translation bound (cm).
    #[must_use]
    pub fn with_t_pos_cm(mut self, cm: f64) -> Self {
        self.thresholds.t_pos_cm = cm;
        self
    }

    /// These settings with a fixed skeleton unit (`None`: from the skeleton).
    #[must_use]
    pub fn with_cm_per_unit(mut self, cm: Option<f64>) -> Self {
        self.thresholds.cm_per_unit = cm;
        self
    }

    /// These settings with another body map.
    #[must_use]
    pub fn with_body_map(mut self, map: BodyMap) -> Self {
        self.thresholds.body_map = map;
        self
    }

    /// These settings with another `S_M` (`s_min`, unless set, follows as
    /// documented at [`Segments::s_min`]).
    #[must_use]
    pub fn with_s_m(mut self, s_m: usize) -> Self {
        self.segments.s_m = s_m;
        self
    }

    /// These settings with an explicit shortest zero-crossing segment.
    #[must_use]
    pub fn with_s_min(mut self, s_min: usize) -> Self {
        self.segments.s_min = Some(s_min);
        self
    }

    /// These settings with another segmentation rule.
    #[must_use]
    pub fn with_segmentation(mut self, rule: Segmentation) -> Self {
        self.segments.rule = rule;
        self
    }

    /// These settings with another residual rule.
    #[must_use]
    pub fn with_residual(mut self, residual: ResidualMode) -> Self {
        self.residual = residual;
        self
    }

    /// These settings with the database used (when one is given) or not.
    #[must_use]
    pub fn with_database(mut self, use_database: bool) -> Self {
        self.use_database = use_database;
        self
    }

    /// These settings with the skeleton embedded or referred to by fingerprint.
    #[must_use]
    pub fn with_embedded_skeleton(mut self, embed: bool) -> Self {
        self.embed_skeleton = embed;
        self
    }

    /// These settings with another [`intra_period`](Settings::intra_period).
    #[must_use]
    pub fn with_intra_period(mut self, intra_period: usize) -> Self {
        self.intra_period = intra_period;
        self
    }

    /// These settings with the in-loop filter on or off (see
    /// [`smoothing`](Settings::smoothing)).
    #[must_use]
    pub fn with_smoothing(mut self, on: bool) -> Self {
        self.smoothing = on;
        self
    }

    /// These settings with intra seams blended or not (see
    /// [`intra_blend`](Settings::intra_blend)).
    #[must_use]
    pub fn with_intra_blend(mut self, on: bool) -> Self {
        self.intra_blend = on;
        self
    }

    /// These settings with another [`seam_blend`](Settings::seam_blend).
    #[must_use]
    pub fn with_seam_blend(mut self, frames: usize) -> Self {
        self.seam_blend = frames;
        self
    }

    /// Whether segment `index` of a track is predicted without reference to
    /// earlier segments.
    pub fn is_intra(&self, index: usize) -> bool {
        is_intra(self.intra_period, index)
    }

    /// Threshold of a group.
    pub fn threshold(&self, g: BodyGroup) -> f64 {
        self.thresholds.threshold(g)
    }

    /// Checks ranges; messages name the field, the accepted range and the
    /// usual value.
    pub fn validate(&self) -> Result<()> {
        self.thresholds.validate()?;
        self.segments.validate()?;
        if !self.search.primitive_bits_valid() {
            return Err(Error::InvalidSettings(format!(
                "search.primitive_bits = {} must be finite and at least 0 (default 8)",
                self.search.primitive_bits
            )));
        }
        let kappa = self.search.compensation;
        if !self.search.compensation_valid() {
            return Err(Error::InvalidSettings(format!(
                "search.compensation = {kappa} must be in 0..={MAX_COMPENSATION} (default 0: off)"
            )));
        }
        if kappa > 0.0 && self.residual == ResidualMode::Paper {
            return Err(Error::InvalidSettings(
                "search.compensation needs bounded residuals (the paper's rule checks no bound)"
                    .into(),
            ));
        }
        if self.intra_period > MAX_INTRA_PERIOD {
            return Err(Error::InvalidSettings(format!(
                "intra_period = {} must be at most {MAX_INTRA_PERIOD} (use 0 for \
                 \"only the first segment\")",
                self.intra_period
            )));
        }
        if self.seam_blend > MAX_SEAM_BLEND {
            return Err(Error::InvalidSettings(format!(
                "seam_blend = {} must be at most {MAX_SEAM_BLEND} (default \
                 {DEFAULT_SEAM_BLEND}, 0 turns the blend off)",
                self.seam_blend
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn search_choices_are_checked() {
        assert!(Search::default().is_valid() && Search::EARLIER.is_valid());
        assert_ne!(Search::default(), Search::EARLIER);
        for bad in [f64::NAN, f64::INFINITY, -1.0] {
            let search = Search {
                primitive_bits: bad,
                ..Search::default()
            };
            assert!(!search.is_valid());
            let r = Settings::default().with_search(search).validate();
            assert!(
                matches!(&r, Err(Error::InvalidSettings(m)) if m.contains("primitive_bits")),
                "{r:?}"
            );
        }
        let zero = Search {
            primitive_bits: 0.0,
            ..Search::default()
        };
        assert!(Settings::default().with_search(zero).validate().is_ok());
    }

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
        assert!(Settings::default().with_t_l(0.0).validate().is_err());
        assert!(Settings::default().with_t_l(f64::NAN).validate().is_err());
        assert!(Settings::default().with_s_m(1).validate().is_err());
        let e = Settings::default().with_s_m(16).with_s_min(16).validate();
        let msg = e.expect_err("s_min 16 does not fit s_m 16").to_string();
        assert!(
            msg.contains("segments.s_min") && msg.contains("1..=8"),
            "{msg}"
        );
        assert!(Settings::default()
            .with_seam_blend(MAX_SEAM_BLEND + 1)
            .validate()
            .is_err());
        let s = Settings::default().with_seam_blend(0);
        assert!(s.validate().is_ok(), "0 turns the blend off");
        for s_m in [16, 32, 64] {
            let s = Settings::default().with_s_m(s_m);
            assert!(s.validate().is_ok(), "{s_m}");
            assert_eq!(s.segments.s_m, s_m, "with_s_m sets only S_M");
            assert_eq!(s.segments.s_min, None);
        }
        assert_eq!(Settings::default().with_s_m(16).segments.s_min(), 8);
        assert_eq!(Settings::default().segments.s_min(), 16);
        let msg = Settings::default()
            .with_t_u_ratio(500.0)
            .validate()
            .unwrap_err()
            .to_string();
        assert!(msg.contains("thresholds.t_u_ratio"), "{msg}");
    }
}
