//! Project automation tasks: `cargo xtask <task>`.
//!
//! - `train-default-db [--data DIR] [-o PATH]`: trains the default primitive
//!   database from the paper's training clips (61_04, 02_02, and 05_20 in place
//!   of 94_01, which exists here only as BVH of another skeleton) and writes
//!   it (default `crates/codec/assets/default.mcdb`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use mocap_codec::{train_database, Settings, TrainingClip};
use mocap_io::{amc, asf, clip, Limits};
use mocap_primitives::TrainConfig;

/// The clips the default database is trained from (subject, clip).
pub const TRAINING_CLIPS: [(&str, &str); 3] = [("61", "61_04"), ("02", "02_02"), ("05", "05_20")];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn data_dir(arg: Option<PathBuf>) -> Result<PathBuf> {
    if let Some(d) = arg {
        return Ok(d);
    }
    match mocap_io::data::locate(&workspace_root()).map_err(anyhow::Error::msg)? {
        mocap_io::data::DataDir::Found(p) => Ok(p),
        mocap_io::data::DataDir::Absent(why) => bail!("no motion data: {why}; pass --data DIR"),
    }
}

/// Trains the default database from the shared clips.
pub fn train_default_db(data: &Path) -> Result<mocap_primitives::Database> {
    let mut loaded = Vec::new();
    for (subject, name) in TRAINING_CLIPS {
        let dir = data.join("cmu/asf-amc").join(subject);
        let s = asf::read(&dir.join(format!("{subject}.asf")), &Limits::default())?;
        let amc_path = dir.join(format!("{name}.amc"));
        let m = amc::read(
            &amc_path,
            &s,
            clip::default_amc_fps(&amc_path),
            &Limits::default(),
        )
        .with_context(|| format!("reading {}", amc_path.display()))?;
        loaded.push((name, s, m));
    }
    let clips: Vec<TrainingClip<'_>> = loaded
        .iter()
        .map(|(n, s, m)| TrainingClip {
            name: n,
            skeleton: s,
            motion: m,
        })
        .collect();
    let config = TrainConfig {
        seed: 0x6d6f_6361_7064_6231,
        ..TrainConfig::default()
    };
    Ok(train_database(&clips, &Settings::default(), &config)?)
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let task = args.next().unwrap_or_default();
    let rest: Vec<String> = args.collect();
    let opt = |name: &str| -> Option<PathBuf> {
        rest.iter()
            .position(|a| a == name)
            .and_then(|i| rest.get(i + 1))
            .map(PathBuf::from)
    };
    match task.as_str() {
        "train-default-db" => {
            let data = data_dir(opt("--data"))?;
            let out = opt("-o")
                .unwrap_or_else(|| workspace_root().join("crates/codec/assets/default.mcdb"));
            let db = train_default_db(&data)?;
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
            Ok(())
        }
        _ => bail!("usage: cargo xtask train-default-db [--data DIR] [-o PATH]"),
    }
}
