//! Project automation tasks: `cargo xtask <task>`.
//!
//! - `train-default-db [--data DIR] [-o PATH]`: trains the default primitive
//!   database from the paper's training clips (61_04, 02_02, and 05_20 in place
//!   of 94_01, which exists here only as BVH of another skeleton) and writes
//!   it (default `crates/codec/assets/default.mcdb`), then the stream
//!   packets' entropy models trained with it, beside it (`default.mcsm`), and
//!   the containers' payload models (`default.mcpm`, and `default-s32.mcpm`
//!   for windows of the paper's 32 frames).
//! - `ratio-table [--data DIR] [--runs N] [--threads N] [--manifest PATH]`:
//!   reproduces the paper's Tables 1 and 2 and the delay figures for the
//!   clips of `xtask/clips.toml`, with baselines and ablations; prints the
//!   markdown, writes it into `docs/results.md` and the plots into
//!   `docs/plots/`. `--runs 0` skips timing (and then runs clips on
//!   `--threads` threads, default 2).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use xtask::manifest::Manifest;
use xtask::{data_dir, plots, ratio, report, train, workspace_root};

/// `cargo xtask <task>`.
#[derive(Parser)]
#[command(
    name = "xtask",
    bin_name = "cargo xtask",
    about = "Project automation tasks"
)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

/// The tasks.
#[derive(Subcommand)]
enum Task {
    /// Train the default primitive database and the stream models beside it.
    TrainDefaultDb(TrainArgs),
    /// Reproduce the paper's tables, baselines and plots into `docs/`.
    RatioTable(RatioArgs),
}

/// Options of `train-default-db`.
#[derive(Args)]
struct TrainArgs {
    /// Motion data directory (default: `MOCAP_DATA`, else `../shared/mocap`).
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Database file to write (default `crates/codec/assets/default.mcdb`);
    /// the stream models go beside it with extension `.mcsm`, the payload
    /// models with `.mcpm` (the short-window ones as `<stem>-s32.mcpm`).
    #[arg(short, long, value_name = "PATH")]
    output: Option<PathBuf>,
}

/// Options of `ratio-table`.
#[derive(Args)]
struct RatioArgs {
    /// Motion data directory (default: `MOCAP_DATA`, else `../shared/mocap`).
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Timed runs per median; 0 skips timing.
    #[arg(long, value_name = "N", default_value_t = 5)]
    runs: usize,
    /// Threads the clips run on when `--runs 0` (timed runs stay on one).
    #[arg(long, value_name = "N", default_value_t = 2)]
    threads: usize,
    /// Clip manifest (default `xtask/clips.toml`).
    #[arg(long, value_name = "PATH")]
    manifest: Option<PathBuf>,
}

fn train_default_db(args: TrainArgs) -> Result<()> {
    let data = data_dir(args.data)?;
    let out = args
        .output
        .unwrap_or_else(|| workspace_root().join("crates/codec/assets/default.mcdb"));
    let db = train::train_default_db(&data)?;
    let bytes = db.to_bytes();
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&out, &bytes)?;
    let prims: usize = db.joints().iter().map(|j| j.primitive_count()).sum();
    println!(
        "wrote {} ({} bytes, {} joints, {} primitives, fingerprint {:016x})",
        out.display(),
        bytes.len(),
        db.joint_count(),
        prims,
        db.fingerprint()
    );
    // The stream models and the containers' payload models are trained with
    // the database just written, beside it.
    write_models(
        &out.with_extension("mcsm"),
        &train::train_default_stream_models(&data, &db)?,
    )?;
    write_models(
        &out.with_extension("mcpm"),
        &train::train_default_payload_models(&data, &db)?,
    )?;
    write_models(
        &out.with_file_name(short_window_name(&out)),
        &train::train_short_window_payload_models(&data, &db)?,
    )
}

/// The short-window payload models' file beside the database `db`
/// (`default.mcdb` -> `default-s32.mcpm`).
fn short_window_name(db: &std::path::Path) -> String {
    let stem = db.file_stem().and_then(|s| s.to_str()).unwrap_or("default");
    format!("{stem}-s32.mcpm")
}

/// Writes trained entropy models to `path` and says so.
fn write_models(path: &std::path::Path, models: &mocap_codec::stream::StreamModels) -> Result<()> {
    let bytes = models.to_bytes();
    std::fs::write(path, &bytes)?;
    println!(
        "wrote {} ({} bytes, fingerprint {:016x})",
        path.display(),
        bytes.len(),
        models.fingerprint()
    );
    Ok(())
}

fn ratio_table(args: RatioArgs) -> Result<()> {
    let (runs, threads) = (args.runs, args.threads);
    let data = data_dir(args.data)?;
    let manifest_path = args.manifest.unwrap_or_else(xtask::manifest::default_path);
    let manifest = Manifest::load(&manifest_path)?;
    let root = workspace_root();
    let opts = ratio::Options {
        data: data.clone(),
        manifest,
        runs,
        threads,
        scratch: root.join("target/ratio-table"),
    };
    eprintln!(
        "ratio-table: data {}, {} timed runs per median",
        data.display(),
        opts.runs
    );
    let table = ratio::run(&opts)?;
    let docs = root.join("docs");
    let plot_files = plots::write(&table, &docs.join("plots"))?;
    let links: Vec<(String, String)> = plot_files
        .into_iter()
        .map(|(title, f)| (title, format!("plots/{f}")))
        .collect();
    let md = report::markdown(&table, &links);
    println!("{md}");
    let results = docs.join("results.md");
    let old = std::fs::read_to_string(&results).ok();
    std::fs::write(&results, report::splice(old.as_deref(), &md))
        .with_context(|| format!("writing {}", results.display()))?;
    eprintln!(
        "wrote {} and {} ({:.0} s)",
        results.display(),
        docs.join("plots").display(),
        table.elapsed.as_secs_f64()
    );
    if !table.db.matches_training() {
        eprintln!(
            "warning: the embedded database differs from one trained from the manifest's \
             training clips; run `cargo xtask train-default-db`"
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::TrainDefaultDb(a) => train_default_db(a),
        Task::RatioTable(a) => ratio_table(a),
    }
}
