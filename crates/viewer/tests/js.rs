//! The page's JavaScript against the Rust reference, under Node: the
//! staircase port replays the same cases trial for trial, and the decoder
//! reads what the packer wrote.

mod support;

use std::process::Command;

use mocap_viewer::scene::{pack_difference, pack_positions, pack_u16, Positions, QuantBox};
use mocap_viewer::staircase::{Config, Rng, Session, Side};
use serde_json::{json, Value};

fn run_node(script: &str, input: &Value, name: &str) -> Option<Value> {
    let node = support::node()?;
    let path = support::artifacts().join(name);
    std::fs::write(&path, input.to_string()).unwrap();
    let out = Command::new(node)
        .arg(
            support::workspace()
                .join("crates/viewer/tests/js")
                .join(script),
        )
        .arg(support::assets())
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "node failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

fn side(s: Side) -> &'static str {
    match s {
        Side::Left => "left",
        Side::Right => "right",
    }
}

/// The Rust side of `staircase_check.js`.
fn rust_case(cfg: Config, clips: u32, seed: u32, script: &[u8]) -> Value {
    let mut s = Session::new(cfg, clips, seed).unwrap();
    let mut trials = Vec::new();
    let mut k = 0;
    while let Some(t) = s.trial() {
        let a = script[k % script.len()];
        k += 1;
        let other = match t.original {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        };
        let (correct, step) = s
            .answer(if a == b'o' { t.original } else { other })
            .unwrap();
        trials.push(json!([
            t.index,
            t.clip,
            t.level,
            side(t.original),
            correct,
            step.moved,
            step.reversal
        ]));
    }
    let st = s.staircase();
    json!({
        "trials": trials,
        "reversals": st.reversals(),
        "threshold": st.threshold(),
        "finished": st.finished(),
    })
}

#[test]
fn js_staircase_replays_the_rust_cases() {
    let paper = Config::paper();
    let mut scripts: Vec<(Config, u32, u32, String)> = vec![
        (paper, 5, 1, "o".into()),
        (paper, 5, 2, "x".into()),
        (paper, 5, 3, "oox".into()),
        (paper, 3, 4, "ooox".into()),
        (paper, 1, 0, "oxoxoo".into()),
        (
            Config {
                reversals: 4,
                max_trials: 30,
                ..paper
            },
            2,
            u32::MAX,
            "ooxoox".into(),
        ),
        (
            Config {
                down_after: 3,
                start_level: 15,
                ..paper
            },
            4,
            99,
            "oooox".into(),
        ),
    ];
    // Random answer scripts: long enough that the runs end by reversals.
    let mut r = Rng::new(2024);
    for seed in 0..20u32 {
        let s: String = (0..97)
            .map(|_| if r.next_u32() % 10 < 7 { 'o' } else { 'x' })
            .collect();
        scripts.push((paper, 5, seed.wrapping_mul(2_654_435_761), s));
    }
    let input: Vec<Value> = scripts
        .iter()
        .map(|(c, n, seed, s)| json!({"config": c, "clips": n, "seed": seed, "script": s}))
        .collect();
    let Some(got) = run_node(
        "staircase_check.js",
        &Value::Array(input),
        "staircase-cases.json",
    ) else {
        return;
    };
    let cases = got["cases"].as_array().unwrap();
    assert_eq!(cases.len(), scripts.len());
    let mut reversal_runs = 0;
    for (i, ((c, n, seed, s), js)) in scripts.iter().zip(cases).enumerate() {
        let want = rust_case(*c, *n, *seed, s.as_bytes());
        assert_eq!(js, &want, "case {i} differs between Rust and JS");
        if want["reversals"].as_array().unwrap().len() >= c.reversals as usize {
            reversal_runs += 1;
        }
    }
    assert!(reversal_runs >= 20, "most cases end by reversals");
    let mut rng = Rng::new(12345);
    let draws: Vec<u32> = (0..1000).map(|_| rng.next_u32()).collect();
    assert_eq!(got["draws"], json!(draws));
}

#[test]
fn js_decoder_reads_the_packed_arrays() {
    let points = 3;
    let frames = 50;
    let mut values = Vec::new();
    for f in 0..frames {
        for p in 0..points {
            let t = f as f64 * 0.1;
            values.push(glam::DVec3::new(
                100.0 * t.sin() + p as f64,
                90.0 + 80.0 * (t * 0.7).cos(),
                -300.0 + 12.0 * t * p as f64,
            ));
        }
    }
    let pos = Positions {
        frames,
        points,
        values,
    };
    let qbox = QuantBox::enclosing([&pos]);
    let q = qbox.quantize_all(&pos);
    let other: Vec<i16> = q
        .iter()
        .enumerate()
        .map(|(i, v)| v.wrapping_add((i % 7) as i16 - 3))
        .collect();
    let u: Vec<u16> = (0..500u32).map(|i| (i * 131 % 65536) as u16).collect();
    let input = json!({
        "points": points,
        "box": qbox,
        "positions": pack_positions(&q, points * 3),
        "difference": pack_difference(&other, &q),
        "u16": pack_u16(&u),
    });
    let Some(got) = run_node("decode_check.js", &input, "packed.json") else {
        return;
    };
    assert_eq!(got["q"], json!(q));
    assert_eq!(got["d"], json!(other));
    assert_eq!(got["u"], json!(u));
    let cm = got["cm"].as_array().unwrap();
    for (i, v) in pos.values.iter().enumerate() {
        for a in 0..3 {
            let js = cm[i * 3 + a].as_f64().unwrap();
            assert!(
                (js - v[a]).abs() <= qbox.scale[a] * 0.5 + 1e-3,
                "{js} vs {}",
                v[a]
            );
        }
    }
}
