//! The embedded default database is exactly what `cargo xtask
//! train-default-db` produces from the shared data today (same clips, order,
//! settings and seed). A failure means the committed asset is stale.

mod common;

use mocap_codec::primitives::TrainConfig;
use mocap_codec::{train_database, Settings, TrainingClip, DEFAULT_DATABASE_BYTES};

/// The training clips of the default database, (subject, clip), in order.
const TRAINING_CLIPS: [(&str, &str); 3] = [("61", "61_04"), ("02", "02_02"), ("05", "05_20")];

/// The seed `xtask` trains with.
const SEED: u64 = 0x6d6f_6361_7064_6231;

#[test]
fn embedded_database_parses() {
    let db = common::db();
    assert!(db.joint_count() > 0);
    assert_eq!(
        db.to_bytes(),
        DEFAULT_DATABASE_BYTES,
        "parse + write is not the identity"
    );
}

#[test]
fn embedded_database_equals_a_fresh_retrain() {
    let Some(data) = common::data() else { return };
    let loaded: Vec<_> = TRAINING_CLIPS
        .iter()
        .map(|(subject, name)| common::shared_amc(&data, subject, name))
        .collect();
    assert_eq!(loaded[0].motion.fps, 60.0, "61_04 is a 60 fps clip");
    assert_eq!(loaded[2].motion.fps, 120.0, "05_20 is a 120 fps clip");
    let clips: Vec<TrainingClip<'_>> = loaded
        .iter()
        .zip(TRAINING_CLIPS)
        .map(|(c, (_, name))| TrainingClip {
            name,
            skeleton: &c.skeleton,
            motion: &c.motion,
        })
        .collect();
    let config = TrainConfig {
        seed: SEED,
        ..TrainConfig::default()
    };
    // The database is trained at the paper's S_M, as `train-default-db` does.
    let settings = Settings::default().with_s_m(mocap_codec::PAPER_S_M);
    let db = train_database(&clips, &settings, &config).expect("training");
    let bytes = db.to_bytes();
    assert_eq!(
        db.fingerprint(),
        common::db().fingerprint(),
        "the committed default database is stale: retrain with `cargo xtask train-default-db`"
    );
    assert!(
        bytes == DEFAULT_DATABASE_BYTES,
        "the committed default database is stale ({} bytes, fresh {} bytes)",
        DEFAULT_DATABASE_BYTES.len(),
        bytes.len()
    );
}
