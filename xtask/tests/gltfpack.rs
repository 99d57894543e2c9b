//! gltfpack as a peer on one clip: the searched bits meet the guarantee,
//! checked on what meshoptimizer's decoder gives back. Skips (with the
//! reason printed) without the shared data, node or the npm packages.

use xtask::gltfpack::{self, Outcome};
use xtask::manifest::{self, Manifest};
use xtask::measure::Loaded;

#[test]
fn gltfpack_meets_the_guarantee_at_the_searched_bits() {
    let Some(data) = mocap_test_support::for_tests(&xtask::workspace_root()) else {
        return;
    };
    let m = Manifest::load(&manifest::default_path()).expect("manifest");
    let entry = m.clips.iter().find(|c| c.name == "02_02").expect("02_02");
    let clip = Loaded::load(entry, &data).unwrap().expect("02_02 present");
    let settings = mocap_codec::Settings::default().with_t_l(m.table1_t_l);
    let scratch = std::env::temp_dir().join(format!("xtask-gltfpack-{}", std::process::id()));
    let out = gltfpack::measure(&clip, &settings, &scratch).unwrap();
    let _ = std::fs::remove_dir_all(&scratch);
    let g = match out {
        Outcome::Measured(g) => g,
        Outcome::Skipped(why) => {
            eprintln!("skipping: {why}");
            return;
        }
    };
    println!("{g:?}");
    assert!(g.searched.met, "{g:?}");
    assert!(g.searched.bytes < g.glb_bytes);
}
