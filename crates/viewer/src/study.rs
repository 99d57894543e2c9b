//! The paper's perceptual study: a page that runs the 2AFC staircase on
//! clips encoded at every level of its `t_L` grid, and the analysis of the
//! results the page saves.

use std::path::{Path, PathBuf};

use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::clip::Clip;
use serde::{Deserialize, Serialize};

use crate::error::{read_bounded, write_file, Error, Result};
use crate::fit::Psychometric;
use crate::html::{page, Asset};
use crate::jnd::Model;
use crate::scene::{
    excerpt, pack_difference, pack_positions, script_json, Figure, Positions, QuantBox,
};
use crate::staircase::{Config, Session, Side};
use crate::Limits;

/// Format tag of results files.
pub const RESULTS_FORMAT: &str = "mocap-study-results";
/// Version of the results format.
pub const RESULTS_VERSION: u32 = 1;

/// A clip of the study, with the name participants' results refer to.
#[derive(Debug, Clone)]
pub struct StudyClip {
    /// Name (e.g. `61_04`).
    pub name: String,
    /// The clip.
    pub clip: Clip,
}

/// Options of [`prepare`].
#[derive(Debug, Clone, PartialEq)]
pub struct StudyOptions {
    /// The staircase.
    pub config: Config,
    /// Start of the excerpt shown, in seconds.
    pub start_seconds: f64,
    /// Length of the excerpt, in seconds (`None`: to the end). Each clip is
    /// embedded once per level, so long excerpts make large pages.
    pub max_seconds: Option<f64>,
    /// `t_U / t_L` of the distorted versions (default: the codec's,
    /// [`Thresholds::t_u_ratio`](mocap_codec::settings::Thresholds::t_u_ratio), which is the paper's 2).
    pub t_u_ratio: f64,
    /// Page title.
    pub title: String,
    /// Encode with the default primitive database.
    pub use_database: bool,
    /// Bounds on the input.
    pub limits: Limits,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            config: Config::paper(),
            start_seconds: 0.0,
            max_seconds: Some(8.0),
            t_u_ratio: Settings::default().thresholds.t_u_ratio,
            title: "Which motion looks more natural?".into(),
            use_database: true,
            limits: Limits::default(),
        }
    }
}

/// One encoded level of one clip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelInfo {
    /// Staircase level.
    pub level: u32,
    /// Its `t_L`.
    pub t_l: f64,
    /// Container bytes.
    pub bytes: usize,
    /// Raw size over container size.
    pub ratio: f64,
    /// Largest lower-body rotation error.
    pub max_distance_lower: f64,
    /// Largest upper-body rotation error.
    pub max_distance_upper: f64,
    /// Largest joint position error (cm) over the excerpt.
    pub max_position_cm: f64,
}

/// One clip of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClipInfo {
    /// Name.
    pub name: String,
    /// Frames of the excerpt.
    pub frames: usize,
    /// Frame rate.
    pub fps: f64,
    /// Every level.
    pub levels: Vec<LevelInfo>,
}

/// What a study page holds (written beside it as `manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Manifest {
    /// Fingerprint of the page's motion data; results carry it.
    pub study_id: String,
    /// Title.
    pub title: String,
    /// The staircase.
    pub config: Config,
    /// The clips.
    pub clips: Vec<ClipInfo>,
}

/// A study page in memory.
#[derive(Debug, Clone)]
pub struct StudyPage {
    /// The page.
    pub html: String,
    /// What it holds.
    pub manifest: Manifest,
}

/// What [`prepare`] wrote.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The page (`index.html`).
    pub page: PathBuf,
    /// `manifest.json`.
    pub manifest_path: PathBuf,
    /// Page size in bytes.
    pub page_bytes: u64,
    /// The manifest.
    pub manifest: Manifest,
}

#[derive(Serialize)]
struct PackedLevel {
    level: u32,
    pos: String,
}

#[derive(Serialize)]
struct PackedStudyClip {
    name: String,
    frames: usize,
    fps: f64,
    figure: Figure,
    #[serde(rename = "box")]
    qbox: QuantBox,
    original: String,
    levels: Vec<PackedLevel>,
}

#[derive(Serialize)]
struct StudyData<'a> {
    kind: &'static str,
    title: &'a str,
    study_id: String,
    config: Config,
    format: &'static str,
    version: u32,
    clips: &'a [PackedStudyClip],
}

/// Builds the study page: every clip cut to the excerpt, encoded and
/// decoded at every level of the staircase grid.
pub fn study_page(clips: &[StudyClip], opts: &StudyOptions) -> Result<StudyPage> {
    opts.config.validate()?;
    if clips.is_empty() {
        return Err(Error::InvalidArgument(
            "a study needs at least one clip".into(),
        ));
    }
    crate::scene::check(
        "study clips",
        clips.len() as u64,
        opts.limits.max_clips as u64,
    )?;
    if !(opts.start_seconds.is_finite() && opts.start_seconds >= 0.0)
        || opts
            .max_seconds
            .is_some_and(|s| !(s.is_finite() && s > 0.0))
    {
        return Err(Error::InvalidArgument(
            "excerpt times must be positive".into(),
        ));
    }
    let db = if opts.use_database {
        Some(mocap_codec::default_database()?)
    } else {
        None
    };
    let mut packed = Vec::with_capacity(clips.len());
    let mut infos = Vec::with_capacity(clips.len());
    for sc in clips {
        let m = &sc.clip.motion;
        let fps = m.fps;
        let start = (opts.start_seconds * fps).round() as usize;
        let len = opts
            .max_seconds
            .map_or(usize::MAX, |s| (s * fps).round().max(1.0) as usize);
        let motion = excerpt(m, start, len);
        if motion.frame_count() < 2 {
            return Err(Error::InvalidArgument(format!(
                "clip {}: the excerpt has fewer than two frames",
                sc.name
            )));
        }
        let skel = &sc.clip.skeleton;
        let fig = Figure::of(skel);
        let orig = Positions::of(skel, &motion, &fig, &opts.limits)?;
        let mut versions = Vec::new();
        let mut levels = Vec::new();
        for level in opts.config.levels() {
            let t_l = opts.config.t_l(level);
            let settings = Settings::default()
                .with_t_l(t_l)
                .with_t_u_ratio(opts.t_u_ratio);
            let enc = Encoder::new(db.as_ref(), settings)?.encode(skel, &motion)?;
            let dec = Decoder::new(db.as_ref()).decode(&enc.bytes, Some(skel))?;
            let pos = Positions::of(skel, &dec.motion, &fig, &opts.limits)?;
            let max_position_cm = orig
                .values
                .iter()
                .zip(&pos.values)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f64::max);
            levels.push(LevelInfo {
                level,
                t_l,
                bytes: enc.report.total_bytes,
                ratio: enc.report.total_ratio(),
                max_distance_lower: enc.report.max_distance_lower,
                max_distance_upper: enc.report.max_distance_upper,
                max_position_cm,
            });
            versions.push((level, pos));
        }
        let qbox = QuantBox::enclosing(std::iter::once(&orig).chain(versions.iter().map(|v| &v.1)));
        let qo = qbox.quantize_all(&orig);
        packed.push(PackedStudyClip {
            name: sc.name.clone(),
            frames: orig.frames,
            fps,
            original: pack_positions(&qo, fig.points * 3),
            levels: versions
                .iter()
                .map(|(level, p)| PackedLevel {
                    level: *level,
                    pos: pack_difference(&qbox.quantize_all(p), &qo),
                })
                .collect(),
            figure: fig,
            qbox,
        });
        infos.push(ClipInfo {
            name: sc.name.clone(),
            frames: orig.frames,
            fps,
            levels,
        });
    }
    let study_id = format!(
        "{:016x}",
        mocap_core::hash::fnv1a(serde_json::to_string(&packed)?.as_bytes())
    );
    let data = StudyData {
        kind: "study",
        title: &opts.title,
        study_id: study_id.clone(),
        config: opts.config,
        format: RESULTS_FORMAT,
        version: RESULTS_VERSION,
        clips: &packed,
    };
    let body = r#"<header><h1 id="title"></h1><span id="status">loading…</span></header>
<main>
<section id="intro">
<p>You will see pairs of motions side by side. One of them is the original recording; the other has been compressed.
Pick the motion that looks <b>more natural and smooth</b>. If you are unsure, pick one at random.</p>
<p><label>Participant <input id="participant" type="text" value="" autocomplete="off"></label>
<label>Seed <input id="seed" type="number" min="0" max="4294967295" step="1"></label></p>
<button id="start" type="button" disabled>Start</button>
</section>
<section id="trial" hidden>
<canvas id="stage" width="960" height="480"></canvas>
<div id="choices"><button id="choose-left" type="button">◀ Left is more natural</button>
<span id="progress"></span>
<button id="choose-right" type="button">Right is more natural ▶</button></div>
<p class="hint">Keys: ← left, → right. Drag to orbit.</p>
</section>
<section id="done" hidden>
<p>Finished, thank you. Save your answers and send the file to the experimenter; nothing has been sent anywhere.</p>
<button id="download" type="button">Download results (JSON)</button>
<pre id="summary"></pre>
</section>
</main>"#;
    let html = page(
        &opts.title,
        body,
        &script_json(&data)?,
        &[Asset::Common, Asset::Player, Asset::Study],
    );
    Ok(StudyPage {
        html,
        manifest: Manifest {
            study_id,
            title: opts.title.clone(),
            config: opts.config,
            clips: infos,
        },
    })
}

/// Builds the study page and writes `index.html` and `manifest.json` into
/// `out_dir` (created if needed).
pub fn prepare(clips: &[StudyClip], out_dir: &Path, opts: &StudyOptions) -> Result<Prepared> {
    let sp = study_page(clips, opts)?;
    std::fs::create_dir_all(out_dir).map_err(|source| Error::File {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let page = out_dir.join("index.html");
    write_file(&page, sp.html.as_bytes())?;
    let manifest_path = out_dir.join("manifest.json");
    let mut mj = serde_json::to_string_pretty(&sp.manifest)?;
    mj.push('\n');
    write_file(&manifest_path, mj.as_bytes())?;
    Ok(Prepared {
        page,
        manifest_path,
        page_bytes: sp.html.len() as u64,
        manifest: sp.manifest,
    })
}

/// One answered trial, as the page records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// 0-based trial number.
    pub index: u32,
    /// Clip index.
    pub clip: u32,
    /// Level of the distorted version.
    pub level: u32,
    /// Its `t_L`.
    pub t_l: f64,
    /// Side of the original.
    pub original: Side,
    /// Side chosen.
    pub chosen: Side,
    /// Whether the original was chosen.
    pub correct: bool,
    /// Time from the trial's start to the answer.
    pub response_ms: f64,
}

/// A participant's results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`RESULTS_FORMAT`].
    pub format: String,
    /// [`RESULTS_VERSION`].
    pub version: u32,
    /// The study page's [`Manifest::study_id`].
    pub study_id: String,
    /// Clip names, by index.
    pub clips: Vec<String>,
    /// Participant label as typed.
    pub participant: String,
    /// Seed of the side randomization.
    pub seed: u32,
    /// The staircase.
    pub config: Config,
    /// Answers in order.
    pub trials: Vec<TrialRecord>,
    /// Reversal levels, as the page computed them.
    pub reversals: Vec<u32>,
    /// Threshold, as the page computed it.
    pub threshold: Option<f64>,
    /// Whether the run reached its end.
    pub finished: bool,
    /// Start time (ISO 8601), informational.
    #[serde(default)]
    pub started: Option<String>,
    /// End time (ISO 8601), informational.
    #[serde(default)]
    pub ended: Option<String>,
}

/// Parses a results file and checks it against a replay of the staircase.
pub fn parse_results(text: &str, limits: &Limits) -> Result<Results> {
    crate::scene::check("results size", text.len() as u64, limits.max_results_bytes)?;
    let r: Results = serde_json::from_str(text)?;
    if r.format != RESULTS_FORMAT || r.version != RESULTS_VERSION {
        return Err(Error::Results(format!(
            "format `{}` version {} (expected `{RESULTS_FORMAT}` {RESULTS_VERSION})",
            r.format, r.version
        )));
    }
    replay(&r)?;
    Ok(r)
}

/// Reads and parses a results file.
pub fn load_results(path: &Path, limits: &Limits) -> Result<Results> {
    let text = read_bounded(path, limits.max_results_bytes)?;
    parse_results(&text, limits).map_err(|e| match e {
        Error::Results(m) => Error::Results(format!("{}: {m}", path.display())),
        other => other,
    })
}

/// Replays the recorded answers through the staircase; every trial's
/// level, clip and sides must be what the procedure would have shown.
/// Returns the staircase's threshold.
pub fn replay(r: &Results) -> Result<Option<f64>> {
    let n = u32::try_from(r.clips.len()).unwrap_or(u32::MAX);
    let mut s = Session::new(r.config, n, r.seed)
        .map_err(|e| Error::Results(format!("participant {}: {e}", r.participant)))?;
    let bad = |i: u32, what: &str| {
        Err(Error::Results(format!(
            "participant {}: trial {i}: {what} does not match the staircase",
            r.participant
        )))
    };
    for t in &r.trials {
        let Some(want) = s.trial() else {
            return bad(t.index, "a trial after the end");
        };
        if t.index != want.index {
            return bad(t.index, "index");
        }
        if t.level != want.level || t.clip != want.clip {
            return bad(t.index, "level or clip");
        }
        if t.original != want.original {
            return bad(t.index, "the original's side");
        }
        let (correct, _) = s.answer(t.chosen)?;
        if correct != t.correct {
            return bad(t.index, "`correct`");
        }
    }
    if s.staircase().reversals() != r.reversals.as_slice() {
        return bad(r.trials.len() as u32, "the reversal list");
    }
    if r.finished != s.staircase().finished() {
        return bad(r.trials.len() as u32, "`finished`");
    }
    let th = s.staircase().threshold();
    let same = match (th, r.threshold) {
        (None, None) => true,
        (Some(a), Some(b)) => (a - b).abs() <= 1e-12,
        _ => false,
    };
    if !same {
        return bad(r.trials.len() as u32, "the threshold");
    }
    Ok(th)
}

/// One participant in an [`Analysis`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParticipantSummary {
    /// Label.
    pub participant: String,
    /// Seed.
    pub seed: u32,
    /// Trials answered.
    pub trials: usize,
    /// Share answered correctly.
    pub correct_share: f64,
    /// Reversal `t_L` values.
    pub reversals_t_l: Vec<f64>,
    /// Threshold (mean of the last reversals), if reached.
    pub threshold: Option<f64>,
    /// Whether the run ended normally.
    pub finished: bool,
    /// Median response time.
    pub median_response_ms: Option<f64>,
}

/// The analysis of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// Per participant, in input order.
    pub participants: Vec<ParticipantSummary>,
    /// Mean threshold over participants with one.
    pub mean: Option<f64>,
    /// Smallest threshold.
    pub min: Option<f64>,
    /// Largest threshold.
    pub max: Option<f64>,
    /// Weibull psychometric function fitted to every trial.
    pub psychometric: Option<Psychometric>,
    /// Its 70.7 %-correct point (the staircase's target).
    pub psychometric_t70: Option<f64>,
    /// Log-normal JND model fitted to the thresholds (two or more needed).
    pub model: Option<Model>,
    /// Notes: mixed studies, unfinished runs.
    pub warnings: Vec<String>,
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 0 {
        0.5 * (v[m - 1] + v[m])
    } else {
        v[m]
    })
}

/// Analyses parsed results (see [`parse_results`]).
pub fn analyze(results: &[Results]) -> Result<Analysis> {
    if results.is_empty() {
        return Err(Error::InvalidArgument("no results to analyse".into()));
    }
    let mut warnings = Vec::new();
    let mut ids: Vec<&str> = results.iter().map(|r| r.study_id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() > 1 {
        warnings.push(format!(
            "results come from {} different study pages: {}",
            ids.len(),
            ids.join(", ")
        ));
    }
    let mut participants = Vec::with_capacity(results.len());
    let mut pooled = Vec::new();
    let mut thresholds = Vec::new();
    for r in results {
        let th = replay(r)?;
        if !r.finished {
            warnings.push(format!("participant {} did not finish", r.participant));
        }
        let correct = r.trials.iter().filter(|t| t.correct).count();
        pooled.extend(r.trials.iter().map(|t| (t.t_l, t.correct)));
        let mut rts: Vec<f64> = r
            .trials
            .iter()
            .map(|t| t.response_ms)
            .filter(|v| v.is_finite())
            .collect();
        if let Some(t) = th {
            thresholds.push(t);
        }
        participants.push(ParticipantSummary {
            participant: r.participant.clone(),
            seed: r.seed,
            trials: r.trials.len(),
            correct_share: correct as f64 / r.trials.len().max(1) as f64,
            reversals_t_l: r.reversals.iter().map(|&l| r.config.t_l(l)).collect(),
            threshold: th,
            finished: r.finished,
            median_response_ms: median(&mut rts),
        });
    }
    let (mean, min, max) = if thresholds.is_empty() {
        (None, None, None)
    } else {
        (
            Some(thresholds.iter().sum::<f64>() / thresholds.len() as f64),
            thresholds.iter().copied().reduce(f64::min),
            thresholds.iter().copied().reduce(f64::max),
        )
    };
    let psychometric = Psychometric::fit(&pooled).ok();
    let psychometric_t70 = psychometric.and_then(|p| p.t_at(std::f64::consts::FRAC_1_SQRT_2));
    let model = Model::fit_thresholds(
        &thresholds,
        &format!(
            "maximum-likelihood log-normal fit to {} participants' staircase thresholds",
            thresholds.len()
        ),
    )
    .ok();
    Ok(Analysis {
        participants,
        mean,
        min,
        max,
        psychometric,
        psychometric_t70,
        model,
        warnings,
    })
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.4}"))
}

impl Analysis {
    /// The analysis as pretty-printed JSON.
    pub fn to_json(&self) -> Result<String> {
        let mut s = serde_json::to_string_pretty(self)?;
        s.push('\n');
        Ok(s)
    }

    /// A plain-text report.
    pub fn report(&self) -> String {
        let mut s = String::new();
        s.push_str("participant          trials  correct  threshold  reversals (t_L)\n");
        for p in &self.participants {
            let rev: Vec<String> = p.reversals_t_l.iter().map(|t| format!("{t:.3}")).collect();
            s.push_str(&format!(
                "{:<20} {:>6}  {:>6.1}%  {:>9}  {}{}\n",
                p.participant,
                p.trials,
                100.0 * p.correct_share,
                fmt_opt(p.threshold),
                rev.join(" "),
                if p.finished { "" } else { "  (unfinished)" }
            ));
        }
        s.push_str(&format!(
            "threshold t_L: mean {}  min {}  max {}  ({} of {} participants)\n",
            fmt_opt(self.mean),
            fmt_opt(self.min),
            fmt_opt(self.max),
            self.participants
                .iter()
                .filter(|p| p.threshold.is_some())
                .count(),
            self.participants.len()
        ));
        if let Some(p) = &self.psychometric {
            s.push_str(&format!(
                "psychometric (Weibull, 2AFC, lapse {:.2}, {} trials): alpha {:.4}  beta {:.2}  70.7% point {}\n",
                p.lapse,
                p.trials,
                p.alpha,
                p.beta,
                fmt_opt(self.psychometric_t70)
            ));
        }
        if let Some(m) = &self.model {
            s.push_str(&format!(
                "JND model (log-normal thresholds): mu {:.4}  sigma {:.4}; share noticing at t_L 0.010: {:.0}%, 0.012: {:.0}%, 0.016: {:.0}%\n",
                m.mu,
                m.sigma,
                100.0 * m.share_noticing(0.010),
                100.0 * m.share_noticing(0.012),
                100.0 * m.share_noticing(0.016)
            ));
        }
        for w in &self.warnings {
            s.push_str(&format!("warning: {w}\n"));
        }
        s
    }
}
