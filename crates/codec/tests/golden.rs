//! Golden manifest: the exact output of the codec on every clip, pinned.
//!
//! For each clip, `fixtures/golden-manifest.txt` holds the SHA-256 of
//! - the container written by the batch encoder at default settings,
//! - the packet file written by the stream encoder at default stream
//!   settings (what `mocap encode --stream` writes),
//! - the decoded channel values: the `f64` bits, little-endian, of every
//!   value of every frame of the batch decoder's motion.
//!
//! The coding path uses only IEEE-754 arithmetic and deterministic
//! transcendental functions, so these hashes are the same on every platform;
//! a change is either an intended format or encoder change (rewrite the
//! manifest with `GOLDEN_UPDATE=1` and review the diff) or a regression.
//!
//! Clips: the bundled fixtures (always), and when the shared data is present
//! every shared ASF/AMC clip and every shared BVH file.
//! Databases are chosen as the CLI does: the built-in one when it knows some
//! of the skeleton's joints, else none.

mod common;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use common::{db, Loaded};
use mocap_codec::stream::{default_stream_models, StreamConfig, StreamEncoder, StreamInfo};
use mocap_codec::{Decoder, Encoder, Settings};
use sha2::{Digest, Sha256};

/// The manifest, relative to the workspace root.
const MANIFEST: &str = "fixtures/golden-manifest.txt";

/// Set to rewrite the manifest from the current output instead of comparing.
const UPDATE_VAR: &str = "GOLDEN_UPDATE";

/// Prefix of the clips that ship with the repository; other names are
/// relative to the data directory.
const FIXTURE_PREFIX: &str = "fixtures/";

/// The three hashes of one clip, as lowercase hex.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Entry {
    container: String,
    stream: String,
    values: String,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

fn sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Encodes `c` in batch and stream form, decodes the container, and hashes
/// all three outputs.
fn entry(c: &Loaded) -> Entry {
    let map = mocap_codec::database_map(&c.skeleton, Some(db()));
    let db = map.iter().any(Option::is_some).then(db);
    let settings = Settings::default().with_database(db.is_some());

    let enc = Encoder::new(db, settings.clone())
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: encode: {e}", c.name));
    let dec = Decoder::new(db)
        .decode(&enc.bytes, None)
        .unwrap_or_else(|e| panic!("{}: decode: {e}", c.name));
    let values: Vec<u8> = dec
        .motion
        .values
        .iter()
        .flat_map(|v| v.to_bits().to_le_bytes())
        .collect();

    // The stream defaults of `mocap encode --stream`: S_M 32, an intra
    // segment every period, all joints in one packet, the default header
    // interval.
    let models = default_stream_models().expect("stream models");
    let packets = StreamEncoder::with_options(
        db,
        Settings::stream().with_database(db.is_some()),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        StreamConfig::default(),
        &models,
    )
    .expect("stream settings")
    .encode_motion(&c.motion)
    .unwrap_or_else(|e| panic!("{}: stream encode: {e}", c.name));
    let stream: Vec<u8> = packets.iter().flat_map(|p| p.bytes.clone()).collect();

    Entry {
        container: sha256(&enc.bytes),
        stream: sha256(&stream),
        values: sha256(&values),
    }
}

/// The bundled fixtures that load (the malformed ones are left out).
fn fixtures(ws: &Path) -> Vec<Loaded> {
    let amc = |name: &str| {
        let mut c = common::load_amc_file(
            &ws.join(format!("fixtures/asf-amc/{name}.amc")),
            &ws.join(format!("fixtures/asf-amc/{name}.asf")),
        );
        c.name = format!("fixtures/asf-amc/{name}.amc");
        c
    };
    vec![
        amc("tiny"),
        amc("tiny_rad"),
        common::shared_bvh(ws, "fixtures/bvh/tiny.bvh"),
        common::shared_bvh(ws, "fixtures/bvh/crlf_tabs.bvh"),
    ]
}

/// The shared clips, named by their path under the data directory.
fn shared(data: &Path) -> Vec<Loaded> {
    let mut out: Vec<Loaded> = common::all_shared_amc(data)
        .iter()
        .map(|(amc, asf)| {
            let mut c = common::load_amc_file(amc, asf);
            c.name = amc
                .strip_prefix(data)
                .unwrap_or(amc)
                .to_string_lossy()
                .replace('\\', "/");
            c
        })
        .collect();
    assert!(!out.is_empty(), "no AMC clips under {}", data.display());
    let bvh = common::all_shared_bvh(data);
    assert!(!bvh.is_empty(), "no BVH files under {}", data.display());
    out.extend(bvh.iter().map(|rel| common::shared_bvh(data, rel)));
    out
}

/// Parses the manifest: `clip container stream values` per line, `#`
/// comments and blank lines ignored.
fn parse(text: &str) -> BTreeMap<String, Entry> {
    let mut out = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let [clip, container, stream, values] = f[..] else {
            panic!("{MANIFEST}:{}: expected 4 fields, got {line:?}", n + 1);
        };
        let e = Entry {
            container: container.into(),
            stream: stream.into(),
            values: values.into(),
        };
        assert!(
            out.insert(clip.to_string(), e).is_none(),
            "{MANIFEST}:{}: {clip} listed twice",
            n + 1
        );
    }
    out
}

fn render(entries: &BTreeMap<String, Entry>) -> String {
    let mut s = String::from(
        "# SHA-256 of the codec's output per clip, checked by crates/codec/tests/golden.rs.\n\
         # Columns: clip, batch container (default settings), stream packet file (default\n\
         # stream settings), decoded channel values (f64 bits, little-endian, frame-major).\n\
         # Clips under fixtures/ ship with the repository; the others are relative to the\n\
         # shared data directory. Rewrite with GOLDEN_UPDATE=1 after an intended change.\n",
    );
    for (clip, e) in entries {
        let _ = writeln!(s, "{clip} {} {} {}", e.container, e.stream, e.values);
    }
    s
}

#[test]
fn output_matches_the_golden_manifest() {
    let ws = common::workspace();
    let path = ws.join(MANIFEST);
    let old = std::fs::read_to_string(&path)
        .map(|t| parse(&t))
        .unwrap_or_default();
    let data = common::data();

    let started = Instant::now();
    let mut clips = fixtures(&ws);
    if let Some(d) = &data {
        clips.extend(shared(d));
    }
    let mut got = BTreeMap::new();
    for c in &clips {
        let t = Instant::now();
        let e = entry(c);
        println!(
            "{}: {} frames, {:.2} s",
            c.name,
            c.motion.frame_count(),
            t.elapsed().as_secs_f64()
        );
        got.insert(c.name.clone(), e);
    }
    println!(
        "{} clips hashed in {:.1} s",
        got.len(),
        started.elapsed().as_secs_f64()
    );

    if std::env::var_os(UPDATE_VAR).is_some_and(|v| !v.is_empty()) {
        let mut new = got;
        if data.is_none() {
            // Without the data only the fixtures were computed: keep the
            // shared clips' lines as they were.
            for (k, v) in old {
                if !k.starts_with(FIXTURE_PREFIX) {
                    new.entry(k).or_insert(v);
                }
            }
        }
        std::fs::write(&path, render(&new)).expect("write the manifest");
        println!("rewrote {MANIFEST} ({} clips)", new.len());
        return;
    }

    let mut problems = Vec::new();
    for (clip, e) in &got {
        match old.get(clip) {
            None => problems.push(format!("{clip}: not in the manifest")),
            Some(want) => {
                for (what, a, b) in [
                    ("container", &e.container, &want.container),
                    ("stream", &e.stream, &want.stream),
                    ("values", &e.values, &want.values),
                ] {
                    if a != b {
                        problems.push(format!("{clip}: {what} {a}, manifest {b}"));
                    }
                }
            }
        }
    }
    for clip in old.keys() {
        let checked = got.contains_key(clip);
        if !checked && (data.is_some() || clip.starts_with(FIXTURE_PREFIX)) {
            problems.push(format!("{clip}: in the manifest but not found"));
        }
    }
    if data.is_none() {
        println!("shared clips not checked: the shared data is absent");
    }
    assert!(
        problems.is_empty(),
        "output differs from {MANIFEST} (rerun with {UPDATE_VAR}=1 after an intended change \
         and review the diff):\n{}",
        problems.join("\n")
    );
}
