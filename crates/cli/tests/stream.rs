//! End-to-end tests of the streaming commands: `encode --stream`, `decode`
//! and `inspect` of packet files, `simulate-loss` and `stream-bench`.

mod common;

use std::path::Path;

use common::{amc, asf, fails, ok, synthetic_clip, value, value_after, Scratch};
use mocap_io::{Limits, Motion};

/// Reads a decoded `.amc` with the `.asf` written next to it.
fn read_decoded(amc_path: &str, fps: f64) -> Motion {
    let asf_path = Path::new(amc_path).with_extension("asf");
    let skel = mocap_io::asf::read(&asf_path, &Limits::default()).unwrap();
    mocap_io::amc::read(Path::new(amc_path), &skel, fps, &Limits::default()).unwrap()
}

/// `encode` of a clip at 30 fps with extra options; returns the output.
fn encode(clip: &(String, String), out: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "encode", &clip.0, "--asf", &clip.1, "--fps", "30", "-o", out,
    ];
    args.extend_from_slice(extra);
    ok(&args)
}

/// `mocap simulate-loss IN -o OUT --loss L --seed S`, its output.
fn simulate(input: &str, out: &str, loss: &str, seed: &str) -> String {
    ok(&[
        "simulate-loss",
        input,
        "-o",
        out,
        "--loss",
        loss,
        "--seed",
        seed,
    ])
}

fn tiny() -> (String, String) {
    (amc(), asf())
}

/// Stream decoding gives exactly the batch decoding of the same settings
/// with `--intra-period 1` and `--no-smoothing` (streams are not filtered),
/// on the fixture and on a clip of many periods.
#[test]
fn stream_decodes_like_batch_with_intra_period_1() {
    let s = Scratch::new("stream-vs-batch");
    let long = synthetic_clip(&s, 150);
    for (name, clip, frames) in [("tiny", tiny(), 3usize), ("synthetic", long, 150)] {
        let mcz = s.path(&format!("{name}.mcz"));
        let mcs = s.path(&format!("{name}.mcs"));
        // The batch file at a stream's settings: S_M 32, intra period 1.
        encode(
            &clip,
            &mcz,
            &["--intra-period", "1", "--no-smoothing", "--sm", "32"],
        );
        let enc = encode(&clip, &mcs, &["--stream"]);
        assert!(enc.contains("packets:"), "{enc}");
        assert!(enc.contains("intra period 1"), "{enc}");
        // A stream's default window is the paper's delay bound, a file's longer.
        assert!(enc.contains("S_M - 1 = 31 frames"), "{enc}");
        if name == "synthetic" {
            let file = s.path("default.mcz");
            encode(&clip, &file, &[]);
            assert_eq!(value(&ok(&["inspect", &file]), "S_M:"), 64.0);
        }
        assert_eq!(
            value(&enc, "total:") as u64,
            std::fs::metadata(&mcs).unwrap().len(),
            "{enc}"
        );
        let segments = value_after(&enc, "bytes:", "segments");
        let headers = value_after(&enc, "bytes:", "headers");
        let framing = value_after(&enc, "bytes:", "framing");
        assert_eq!(segments + headers + framing, value(&enc, "total:"), "{enc}");
        assert_eq!(segments, value(&enc, "payload:"), "{enc}");
        assert!(value(&enc, "max d lower:") <= 0.01, "{enc}");
        assert!(value(&enc, "max d upper:") <= 0.02, "{enc}");

        let a = s.path(&format!("{name}-batch.amc"));
        let b = s.path(&format!("{name}-stream.amc"));
        ok(&["decode", &mcz, "-o", &a]);
        let dec = ok(&["decode", &mcs, "-o", &b]);
        assert!(dec.contains(&format!("decoded {frames} frames")), "{dec}");
        assert!(dec.contains("the end packet says"), "{dec}");
        assert_eq!(value(&dec, "first frame:"), 0.0, "{dec}");
        assert_eq!(value(&dec, "rejected:"), 0.0, "{dec}");
        assert_eq!(value(&dec, "lost:"), 0.0, "{dec}");
        assert_eq!(value(&dec, "concealed:"), 0.0, "{dec}");
        assert!(
            dec.contains(&format!("{frames} of {frames} frames exact")),
            "{dec}"
        );
        let (ma, mb) = (read_decoded(&a, 30.0), read_decoded(&b, 30.0));
        assert_eq!(ma.frame_count(), frames);
        assert_eq!(mb.frame_count(), frames);
        assert_eq!(
            ma.values, mb.values,
            "{name}: stream and batch decodings differ"
        );
        assert_eq!(
            std::fs::read_to_string(&a).unwrap(),
            std::fs::read_to_string(&b).unwrap(),
            "{name}: AMC texts differ"
        );

        // The errors the encoder reports are those measured on the output.
        let cmp = ok(&["compare", &clip.0, &b, "--fps", "30", "--asf", &clip.1]);
        for key in ["max d lower:", "max d upper:"] {
            assert!(
                (value(&cmp, key) - value(&enc, key)).abs() < 2e-6,
                "{key}\n{enc}\n{cmp}"
            );
        }
    }
}

#[test]
fn stream_encoding_is_deterministic_and_options_reach_the_packets() {
    let s = Scratch::new("stream-options");
    let clip = synthetic_clip(&s, 100);
    let opts = [
        "--stream",
        "--sm",
        "8",
        "--joints-per-packet",
        "2",
        "--header-interval",
        "4",
        "--stream-id",
        "5",
    ];
    let (a, b) = (s.path("a.mcs"), s.path("b.mcs"));
    let enc = encode(&clip, &a, &opts);
    encode(&clip, &b, &opts);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // 100 frames in periods of 8: 13 periods, 5 joints with channels in 3
    // groups of at most 2, a header every 4 periods.
    assert!(
        enc.contains("packets:   44 (4 header, 39 segment, 1 end), stream id 5"),
        "{enc}"
    );
    assert!(
        enc.contains("2 joints per packet, 3 packets per period"),
        "{enc}"
    );
    assert!(enc.contains("S_M - 1 = 7 frames"), "{enc}");
    // The compact framing: one sync byte, then a kind byte with bit 0x20 (a header, stream id
    // written); with `--crc32` the framing of earlier versions, 3 bytes more per packet.
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(&bytes[..2], &[0xB5, 0x20]);
    let c = s.path("c.mcs");
    let enc32 = encode(&clip, &c, &[&opts[..], &["--crc32"]].concat());
    assert!(enc32.contains("packets:   44 "), "{enc32}");
    let long = std::fs::read(&c).unwrap();
    assert_eq!(&long[..3], &[0xB5, 0x4D, 0x00]);
    assert_eq!(long.len(), bytes.len() + 3 * 44);

    let ins = ok(&["inspect", &a]);
    assert!(
        ins.contains("mocap-codec packet file, stream id 5"),
        "{ins}"
    );
    assert_eq!(value(&ins, "S_M:"), 8.0, "{ins}");
    assert_eq!(value(&ins, "frames:"), 100.0, "{ins}");
    assert!(ins.contains("intra:      period 1"), "{ins}");
    assert!(
        ins.contains("packets:    2 joints per segment packet, 3 per period"),
        "{ins}"
    );
    assert!(
        ins.contains("kinds:      4 header") && ins.contains("identical"),
        "{ins}"
    );
    assert!(ins.contains("39 segment"), "{ins}");
    assert!(ins.contains("1 end"), "{ins}");
    assert!(ins.contains("skeleton:   embedded ASF, 6 joints"), "{ins}");
    assert!(ins.contains("(the built-in stream models)"), "{ins}");
    assert_eq!(value(&ins, "gaps:"), 0.0, "{ins}");
    assert!(ins.contains("damaged:    none"), "{ins}");
    assert!(ins.contains("decode:     ok, 100 frames"), "{ins}");
    assert_eq!(
        value_after(&ins, "size:", "total"),
        bytes.len() as f64,
        "{ins}"
    );

    // Intra period 0 is allowed in a stream and shown; and --intra-period
    // works without --stream too.
    let c = s.path("c.mcs");
    encode(&clip, &c, &["--stream", "--intra-period", "0"]);
    let ins = ok(&["inspect", &c]);
    assert!(ins.contains("intra:      period 0"), "{ins}");
    let m = s.path("m.mcz");
    let enc = encode(&clip, &m, &["--intra-period", "4"]);
    assert!(enc.contains("intra period 4"), "{enc}");
}

/// Packets dropped by `simulate-loss` are reported by `decode`, which still
/// gives every frame.
#[test]
fn simulated_loss_is_reported_and_concealed() {
    let s = Scratch::new("stream-loss");
    let clip = synthetic_clip(&s, 120);
    let mcs = s.path("c.mcs");
    encode(
        &clip,
        &mcs,
        &["--stream", "--sm", "8", "--joints-per-packet", "2"],
    );
    let lossy = s.path("lossy.mcs");
    let sim = simulate(&mcs, &lossy, "0.2", "3");
    // 15 periods x 3 groups.
    let dropped = value(&sim, "dropped:");
    assert!(
        sim.contains(&format!("dropped:   {dropped} of 45 segment packets")),
        "{sim}"
    );
    assert!(dropped > 0.0 && dropped < 45.0, "{sim}");
    assert!(
        sim.contains("frames 0..8 joints") || sim.contains("joints"),
        "{sim}"
    );
    assert_eq!(value(&sim, "damaged:"), 0.0, "{sim}");
    let kept = std::fs::read(&lossy).unwrap().len() as f64;
    assert_eq!(value_after(&sim, "output:", "),"), kept, "{sim}");

    // The same seed gives the same file; another seed another pattern.
    let again = s.path("again.mcs");
    simulate(&mcs, &again, "0.2", "3");
    assert_eq!(
        std::fs::read(&lossy).unwrap(),
        std::fs::read(&again).unwrap()
    );
    let other = s.path("other.mcs");
    simulate(&mcs, &other, "0.2", "4");
    assert_ne!(
        std::fs::read(&lossy).unwrap(),
        std::fs::read(&other).unwrap()
    );

    let out = s.path("d.amc");
    let dec = ok(&["decode", &lossy, "-o", &out]);
    assert!(dec.contains("decoded 120 frames"), "{dec}");
    assert_eq!(value(&dec, "lost:"), dropped, "{dec}");
    assert_eq!(value_after(&dec, "gaps:", "gaps,"), dropped, "{dec}");
    assert_eq!(value(&dec, "rejected:"), 0.0, "{dec}");
    let concealed = value(&dec, "concealed:");
    // Each lost packet conceals its joints (at most 2) over its 8 frames
    // and the next period's first 4 (a blended intra seam).
    assert!(
        concealed > 0.0 && concealed <= dropped * 2.0 * 12.0,
        "{dec}"
    );
    assert_eq!(read_decoded(&out, 30.0).frame_count(), 120);

    let ins = ok(&["inspect", &lossy]);
    assert_eq!(value_after(&ins, "gaps:", "gaps,"), dropped, "{ins}");

    // No loss: the file is unchanged.
    let same = s.path("same.mcs");
    simulate(&mcs, &same, "0", "1");
    assert_eq!(std::fs::read(&mcs).unwrap(), std::fs::read(&same).unwrap());

    // Every segment lost: still every frame, all concealed.
    let none = s.path("none.mcs");
    let sim = simulate(&mcs, &none, "1", "1");
    assert!(sim.contains("dropped:   45 of 45"), "{sim}");
    let dec = ok(&["decode", &none, "-o", &out]);
    assert!(dec.contains("decoded 120 frames"), "{dec}");
    assert!(dec.contains("0 of 120 frames exact"), "{dec}");
}

#[test]
fn flipped_bytes_are_reported_not_fatal() {
    let s = Scratch::new("stream-flip");
    let clip = synthetic_clip(&s, 120);
    let mcs = s.path("c.mcs");
    encode(&clip, &mcs, &["--stream", "--sm", "8"]);
    let bad = s.path("bad.mcs");
    let sim = ok(&[
        "simulate-loss",
        &mcs,
        "-o",
        &bad,
        "--loss",
        "0",
        "--flip",
        "0.3",
        "--seed",
        "11",
    ]);
    let flipped = value(&sim, "damaged:");
    assert!(flipped > 0.0, "{sim}");
    assert!(sim.contains("at byte"), "{sim}");
    assert_eq!(
        std::fs::read(&bad).unwrap().len(),
        std::fs::read(&mcs).unwrap().len()
    );
    let out = s.path("d.amc");
    let dec = ok(&["decode", &bad, "-o", &out]);
    assert!(dec.contains("decoded 120 frames"), "{dec}");
    // Adjacent damaged packets are one damaged stretch to the reader.
    let rejected = value(&dec, "rejected:");
    assert!(rejected >= 1.0 && rejected <= flipped, "{sim}\n{dec}");
    assert_eq!(value(&dec, "lost:"), flipped, "{dec}");
    assert_eq!(read_decoded(&out, 30.0).frame_count(), 120);
    let ins = ok(&["inspect", &bad]);
    assert_eq!(value(&ins, "damaged:"), rejected, "{ins}");
    assert!(ins.contains("decode:     ok, 120 frames"), "{ins}");

    // Damage in the very first bytes: still recognised as a packet file;
    // with a header that embeds the skeleton every period the decoder joins
    // at the next one.
    let often = s.path("often.mcs");
    encode(
        &clip,
        &often,
        &[
            "--stream",
            "--sm",
            "8",
            "--header-interval",
            "1",
            "--skeleton-interval",
            "1",
        ],
    );
    let mut bytes = std::fs::read(&often).unwrap();
    bytes[0] ^= 0xFF;
    let hit = s.path("hit.mcs");
    std::fs::write(&hit, &bytes).unwrap();
    let dec = ok(&["decode", &hit, "-o", &out]);
    assert_eq!(value(&dec, "first frame:"), 8.0, "{dec}");
    assert!(dec.contains("decoded 112 frames"), "{dec}");
    let ins = ok(&["inspect", &hit]);
    assert!(ins.contains("damaged:    1 stretch,"), "{ins}");

    // Header and end packets too, with --drop-all-kinds: a repeated header
    // or none; decode either works or fails on one line.
    let all = s.path("all.mcs");
    let sim = ok(&[
        "simulate-loss",
        &mcs,
        "-o",
        &all,
        "--loss",
        "0.3",
        "--seed",
        "2",
        "--drop-all-kinds",
    ]);
    assert!(sim.contains("for every packet"), "{sim}");
    let r = common::mocap(&["decode", &all, "-o", &out]);
    if !r.ok {
        assert_eq!(r.err.trim_end().lines().count(), 1, "{}", r.err);
    }
}

#[test]
fn stream_bench_prints_its_figures() {
    let out = ok(&[
        "stream-bench",
        &amc(),
        "--asf",
        &asf(),
        "--fps",
        "30",
        "--streams",
        "3",
    ]);
    for want in [
        "parameters: t_L 0.01",
        "S_M 32",
        "intra period 1",
        "3 streams",
        "back to back",
        "encode:     latency per push_frame and finish (12 calls over all streams): median ",
        "decode:     per segment packet",
        "9 frames (9 exact)",
        "state:      encoder at most",
        "ratio ",
    ] {
        assert!(out.contains(want), "{want}:\n{out}");
    }
    for line in out.lines().filter(|l| l.contains("median")) {
        assert!(line.contains("p99") && line.contains("max"), "{line}");
    }
    assert!(!out.to_lowercase().contains("target"), "{out}");

    let s = Scratch::new("stream-bench");
    let clip = synthetic_clip(&s, 40);
    let out = ok(&[
        "stream-bench",
        &clip.0,
        "--asf",
        &clip.1,
        "--fps",
        "200",
        "--realtime",
        "--joints-per-packet",
        "2",
        "--intra-period",
        "2",
        "--tl",
        "0.02",
        "--sm",
        "8",
    ]);
    for want in [
        "t_L 0.02",
        "S_M 8",
        "intra period 2",
        "2 joints per packet",
        "1 stream,",
        "real time",
        "40 frames (40 exact)",
        "frames started more than one frame period late",
    ] {
        assert!(out.contains(want), "{want}:\n{out}");
    }
    let e = fails(&["stream-bench", &amc(), "--fps", "30", "--streams", "0"]);
    assert!(e.contains("--streams"), "{e}");

    // Pipelined: the same stream, coded on a thread of its own, in real
    // time (waiting for the packets) and back to back.
    let base = [
        "stream-bench",
        &clip.0,
        "--asf",
        &clip.1,
        "--fps",
        "200",
        "--sm",
        "8",
    ];
    let direct = ok(&base);
    for extra in [&["--realtime"][..], &[][..]] {
        let args = [&base[..], &["--pipelined", "--streams", "2"][..], extra].concat();
        let out = ok(&args);
        for want in [
            "calls that closed a period and handed it to the coding thread (10, ",
            "coding thread, hand-off to packets ready (12 periods): median ",
            "80 frames (80 exact)",
            "a coding thread per stream",
        ] {
            assert!(out.contains(want), "{want}:\n{out}");
        }
        let line = |o: &str| {
            o.lines()
                .find(|l| l.starts_with("stream:"))
                .map(|l| l.split(';').next().unwrap_or("").replace(" B for all", ""))
                .unwrap_or_default()
        };
        assert_eq!(line(&out), line(&direct), "{out}\n{direct}");
    }
    let e = fails(&[
        "stream-bench",
        &amc(),
        "--fps",
        "30",
        "--pipelined",
        "--streams",
        "65",
    ]);
    assert!(e.contains("--pipelined takes at most 64"), "{e}");
}

/// `stream-bench` takes the same threshold options as `encode` and codes
/// with them: its parameters line shows them, and its stream is exactly the
/// size of the packet file `encode --stream` writes with the same options.
#[test]
fn stream_bench_applies_the_threshold_options() {
    let s = Scratch::new("stream-bench-thresholds");
    let clip = synthetic_clip(&s, 120);
    let mcs = s.path("t.mcs");
    let opts = ["--tu-ratio", "3.5", "--tpos-cm", "0.75", "--tl", "0.02"];
    encode(&clip, &mcs, &[&["--stream"][..], &opts[..]].concat());
    let written = std::fs::metadata(&mcs).unwrap().len();
    let bench = |extra: &[&str]| {
        let mut args = vec!["stream-bench", &clip.0, "--asf", &clip.1, "--fps", "30"];
        args.extend_from_slice(extra);
        ok(&args)
    };
    let out = bench(&opts);
    for want in ["t_L 0.02", "t_U 3.5 x t_L", "t_pos 0.75 cm"] {
        assert!(out.contains(want), "{want}:\n{out}");
    }
    let per_stream = |out: &str| value_after(out, "stream:", "packets,");
    assert_eq!(per_stream(&out), written as f64, "{out}");
    let default = bench(&["--tl", "0.02"]);
    assert!(default.contains("t_U 2 x t_L, t_pos 0.1 cm"), "{default}");
    assert_ne!(per_stream(&default), per_stream(&out), "{default}\n{out}");
}

#[test]
fn packet_file_errors_are_one_line() {
    let s = Scratch::new("stream-errors");
    let clip = tiny();
    let mcs = s.path("t.mcs");
    let mcz = s.path("t.mcz");
    encode(&clip, &mcs, &["--stream"]);
    encode(&clip, &mcz, &[]);
    let out = s.path("o.amc");

    // The database and skeleton a stream needs.
    let e = fails(&["decode", &mcs, "--no-db", "-o", &out]);
    assert!(e.contains("database mismatch") && e.contains("--db"), "{e}");
    let bare = s.path("bare.mcs");
    encode(&clip, &bare, &["--stream", "--no-skeleton"]);
    let e = fails(&["decode", &bare, "-o", &out]);
    assert!(e.contains("--asf"), "{e}");
    let dec = ok(&["decode", &bare, "--asf", &asf(), "-o", &out]);
    assert!(dec.contains("decoded 3 frames"), "{dec}");
    let ins = ok(&["inspect", &bare, "--asf", &asf()]);
    assert!(ins.contains("skeleton:   by fingerprint"), "{ins}");

    // Stream ids.
    let e = fails(&["decode", &mcs, "--stream-id", "9", "-o", &out]);
    assert!(e.contains("stream id 9"), "{e}");
    let e = fails(&["decode", &mcz, "--stream-id", "0", "-o", &out]);
    assert!(e.contains("packet files"), "{e}");

    // simulate-loss wants a packet file and probabilities.
    let e = fails(&[
        "simulate-loss",
        &mcz,
        "-o",
        &out,
        "--loss",
        "0.1",
        "--seed",
        "1",
    ]);
    assert!(e.contains("not a packet file"), "{e}");
    let e = fails(&[
        "simulate-loss",
        &mcs,
        "-o",
        &out,
        "--loss",
        "1.5",
        "--seed",
        "1",
    ]);
    assert!(e.contains("--loss"), "{e}");
    let e = fails(&["simulate-loss", &mcs, "-o", &out, "--loss", "0.1"]);
    assert!(e.contains("--seed"), "{e}");

    // Stream-only options need --stream; --report is batch-only.
    let e = fails(&[
        "encode",
        &amc(),
        "--fps",
        "30",
        "-o",
        &mcz,
        "--joints-per-packet",
        "2",
    ]);
    assert!(e.contains("--stream"), "{e}");
    let e = fails(&[
        "encode",
        &amc(),
        "--fps",
        "30",
        "-o",
        &mcs,
        "--stream",
        "--report",
    ]);
    assert!(e.contains("--report"), "{e}");

    // Garbage after the sync bytes is not a stream.
    let junk = s.path("junk.mcs");
    std::fs::write(&junk, [0xB5, 0x4D, 1, 2, 3, 4, 5, 6, 7, 8, 9]).unwrap();
    let e = fails(&["decode", &junk, "-o", &out]);
    assert!(e.contains("header"), "{e}");
    fails(&["inspect", &junk]);
}

/// Two streams in one file: each decodes on its own.
#[test]
fn streams_sharing_a_file() {
    let s = Scratch::new("stream-two");
    let long = synthetic_clip(&s, 64);
    let (a, b) = (s.path("a.mcs"), s.path("b.mcs"));
    encode(&long, &a, &["--stream"]);
    encode(&tiny(), &b, &["--stream", "--stream-id", "7"]);
    let both = s.path("both.mcs");
    let mut bytes = std::fs::read(&a).unwrap();
    bytes.extend(std::fs::read(&b).unwrap());
    std::fs::write(&both, &bytes).unwrap();
    let out = s.path("d.amc");
    let dec = ok(&["decode", &both, "-o", &out]);
    assert!(
        dec.contains("decoded 64 frames") && dec.contains("stream id 0"),
        "{dec}"
    );
    assert!(dec.contains("of other stream ids"), "{dec}");
    let dec = ok(&["decode", &both, "--stream-id", "7", "-o", &out]);
    assert!(
        dec.contains("decoded 3 frames") && dec.contains("stream id 7"),
        "{dec}"
    );
    let ins = ok(&["inspect", &both]);
    assert!(ins.contains("also stream ids 7"), "{ins}");
    let ins = ok(&["inspect", &both, "--stream-id", "7"]);
    assert!(
        ins.contains("stream id 7") && ins.contains("frames:     3"),
        "{ins}"
    );
}

#[test]
fn new_commands_have_help() {
    for cmd in ["simulate-loss", "stream-bench"] {
        let out = ok(&[cmd, "--help"]);
        assert!(out.contains("Usage: mocap"), "{cmd}: {out}");
    }
}

/// On a cut of a shared CMU clip (skipped without the data): loss on a
/// real skeleton with the built-in database.
#[test]
fn shared_clip_stream_with_loss() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let Some(data) = mocap_test_support::for_tests(&root) else {
        return;
    };
    let src = data.join("cmu/asf-amc/61/61_04.amc");
    let skel = data.join("cmu/asf-amc/61/61.asf");
    if !src.exists() || !skel.exists() {
        eprintln!("skipping: {} absent", src.display());
        return;
    }
    // The first 200 frames: AMC frames start at lines holding only a number.
    let text = std::fs::read_to_string(&src).unwrap();
    let mut cut = String::new();
    let mut frames = 0;
    for line in text.lines() {
        if line.trim().parse::<u64>().is_ok() {
            frames += 1;
            if frames > 200 {
                break;
            }
        }
        cut.push_str(line);
        cut.push('\n');
    }
    let s = Scratch::new("stream-shared");
    let amc_path = s.path("61_04.amc");
    std::fs::write(&amc_path, cut).unwrap();
    let clip = (amc_path, skel.display().to_string());
    let run = |args: &[&str]| {
        let mut a = vec![args[0], &clip.0, "--asf", &clip.1, "--fps", "60"];
        a.extend_from_slice(&args[1..]);
        ok(&a)
    };
    let mcs = s.path("c.mcs");
    let enc = run(&["encode", "-o", &mcs, "--stream", "--joints-per-packet", "8"]);
    assert!(enc.contains("database:  built-in"), "{enc}");
    assert!(value(&enc, "max d lower:") <= 0.01, "{enc}");
    let lossy = s.path("l.mcs");
    let sim = simulate(&mcs, &lossy, "0.1", "5");
    let dropped = value(&sim, "dropped:");
    let out = s.path("d.amc");
    let dec = ok(&["decode", &lossy, "-o", &out]);
    assert!(dec.contains("decoded 200 frames"), "{dec}");
    assert_eq!(value(&dec, "lost:"), dropped, "{dec}");
    let bench = run(&["stream-bench", "--streams", "2"]);
    assert!(bench.contains("400 frames (400 exact)"), "{bench}");
}

/// `--redundancy K` sends copies that `decode` uses for lost packets.
#[test]
fn redundant_copies_are_used_for_lost_packets() {
    let s = Scratch::new("stream-copies");
    let clip = synthetic_clip(&s, 120);
    let mcs = s.path("c.mcs");
    encode(
        &clip,
        &mcs,
        &[
            "--stream",
            "--sm",
            "8",
            "--joints-per-packet",
            "2",
            "--redundancy",
            "5",
        ],
    );
    let ins = ok(&["inspect", &mcs]);
    // One copy packet per period, every group's copy in it.
    assert!(ins.contains("15 redundant"), "{ins}");
    let lossy = s.path("lossy.mcs");
    let sim = simulate(&mcs, &lossy, "0.2", "3");
    assert!(
        sim.contains("of 60 segment packets and redundant copies"),
        "{sim}"
    );
    let out = s.path("d.amc");
    let dec = ok(&["decode", &lossy, "-o", &out]);
    assert!(dec.contains("recovered from redundant copies"), "{dec}");
    assert_eq!(read_decoded(&out, 30.0).frame_count(), 120);
    // K = 1 is refused.
    let bad = s.path("bad.mcs");
    let err = fails(&[
        "encode",
        &clip.0,
        "--asf",
        &clip.1,
        "--fps",
        "30",
        "-o",
        &bad,
        "--stream",
        "--redundancy",
        "1",
    ]);
    assert!(err.contains("redundancy"), "{err}");
}
