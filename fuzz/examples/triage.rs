//! Runs every file of a target's corpus through the target's entry point and
//! groups the outcomes (`Ok`, or the error message with digits blanked), printing
//! the smallest input of each group: the candidates for regression tests, as
//! each group is a distinct path through the code under test.
//!
//! With `--min OUT`, each printed input is also shrunk (chunks deleted while
//! the outcome stays the same; checksums fixed for `db`, `container` and
//! `packets`) and written to `OUT/<n>` for embedding in a test. For
//! `packets`, the outcome of a decode-mode input is that of
//! `StreamDecoder::decode_all`.
//!
//! `--all` also lists every input with its outcome.
//!
//! Usage: `cargo run --release --example triage -- TARGET [DIR] [--min OUT] [--all]`
//! (default DIR `fuzz/corpus/TARGET`).

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use mocap_codec::Decoder;
use mocap_codec::StreamDecoder;
use mocap_fuzz::{
    decode_script, default_db, fixed_packet_stream, parse_script, tiny_skeleton, with_fixed_crc,
    with_fixed_fingerprint,
};
use mocap_io::{amc, asf, bvh, text, Format, Limits};

fn outcome(target: &str, data: &[u8]) -> String {
    let limits = Limits::default();
    let r: Result<String, String> = match target {
        "asf" => text::decode_utf8(data, Format::Asf)
            .and_then(|t| asf::parse_str(t, &limits))
            .map(|s| format!("{} joints", s.joints.len()))
            .map_err(|e| e.to_string()),
        "amc" => text::decode_utf8(data, Format::Amc)
            .and_then(|t| amc::parse_str(t, tiny_skeleton(), 120.0, &limits))
            .map(|m| format!("{} frames", m.frame_count()))
            .map_err(|e| e.to_string()),
        "bvh" => text::decode_utf8(data, Format::Bvh)
            .and_then(|t| bvh::parse_str(t, &limits))
            .map(|b| format!("{} warnings", b.warnings.len()))
            .map_err(|e| e.to_string()),
        "db" => {
            let bytes = with_fixed_fingerprint(data).unwrap_or_else(|| data.to_vec());
            mocap_primitives::Database::from_bytes(&bytes, &mocap_primitives::Limits::default())
                .map(|d| format!("{} joints", d.joint_count()))
                .map_err(|e| e.to_string())
        }
        "container" => {
            let bytes = with_fixed_crc(data).unwrap_or_else(|| data.to_vec());
            Decoder::new(Some(default_db()))
                .decode(&bytes, None)
                .map(|d| format!("{} frames", d.header.frames))
                .map_err(|e| e.to_string())
        }
        "entropy_mixed" => {
            let (head, ops, rest) = parse_script(data);
            if head & 0x80 != 0 {
                Ok("encode mode".into())
            } else {
                decode_script(&ops, rest)
                    .map(|v| format!("{} values", v.len()))
                    .map_err(|e| e.to_string())
            }
        }
        "packets" => match data.split_first() {
            Some((m, rest)) if m & 1 == 0 => StreamDecoder::new(Some(default_db()))
                .and_then(|d| d.decode_all(&fixed_packet_stream(rest)))
                .map(|d| format!("{} frames", d.tracks.frames))
                .map_err(|e| e.to_string()),
            Some(_) => Ok("round trip".into()),
            None => Ok("empty".into()),
        },
        other => panic!("no triage for target `{other}`"),
    };
    let key = match r {
        Ok(_) => "Ok".to_string(),
        Err(e) => e,
    };
    // Blank quoted tokens and numbers: the group is the kind of outcome.
    let mut out = String::new();
    let mut quoted = false;
    for c in key.chars() {
        match c {
            '`' => {
                quoted = !quoted;
                if quoted {
                    out.push('_');
                }
            }
            _ if quoted => {}
            c if c.is_ascii_digit() => {
                if !out.ends_with('#') {
                    out.push('#');
                }
            }
            c => out.push(c),
        }
    }
    out.chars().take(100).collect()
}

/// The bytes the target actually decodes (checksums made consistent).
fn effective(target: &str, data: &[u8]) -> Vec<u8> {
    let fixed = match target {
        "db" => with_fixed_fingerprint(data),
        "container" => with_fixed_crc(data),
        "packets" => match data.split_first() {
            Some((m, rest)) if m & 1 == 0 => {
                let mut v = vec![*m];
                v.extend(fixed_packet_stream(rest));
                Some(v)
            }
            _ => None,
        },
        _ => None,
    };
    fixed.unwrap_or_else(|| data.to_vec())
}

/// Greedy chunk deletion keeping the outcome.
fn minimize(target: &str, data: &[u8]) -> Vec<u8> {
    let key = outcome(target, data);
    let mut cur = effective(target, data);
    let mut chunk = cur.len().div_ceil(2).max(1);
    loop {
        let mut i = 0;
        while i < cur.len() {
            let end = (i + chunk).min(cur.len());
            let mut cand = cur[..i].to_vec();
            cand.extend_from_slice(&cur[end..]);
            if outcome(target, &cand) == key {
                cur = effective(target, &cand);
            } else {
                i += chunk;
            }
        }
        if chunk == 1 {
            return cur;
        }
        chunk /= 2;
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let min_out = args
        .iter()
        .position(|a| a == "--min")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    let mut pos = args.iter().take_while(|a| !a.starts_with("--"));
    let target = pos
        .next()
        .expect("usage: triage TARGET [DIR] [--min OUT]")
        .clone();
    let dir = pos.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("corpus")
            .join(&target)
    });
    let mut groups: BTreeMap<String, (usize, PathBuf, usize)> = BTreeMap::new();
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .expect("corpus dir")
        .map(|e| e.expect("dir entry").path())
        .collect();
    files.sort();
    let all = args.iter().any(|a| a == "--all");
    for p in files {
        let data = fs::read(&p).expect("read input");
        let key = outcome(&target, &data);
        if all {
            println!("{:7} B  {}  {key}", data.len(), p.display());
        }
        let e = groups.entry(key).or_insert((usize::MAX, p.clone(), 0));
        e.2 += 1;
        if data.len() < e.0 {
            e.0 = data.len();
            e.1 = p;
        }
    }
    for (n, (key, (len, path, count))) in groups.into_iter().enumerate() {
        println!("{n:3} {count:6} {len:7} B  {}  {key}", path.display());
        if let Some(out) = &min_out {
            let data = fs::read(&path).expect("read input");
            let small = minimize(&target, &data);
            fs::create_dir_all(out).expect("create output dir");
            fs::write(out.join(n.to_string()), &small).expect("write minimized input");
            println!("    minimized to {} B", small.len());
            if target == "entropy_mixed" {
                let (head, ops, rest) = parse_script(&small);
                println!("    head {head:#04x} ops {ops:?} stream {} B", rest.len());
            }
        }
    }
}
