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

fn b64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[test]
fn gltf_text_with_data_uri_or_bin_file_reads_as_the_glb() {
    let glb = fixture_glb();
    let base = read_glb(&glb, &ReadOptions::default()).unwrap();
    let (mut j, bin) = split(&glb);
    let dir = std::env::temp_dir().join(format!("mocap-gltf-text-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    j["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{}", b64(&bin)).into();
    let p = dir.join("embedded.gltf");
    std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
    assert_eq!(
        mocap_gltf::read_file(&p, &ReadOptions::default()).unwrap(),
        base
    );
    j["buffers"][0]["uri"] = "clip.bin".into();
    std::fs::write(dir.join("clip.bin"), &bin).unwrap();
    let p = dir.join("external.gltf");
    std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
    assert_eq!(
        mocap_gltf::read_file(&p, &ReadOptions::default()).unwrap(),
        base
    );
    j["buffers"][0]["uri"] = "../clip.bin".into();
    std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
    unsupported(
        mocap_gltf::read_file(&p, &ReadOptions::default()),
        "plain relative",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cubic_spline_samplers_are_resampled() {
    let glb = fixture_glb();
    let base = read_glb(&glb, &ReadOptions::default()).unwrap();
    let (mut j, mut bin) = split(&glb);
    // Every sampler as CUBICSPLINE with zero tangents: the keys are unchanged.
    let samplers = j["animations"][0]["samplers"].as_array().unwrap().clone();
    for (si, s) in samplers.iter().enumerate() {
        let out = s["output"].as_u64().unwrap() as usize;
        let acc = j["accessors"][out].clone();
        let comps = if acc["type"] == "VEC4" { 4 } else { 3 };
        let count = acc["count"].as_u64().unwrap() as usize;
        let view = &j["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap() as usize;
        let old = bin[off..off + count * comps * 4].to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let start = bin.len();
        for k in 0..count {
            bin.extend(vec![0u8; comps * 4]);
            bin.extend_from_slice(&old[k * comps * 4..(k + 1) * comps * 4]);
            bin.extend(vec![0u8; comps * 4]);
        }
        let views = j["bufferViews"].as_array_mut().unwrap();
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start}),
        );
        let v = views.len() - 1;
        let accs = j["accessors"].as_array_mut().unwrap();
        accs.push(serde_json::json!({"bufferView": v, "componentType": 5126, "count": 3 * count, "type": acc["type"]}));
        let a = accs.len() - 1;
        j["animations"][0]["samplers"][si]["output"] = a.into();
        j["animations"][0]["samplers"][si]["interpolation"] = "CUBICSPLINE".into();
    }
    j["buffers"][0]["byteLength"] = bin.len().into();
    let cubic = read_glb(&join(&j, &bin), &ReadOptions::default()).unwrap();
    assert_eq!(cubic.motion, base.motion);
    // Between keys: a smooth blend, within the two keys' range for a translation.
    let fine = read_glb(
        &join(&j, &bin),
        &ReadOptions::default().with_fps(Some(240.0)),
    )
    .unwrap();
    for f in 0..4 {
        let (a, b, m) = (
            base.motion.frame(f).unwrap()[0],
            base.motion.frame(f + 1).unwrap()[0],
            fine.motion.frame(2 * f + 1).unwrap()[0],
        );
        // f32 key times put the sample a hair off the middle.
        assert!((m - (a + b) / 2.0).abs() < 1e-4, "{a} {m} {b}");
    }
}
