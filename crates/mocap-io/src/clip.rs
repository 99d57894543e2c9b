//! Loading and saving whole clips by file extension: `.bvh`, or `.amc` with
//! its `.asf` skeleton.

use std::path::{Path, PathBuf};

use crate::error::{Error, Format, Limits, Result, Warning};
use crate::model::{Convention, Motion, Skeleton};
use crate::{amc, asf, bvh, convert};

/// CMU subjects recorded at 60 fps; the rest of the CMU database is 120 fps.
pub const CMU_60FPS_SUBJECTS: [&str; 4] = ["60", "61", "79", "88"];

/// Default AMC frame rate when none is given: 120 fps, except 60 for the CMU
/// subjects in [`CMU_60FPS_SUBJECTS`] (recognised by an `NN_MM.amc` file name).
pub fn default_amc_fps(path: &Path) -> f64 {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let subject = stem.split('_').next().unwrap_or("");
    if stem.contains('_') && CMU_60FPS_SUBJECTS.contains(&subject) {
        60.0
    } else {
        120.0
    }
}

/// A skeleton with its motion, as read from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Format of the motion file.
    pub format: Format,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// The motion.
    pub motion: Motion,
    /// Oddities the parser accepted.
    pub warnings: Vec<Warning>,
}

/// Format implied by a file extension.
pub fn format_of(path: &Path) -> Option<Format> {
    match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
        "bvh" => Some(Format::Bvh),
        "amc" => Some(Format::Amc),
        "asf" => Some(Format::Asf),
        _ => None,
    }
}

/// Finds the skeleton of an AMC file: `asf` if given, else in the AMC's
/// directory `<stem>.asf`, the CMU subject's `<NN>.asf` for `NN_MM.amc`, or
/// the only `.asf` there.
pub fn find_asf(amc_path: &Path, asf: Option<&Path>) -> Result<PathBuf> {
    if let Some(a) = asf {
        return Ok(a.to_path_buf());
    }
    if let Err(e) = std::fs::metadata(amc_path) {
        return Err(Error::Io {
            path: Some(amc_path.to_path_buf()),
            source: e,
        });
    }
    let dir = amc_path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let rd = std::fs::read_dir(dir).map_err(|e| Error::Io {
        path: Some(dir.to_path_buf()),
        source: e,
    })?;
    let mut found: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| format_of(p) == Some(Format::Asf))
        .collect();
    found.sort();
    // Prefer `<stem>.asf`, then the CMU subject's `<NN>.asf` for `NN_MM.amc`.
    let stem = amc_path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let subject = stem.split('_').next().unwrap_or(stem);
    for want in [stem, subject] {
        if let Some(p) = found
            .iter()
            .find(|p| p.file_stem().and_then(|s| s.to_str()) == Some(want))
        {
            return Ok(p.clone());
        }
    }
    match found.len() {
        1 => Ok(found.remove(0)),
        0 => Err(Error::InvalidArgument(format!(
            "no .asf skeleton next to {}; pass one with --asf",
            amc_path.display()
        ))),
        n => Err(Error::InvalidArgument(format!(
            "{n} .asf files next to {}; pass one with --asf",
            amc_path.display()
        ))),
    }
}

/// Loads a clip: a `.bvh`, or an `.amc` with its skeleton (see [`find_asf`])
/// at `fps` (default: [`default_amc_fps`]).
pub fn load(
    path: &Path,
    asf_path: Option<&Path>,
    fps: Option<f64>,
    limits: &Limits,
) -> Result<Clip> {
    match format_of(path) {
        Some(Format::Bvh) => {
            let b = bvh::read(path, limits)?;
            Ok(Clip {
                format: Format::Bvh,
                skeleton: b.skeleton,
                motion: b.motion,
                warnings: b.warnings,
            })
        }
        Some(Format::Amc) => {
            let ap = find_asf(path, asf_path)?;
            let skeleton = asf::read(&ap, limits)?;
            let fps = fps.unwrap_or_else(|| default_amc_fps(path));
            let motion = amc::read(path, &skeleton, fps, limits)?;
            Ok(Clip {
                format: Format::Amc,
                skeleton,
                motion,
                warnings: Vec::new(),
            })
        }
        _ => Err(Error::InvalidArgument(format!(
            "{}: unknown motion file extension (expected .bvh or .amc)",
            path.display()
        ))),
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::Io {
        path: Some(path.to_path_buf()),
        source: e,
    })
}

/// Saves a clip to `path` (`.bvh` or `.amc`), converting the skeleton model
/// when needed. For `.amc` the skeleton goes to `asf_out`, or next to the AMC
/// with the extension `.asf`. Returns the paths written.
pub fn save(
    path: &Path,
    skeleton: &Skeleton,
    motion: &Motion,
    asf_out: Option<&Path>,
) -> Result<Vec<PathBuf>> {
    match format_of(path) {
        Some(Format::Bvh) => {
            let text = match skeleton.convention {
                Convention::Bvh => bvh::write(skeleton, motion)?,
                Convention::Acclaim => {
                    let (s, m) = convert::acclaim_to_bvh(skeleton, motion)?;
                    bvh::write(&s, &m)?
                }
            };
            write_file(path, &text)?;
            Ok(vec![path.to_path_buf()])
        }
        Some(Format::Amc) => {
            let (s, m) = match skeleton.convention {
                Convention::Acclaim => (skeleton.clone(), motion.clone()),
                Convention::Bvh => convert::bvh_to_acclaim(skeleton, motion)?,
            };
            let ap = asf_out.map_or_else(|| path.with_extension("asf"), Path::to_path_buf);
            write_file(&ap, &asf::write(&s)?)?;
            write_file(path, &amc::write(&s, &m)?)?;
            Ok(vec![ap, path.to_path_buf()])
        }
        _ => Err(Error::InvalidArgument(format!(
            "{}: unknown output extension (expected .bvh or .amc)",
            path.display()
        ))),
    }
}
