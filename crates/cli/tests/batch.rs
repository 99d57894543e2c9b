//! Batch mode of `mocap encode` and `mocap decode`: directories into a
//! mirrored tree, failures isolated and named, `--json`, and outputs that do
//! not depend on `--jobs`.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{amc, asf, bvh, fails, mocap, ok, Scratch};

/// Every file below `dir`: relative path -> bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A library: `a/tiny.amc` with its ASF, `b/tiny.bvh`, and with `bad` a
/// malformed `b/broken.bvh`.
fn library(s: &Scratch, bad: bool) -> String {
    let lib = s.0.join("lib");
    std::fs::create_dir_all(lib.join("a")).unwrap();
    std::fs::create_dir_all(lib.join("b")).unwrap();
    std::fs::copy(amc(), lib.join("a/tiny.amc")).unwrap();
    std::fs::copy(asf(), lib.join("a/tiny.asf")).unwrap();
    std::fs::copy(bvh(), lib.join("b/tiny.bvh")).unwrap();
    if bad {
        std::fs::write(
            lib.join("b/broken.bvh"),
            "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0\n",
        )
        .unwrap();
    }
    lib.display().to_string()
}

fn names(t: &BTreeMap<PathBuf, Vec<u8>>) -> Vec<String> {
    t.keys().map(|p| p.display().to_string()).collect()
}

#[test]
fn a_malformed_file_fails_alone_and_is_named() {
    let s = Scratch::new("batch-bad");
    let lib = library(&s, true);
    let out = s.path("out");
    let r = mocap(&["encode", &lib, "-o", &out, "--fps", "30", "--jobs", "2"]);
    assert!(
        !r.ok,
        "a failed file makes the exit status non-zero: {}",
        r.out
    );
    // The good clips are written, mirrored; nothing of the bad one, no temporary file.
    assert_eq!(names(&tree(Path::new(&out))), ["a/tiny.mcz", "b/tiny.mcz"]);
    let err_lines: Vec<&str> = r.err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert!(
        err_lines
            .iter()
            .any(|l| l.contains("broken.bvh") && !l.contains("files failed")),
        "{}",
        r.err
    );
    let last = r.err.trim_end().lines().last().unwrap();
    assert!(
        last.starts_with("error: 1 of 3 files failed: ") && last.ends_with("broken.bvh"),
        "{last}"
    );
    assert!(
        r.out.contains("files:     2 encoded, 1 failed"),
        "{}",
        r.out
    );

    // Decoding the written tree (plus a file that is no container) works the same way.
    let junk = s.path("out/b/junk.mcz");
    std::fs::write(&junk, b"not a container").unwrap();
    let dec = s.path("dec");
    let r = mocap(&["decode", &out, "-o", &dec]);
    assert!(!r.ok);
    assert!(r.err.trim_end().ends_with("junk.mcz"), "{}", r.err);
    assert_eq!(
        names(&tree(Path::new(&dec))),
        ["a/tiny.amc", "a/tiny.asf", "b/tiny.bvh"]
    );
}

#[test]
fn json_report_parses_and_describes_every_clip() {
    let s = Scratch::new("batch-json");
    let lib = library(&s, true);
    let out = s.path("out");
    let r = mocap(&["encode", &lib, "-o", &out, "--fps", "30", "--json", "-q"]);
    assert!(!r.ok);
    let doc: serde_json::Value = serde_json::from_str(&r.out).expect("stdout is one JSON document");
    assert_eq!(doc["command"], "encode");
    let clips = doc["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 3);
    let by_name = |n: &str| {
        clips
            .iter()
            .find(|c| c["input"].as_str().unwrap().ends_with(n))
            .unwrap_or_else(|| panic!("no {n} in {clips:?}"))
    };
    let good = by_name("tiny.amc");
    assert!(good["error"].is_null());
    assert_eq!(good["frames"], 3);
    assert_eq!(good["raw_bytes"], 168);
    assert!(good["total_bytes"].as_u64().unwrap() > 0);
    assert!(good["max_d_lower"].as_f64().unwrap() <= 0.01);
    assert!(good["max_d_upper"].as_f64().unwrap() <= 0.02);
    assert!(good["outputs"][0].as_str().unwrap().ends_with("tiny.mcz"));
    let bad = by_name("broken.bvh");
    assert!(bad["error"].as_str().unwrap().contains("broken.bvh"));
    assert!(bad["outputs"].as_array().unwrap().is_empty());
    let sum = &doc["summary"];
    assert_eq!(
        (
            sum["files"].as_u64(),
            sum["encoded"].as_u64(),
            sum["failed"].as_u64()
        ),
        (Some(3), Some(2), Some(1))
    );
    assert_eq!(
        sum["frames"].as_u64().unwrap(),
        good["frames"].as_u64().unwrap() + by_name("tiny.bvh")["frames"].as_u64().unwrap()
    );
    assert!(sum["failures"][0].as_str().unwrap().ends_with("broken.bvh"));

    let dec = s.path("dec");
    let r = mocap(&["decode", &out, "-o", &dec, "--json"]);
    assert!(r.ok, "{}", r.err);
    let doc: serde_json::Value = serde_json::from_str(&r.out).unwrap();
    assert_eq!(doc["summary"]["decoded"], 2);
    assert_eq!(doc["clips"][0]["kind"], "container");
}

#[test]
fn outputs_do_not_depend_on_the_number_of_jobs() {
    let s = Scratch::new("batch-jobs");
    let lib = library(&s, false);
    // A file argument beside the directory: paths below the deepest
    // directory holding every input.
    let other = s.0.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let fx = common::fixtures().join("asf-amc");
    std::fs::copy(fx.join("tiny_rad.amc"), other.join("tiny_rad.amc")).unwrap();
    std::fs::copy(fx.join("tiny_rad.asf"), other.join("tiny_rad.asf")).unwrap();
    let tiny_rad = other.join("tiny_rad.amc").display().to_string();
    let (one, two) = (s.path("one"), s.path("two"));
    for (dir, jobs) in [(&one, "1"), (&two, "2")] {
        ok(&[
            "encode", &lib, &tiny_rad, "-o", dir, "--fps", "30", "-j", jobs,
        ]);
    }
    let (t1, t2) = (tree(Path::new(&one)), tree(Path::new(&two)));
    assert_eq!(
        names(&t1),
        ["lib/a/tiny.mcz", "lib/b/tiny.mcz", "other/tiny_rad.mcz"]
    );
    assert_eq!(t1, t2);
    // The same bytes as single-file mode.
    let single = s.path("single.mcz");
    ok(&[
        "encode",
        &format!("{lib}/a/tiny.amc"),
        "-o",
        &single,
        "--fps",
        "30",
    ]);
    assert_eq!(
        std::fs::read(&single).unwrap(),
        t1[Path::new("lib/a/tiny.mcz")]
    );
    for (src, dst, jobs) in [(&one, s.path("d1"), "1"), (&two, s.path("d2"), "2")] {
        ok(&["decode", src, "-o", &dst, "--jobs", jobs]);
    }
    assert_eq!(tree(&s.0.join("d1")), tree(&s.0.join("d2")));
    // Stream outputs too.
    for (dir, jobs) in [(s.path("s1"), "1"), (s.path("s2"), "2")] {
        ok(&[
            "encode", &lib, "-o", &dir, "--fps", "30", "--stream", "-j", jobs,
        ]);
    }
    let s1 = tree(&s.0.join("s1"));
    assert_eq!(names(&s1), ["a/tiny.mcs", "b/tiny.mcs"]);
    assert_eq!(s1, tree(&s.0.join("s2")));
}

#[test]
fn one_file_into_a_directory_is_batch_and_single_mode_rejects_batch_options() {
    let s = Scratch::new("batch-mode");
    let out = s.path("out");
    std::fs::create_dir_all(&out).unwrap();
    let r = ok(&["encode", &amc(), "-o", &out, "--fps", "30"]);
    assert!(r.contains("files:     1 encoded, 0 failed"), "{r}");
    assert!(s.0.join("out/tiny.mcz").is_file());
    let e = fails(&[
        "encode",
        &amc(),
        "-o",
        &s.path("x.mcz"),
        "--fps",
        "30",
        "--json",
    ]);
    assert!(e.contains("--json applies to batch mode"), "{e}");
    // Two inputs for one output: the first is written, the second refused.
    let lib = library(&s, false);
    std::fs::copy(bvh(), s.0.join("lib/a/tiny.bvh")).unwrap();
    let r = mocap(&["encode", &lib, "-o", &s.path("clash"), "--fps", "30"]);
    assert!(!r.ok);
    assert!(r.err.contains("its output would be that of"), "{}", r.err);
    assert!(r.err.trim_end().ends_with("tiny.bvh"), "{}", r.err);
    assert_eq!(
        names(&tree(&s.0.join("clash"))),
        ["a/tiny.mcz", "b/tiny.mcz"]
    );
    // A directory without clips is an error, not a silent success.
    let empty = s.path("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = fails(&["encode", &empty, "-o", &s.path("none")]);
    assert!(e.contains("no .amc, .bvh, .glb or .gltf files"), "{e}");
    // Several inputs need a directory, not a file name.
    let e = fails(&[
        "encode",
        &amc(),
        &bvh(),
        "-o",
        &s.path("x.mcz"),
        "--fps",
        "30",
    ]);
    assert!(e.contains("must be a directory"), "{e}");
    assert!(!s.0.join("x.mcz").exists());
}

#[test]
fn gltf_files_are_batch_inputs_beside_amc_and_bvh() {
    let s = Scratch::new("batch-glb");
    let lib = library(&s, false);
    let glb = format!("{lib}/c/tiny.glb");
    std::fs::create_dir_all(format!("{lib}/c")).unwrap();
    ok(&["convert", &bvh(), "-o", &glb]);
    let out = s.path("out");
    // `--animation` selects the glTF file's animation and leaves the AMC and
    // BVH inputs alone.
    let r = ok(&[
        "encode",
        &lib,
        "-o",
        &out,
        "--fps",
        "30",
        "--animation",
        "0",
        "--quiet",
    ]);
    assert_eq!(
        names(&tree(Path::new(&out))),
        ["a/tiny.mcz", "b/tiny.mcz", "c/tiny.mcz"]
    );
    assert!(r.contains("files:     3 encoded, 0 failed"), "{r}");
    // Each file as single-file mode writes it.
    let single = s.path("single.mcz");
    ok(&["encode", &glb, "-o", &single, "--fps", "30"]);
    assert_eq!(
        std::fs::read(&single).unwrap(),
        std::fs::read(Path::new(&out).join("c/tiny.mcz")).unwrap()
    );
}
