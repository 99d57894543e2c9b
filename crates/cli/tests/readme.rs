//! The README's first run: its main-job commands, read from the README
//! itself, on the bundled real clip, with a real ratio and errors in bounds.

mod common;

use std::path::Path;

use common::{fixtures, ok, value, value_after, Scratch};

/// The `mocap` arguments of the main-job commands in the README's set-up
/// block (`cargo run --release -p mocap-cli -- ARGS`, continuation lines
/// joined), `target/` replaced by `scratch`.
fn readme_main_job(scratch: &Scratch) -> Vec<Vec<String>> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .expect("read README.md");
    let block = readme
        .split_once("# the main job")
        .expect("the README has a main-job block")
        .1
        .split("\n\n")
        .next()
        .unwrap();
    let joined = block.replace("\\\n", " ");
    let prefix = "cargo run --release -p mocap-cli -- ";
    let root = fixtures().join("..");
    joined
        .lines()
        .filter_map(|l| l.trim().strip_prefix(prefix))
        .map(|args| {
            args.split_whitespace()
                .map(|a| match a.strip_prefix("target/") {
                    Some(rest) => scratch.path(rest),
                    None if a.starts_with("fixtures/") => root.join(a).display().to_string(),
                    None => a.to_string(),
                })
                .collect()
        })
        .collect()
}

#[test]
fn readme_main_job_gives_a_real_ratio_within_the_bounds() {
    let s = Scratch::new("readme");
    let cmds = readme_main_job(&s);
    let names: Vec<&str> = cmds.iter().map(|c| c[0].as_str()).collect();
    assert_eq!(names, ["encode", "decode", "compare"], "{cmds:?}");
    let run = |c: &Vec<String>| ok(&c.iter().map(String::as_str).collect::<Vec<_>>());

    let enc = run(&cmds[0]);
    assert!(
        enc.contains("298 frames at 120 fps"),
        "the real clip at its frame rate: {enc}"
    );
    let total = value_after(&enc, "total:", "ratio");
    let payload = value_after(&enc, "payload:", "ratio");
    assert!(total > 10.0 && payload > total, "{enc}");
    assert!(value(&enc, "max d lower:") <= 0.01, "{enc}");
    assert!(value(&enc, "max d upper:") <= 0.02, "{enc}");
    assert!(value(&enc, "max translation:") <= 0.1, "{enc}");

    let dec = run(&cmds[1]);
    assert!(dec.contains("decoded 298 frames at 120 fps"), "{dec}");

    // The decoded file measured on its own, through the text round trip.
    let cmp = run(&cmds[2]);
    let eps = 1e-6;
    assert!(value(&cmp, "max d lower:") <= 0.01 + eps, "{cmp}");
    assert!(value(&cmp, "max d upper:") <= 0.02 + eps, "{cmp}");
    let pos = value(&cmp, "position max:");
    assert!(pos > 0.0 && pos < 10.0, "{cmp}");
}
