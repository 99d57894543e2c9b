//! Project automation tasks: `cargo xtask <task>`.
//!
//! - `train-default-db [--data DIR] [-o PATH]`: trains the default primitive
//!   database from the paper's training clips (61_04, 02_02, and 05_20 in place
//!   of 94_01, which exists here only as BVH of another skeleton) and writes
//!   it (default `crates/codec/assets/default.mcdb`), then the stream
//!   packets' entropy models trained with it, beside it (`default.mcsm`).
//! - `ratio-table [--data DIR] [--runs N] [--threads N] [--manifest PATH]`:
//!   reproduces the paper's Tables 1 and 2 and the delay figures for the
//!   clips of `xtask/clips.toml`, with baselines and ablations; prints the
//!   markdown, writes it into `docs/results.md` and the plots into
//!   `docs/plots/`. `--runs 0` skips timing (and then runs clips on
//!   `--threads` threads, default 2).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use xtask::manifest::Manifest;
use xtask::{data_dir, plots, ratio, report, train, workspace_root};

const USAGE: &str = "usage: cargo xtask train-default-db [--data DIR] [-o PATH]\n       \
                     cargo xtask ratio-table [--data DIR] [--runs N] [--threads N] [--manifest PATH]";

struct Args(Vec<String>);

impl Args {
    fn value(&self, name: &str) -> Result<Option<&str>> {
        match self.0.iter().position(|a| a == name) {
            None => Ok(None),
            Some(i) => match self.0.get(i + 1) {
                Some(v) => Ok(Some(v.as_str())),
                None => bail!("{name} needs a value\n{USAGE}"),
            },
        }
    }
    fn path(&self, name: &str) -> Result<Option<PathBuf>> {
        Ok(self.value(name)?.map(PathBuf::from))
    }
    fn number(&self, name: &str, default: usize) -> Result<usize> {
        match self.value(name)? {
            None => Ok(default),
            Some(v) => v
                .parse()
                .with_context(|| format!("{name} {v}: not a number")),
        }
    }
    fn check(&self, known: &[&str]) -> Result<()> {
        let mut it = self.0.iter();
        while let Some(a) = it.next() {
            if !known.contains(&a.as_str()) {
                bail!("unknown argument `{a}`\n{USAGE}");
            }
            it.next();
        }
        Ok(())
    }
}

fn train_default_db(args: &Args) -> Result<()> {
    args.check(&["--data", "-o"])?;
    let data = data_dir(args.path("--data")?)?;
    let out = args
        .path("-o")?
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
    // The stream models are trained with the database just written, beside it.
    let models = train::train_default_stream_models(&data, &db)?;
    let m_out = out.with_extension("mcsm");
    let m_bytes = models.to_bytes();
    std::fs::write(&m_out, &m_bytes)?;
    println!(
        "wrote {} ({} bytes, fingerprint {:016x})",
        m_out.display(),
        m_bytes.len(),
        models.fingerprint()
    );
    Ok(())
}

fn ratio_table(args: &Args) -> Result<()> {
    args.check(&["--data", "--runs", "--threads", "--manifest"])?;
    let runs = args.number("--runs", 5)?;
    let threads = args.number("--threads", 2)?;
    let data = data_dir(args.path("--data")?)?;
    let manifest_path = args
        .path("--manifest")?
        .unwrap_or_else(xtask::manifest::default_path);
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
    let mut args = std::env::args().skip(1);
    let task = args.next().unwrap_or_default();
    let rest = Args(args.collect());
    match task.as_str() {
        "train-default-db" => train_default_db(&rest),
        "ratio-table" => ratio_table(&rest),
        _ => bail!("{USAGE}"),
    }
}
