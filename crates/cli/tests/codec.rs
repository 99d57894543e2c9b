//! End-to-end tests of `mocap train/encode/inspect/decode/compare` on the
//! bundled fixtures, plus one test on a shared CMU clip when present.

mod common;

use std::path::Path;

use common::{amc, asf, bvh, fails, mocap, ok, synthetic_clip, value, value_after, Scratch};

fn encode_tiny_amc(s: &Scratch, name: &str, extra: &[&str]) -> (String, String) {
    let out = s.path(name);
    let mut args = vec!["encode", &amc(), "--fps", "30", "--asf", &asf(), "-o", &out]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    args.extend(extra.iter().map(|x| x.to_string()));
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    (ok(&a), out)
}

#[test]
fn amc_encode_inspect_decode_compare() {
    let s = Scratch::new("amc-roundtrip");
    let (enc, mcz) = encode_tiny_amc(&s, "t.mcz", &[]);
    // The raw size is the fixture's: 14 DOFs, 3 frames.
    assert!(
        enc.contains("raw:       168 B (14 DOF values x 4 B x 3 frames)"),
        "{enc}"
    );
    assert!(enc.contains(":1 vs raw"), "{enc}");
    assert!(enc.contains("bits/frame"), "{enc}");
    let (lo, up) = (value(&enc, "max d lower:"), value(&enc, "max d upper:"));
    assert!(lo <= 0.01 && up <= 0.02, "{enc}");
    let total = value(&enc, "total:") as u64;
    assert_eq!(total, std::fs::metadata(&mcz).unwrap().len());

    let ins = ok(&["inspect", &mcz]);
    assert!(ins.contains("container version"), "{ins}");
    assert_eq!(value(&ins, "t_L:"), 0.01);
    assert_eq!(value(&ins, "S_M:"), 64.0);
    assert_eq!(value(&ins, "frames:"), 3.0);
    assert!(ins.contains("skeleton:   embedded ASF, 6 joints"), "{ins}");
    assert!(ins.contains("(the built-in database)"), "{ins}");
    assert!(
        ins.contains(&format!("size:       total {total} B")),
        "{ins}"
    );
    assert!(ins.contains("decode:     ok, 3 frames"), "{ins}");

    let dec_amc = s.path("d.amc");
    let dec = ok(&["decode", &mcz, "-o", &dec_amc]);
    assert!(dec.contains("decoded 3 frames"), "{dec}");
    assert!(s.0.join("d.asf").exists());
    let cmp = ok(&["compare", &amc(), &dec_amc, "--fps", "30", "--asf", &asf()]);
    let (clo, cup) = (value(&cmp, "max d lower:"), value(&cmp, "max d upper:"));
    assert!(clo <= 0.01 && cup <= 0.02, "{cmp}");
    // What compare measures on the written files is what the encoder reported.
    assert!(
        (clo - lo).abs() < 2e-6 && (cup - up).abs() < 2e-6,
        "{enc}\n{cmp}"
    );
    assert!(
        cmp.contains("cm per unit: 5.6444 (from the ASF units"),
        "{cmp}"
    );
    assert!(value(&cmp, "position max:") >= value(&cmp, "position mean:"));

    // Decoding to BVH converts the skeleton; the rotations still compare.
    let dec_bvh = s.path("d.bvh");
    ok(&["decode", &mcz, "-o", &dec_bvh]);
    let cmp = ok(&["compare", &amc(), &dec_bvh, "--fps", "30", "--asf", &asf()]);
    assert!(value(&cmp, "max d lower:") <= 0.01, "{cmp}");
    assert!(value(&cmp, "max d upper:") <= 0.02, "{cmp}");
}

#[test]
fn bvh_roundtrip_and_report() {
    let s = Scratch::new("bvh-roundtrip");
    let mcz = s.path("b.mcz");
    let enc = ok(&["encode", &bvh(), "-o", &mcz, "--report"]);
    // The built-in database knows CMU joints, not these.
    assert!(enc.contains("database:  none"), "{enc}");
    for want in [
        "Hips",
        "Spine",
        "mixamorig:Left Leg",
        "rotation coefficients",
    ] {
        assert!(enc.contains(want), "{want}: {enc}");
    }
    assert!(
        enc.contains("1 cm per unit from default 1 for BVH"),
        "{enc}"
    );
    let out = s.path("b.bvh");
    ok(&["decode", &mcz, "--no-db", "-o", &out]);
    let cmp = ok(&["compare", &bvh(), &out]);
    assert!(value(&cmp, "max d lower:") <= 0.01, "{cmp}");
    assert!(value(&cmp, "max d upper:") <= 0.02, "{cmp}");
    // Translation bound 0.1 cm; the root's origin is its translation.
    assert!(value(&cmp, "position max:") > 0.0, "{cmp}");
    assert!(cmp.contains("default 1 for BVH"), "{cmp}");

    // A tighter threshold is honoured end to end.
    let tight = s.path("tight.mcz");
    let enc = ok(&["encode", &bvh(), "-o", &tight, "--tl", "0.002"]);
    assert!(value(&enc, "max d lower:") <= 0.002, "{enc}");
    assert!(value(&enc, "max d upper:") <= 0.004, "{enc}");
}

#[test]
fn encoding_is_deterministic_and_options_reach_the_header() {
    let s = Scratch::new("determinism");
    let (_, a) = encode_tiny_amc(&s, "a.mcz", &["--sm", "16", "--tl", "0.02"]);
    let (_, b) = encode_tiny_amc(&s, "b.mcz", &["--sm", "16", "--tl", "0.02"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let ins = ok(&["inspect", &a]);
    assert_eq!(value(&ins, "S_M:"), 16.0, "{ins}");
    assert_eq!(value(&ins, "t_L:"), 0.02, "{ins}");

    let (enc, p) = encode_tiny_amc(&s, "p.mcz", &["--paper-residual", "--no-db"]);
    assert!(enc.contains("not enforced"), "{enc}");
    let ins = ok(&["inspect", &p]);
    assert!(ins.contains("residual:   paper"), "{ins}");
    assert!(ins.contains("database:   none"), "{ins}");

    // Trained payload models by default, the file's own tables on request:
    // never smaller, the same decoded motion.
    let (trained, _) = encode_tiny_amc(&s, "t.mcz", &[]);
    let (own, o) = encode_tiny_amc(&s, "o.mcz", &["--own-tables"]);
    assert!(
        value(&trained, "payload:") <= value(&own, "payload:"),
        "{trained}\n{own}"
    );
    let ins = ok(&["inspect", &o]);
    assert!(ins.contains("tables:     the payload's own"), "{ins}");
    let ins = ok(&["inspect", &s.path("t.mcz")]);
    assert!(ins.contains("tables:     trained ("), "{ins}");
    let (da, db) = (s.path("t.amc"), s.path("o.amc"));
    ok(&["decode", &s.path("t.mcz"), "-o", &da]);
    ok(&["decode", &o, "-o", &db]);
    assert_eq!(std::fs::read(&da).unwrap(), std::fs::read(&db).unwrap());
}

#[test]
fn trained_database_is_accepted_and_required() {
    let s = Scratch::new("train");
    let db = s.path("tiny.mcdb");
    let tr = ok(&["train", "-o", &db, &amc(), "--fps", "30", "--asf", &asf()]);
    for want in ["size:", "joints:", "primitives:", "fingerprint:"] {
        assert!(tr.contains(want), "{want}: {tr}");
    }
    let size = value(&tr, "size:") as u64;
    assert_eq!(size, std::fs::metadata(&db).unwrap().len());
    let fp = tr
        .lines()
        .find_map(|l| l.strip_prefix("fingerprint: "))
        .unwrap()
        .to_string();
    // Same clips and seed: same database.
    let db2 = s.path("again.mcdb");
    ok(&["train", "-o", &db2, &amc(), "--fps", "30", "--asf", &asf()]);
    assert_eq!(std::fs::read(&db).unwrap(), std::fs::read(&db2).unwrap());

    let (enc, mcz) = encode_tiny_amc(&s, "t.mcz", &["--db", &db]);
    assert!(enc.contains(&format!("(fingerprint {fp})")), "{enc}");
    let ins = ok(&["inspect", &mcz]);
    assert!(
        ins.contains(&format!("database:   {fp} (not the built-in")),
        "{ins}"
    );
    assert!(ins.contains("decode:     not checked"), "{ins}");
    let ins = ok(&["inspect", &mcz, "--db", &db]);
    assert!(ins.contains("decode:     ok, 3 frames"), "{ins}");

    let out = s.path("d.amc");
    ok(&["decode", &mcz, "--db", &db, "-o", &out]);
    let cmp = ok(&["compare", &amc(), &out, "--fps", "30", "--asf", &asf()]);
    assert!(value(&cmp, "max d lower:") <= 0.01, "{cmp}");

    // Decoding with the wrong database, or none, is a one-line error.
    let e = fails(&["decode", &mcz, "-o", &out]);
    assert!(e.contains("database mismatch") && e.contains("--db"), "{e}");
    let e = fails(&["decode", &mcz, "--no-db", "-o", &out]);
    assert!(e.contains("database mismatch"), "{e}");

    // A clip of another family is reported, not silently dropped.
    let r = mocap(&[
        "train",
        "-o",
        &s.path("mixed.mcdb"),
        &amc(),
        &bvh(),
        "--fps",
        "30",
    ]);
    assert!(r.ok && r.err.contains("shares no joint"), "{}", r.err);

    // A database of another skeleton family is refused when named explicitly.
    let bdb = s.path("bvh.mcdb");
    ok(&["train", "-o", &bdb, &bvh()]);
    let e = fails(&[
        "encode",
        &amc(),
        "--fps",
        "30",
        "--db",
        &bdb,
        "-o",
        &s.path("x.mcz"),
    ]);
    assert!(e.contains("knows none of the joints"), "{e}");
}

#[test]
fn stream_without_skeleton_needs_asf() {
    let s = Scratch::new("noskel");
    let (with, _) = encode_tiny_amc(&s, "with.mcz", &[]);
    let (without, mcz) = encode_tiny_amc(&s, "without.mcz", &["--no-skeleton"]);
    assert!(value(&without, "total:") < value(&with, "total:"));
    assert_eq!(value(&without, "payload:"), value(&with, "payload:"));
    let out = s.path("d.bvh");
    let e = fails(&["decode", &mcz, "-o", &out]);
    assert!(e.contains("--asf"), "{e}");
    let e = fails(&["inspect", &mcz]);
    assert!(e.contains("--asf"), "{e}");
    ok(&["decode", &mcz, "--asf", &asf(), "-o", &out]);
    let ins = ok(&["inspect", &mcz, "--asf", &asf()]);
    assert!(ins.contains("skeleton:   by fingerprint"), "{ins}");
    // Another skeleton does not fit the fingerprint.
    let e = fails(&["decode", &mcz, "--asf", &bvh(), "-o", &out]);
    assert!(e.contains("skeleton required"), "{e}");
}

#[test]
fn inspect_recognises_streams_by_content() {
    let s = Scratch::new("magic");
    let (_, mcz) = encode_tiny_amc(&s, "t.mcz", &[]);
    let renamed = s.path("stream.bin");
    std::fs::copy(&mcz, &renamed).unwrap();
    let ins = ok(&["inspect", &renamed]);
    assert!(ins.contains("mocap-codec stream"), "{ins}");
    // The clip inspector still handles clips.
    let ins = ok(&["inspect", &bvh()]);
    assert!(ins.contains("format:    BVH"), "{ins}");
}

#[test]
fn errors_are_one_line_and_nonzero() {
    let s = Scratch::new("errors");
    let (_, mcz) = encode_tiny_amc(&s, "t.mcz", &[]);
    let out = s.path("o.amc");

    let e = fails(&["encode", "/definitely/not/here.amc", "-o", &s.path("x.mcz")]);
    assert!(e.contains("here.amc"), "{e}");
    let e = fails(&["decode", "/definitely/not/here.mcz", "-o", &out]);
    assert!(e.contains("here.mcz"), "{e}");
    fails(&["inspect", "/definitely/not/here.mcz"]);

    // One flipped byte fails the checksum; a cut stream fails too.
    let mut bytes = std::fs::read(&mcz).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    let bad = s.path("bad.mcz");
    std::fs::write(&bad, &bytes).unwrap();
    let e = fails(&["decode", &bad, "-o", &out]);
    assert!(e.contains("checksum"), "{e}");
    fails(&["inspect", &bad]);
    let cut = s.path("cut.mcz");
    std::fs::write(&cut, &std::fs::read(&mcz).unwrap()[..20]).unwrap();
    fails(&["decode", &cut, "-o", &out]);
    let junk = s.path("junk.mcz");
    std::fs::write(&junk, b"not a stream at all").unwrap();
    let e = fails(&["inspect", &junk]);
    assert!(e.contains("magic"), "{e}");

    // A file that is not a database.
    let e = fails(&["decode", &mcz, "--db", &asf(), "-o", &out]);
    assert!(e.contains("database"), "{e}");

    // Bad settings and usage errors.
    let e = fails(&[
        "encode",
        &amc(),
        "--fps",
        "30",
        "--tl",
        "0",
        "-o",
        &s.path("x.mcz"),
    ]);
    assert!(e.contains("t_l"), "{e}");
    let e = fails(&["encode", &amc()]);
    assert!(e.contains("--output"), "{e}");
    fails(&["decode", &mcz, "--db", &asf(), "--no-db", "-o", &out]);

    // Frame counts must match.
    let text = std::fs::read_to_string(bvh()).unwrap();
    let short: String = text
        .replace("Frames: 3", "Frames: 2")
        .lines()
        .take(text.lines().count() - 1)
        .map(|l| format!("{l}\n"))
        .collect();
    let short_path = s.path("short.bvh");
    std::fs::write(&short_path, short).unwrap();
    let e = fails(&["compare", &bvh(), &short_path]);
    assert!(e.contains("frame counts differ"), "{e}");
    // Different skeletons cannot be compared.
    let e = fails(&["compare", &amc(), &bvh(), "--fps", "30"]);
    assert!(e.contains("missing"), "{e}");
}

#[test]
fn every_command_has_help() {
    for cmd in ["inspect", "convert", "train", "encode", "decode", "compare"] {
        let out = ok(&[cmd, "--help"]);
        assert!(out.contains("Usage: mocap"), "{cmd}: {out}");
    }
}

/// The smoothness figures: encode measures its decoded tracks, compare the
/// decoded file, and they agree; a clip against itself is as smooth as itself.
#[test]
fn smoothness_figures_agree_between_encode_and_compare() {
    let s = Scratch::new("smoothness");
    let (clip, skel) = synthetic_clip(&s, 200);
    let mcz = s.path("c.mcz");
    let enc = ok(&["encode", &clip, "--asf", &skel, "--fps", "30", "-o", &mcz]);
    let enc_ratio = value_after(&enc, "accel p99:", "ratio");
    let enc_jump = value_after(&enc, "error jump:", "p99");
    assert!(enc_ratio > 0.0 && enc_jump >= 0.0, "{enc}");
    let out = s.path("d.amc");
    ok(&["decode", &mcz, "-o", &out]);
    let cmp = ok(&["compare", &clip, &out, "--asf", &skel, "--fps", "30"]);
    assert!(cmp.contains("seams every S_M = 64 frames"), "{cmp}");
    // The written file rounds the decoded values; the figures barely move.
    let cmp_ratio = value_after(&cmp, "accel p99 all", "ratio");
    assert!(
        (cmp_ratio - enc_ratio).abs() < 1e-2 * enc_ratio,
        "{enc}\n{cmp}"
    );
    let cmp_jump = value_after(&cmp, "error jump all", "p99");
    assert!(
        (cmp_jump - enc_jump).abs() < 1e-3 + 1e-2 * enc_jump,
        "{enc}\n{cmp}"
    );
    // 200 frames: transitions into frames 64, 128, 192 are seams.
    let points = value(&cmp, "smoothness:");
    assert!(points > 0.0, "{cmp}");
    assert_eq!(
        value_after(&cmp, "error jump seams", "cm ("),
        3.0 * points,
        "{cmp}"
    );
    assert_eq!(
        value_after(&cmp, "error jump all", "cm ("),
        199.0 * points,
        "{cmp}"
    );
    let same = ok(&[
        "compare", &clip, &clip, "--asf", &skel, "--asf2", &skel, "--fps", "30", "--sm", "0",
    ]);
    assert_eq!(value_after(&same, "accel p99 all", "ratio"), 1.0, "{same}");
    assert_eq!(value_after(&same, "error jump all", "p99"), 0.0, "{same}");
    assert!(same.contains("no seams"), "{same}");
}

/// On a shared CMU clip (skipped without the data): the default database
/// fits, a ratio is printed and the lower body stays within t_L = 0.01.
#[test]
fn shared_clip_roundtrip() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let Some(data) = mocap_test_support::for_tests(&root) else {
        return;
    };
    let clip = data.join("cmu/asf-amc/02/02_02.amc");
    if !clip.exists() {
        eprintln!("skipping: {} absent", clip.display());
        return;
    }
    let clip = clip.display().to_string();
    let s = Scratch::new("shared");
    let mcz = s.path("c.mcz");
    let enc = ok(&["encode", &clip, "-o", &mcz, "--report"]);
    assert!(enc.contains("database:  built-in"), "{enc}");
    let payload_ratio = enc
        .lines()
        .find(|l| l.starts_with("payload:"))
        .and_then(|l| l.split("ratio ").nth(1))
        .and_then(|r| r.split(':').next())
        .and_then(|r| r.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no ratio in {enc}"));
    assert!(payload_ratio > 1.0, "{enc}");
    assert!(value(&enc, "max d lower:") <= 0.01, "{enc}");
    let out = s.path("c.amc");
    ok(&["decode", &mcz, "-o", &out]);
    let cmp = ok(&["compare", &clip, &out]);
    assert!(value(&cmp, "max d lower:") <= 0.01, "{cmp}");
    assert!(value(&cmp, "max d upper:") <= 0.02, "{cmp}");
    assert_eq!(
        value(&cmp, "frames:"),
        value(&ok(&["inspect", &mcz]), "frames:")
    );
}
