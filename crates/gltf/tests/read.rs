//! The reader on damaged and edited files: errors, never panics, and the
//! refusals it documents.

use std::path::Path;

use mocap_gltf::{read_glb, write_glb, AnimationChoice, Error, ReadOptions, WriteOptions};
use mocap_io::{clip, Limits};
use serde_json::Value;

fn fixture_glb() -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/cmu/02_02.amc");
    let c = clip::load(&p, None, None, &Limits::default()).unwrap();
    // A short piece keeps the damage loops fast.
    let mut m = c.motion.clone();
    m.values.truncate(m.channels * 5);
    write_glb(&c.skeleton, &m, &WriteOptions::default()).unwrap()
}

fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    let jlen = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&glb[20..20 + jlen]).unwrap();
    let bin = glb[20 + jlen + 8..].to_vec();
    (json, bin)
}

fn join(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(j);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(bin);
    out
}

fn edited(f: impl FnOnce(&mut Value)) -> Result<mocap_gltf::GltfClip, Error> {
    let (mut j, bin) = split(&fixture_glb());
    f(&mut j);
    read_glb(&join(&j, &bin), &ReadOptions::default())
}

fn unsupported(r: Result<mocap_gltf::GltfClip, Error>, what: &str) {
    match r {
        Err(Error::Unsupported(m)) => assert!(m.contains(what), "{m}"),
        other => panic!("expected unsupported {what}, got {other:?}"),
    }
}

#[test]
fn truncated_and_damaged_files_are_errors() {
    let g = fixture_glb();
    for n in (0..g.len()).step_by(7) {
        let _ = read_glb(&g[..n], &ReadOptions::default());
    }
    let mut s: u64 = 1;
    for _ in 0..3000 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut h = g.clone();
        let at = (s >> 33) as usize % h.len();
        h[at] ^= 1 << ((s >> 29) % 8);
        let _ = read_glb(&h, &ReadOptions::default());
    }
}

#[test]
fn huge_counts_are_bounded_by_the_buffer() {
    for which in ["input", "output"] {
        let r = edited(|j| {
            let a = j["animations"][0]["samplers"][0][which].as_u64().unwrap() as usize;
            j["accessors"][a]["count"] = Value::from(4_000_000_000u64);
        });
        assert!(
            matches!(r, Err(Error::Malformed(_))),
            "{which}: {:?}",
            r.err()
        );
    }
}

#[test]
fn refusals_are_clear() {
    unsupported(
        edited(|j| {
            let s = j["skins"][0].clone();
            j["skins"].as_array_mut().unwrap().push(s);
        }),
        "2 skins",
    );
    unsupported(edited(|j| j["skins"] = Value::Array(vec![])), "no skin");
    unsupported(
        edited(|j| j["animations"][0]["channels"][0]["target"]["path"] = "weights".into()),
        "morph target",
    );
    unsupported(
        edited(|j| j["extensionsRequired"] = serde_json::json!(["EXT_meshopt_compression"])),
        "decompress",
    );
    unsupported(
        edited(|j| j["nodes"][3]["scale"] = serde_json::json!([2.0, 2.0, 2.0])),
        "scale on joint",
    );
    let r = read_glb(
        &fixture_glb(),
        &ReadOptions::default().with_animation(AnimationChoice::Name("walk".into())),
    );
    unsupported(r, "the file has: motion");
    let r = read_glb(
        &fixture_glb(),
        &ReadOptions::default().with_animation(AnimationChoice::Index(1)),
    );
    unsupported(r, "no animation 1");
}

#[test]
fn step_samplers_and_named_choice_read_the_same_keys() {
    let base = read_glb(&fixture_glb(), &ReadOptions::default()).unwrap();
    let named = read_glb(
        &fixture_glb(),
        &ReadOptions::default().with_animation(AnimationChoice::parse("motion")),
    )
    .unwrap();
    assert_eq!(base, named);
    let step = edited(|j| {
        for s in j["animations"][0]["samplers"].as_array_mut().unwrap() {
            s["interpolation"] = "STEP".into();
        }
    })
    .unwrap();
    assert_eq!(base.motion, step.motion);
    // Resampled at twice the rate: the keys come back at even frames.
    let fine = read_glb(
        &fixture_glb(),
        &ReadOptions::default().with_fps(Some(240.0)),
    )
    .unwrap();
    assert_eq!(fine.motion.frame_count(), 9);
    for f in 0..5 {
        let a = base.motion.frame(f).unwrap();
        let b = fine.motion.frame(2 * f).unwrap();
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-6, "frame {f}: {x} vs {y}");
        }
    }
}
