//! End-to-end tests of the `mocap` binary on the bundled fixtures.

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn mocap(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mocap"))
        .args(args)
        .output()
        .expect("run mocap");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn inspect_reports_raw_size_with_denominator() {
    let f = fixtures().join("asf-amc/tiny.amc");
    let (ok, out, err) = mocap(&["inspect", f.to_str().unwrap(), "--fps", "30"]);
    assert!(ok, "{err}");
    assert!(out.contains("frames:    3"), "{out}");
    assert!(
        out.contains("raw size:  168 bytes (14 DOF values x 4 bytes x 3 frames)"),
        "{out}"
    );
}

#[test]
fn convert_amc_to_bvh_and_back() {
    let dir = std::env::temp_dir().join(format!("mocap-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bvh = dir.join("t.bvh");
    let amc = dir.join("t.amc");
    let f = fixtures().join("asf-amc/tiny.amc");
    let (ok, _, err) = mocap(&[
        "convert",
        f.to_str().unwrap(),
        "--fps",
        "30",
        "-o",
        bvh.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = mocap(&[
        "convert",
        bvh.to_str().unwrap(),
        "-o",
        amc.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(dir.join("t.asf").exists());
    let (ok, out, err) = mocap(&["inspect", amc.to_str().unwrap(), "--fps", "30"]);
    assert!(ok, "{err}");
    assert!(out.contains("frames:    3"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gltf_out_and_in() {
    let dir = std::env::temp_dir().join(format!("mocap-cli-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let amc = fixtures().join("cmu/02_02.amc");
    let amc = amc.to_str().unwrap();
    let run = |args: &[&str]| {
        let (ok, out, err) = mocap(args);
        assert!(ok, "{args:?}: {err}");
        out
    };
    run(&["convert", amc, "-o", &p("a.glb")]);
    let ins = run(&["inspect", &p("a.glb")]);
    assert!(ins.contains("format:    glTF 2.0 (read as BVH)"), "{ins}");
    run(&["encode", &p("a.glb"), "--animation", "a", "-o", &p("a.mcz")]);
    run(&["decode", &p("a.mcz"), "-o", &p("b.glb")]);
    run(&[
        "convert",
        &p("b.glb"),
        "--animation",
        "0",
        "-o",
        &p("b.bvh"),
    ]);
    // Units survive in glTF (metres), so positions compare in centimetres.
    let out = run(&["compare", amc, &p("a.glb")]);
    assert!(out.contains("position max:  0.0000"), "{out}");
    // A BVH states no unit: --cm-per-unit scales it into metres (the BVH from
    // glTF is in centimetres).
    for (cm, same) in [("1", true), ("2.54", false)] {
        run(&[
            "convert",
            &p("b.bvh"),
            "--cm-per-unit",
            cm,
            "-o",
            &p("c.glb"),
        ]);
        let out = run(&["compare", &p("b.glb"), &p("c.glb")]);
        assert_eq!(out.contains("position max:  0.0000"), same, "{cm}: {out}");
    }
    let (ok, _, err) = mocap(&[
        "convert",
        &p("a.glb"),
        "--animation",
        "walk",
        "-o",
        &p("c.bvh"),
    ]);
    assert!(!ok);
    assert!(err.contains("no animation named `walk`"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn errors_are_one_line_and_nonzero() {
    let (ok, _, err) = mocap(&["inspect", "/definitely/not/here.bvh"]);
    assert!(!ok);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");

    let bad = fixtures().join("bvh/wrong_value_count.bvh");
    let (ok, _, err) = mocap(&["inspect", bad.to_str().unwrap()]);
    assert!(!ok);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("wrong_value_count.bvh:"), "{err}");

    let (ok, _, err) = mocap(&["inspect", "x.txt"]);
    assert!(!ok && err.contains("extension"), "{err}");
}

#[test]
fn view_plot_and_jnd_commands() {
    let dir = std::env::temp_dir().join(format!("mocap-cli-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bvh = fixtures().join("bvh/tiny.bvh");
    let page = dir.join("v.html");
    let (ok, out, err) = mocap(&[
        "view",
        bvh.to_str().unwrap(),
        "--encode",
        "0.01",
        "-o",
        page.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<canvas") && !html.contains("http://") && !html.contains("https://"));
    let svg = dir.join("p.svg");
    let (ok, _, err) = mocap(&[
        "plot",
        bvh.to_str().unwrap(),
        bvh.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let (ok, out, err) = mocap(&["jnd", "--tl", "0.012"]);
    assert!(ok, "{err}");
    assert!(out.contains("% of viewers"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}
