//! Batch mode of `mocap encode` and `mocap decode`: many files and
//! directories into an output directory that mirrors the input tree, clips
//! in parallel, one summary (or a JSON report) at the end.
//!
//! A command is in batch mode when it is given several inputs, a directory
//! among them, or `-o` names an existing directory; otherwise it is the
//! single-file command it always was. Each clip is coded exactly as in
//! single-file mode and its output written under a temporary name, then
//! renamed, so a failing clip leaves nothing behind and never stops the others.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

/// Options of batch mode, shared by `encode` and `decode`.
#[derive(Args, Clone, Debug, Default)]
#[command(
    next_help_heading = "Batch mode (several inputs, a directory, or -o an existing directory)"
)]
pub(crate) struct BatchArgs {
    /// Clips coded at once (default: the number of cores).
    #[arg(short, long, value_name = "N")]
    pub jobs: Option<usize>,
    /// No progress bar (it is shown only when stderr is a terminal anyway).
    #[arg(short, long)]
    pub quiet: bool,
    /// Print one JSON document (every clip and the summary) on stdout
    /// instead of the summary.
    #[arg(long)]
    pub json: bool,
}

impl BatchArgs {
    /// Rejects the options that only batch mode can honour.
    pub(crate) fn check_single(&self) -> Result<()> {
        if self.json {
            bail!(
                "--json applies to batch mode (several inputs, a directory, or -o an existing directory)"
            );
        }
        Ok(())
    }
}

/// Whether the command line selects batch mode.
pub(crate) fn is_batch(inputs: &[PathBuf], output: &Path) -> bool {
    inputs.len() > 1 || inputs.iter().any(|p| p.is_dir()) || output.is_dir()
}

/// One input file and where its output goes.
#[derive(Debug, Clone)]
pub(crate) struct Job {
    /// The input as the user would name it (an argument, or a path found
    /// below a directory argument).
    pub input: PathBuf,
    /// Output path below the output directory, before the output extension.
    pub rel: PathBuf,
    /// Why the file cannot be processed, found while planning.
    pub problem: Option<String>,
}

/// The files of `inputs`: files as given, directories walked recursively in
/// sorted order for files with one of the extensions `pick` (lower case,
/// compared case-insensitively). Output paths are relative to the deepest
/// directory holding every input, so the output tree mirrors the input
/// tree. Symbolic links to directories are not followed (no cycles).
pub(crate) fn plan(inputs: &[PathBuf], pick: &[&str]) -> Result<Vec<Job>> {
    // (input, canonical directory it lies in, path below that directory,
    // problem found)
    let mut found: Vec<(PathBuf, PathBuf, PathBuf, Option<String>)> = Vec::new();
    for arg in inputs {
        if arg.is_dir() {
            match std::fs::canonicalize(arg) {
                Ok(base) => {
                    let mut files = Vec::new();
                    walk(arg, Path::new(""), pick, &mut files);
                    for (path, rel, problem) in files {
                        found.push((path, base.clone(), rel, problem));
                    }
                }
                Err(e) => found.push((arg.clone(), arg.clone(), arg.clone(), Some(e.to_string()))),
            }
        } else {
            let name = PathBuf::from(arg.file_name().unwrap_or(arg.as_os_str()));
            let dir = std::fs::canonicalize(arg)
                .ok()
                .and_then(|p| p.parent().map(Path::to_path_buf))
                .unwrap_or_default();
            found.push((arg.clone(), dir, name, None));
        }
    }
    let root = common_dir(
        found
            .iter()
            .map(|f| f.1.as_path())
            .filter(|d| d.is_absolute()),
    );
    let mut jobs: Vec<(PathBuf, Job)> = found
        .into_iter()
        .map(|(input, dir, rel, problem)| {
            let below = dir.strip_prefix(&root).unwrap_or(Path::new(""));
            let canonical = dir.join(&rel);
            let rel = below.join(rel);
            (
                canonical,
                Job {
                    input,
                    rel,
                    problem,
                },
            )
        })
        .collect();
    jobs.sort_by(|a, b| a.1.rel.cmp(&b.1.rel).then_with(|| a.0.cmp(&b.0)));
    // The same file named twice (a directory and a file in it) is done once.
    jobs.dedup_by(|b, a| a.0 == b.0);
    let mut jobs: Vec<Job> = jobs.into_iter().map(|(_, j)| j).collect();
    // Inputs whose outputs would be the same file (`x.amc` and `x.bvh`):
    // the first keeps it, the others fail.
    let mut taken: HashMap<PathBuf, usize> = HashMap::new();
    for i in 0..jobs.len() {
        let key = jobs[i].rel.with_extension("");
        match taken.get(&key) {
            Some(&first) if jobs[i].problem.is_none() => {
                let msg = format!(
                    "its output would be that of {} (rename one of them)",
                    jobs[first].input.display()
                );
                jobs[i].problem = Some(msg);
            }
            Some(_) => {}
            None => {
                taken.insert(key, i);
            }
        }
    }
    if jobs.is_empty() {
        // Most likely a mistyped directory: succeeding on nothing would hide it.
        let exts: Vec<String> = pick.iter().map(|e| format!(".{e}")).collect();
        let list = match exts.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => exts.join(""),
        };
        bail!("no {list} files in the inputs");
    }
    Ok(jobs)
}

/// Files below `dir` (`rel` below the argument) with a picked extension.
fn walk(dir: &Path, rel: &Path, pick: &[&str], out: &mut Vec<(PathBuf, PathBuf, Option<String>)>) {
    let entries = match std::fs::read_dir(dir) {
        Ok(rd) => rd.collect::<std::io::Result<Vec<_>>>(),
        Err(e) => Err(e),
    };
    let mut entries = match entries {
        Ok(e) => e,
        Err(e) => {
            out.push((
                dir.to_path_buf(),
                rel.to_path_buf(),
                Some(format!("cannot read directory: {e}")),
            ));
            return;
        }
    };
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = e.path();
        let r = rel.join(e.file_name());
        let Ok(kind) = e.file_type() else { continue };
        if kind.is_dir() {
            walk(&path, &r, pick, out);
        } else if (kind.is_file() || (kind.is_symlink() && path.is_file()))
            && path
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| pick.contains(&x.to_ascii_lowercase().as_str()))
        {
            out.push((path, r, None));
        }
    }
}

/// The deepest directory that holds all of `dirs` (empty for none).
fn common_dir<'a>(mut dirs: impl Iterator<Item = &'a Path>) -> PathBuf {
    let Some(first) = dirs.next() else {
        return PathBuf::new();
    };
    let mut root = first.to_path_buf();
    for d in dirs {
        while !d.starts_with(&root) {
            if !root.pop() {
                return PathBuf::new();
            }
        }
    }
    root
}

/// What coding one clip produced: the files to write (output extension and
/// bytes, written in this order), its figures, parser warnings.
pub(crate) struct Done<T> {
    /// Output extension and bytes of each file.
    pub outputs: Vec<(&'static str, Vec<u8>)>,
    /// What the command reports of the clip.
    pub figures: T,
    /// Parser warnings.
    pub warnings: Vec<String>,
}

/// The outcome of one clip.
pub(crate) struct Outcome<T> {
    /// The input.
    pub input: PathBuf,
    /// The files written.
    pub outputs: Vec<PathBuf>,
    /// The figures, or why the clip failed (one line).
    pub result: std::result::Result<T, String>,
    /// Parser warnings.
    pub warnings: Vec<String>,
    /// Wall time of coding and writing this clip.
    pub seconds: f64,
}

/// A whole batch.
pub(crate) struct Batch<T> {
    /// One per job, in job order.
    pub outcomes: Vec<Outcome<T>>,
    /// Worker threads used.
    pub jobs: usize,
    /// Wall time of the coding and writing.
    pub seconds: f64,
}

/// Extensions of the files the commands write or read.
const FILE_EXTENSIONS: &[&str] = &["mcz", "mcs", "amc", "asf", "bvh"];

/// Runs `work` on every job on `--jobs` threads and writes the outputs
/// below `out_dir`; the outcomes come back in job order whatever the
/// number of threads.
pub(crate) fn run<T, F>(
    jobs: &[Job],
    out_dir: &Path,
    a: &BatchArgs,
    verb: &str,
    work: F,
) -> Result<Batch<T>>
where
    T: Send,
    F: Fn(&Path) -> Result<Done<T>> + Sync,
{
    // A missing `-o x.mcz` is more likely a slip than a wish for a
    // directory of that name.
    let file_like = out_dir
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| FILE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
    if (out_dir.exists() && !out_dir.is_dir()) || (!out_dir.exists() && file_like) {
        bail!(
            "-o {} must be a directory in batch mode (several inputs or a directory)",
            out_dir.display()
        );
    }
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let threads = match a.jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, usize::from),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let bar = if a.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(jobs.len() as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix} {bar:30} {pos}/{len} [{elapsed_precise}, eta {eta}] {wide_msg}",
        ) {
            b.set_style(style);
        }
        b.set_prefix(verb.to_string());
        b
    };
    let start = Instant::now();
    let outcomes = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let o = one(job, out_dir, &work);
                bar.set_message(job.rel.display().to_string());
                bar.inc(1);
                o
            })
            .collect::<Vec<_>>()
    });
    bar.finish_and_clear();
    Ok(Batch {
        outcomes,
        jobs: threads,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// One job: coded, its outputs written; any failure (a panic included)
/// kept in the outcome.
fn one<T, F>(job: &Job, out_dir: &Path, work: &F) -> Outcome<T>
where
    F: Fn(&Path) -> Result<Done<T>>,
{
    let mut o = Outcome {
        input: job.input.clone(),
        outputs: Vec::new(),
        result: Err(String::new()),
        warnings: Vec::new(),
        seconds: 0.0,
    };
    let start = Instant::now();
    if let Some(p) = &job.problem {
        o.result = Err(p.clone());
        return o;
    }
    let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&job.input)))
        .unwrap_or_else(|_| Err(anyhow!("internal error (the coder panicked)")));
    o.result = match done {
        Ok(d) => {
            o.warnings = d.warnings;
            let files: Vec<(PathBuf, Vec<u8>)> = d
                .outputs
                .into_iter()
                .map(|(ext, bytes)| (out_dir.join(job.rel.with_extension(ext)), bytes))
                .collect();
            match write_all(&files) {
                Ok(()) => {
                    o.outputs = files.into_iter().map(|f| f.0).collect();
                    Ok(d.figures)
                }
                Err(e) => Err(crate::one_line(&e)),
            }
        }
        Err(e) => Err(crate::one_line(&e)),
    };
    o.seconds = start.elapsed().as_secs_f64();
    o
}

/// Writes every file under a temporary name beside it, then renames them
/// all: a failure leaves none of them (and no temporary file) behind.
fn write_all(files: &[(PathBuf, Vec<u8>)]) -> Result<()> {
    let mut temps: Vec<PathBuf> = Vec::new();
    let result = (|| {
        for (path, bytes) in files {
            let dir = path.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let name = path.file_name().unwrap_or_default().to_string_lossy();
            let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
            temps.push(tmp.clone());
            std::fs::write(&tmp, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        for ((path, _), tmp) in files.iter().zip(&temps) {
            std::fs::rename(tmp, path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    })();
    if result.is_err() {
        for t in &temps {
            let _ = std::fs::remove_file(t);
        }
    }
    result
}

/// Prints the warnings and failures on stderr (in input order) and turns
/// the failures into the command's error, naming every failed file.
pub(crate) fn report_failures<T>(outcomes: &[Outcome<T>]) -> Result<()> {
    let mut failed = Vec::new();
    for o in outcomes {
        let name = o.input.display().to_string();
        for w in &o.warnings {
            eprintln!("warning: {name}: {w}");
        }
        if let Err(e) = &o.result {
            if e.contains(&name) {
                eprintln!("error: {e}");
            } else {
                eprintln!("error: {name}: {e}");
            }
            failed.push(name);
        }
    }
    if failed.is_empty() {
        return Ok(());
    }
    bail!(
        "{} of {} files failed: {}",
        failed.len(),
        outcomes.len(),
        failed.join(", ")
    )
}

/// `raw / x`, none for an empty `x`.
pub(crate) fn ratio_of(raw: u64, x: u64) -> Option<f64> {
    (x > 0).then(|| raw as f64 / x as f64)
}

/// The largest of a figure over the clips and the clip it belongs to.
#[derive(Debug, Default, Serialize, Clone)]
pub(crate) struct Worst {
    /// The figure.
    pub value: f64,
    /// The clip.
    pub input: String,
}

impl Worst {
    /// Keeps `value` if it is larger (the first clip wins ties).
    pub(crate) fn add(slot: &mut Option<Worst>, value: Option<f64>, input: &Path) {
        if let Some(v) = value {
            if slot.as_ref().map_or(true, |w| v > w.value) {
                *slot = Some(Worst {
                    value: v,
                    input: input.display().to_string(),
                });
            }
        }
    }

    /// `0.009993 (path)`, or `-`.
    pub(crate) fn show(slot: &Option<Worst>, unit: &str) -> String {
        slot.as_ref().map_or_else(
            || "-".to_string(),
            |w| format!("{:.6}{unit} ({})", w.value, w.input),
        )
    }
}

/// Prints a JSON document on stdout.
pub(crate) fn print_json<T: Serialize>(doc: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(doc).context("cannot write the JSON report")?;
    println!("{text}");
    Ok(())
}

/// The figure `x:1`, or `-`.
pub(crate) fn show_ratio(r: Option<f64>) -> String {
    r.map_or_else(|| "-".to_string(), |r| format!("{r:.1}:1"))
}
