//! `mocap decode`: an `.mcz` stream back to AMC/ASF or BVH.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use mocap_codec::primitives::Database;
use mocap_codec::{Decoded, Decoder};
use mocap_io::{clip, Skeleton};

use crate::common::{self, num};
use crate::DbArgs;

/// Options of `mocap decode`.
#[derive(Args, Debug)]
pub(crate) struct DecodeArgs {
    /// Input stream (`.mcz`).
    input: PathBuf,
    /// Output `.amc` (its skeleton goes next to it as `.asf`) or `.bvh`.
    #[arg(short, long, value_name = "OUT.amc|OUT.bvh")]
    output: PathBuf,
    #[command(flatten)]
    db: DbArgs,
    /// Skeleton (`.asf`, or a `.bvh` for its hierarchy) of a stream that
    /// does not embed its own.
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Where to write the skeleton of an AMC output (default: OUT with .asf).
    #[arg(long, value_name = "S.asf")]
    skeleton_out: Option<PathBuf>,
}

/// Reads a stream file.
pub(crate) fn read_stream(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

/// A codec error as one message, with a hint for the errors a user can fix.
pub(crate) fn explain(e: &mocap_codec::Error) -> String {
    let hint = match e {
        mocap_codec::Error::DatabaseMismatch { .. } => "; pass its database with --db",
        mocap_codec::Error::SkeletonRequired(_) => "; pass its skeleton with --asf",
        _ => "",
    };
    format!("{e}{hint}")
}

/// Decodes `bytes` read from `path`.
pub(crate) fn decode_bytes(
    path: &Path,
    bytes: &[u8],
    db: Option<&Database>,
    skeleton: Option<&Skeleton>,
) -> Result<Decoded> {
    Decoder::new(db)
        .decode(bytes, skeleton)
        .map_err(|e| anyhow::anyhow!("cannot decode {}: {}", path.display(), explain(&e)))
}

pub(crate) fn run(a: &DecodeArgs) -> Result<()> {
    let bytes = read_stream(&a.input)?;
    let chosen = common::choose_database(&a.db)?;
    let skel = a.asf.as_deref().map(common::load_skeleton).transpose()?;
    let d = decode_bytes(&a.input, &bytes, chosen.db.as_ref(), skel.as_ref())?;
    let written = clip::save(&a.output, &d.skeleton, &d.motion, a.skeleton_out.as_deref())
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    let db = if d.header.database == 0 {
        "no database".to_string()
    } else {
        format!("database {} ({:016x})", chosen.origin, d.header.database)
    };
    println!(
        "decoded {} frames at {} fps, {} joints, {db}",
        d.motion.frame_count(),
        num(d.motion.fps),
        d.skeleton.joints.len()
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
