//! Project automation behind `cargo xtask`: training the default primitive
//! database ([`train`]) and reproducing the paper's tables ([`ratio`]).
//!
//! `cargo xtask ratio-table` reads the clip manifest `xtask/clips.toml`
//! ([`manifest`]), encodes every available clip with the codec under the
//! paper's settings and the ablations, decodes each stream, writes the
//! decoded motion to disk as ASF/AMC and re-parses it, and measures the
//! errors on what was read back ([`measure`]). [`report`] renders the
//! markdown tables and the snapshot text that `xtask/tests/ratio_table.rs`
//! checks; [`plots`] draws the rate-distortion curves. [`baselines`] and
//! [`peers`] are the other compressors measured in the same run, and
//! [`gltfpack`] the glTF animation compressor on our `.glb`.
//!
//! ```
//! let m = xtask::manifest::Manifest::parse(
//!     r#"
//!     table1_t_l = 0.01
//!     t_l_sweep = [0.005, 0.01]
//!     delay_s_m = [16, 32]
//!
//!     [[clip]]
//!     name = "61_04"
//!     description = "salsa dance"
//!     file = "cmu/asf-amc/61/61_04.amc"
//!     fps = 60
//!     roles = ["training", "evaluated"]
//!     paper_cr = 51
//!     "#,
//! )?;
//! assert_eq!(m.clips[0].paper_cr, Some(51.0));
//! assert_eq!(m.table1_index(), Some(1));
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod baselines;
pub mod gltfpack;
pub mod manifest;
pub mod measure;
pub mod peers;
pub mod plots;
pub mod primitives_only;
pub mod ratio;
pub mod report;
pub mod streaming;
pub mod train;

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

/// The workspace root (the parent of this crate's directory).
pub fn workspace_root() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    p.canonicalize().unwrap_or(p)
}

/// The motion data directory: `arg` when given, else `MOCAP_DATA`, else
/// `../shared/mocap` beside the workspace.
pub fn data_dir(arg: Option<PathBuf>) -> Result<PathBuf> {
    if let Some(d) = arg {
        if !d.is_dir() {
            bail!("--data {} is not a directory", d.display());
        }
        return Ok(d);
    }
    match mocap_test_support::locate(&workspace_root()).map_err(anyhow::Error::msg)? {
        mocap_test_support::DataDir::Found(p) => Ok(p),
        mocap_test_support::DataDir::Absent(why) => bail!("no motion data: {why}; pass --data DIR"),
    }
}
