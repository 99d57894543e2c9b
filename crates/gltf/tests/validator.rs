//! Every `.glb` the writer makes passes the Khronos glTF validator
//! (`gltf-validator` from npm) without errors.

mod support;

use std::process::Command;

use mocap_gltf::{write_glb, WriteOptions};

#[test]
fn written_files_pass_the_khronos_validator() {
    let Some(node) = support::node_with_packages() else {
        return;
    };
    let dir = support::artifacts().join("validator");
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for (i, p) in support::clips().iter().enumerate() {
        let c = support::load(p);
        let out = dir.join(format!(
            "{i:02}-{}.glb",
            p.file_stem().unwrap().to_string_lossy()
        ));
        std::fs::write(
            &out,
            write_glb(&c.skeleton, &c.motion, &WriteOptions::default()).unwrap(),
        )
        .unwrap();
        files.push(out);
    }
    let out = Command::new(node)
        .arg(support::web().join("validate.mjs"))
        .args(&files)
        .output()
        .expect("run node");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut seen = 0;
    for line in text.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        println!(
            "{}: {} errors, {} warnings, {} infos, {} hints",
            r["file"].as_str().unwrap().rsplit('/').next().unwrap(),
            r["errors"],
            r["warnings"],
            r["infos"],
            r["hints"]
        );
        assert_eq!(r["errors"], 0, "{}", r["messages"]);
        assert_eq!(r["warnings"], 0, "{}", r["messages"]);
        seen += 1;
    }
    assert_eq!(seen, files.len());
}
