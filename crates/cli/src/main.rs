//! The `mocap` command-line tool: inspect, convert (and, as the codec
//! stages land, encode/decode) motion-capture clips.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use mocap_io::{clip, Limits};

#[derive(Parser)]
#[command(
    name = "mocap",
    version,
    about = "Motion-capture codec tools (ASF/AMC and BVH)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print format, joints, DOFs, frames, frame rate, duration and raw size of a clip.
    Inspect {
        /// A `.bvh` or `.amc` file.
        file: PathBuf,
        /// Skeleton of an AMC file (default: the only .asf in its folder).
        #[arg(long)]
        asf: Option<PathBuf>,
        /// Frame rate of an AMC file (default 120; 60 for CMU subjects 60, 61, 79, 88).
        #[arg(long)]
        fps: Option<f64>,
    },
    /// Convert between AMC and BVH (or rewrite in the same format).
    Convert {
        /// Input `.bvh` or `.amc`.
        input: PathBuf,
        /// Output `.bvh` or `.amc`.
        #[arg(short, long)]
        output: PathBuf,
        /// Skeleton of an AMC input.
        #[arg(long)]
        asf: Option<PathBuf>,
        /// Frame rate of an AMC input.
        #[arg(long)]
        fps: Option<f64>,
        /// Where to write the skeleton of an AMC output (default: OUT with .asf).
        #[arg(long)]
        skeleton_out: Option<PathBuf>,
    },
}

fn check_fps(fps: Option<f64>) -> Result<()> {
    if let Some(f) = fps {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps must be a positive number, got {f}");
        }
    }
    Ok(())
}

fn load(file: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<clip::Clip> {
    check_fps(fps)?;
    let c = clip::load(file, asf, fps, &Limits::default())
        .with_context(|| format!("cannot load {}", file.display()))?;
    for w in &c.warnings {
        eprintln!("warning: {}: {w}", file.display());
    }
    Ok(c)
}

fn inspect(file: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<()> {
    let c = load(file, asf, fps)?;
    let s = &c.skeleton;
    let m = &c.motion;
    let rot: usize = s.joints.iter().map(|j| j.rotation_dofs()).sum();
    let dofs = s.channel_count();
    println!("file:      {}", file.display());
    println!("format:    {}", c.format);
    println!(
        "joints:    {} ({} with rotation DOFs)",
        s.joints.len(),
        s.joints.iter().filter(|j| j.rotation_dofs() > 0).count()
    );
    println!(
        "DOFs:      {dofs} ({rot} rotational, {} translational)",
        dofs - rot
    );
    println!("frames:    {}", m.frame_count());
    println!("fps:       {}", m.fps);
    println!("duration:  {:.3} s", m.duration());
    println!(
        "raw size:  {} bytes ({dofs} DOF values x 4 bytes x {} frames)",
        m.raw_bytes(),
        m.frame_count()
    );
    match s.units.cm_per_unit() {
        Some(cm) => println!("units:     1 length unit = {cm:.4} cm"),
        None => println!("units:     length unit not stated by the file"),
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Inspect { file, asf, fps } => inspect(&file, asf.as_deref(), fps),
        Cmd::Convert {
            input,
            output,
            asf,
            fps,
            skeleton_out,
        } => {
            let c = load(&input, asf.as_deref(), fps)?;
            let written = clip::save(&output, &c.skeleton, &c.motion, skeleton_out.as_deref())
                .with_context(|| format!("cannot write {}", output.display()))?;
            for p in written {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
    }
}

/// The error chain on one line, skipping causes already spelled out by the
/// message before them.
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if out.contains(&c) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&c);
    }
    out
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}
