//! The side-by-side viewer page.

use mocap_codec::Settings;
use mocap_io::clip::Clip;
use serde::Serialize;

use crate::compare::{compare, Comparison};
use crate::error::{Error, Result};
use crate::html::{page, Asset};
use crate::scene::{pack_positions, pack_u16, pose_clip, script_json, PackedClip, QuantBox};
use crate::Limits;

/// How the two clips share the canvas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Two viewports, one camera.
    #[default]
    Side,
    /// One viewport, B drawn over A.
    Overlay,
}

/// Options of [`view_page`].
#[derive(Debug, Clone, PartialEq)]
pub struct ViewOptions {
    /// Page title.
    pub title: String,
    /// Labels of A and B.
    pub labels: [String; 2],
    /// `t_L` the error colours are scaled to (red at the joint's threshold).
    pub t_l: f64,
    /// `t_U / t_L` (default: the codec's, [`Thresholds::t_u_ratio`](mocap_codec::settings::Thresholds::t_u_ratio)).
    pub t_u_ratio: f64,
    /// Initial layout (the page can switch).
    pub layout: Layout,
    /// Bounds on the input.
    pub limits: Limits,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            title: "mocap view".into(),
            labels: ["A".into(), "B".into()],
            t_l: Settings::default().thresholds.t_l,
            t_u_ratio: Settings::default().thresholds.t_u_ratio,
            layout: Layout::Side,
            limits: Limits::default(),
        }
    }
}

/// Errors as embedded: per joint, per frame, 16-bit.
#[derive(Debug, Clone, Serialize)]
struct PackedErrors {
    frames: usize,
    joints: usize,
    /// Quaternion distance per unit of `rot`.
    rot_unit: f64,
    /// Centimetres per unit of `pos`.
    pos_unit: f64,
    rot: String,
    pos: String,
    /// Per joint threshold (`t_L` or `t_U`).
    thresholds: Vec<f64>,
    t_l: f64,
    t_u: f64,
}

#[derive(Debug, Clone, Serialize)]
struct ViewData<'a> {
    kind: &'static str,
    title: &'a str,
    layout: Layout,
    #[serde(rename = "box")]
    qbox: QuantBox,
    clips: Vec<PackedClip>,
    errors: Option<PackedErrors>,
}

/// Quaternion distance per stored unit (range 0..1.64).
pub const ROT_UNIT: f64 = 1.0 / 40_000.0;
/// Centimetres per stored unit (range 0..655 cm).
pub const POS_UNIT: f64 = 0.01;

fn quantize_unit(v: f64, unit: f64) -> u16 {
    let q = (v / unit).round();
    if q.is_finite() {
        q.clamp(0.0, 65535.0) as u16
    } else {
        u16::MAX
    }
}

fn pack_errors(cmp: &Comparison, opts: &ViewOptions) -> PackedErrors {
    let mut rot = Vec::with_capacity(cmp.rotation.len() * cmp.frames);
    for track in &cmp.rotation {
        rot.extend(track.iter().map(|v| quantize_unit(*v, ROT_UNIT)));
    }
    let mut pos = Vec::with_capacity(cmp.position_cm.len() * cmp.frames);
    for track in &cmp.position_cm {
        pos.extend(track.iter().map(|v| quantize_unit(*v, POS_UNIT)));
    }
    let t_u = opts.t_l * opts.t_u_ratio;
    PackedErrors {
        frames: cmp.frames,
        joints: cmp.rotation.len(),
        rot_unit: ROT_UNIT,
        pos_unit: POS_UNIT,
        rot: pack_u16(&rot),
        pos: pack_u16(&pos),
        thresholds: cmp
            .figure
            .lower
            .iter()
            .map(|&l| if l { opts.t_l } else { t_u })
            .collect(),
        t_l: opts.t_l,
        t_u,
    }
}

/// A self-contained HTML page playing `a` (and `b`, with per-joint error
/// colours and an error-over-time plot when the skeletons agree).
pub fn view_page(a: &Clip, b: Option<&Clip>, opts: &ViewOptions) -> Result<String> {
    if !(opts.t_l.is_finite()
        && opts.t_l > 0.0
        && opts.t_u_ratio.is_finite()
        && opts.t_u_ratio > 0.0)
    {
        return Err(Error::InvalidArgument(
            "t_l and t_u_ratio must be positive".into(),
        ));
    }
    if a.motion.frame_count() == 0 || b.is_some_and(|b| b.motion.frame_count() == 0) {
        return Err(Error::InvalidArgument(
            "a clip to view has no frames".into(),
        ));
    }
    let (fa, pa) = pose_clip(a, &opts.limits)?;
    let second = match b {
        Some(b) => Some(pose_clip(b, &opts.limits)?),
        None => None,
    };
    let qbox = QuantBox::enclosing(std::iter::once(&pa).chain(second.as_ref().map(|s| &s.1)));
    let mut clips = vec![PackedClip {
        label: opts.labels[0].clone(),
        frames: pa.frames,
        fps: a.motion.fps,
        pos: pack_positions(&qbox.quantize_all(&pa), fa.points * 3),
        figure: fa,
    }];
    let mut errors = None;
    if let (Some(b), Some((fb, pb))) = (b, second) {
        clips.push(PackedClip {
            label: opts.labels[1].clone(),
            frames: pb.frames,
            fps: b.motion.fps,
            pos: pack_positions(&qbox.quantize_all(&pb), fb.points * 3),
            figure: fb,
        });
        // Different skeletons still play side by side, without errors.
        if crate::compare::same_structure(a, b).is_ok() {
            errors = Some(pack_errors(&compare(a, b, &opts.limits)?, opts));
        }
    }
    let data = ViewData {
        kind: "view",
        title: &opts.title,
        layout: opts.layout,
        qbox,
        clips,
        errors,
    };
    let body = r#"<header><h1 id="title"></h1><span id="status">loading…</span></header>
<main>
<canvas id="stage" width="960" height="480"></canvas>
<div id="controls">
<button id="play" type="button">Pause</button>
<input id="scrub" type="range" min="0" max="0" value="0" step="1" aria-label="frame">
<span id="frameinfo">0</span>
<label>speed <select id="speed"><option value="0.25">0.25×</option><option value="0.5">0.5×</option><option value="1" selected>1×</option><option value="2">2×</option></select></label>
<label>layout <select id="layout"><option value="side">side by side</option><option value="overlay">overlay</option></select></label>
<label id="colorby-label">colour <select id="colorby"><option value="rot">rotation error / threshold</option><option value="pos">position error (cm)</option><option value="none">none</option></select></label>
</div>
<canvas id="plot" width="960" height="200"></canvas>
<p id="legend"></p>
<p class="hint">Drag to orbit, wheel to zoom, click the plot to jump. Keys: space play/pause, ←/→ one frame.</p>
</main>"#;
    Ok(page(
        &opts.title,
        body,
        &script_json(&data)?,
        &[Asset::Common, Asset::Player, Asset::Viewer],
    ))
}
