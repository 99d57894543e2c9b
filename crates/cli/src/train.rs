//! `mocap train`: a primitive database from clips.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::primitives::TrainConfig;
use mocap_codec::{train_database, Settings, TrainingClip};

use crate::codec_args::SegmentArgs;
use crate::common::{self, Progress};

/// Options of `mocap train`.
#[derive(Args, Debug)]
pub(crate) struct TrainArgs {
    /// Clips (`.amc` or `.bvh`) of one skeleton family; the first clip's
    /// joints define the database, later clips' joints are matched by name.
    #[arg(required = true, value_name = "CLIP")]
    clips: Vec<PathBuf>,
    /// Output database file (`.mcdb`).
    #[arg(short, long, value_name = "DB")]
    output: PathBuf,
    /// Skeleton of every AMC clip (default: found next to each clip).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Frame rate of AMC clips (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    /// Random seed of the clustering.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Largest number of primitives per joint (K is searched from
    /// min(5, K_MAX) up to K_MAX).
    #[arg(long, default_value_t = 25)]
    k_max: usize,
    #[command(flatten)]
    segment: SegmentArgs,
}

pub(crate) fn run(a: &TrainArgs) -> Result<()> {
    common::check_fps(a.fps)?;
    if a.k_max == 0 {
        bail!("--k-max must be at least 1");
    }
    let settings = Settings::default().with_s_m(a.segment.training_s_m());
    settings.validate().context("bad --sm")?;
    let mut loaded = Vec::with_capacity(a.clips.len());
    let mut progress = Progress::new("loading clip", a.clips.len());
    for p in &a.clips {
        progress.start(&p.display().to_string());
        let c = common::load(p, a.asf.as_deref(), a.fps)?;
        let name = p
            .file_stem()
            .map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into());
        loaded.push((name, p, c));
    }
    if let Some(((_, first_path, first), rest)) = loaded.split_first() {
        // The trainer silently skips joints it cannot match; a clip that
        // matches none is almost certainly of another skeleton family.
        for (_, path, c) in rest {
            let shared = first
                .skeleton
                .joints
                .iter()
                .filter(|j| j.rotation_dofs() > 0)
                .filter(|j| {
                    c.skeleton
                        .joint_index(&j.name)
                        .and_then(|k| c.skeleton.joints.get(k))
                        .is_some_and(|o| o.rotation_dofs() == j.rotation_dofs())
                })
                .count();
            if shared == 0 {
                progress.finish();
                eprintln!(
                    "warning: {} shares no joint (by name and rotation DOF count) with \
                     {}, whose skeleton the database follows; it adds nothing",
                    path.display(),
                    first_path.display()
                );
            }
        }
    }
    progress.message(&format!("training on {} clips ...", loaded.len()));
    let clips: Vec<TrainingClip<'_>> = loaded
        .iter()
        .map(|(name, _, c)| TrainingClip {
            name,
            skeleton: &c.skeleton,
            motion: &c.motion,
        })
        .collect();
    let config = TrainConfig {
        seed: a.seed,
        k_min: TrainConfig::default().k_min.min(a.k_max),
        k_max: a.k_max,
        ..TrainConfig::default()
    };
    let db = train_database(&clips, &settings, &config).context("training failed")?;
    progress.finish();
    let bytes = db.to_bytes();
    std::fs::write(&a.output, &bytes)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    let frames: usize = loaded.iter().map(|(_, _, c)| c.motion.frame_count()).sum();
    let prims: usize = db.joints().iter().map(|j| j.primitive_count()).sum();
    let with = db
        .joints()
        .iter()
        .filter(|j| j.primitive_count() > 0)
        .count();
    println!(
        "trained on {} clips ({frames} frames), S_M {}, seed {}, K {}..={}",
        loaded.len(),
        settings.segments.s_m,
        a.seed,
        config.k_min,
        config.k_max
    );
    println!("wrote {}", a.output.display());
    println!("size:        {} B", bytes.len());
    println!("joints:      {} ({with} with primitives)", db.joint_count());
    println!("primitives:  {prims}");
    println!("fingerprint: {:016x}", db.fingerprint());
    Ok(())
}
