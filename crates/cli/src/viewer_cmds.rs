//! `mocap view`, `mocap plot`, `mocap study` and `mocap jnd`: the viewer,
//! error figures and the paper's 2AFC perceptual study.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use mocap_codec::primitives::Database;
use mocap_codec::Settings;
use mocap_io::clip::{self, Clip};
use mocap_viewer::jnd::Model;
use mocap_viewer::staircase::Config;
use mocap_viewer::study::{self, StudyClip, StudyOptions};
use mocap_viewer::{Layout, Limits, PlotOptions, ViewOptions};

use crate::codec_args::{CodecArgs, Target};
use crate::common;

/// How `.amc` inputs find their skeleton and frame rate.
#[derive(Args, Clone)]
pub struct LoadArgs {
    /// ASF skeleton for .amc inputs (default: found next to the AMC).
    #[arg(long)]
    pub asf: Option<PathBuf>,
    /// Frame rate of .amc inputs (default: 60 for CMU subjects 60/61/79/88, else 120).
    #[arg(long)]
    pub fps: Option<f64>,
}

fn load(path: &Path, l: &LoadArgs) -> Result<Clip> {
    if let Some(f) = l.fps {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps must be a positive number, got {f}");
        }
    }
    clip::load(path, l.asf.as_deref(), l.fps, &mocap_io::Limits::default())
        .with_context(|| format!("cannot load {}", path.display()))
}

fn is_mcz(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()) == Some("mcz")
}

/// B of a comparison: a clip file, or an .mcz stream of A decoded with `db`.
fn load_b(a: &Clip, path: &Path, l: &LoadArgs, db: Option<&Database>) -> Result<Clip> {
    if is_mcz(path) {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        return Ok(mocap_viewer::codec::decode_with(a, db, &bytes)?);
    }
    load(path, l)
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .to_string()
}

/// Arguments of `mocap view`.
#[derive(Args)]
pub struct ViewCmd {
    /// Clip A (.amc or .bvh).
    pub a: PathBuf,
    /// Clip B (.amc, .bvh, or an .mcz stream of A); compared against A.
    pub b: Option<PathBuf>,
    /// Output HTML file.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Instead of B: compare A with itself encoded (with the codec options)
    /// and decoded at this t_L. Error colours are scaled to `--tl` and
    /// `--tu-ratio` (red at t_L lower body, t_U upper body).
    #[arg(long, value_name = "T_L", conflicts_with = "b")]
    pub encode: Option<f64>,
    /// Start with B drawn over A instead of side by side.
    #[arg(long)]
    pub overlay: bool,
    #[command(flatten)]
    pub load: LoadArgs,
    // Last: its help heading would also cover any option declared after it.
    #[command(flatten)]
    pub(crate) codec: CodecArgs,
}

/// Runs `mocap view`.
pub fn run_view(c: &ViewCmd) -> Result<()> {
    let a = load(&c.a, &c.load)?;
    // The database is loaded only when something is encoded or decoded.
    let needs_db = c.encode.is_some() || c.b.as_deref().is_some_and(is_mcz);
    let chosen = if needs_db {
        Some(common::choose_database(&c.codec.db)?)
    } else {
        None
    };
    let chosen_db = chosen.as_ref().and_then(|ch| ch.db.as_ref());
    let (b, label_b) = match (&c.b, c.encode) {
        (Some(p), _) => (Some(load_b(&a, p, &c.load, chosen_db)?), stem(p)),
        (None, Some(t)) => {
            let db = match &chosen {
                Some(ch) => common::fitted_database(ch, &a.skeleton, &c.a)?.0,
                None => None,
            };
            let settings = c.codec.settings(Target::Container)?.with_t_l(t);
            (
                Some(mocap_viewer::codec::roundtrip_with(&a, db, settings)?.0),
                format!("decoded, t_L = {t}"),
            )
        }
        (None, None) => (None, String::new()),
    };
    let opts = ViewOptions {
        title: match &b {
            Some(_) => format!("{} vs {label_b}", stem(&c.a)),
            None => stem(&c.a),
        },
        labels: [stem(&c.a), label_b],
        t_l: c.codec.tl,
        t_u_ratio: c.codec.tu_ratio,
        layout: if c.overlay {
            Layout::Overlay
        } else {
            Layout::Side
        },
        ..ViewOptions::default()
    };
    let page = mocap_viewer::view_page(&a, b.as_ref(), &opts)?;
    std::fs::write(&c.out, &page).with_context(|| format!("cannot write {}", c.out.display()))?;
    println!("wrote {} ({} bytes)", c.out.display(), page.len());
    Ok(())
}

/// Arguments of `mocap plot`.
#[derive(Args)]
pub struct PlotCmd {
    /// Clip A (the reference).
    pub a: PathBuf,
    /// Clip B (.amc, .bvh, or an .mcz stream of A).
    pub b: PathBuf,
    /// Output figure (.svg).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Draw t_L and t_U = RATIO x t_L (`--tu-ratio`) as reference lines.
    #[arg(long)]
    pub tl: Option<f64>,
    /// t_U as a multiple of t_L for the reference lines.
    #[arg(long, value_name = "RATIO", default_value_t = Settings::default().thresholds.t_u_ratio)]
    pub tu_ratio: f64,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// Runs `mocap plot`.
pub fn run_plot(c: &PlotCmd) -> Result<()> {
    let a = load(&c.a, &c.load)?;
    let db = if is_mcz(&c.b) {
        Some(common::builtin_database()?)
    } else {
        None
    };
    let b = load_b(&a, &c.b, &c.load, db.as_ref())?;
    let opts = PlotOptions {
        title: format!(
            "{} vs {}: per-joint error over time",
            stem(&c.a),
            stem(&c.b)
        ),
        t_l: c.tl,
        t_u_ratio: c.tu_ratio,
        ..PlotOptions::default()
    };
    mocap_viewer::plot_errors_with(&a, &b, &c.out, &opts)?;
    println!("wrote {}", c.out.display());
    Ok(())
}

/// `mocap study` subcommands.
#[derive(Subcommand)]
pub enum StudyCmd {
    /// Encode clips at every t_L of the staircase grid and write a self-contained study page.
    Prepare {
        /// Clips (.amc or .bvh); trials alternate between them.
        #[arg(required = true)]
        clips: Vec<PathBuf>,
        /// Output directory (index.html, manifest.json).
        #[arg(short, long)]
        out: PathBuf,
        /// Seconds of each clip to show (0: whole clip).
        #[arg(long, default_value_t = 8.0)]
        seconds: f64,
        /// Start of the excerpt in seconds.
        #[arg(long, default_value_t = 0.0)]
        start: f64,
        /// Reversals that end a run.
        #[arg(long, default_value_t = 10)]
        reversals: u32,
        /// Trials that end a run regardless.
        #[arg(long, default_value_t = 120)]
        max_trials: u32,
        /// Encode without the default primitive database.
        #[arg(long)]
        no_db: bool,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Per-participant thresholds, mean/min/max, psychometric and JND fits.
    Analyze {
        /// Results files downloaded from the study page.
        #[arg(required = true)]
        results: Vec<PathBuf>,
        /// Also write the analysis as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the fitted JND model (for `mocap jnd --model`).
        #[arg(long)]
        model_out: Option<PathBuf>,
    },
}

/// Runs `mocap study ...`.
pub fn run_study(c: &StudyCmd) -> Result<()> {
    match c {
        StudyCmd::Prepare {
            clips,
            out,
            seconds,
            start,
            reversals,
            max_trials,
            no_db,
            load: l,
        } => {
            let clips = clips
                .iter()
                .map(|p| {
                    Ok(StudyClip {
                        name: stem(p),
                        clip: load(p, l)?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let opts = StudyOptions {
                config: Config {
                    reversals: *reversals,
                    max_trials: *max_trials,
                    ..Config::paper()
                },
                start_seconds: *start,
                max_seconds: if *seconds > 0.0 { Some(*seconds) } else { None },
                use_database: !no_db,
                ..StudyOptions::default()
            };
            let p = study::prepare(&clips, out, &opts)?;
            println!(
                "wrote {} ({} bytes) and {}; study id {}",
                p.page.display(),
                p.page_bytes,
                p.manifest_path.display(),
                p.manifest.study_id
            );
            Ok(())
        }
        StudyCmd::Analyze {
            results,
            json,
            model_out,
        } => {
            let rs = results
                .iter()
                .map(|p| study::load_results(p, &Limits::default()).map_err(anyhow::Error::from))
                .collect::<Result<Vec<_>>>()?;
            let an = study::analyze(&rs)?;
            print!("{}", an.report());
            if let Some(p) = json {
                std::fs::write(p, an.to_json()?)?;
            }
            if let Some(p) = model_out {
                let Some(m) = &an.model else {
                    bail!("need two or more thresholds to fit a JND model")
                };
                std::fs::write(p, m.to_json()?)?;
            }
            Ok(())
        }
    }
}

/// Arguments of `mocap jnd`.
#[derive(Args)]
pub struct JndCmd {
    /// t_L to evaluate.
    #[arg(long)]
    pub tl: f64,
    /// JND model JSON from `mocap study analyze --model-out` (default: the paper approximation).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Runs `mocap jnd`.
pub fn run_jnd(c: &JndCmd) -> Result<()> {
    let m = match &c.model {
        Some(p) => Model::from_json(
            &std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?,
        )?,
        None => Model::paper(),
    };
    println!(
        "t_L {}: an estimated {:.1}% of viewers would notice the distortion\nmodel: {}",
        c.tl,
        100.0 * m.share_noticing(c.tl),
        m.label
    );
    Ok(())
}
