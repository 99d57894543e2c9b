//! Training the default primitive database (`cargo xtask train-default-db`).

use std::path::Path;

use anyhow::{Context, Result};
use mocap_codec::stream::{train_payload_models, train_stream_models, StreamModels};
use mocap_codec::{train_database, Settings, TrainingClip, PAPER_S_M};
use mocap_io::{amc, asf, clip, Limits, Motion, Skeleton};
use mocap_primitives::{Database, TrainConfig};

/// The clips the default database is trained from (subject, clip): the
/// paper's 61_04 and 02_02, and 05_20 in place of 94_01, which exists here
/// only as BVH of another skeleton.
pub const TRAINING_CLIPS: [(&str, &str); 3] = [("61", "61_04"), ("02", "02_02"), ("05", "05_20")];

/// Seed of the k-means++ initialisation (fixed: the database is committed).
pub const SEED: u64 = 0x6d6f_6361_7064_6231;

/// Trains the default database from the shared clips.
pub fn train_default_db(data: &Path) -> Result<Database> {
    train_from(data, &TRAINING_CLIPS)
}

/// Trains the default stream models from the same clips, with the default
/// settings of streams ([`Settings::stream`]) and the given (default)
/// database.
pub fn train_default_stream_models(data: &Path, db: &Database) -> Result<StreamModels> {
    train_stream_models_from(data, &TRAINING_CLIPS, db)
}

/// Trains stream models from CMU clips `(subject, clip)` as
/// [`train_default_stream_models`] does.
pub fn train_stream_models_from(
    data: &Path,
    clips: &[(&str, &str)],
    db: &Database,
) -> Result<StreamModels> {
    let settings = Settings::stream();
    models_from(data, clips, |c| train_stream_models(c, &settings, Some(db)))
}

/// Trains the default payload models of containers from the same clips,
/// with the default settings and the given (default) database.
pub fn train_default_payload_models(data: &Path, db: &Database) -> Result<StreamModels> {
    train_payload_models_from(data, &TRAINING_CLIPS, db, &Settings::default())
}

/// Trains the short-window payload models (those of containers with
/// `S_M` below 48) from the same clips, at the paper's `S_M`.
pub fn train_short_window_payload_models(data: &Path, db: &Database) -> Result<StreamModels> {
    let settings = Settings::default().with_s_m(PAPER_S_M);
    train_payload_models_from(data, &TRAINING_CLIPS, db, &settings)
}

/// Trains payload models from CMU clips `(subject, clip)` as
/// [`train_default_payload_models`] does, with `settings`.
pub fn train_payload_models_from(
    data: &Path,
    clips: &[(&str, &str)],
    db: &Database,
    settings: &Settings,
) -> Result<StreamModels> {
    models_from(data, clips, |c| train_payload_models(c, settings, Some(db)))
}

/// Loads CMU clips `(subject, clip)` and trains models from them with `train`.
fn models_from(
    data: &Path,
    clips: &[(&str, &str)],
    train: impl Fn(&[TrainingClip<'_>]) -> mocap_codec::Result<StreamModels>,
) -> Result<StreamModels> {
    let loaded = load(data, clips)?;
    Ok(train(&as_training(&loaded))?)
}

fn load(data: &Path, clips: &[(&str, &str)]) -> Result<Vec<(String, Skeleton, Motion)>> {
    let mut loaded = Vec::new();
    for (subject, name) in clips {
        let dir = data.join("cmu/asf-amc").join(subject);
        let asf_path = dir.join(format!("{subject}.asf"));
        let s = asf::read(&asf_path, &Limits::default())
            .with_context(|| format!("reading {}", asf_path.display()))?;
        let amc_path = dir.join(format!("{name}.amc"));
        let m = amc::read(
            &amc_path,
            &s,
            clip::default_amc_fps(&amc_path),
            &Limits::default(),
        )
        .with_context(|| format!("reading {}", amc_path.display()))?;
        loaded.push((name.to_string(), s, m));
    }
    Ok(loaded)
}

fn as_training(loaded: &[(String, Skeleton, Motion)]) -> Vec<TrainingClip<'_>> {
    loaded
        .iter()
        .map(|(n, s, m)| TrainingClip {
            name: n,
            skeleton: s,
            motion: m,
        })
        .collect()
}

/// Trains a database from CMU clips `(subject, clip)` under
/// `data/cmu/asf-amc/<subject>/`, with the default settings at the paper's
/// `S_M` (its segments are at most 32 frames) and [`SEED`].
pub fn train_from(data: &Path, clips: &[(&str, &str)]) -> Result<Database> {
    let loaded = load(data, clips)?;
    let clips = as_training(&loaded);
    let config = TrainConfig {
        seed: SEED,
        ..TrainConfig::default()
    };
    let settings = Settings::default().with_s_m(PAPER_S_M);
    Ok(train_database(&clips, &settings, &config)?)
}
