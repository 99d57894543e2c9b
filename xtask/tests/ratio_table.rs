//! The ratio table's deterministic columns (ratios to 0.1, errors to 1e-4),
//! computed by the same code as `cargo xtask ratio-table` and checked
//! against the snapshots in `tests/snapshots/`. A codec change that moves a
//! ratio or an error shows up here; regenerate with
//! `INSTA_UPDATE=always cargo test -p xtask --test ratio_table` and review
//! the diff. Skips (with the reason printed) when the shared data is absent.

use xtask::manifest::{self, Manifest, Role};
use xtask::{ratio, report};

#[test]
fn ratio_table_matches_snapshots() {
    let Some(data) = mocap_test_support::for_tests(&xtask::workspace_root()) else {
        return;
    };
    let manifest = Manifest::load(&manifest::default_path()).expect("manifest");
    let scratch = std::env::temp_dir().join(format!("xtask-ratio-table-{}", std::process::id()));
    let opts = ratio::Options {
        data,
        manifest: manifest.clone(),
        runs: 0,
        threads: 2,
        scratch: scratch.clone(),
    };
    let t = ratio::run(&opts).expect("ratio table");
    let _ = std::fs::remove_dir_all(&scratch);

    // Every manifest clip is listed, present or not.
    assert_eq!(t.clips.len(), manifest.clips.len());
    assert!(t.clips.iter().any(|c| c.results.is_some()), "no clip found");
    // The embedded database is the one the training roles give.
    assert!(
        t.db.matches_training(),
        "default database {:016x} differs from one trained from the manifest's training clips \
         ({:016x}): run `cargo xtask train-default-db`",
        t.db.fingerprint,
        t.db.retrained_fingerprint
    );
    assert!(
        t.db.models_match_training(),
        "default stream models {:016x} differ from retrained ones ({:016x}): run `cargo xtask \
         train-default-db`",
        t.db.models_fingerprint,
        t.db.retrained_models_fingerprint
    );
    // The bounded rows keep the codec's guarantee on what was read back from disk.
    let slack = 1e-6;
    for c in &t.clips {
        let Some(r) = &c.results else { continue };
        let name = &c.entry.name;
        assert_eq!(r.sweep.len(), manifest.t_l_sweep.len(), "{name}");
        let want_delay = if c.entry.has(Role::Delay) {
            manifest.delay_s_m.len()
        } else {
            0
        };
        assert_eq!(r.delay.len(), want_delay, "{name}");
        assert_eq!(r.delay_zero_crossing.len(), want_delay, "{name}");
        let bounded = r.sweep.iter().chain(&r.delay).chain(&r.delay_zero_crossing);
        for row in bounded.chain([&r.no_database, &r.zero_crossing]) {
            let t_l = row.setup.t_l;
            let e = &row.errors;
            assert!(
                e.max_d_lower <= t_l + slack,
                "{name} {:?}: {e:?}",
                row.setup
            );
            assert!(
                e.max_d_upper <= 2.0 * t_l + slack,
                "{name} {:?}: {e:?}",
                row.setup
            );
            assert!(
                e.max_translation_cm <= 0.1 + slack,
                "{name} {:?}: {e:?}",
                row.setup
            );
            assert!(row.timing.is_none());
            assert!(row.payload_bytes < row.total_bytes);
        }
        // The peers' searched bounds meet the same guarantee (checked by the
        // search and again together); every peer and layout is measured.
        assert_eq!(r.peers.rows.len(), 14, "{name}");
        for p in r.peers.rows.iter().filter(|p| !p.a_priori) {
            assert!(p.met, "{name} {:?} {:?}: {:?}", p.peer, p.layout, p.worst);
            assert!(p.timing.is_none());
        }
        // gltfpack at its searched bits keeps the guarantee (when node is there).
        if let xtask::gltfpack::Outcome::Measured(g) = &r.gltfpack {
            assert!(g.searched.met, "{name} gltfpack: {:?}", g.searched);
        }
        // Packets marked decoded are exact under loss; streams cover every frame.
        assert!(r.stream.loss.decoded_exact, "{name}: stream under loss");
        assert!(
            r.stream.loss.dropped > 0,
            "{name}: the loss pattern dropped nothing"
        );
        // A looser threshold never costs more bytes.
        for w in r.sweep.windows(2) {
            assert!(
                w[1].payload_bytes <= w[0].payload_bytes,
                "{name}: t_L {} -> {} grew the payload",
                w[0].setup.t_l,
                w[1].setup.t_l
            );
        }
    }

    for (name, text) in report::snapshots(&t) {
        insta::assert_snapshot!(name, text);
    }
}
