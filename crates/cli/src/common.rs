//! Helpers shared by the commands: loading clips, skeletons and databases,
//! the progress counter and number formatting.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use mocap_codec::primitives::{self, Database};
use mocap_io::{asf, bvh, clip, Format, Limits, Motion, Skeleton};

use crate::DbArgs;

/// Rejects a non-positive or non-finite `--fps`.
pub(crate) fn check_fps(fps: Option<f64>) -> Result<()> {
    if let Some(f) = fps {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps must be a positive number, got {f}");
        }
    }
    Ok(())
}

/// Loads a `.bvh`, `.amc` or glTF clip, printing parser warnings to stderr.
pub(crate) fn load(file: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<clip::Clip> {
    load_with(file, asf, fps, None)
}

/// [`load`] choosing the animation of a glTF file (`NAME` or index; default
/// the first). For glTF, `fps` is the rate to resample at when the keys are
/// not on one uniform timeline.
pub(crate) fn load_with(
    file: &Path,
    asf: Option<&Path>,
    fps: Option<f64>,
    animation: Option<&str>,
) -> Result<clip::Clip> {
    let (c, warnings) = load_quiet(file, asf, fps, animation)?;
    for w in &warnings {
        eprintln!("warning: {}: {w}", file.display());
    }
    Ok(c)
}

/// [`load_with`] returning the reader's warnings instead of printing them
/// (batch mode reports them per clip).
pub(crate) fn load_quiet(
    file: &Path,
    asf: Option<&Path>,
    fps: Option<f64>,
    animation: Option<&str>,
) -> Result<(clip::Clip, Vec<String>)> {
    check_fps(fps)?;
    if mocap_gltf::is_gltf_path(file) {
        let opts = mocap_gltf::ReadOptions::default()
            .with_fps(fps)
            .with_animation(
                animation.map_or_else(Default::default, mocap_gltf::AnimationChoice::parse),
            );
        let g = mocap_gltf::read_file(file, &opts)
            .with_context(|| format!("cannot load {}", file.display()))?;
        let warnings = g.warnings.iter().map(|w| w.to_string()).collect();
        let c = clip::Clip {
            format: Format::Bvh,
            skeleton: g.skeleton,
            motion: g.motion,
            warnings: Vec::new(),
        };
        return Ok((c, warnings));
    }
    if animation.is_some() {
        bail!(
            "--animation applies to glTF inputs; {} is not one",
            file.display()
        );
    }
    let c = clip::load(file, asf, fps, &Limits::default())
        .with_context(|| format!("cannot load {}", file.display()))?;
    let warnings = c.warnings.iter().map(|w| w.to_string()).collect();
    Ok((c, warnings))
}

/// Saves a clip as `.bvh`, `.amc` (+ `.asf`) or `.glb` by the extension of
/// `path`; returns the paths written.
pub(crate) fn save(
    path: &Path,
    skeleton: &Skeleton,
    motion: &Motion,
    skeleton_out: Option<&Path>,
) -> Result<Vec<PathBuf>> {
    save_with(path, skeleton, motion, skeleton_out, None)
}

/// [`save`] with the centimetres per unit of a glTF output (metres there),
/// for skeletons that do not state their unit (default 1).
pub(crate) fn save_with(
    path: &Path,
    skeleton: &Skeleton,
    motion: &Motion,
    skeleton_out: Option<&Path>,
    cm_per_unit: Option<f64>,
) -> Result<Vec<PathBuf>> {
    if mocap_gltf::is_gltf_path(path) {
        if !path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
        {
            bail!("{}: glTF output is binary: use .glb", path.display());
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .map(str::to_string);
        if let Some(c) = cm_per_unit {
            if !(c.is_finite() && c > 0.0) {
                bail!("--cm-per-unit must be a positive number, got {c}");
            }
        }
        let opts = mocap_gltf::WriteOptions::default()
            .with_animation_name(name)
            .with_cm_per_unit(cm_per_unit);
        mocap_gltf::write_file(path, skeleton, motion, &opts)
            .with_context(|| format!("cannot write {}", path.display()))?;
        return Ok(vec![path.to_path_buf()]);
    }
    if cm_per_unit.is_some() {
        bail!("--cm-per-unit applies to .glb outputs");
    }
    clip::save(path, skeleton, motion, skeleton_out)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Loads a skeleton from an `.asf`, or the hierarchy of a `.bvh`.
pub(crate) fn load_skeleton(path: &Path) -> Result<Skeleton> {
    let s = match clip::format_of(path) {
        Some(Format::Asf) => asf::read(path, &Limits::default()),
        Some(Format::Bvh) => bvh::read(path, &Limits::default()).map(|b| b.skeleton),
        _ => bail!(
            "{}: a skeleton must be an .asf or .bvh file",
            path.display()
        ),
    };
    s.with_context(|| format!("cannot load skeleton {}", path.display()))
}

/// Reads a primitive database file.
pub(crate) fn read_database(path: &Path) -> Result<Database> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read database {}", path.display()))?;
    Database::from_bytes(&bytes, &primitives::Limits::default())
        .with_context(|| format!("cannot load database {}", path.display()))
}

/// The built-in database.
pub(crate) fn builtin_database() -> Result<Database> {
    mocap_codec::default_database().context("cannot load the built-in database")
}

/// A database with a description of where it came from.
pub(crate) struct ChosenDb {
    /// The database, if any.
    pub db: Option<Database>,
    /// `built-in`, the file name, or `none`.
    pub origin: String,
    /// Whether it was named explicitly with `--db`.
    pub explicit: bool,
}

/// The database the options select: `--db FILE`, none for `--no-db`, else
/// the built-in one.
pub(crate) fn choose_database(a: &DbArgs) -> Result<ChosenDb> {
    Ok(match (&a.db, a.no_db) {
        (_, true) => ChosenDb {
            db: None,
            origin: "none".into(),
            explicit: false,
        },
        (Some(p), false) => ChosenDb {
            db: Some(read_database(p)?),
            origin: p.display().to_string(),
            explicit: true,
        },
        (None, false) => ChosenDb {
            db: Some(builtin_database()?),
            origin: "built-in".into(),
            explicit: false,
        },
    })
}

/// The chosen database if it knows some of the skeleton's joints (an
/// explicitly named one that knows none is an error), with a line saying
/// what is used.
pub(crate) fn fitted_database<'a>(
    chosen: &'a ChosenDb,
    skel: &Skeleton,
    input: &Path,
) -> Result<(Option<&'a Database>, String)> {
    let map = mocap_codec::database_map(skel, chosen.db.as_ref());
    let fitted = map.iter().filter(|m| m.is_some()).count();
    Ok(match &chosen.db {
        None => (None, "none".to_string()),
        Some(_) if fitted == 0 && chosen.explicit => bail!(
            "database {} knows none of the joints of {} (matched by name and rotation DOF count); \
             use another --db or --no-db",
            chosen.origin,
            input.display()
        ),
        Some(_) if fitted == 0 => (
            None,
            "none (the built-in database knows none of these joints)".to_string(),
        ),
        Some(d) => (
            Some(d),
            format!(
                "{} (fingerprint {:016x}), primitives for {fitted} of {} joints",
                chosen.origin,
                d.fingerprint(),
                skel.joints.len()
            ),
        ),
    })
}

/// Where a centimetre scale came from.
pub(crate) fn cm_per_unit(over: Option<f64>, skel: &Skeleton) -> Result<(f64, &'static str)> {
    if let Some(c) = over {
        if !(c.is_finite() && c > 0.0) {
            bail!("--cm-per-unit must be a positive number, got {c}");
        }
        return Ok((c, "--cm-per-unit"));
    }
    Ok(match skel.units.cm_per_unit() {
        Some(c) => (c, "the ASF units"),
        None => (1.0, "default 1 for BVH"),
    })
}

/// A number with at most four decimals, trailing zeros dropped.
pub(crate) fn num(x: f64) -> String {
    let s = format!("{x:.4}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `raw / x` as `21.1:1`.
pub(crate) fn ratio(raw: u64, x: usize) -> String {
    if x == 0 {
        return "-".into();
    }
    format!("{:.1}:1", raw as f64 / x as f64)
}

/// Bits per frame of `bytes` over `frames`.
pub(crate) fn bits_per_frame(bytes: usize, frames: usize) -> f64 {
    if frames == 0 {
        0.0
    } else {
        bytes as f64 * 8.0 / frames as f64
    }
}

/// `1 packet`, `2 packets`.
pub(crate) fn plural(n: usize, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}

/// `part / whole` in percent, `-` for an empty whole.
pub(crate) fn percent(part: f64, whole: f64) -> String {
    if whole > 0.0 {
        format!("{:.1}%", 100.0 * part / whole)
    } else {
        "-".into()
    }
}

/// A one-line counter on stderr, shown only when stderr is a terminal so
/// logs and pipes stay clean.
pub(crate) struct Progress {
    what: &'static str,
    total: usize,
    done: usize,
    on: bool,
}

impl Progress {
    /// A counter over `total` items.
    pub(crate) fn new(what: &'static str, total: usize) -> Self {
        Progress {
            what,
            total,
            done: 0,
            on: std::io::stderr().is_terminal(),
        }
    }

    /// Shows that work on `item` starts.
    pub(crate) fn start(&mut self, item: &str) {
        if self.on {
            let mut e = std::io::stderr().lock();
            let _ = write!(
                e,
                "\r\x1b[2K{} {}/{}: {item}",
                self.what,
                self.done + 1,
                self.total
            );
            let _ = e.flush();
        }
        self.done += 1;
    }

    /// Shows a message in place of the counter.
    pub(crate) fn message(&self, msg: &str) {
        if self.on {
            let mut e = std::io::stderr().lock();
            let _ = write!(e, "\r\x1b[2K{msg}");
            let _ = e.flush();
        }
    }

    /// Clears the line.
    pub(crate) fn finish(&self) {
        if self.on {
            let mut e = std::io::stderr().lock();
            let _ = write!(e, "\r\x1b[2K");
            let _ = e.flush();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // An error path must not leave a half-drawn counter before `error: ...`.
        self.finish();
    }
}
