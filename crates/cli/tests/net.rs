//! `mocap send` and `mocap receive` on the loopback interface: exact
//! delivery, seeded impairments, and datagrams that are not the stream.

mod common;

use std::io::{BufRead, BufReader, Read};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{amc, asf, ok, synthetic_clip, value, value_after, Scratch};
use mocap_codec::stream::packet::{self, PacketCheck, PacketKind};

/// A receiver listening on an ephemeral loopback port.
struct Receiver {
    child: Child,
    addr: String,
    out: BufReader<std::process::ChildStdout>,
}

fn receive(args: &[&str]) -> Receiver {
    let mut child = Command::new(env!("CARGO_BIN_EXE_mocap"))
        .args(["receive", "--listen", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run mocap receive");
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let addr = line
        .strip_prefix("listening: ")
        .unwrap_or_else(|| panic!("no address in `{line}`"))
        .trim()
        .to_string();
    Receiver { child, addr, out }
}

impl Receiver {
    /// Waits (at most 8 s) for the receiver to exit; its whole output.
    fn finish(mut self) -> String {
        let deadline = Instant::now() + Duration::from_secs(8);
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                self.child.kill().ok();
                panic!("mocap receive did not finish in time");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut out = String::new();
        self.out.read_to_string(&mut out).unwrap();
        let mut err = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            e.read_to_string(&mut err).unwrap();
        }
        assert!(status.success(), "mocap receive failed: {err}\n{out}");
        out
    }
}

/// Sends and receives `clip`, then checks the output equals decoding the
/// packet file `encode --stream` writes with the same options.
fn loopback_matches_batch(s: &Scratch, name: &str, clip: &(String, String), extra: &[&str]) {
    let out = s.path(&format!("{name}-received.amc"));
    let r = receive(&["-o", &out, "--idle-timeout", "3"]);
    let mut send = vec![
        "send", &clip.0, "--asf", &clip.1, "--fps", "30", "--to", &r.addr,
    ];
    send.extend_from_slice(extra);
    ok(&send);
    let report = r.finish();
    assert!(report.contains("stopped: end packet"), "{report}");
    assert_eq!(value_after(&report, "frames:", "exact,"), 0.0, "{report}");

    let mcs = s.path(&format!("{name}.mcs"));
    let reference = s.path(&format!("{name}-decoded.amc"));
    let mut encode = vec![
        "encode", &clip.0, "--asf", &clip.1, "--fps", "30", "--stream", "-o", &mcs,
    ];
    encode.extend_from_slice(extra);
    ok(&encode);
    ok(&["decode", &mcs, "-o", &reference]);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(&reference).unwrap(),
        "{name}: received clip differs from the batch-decoded packet file"
    );
}

#[test]
fn lossless_loopback_decodes_like_the_packet_file() {
    let s = Scratch::new("net-exact");
    loopback_matches_batch(&s, "tiny", &(amc(), asf()), &[]);
    let long = synthetic_clip(&s, 300);
    loopback_matches_batch(&s, "synthetic", &long, &["--joints-per-packet", "2"]);
}

/// Seeded drop, reorder and duplicate: the receiver repairs the reordering,
/// drops the duplicates, conceals exactly the dropped packets and finishes.
#[test]
fn impaired_loopback_finishes_and_reports() {
    let s = Scratch::new("net-impaired");
    let clip = synthetic_clip(&s, 300);
    let out = s.path("received.amc");
    // A short hold: the gap before the end packet is not waited out for the
    // default two periods.
    let r = receive(&["-o", &out, "--idle-timeout", "2", "--hold-ms", "150"]);
    let sent = ok(&[
        "send",
        &clip.0,
        "--asf",
        &clip.1,
        "--fps",
        "30",
        "--to",
        &r.addr,
        "--joints-per-packet",
        "1",
        "--loss",
        "0.1",
        "--reorder",
        "0.2",
        "--duplicate",
        "0.1",
        "--seed",
        "7",
    ]);
    let report = r.finish();
    let dropped = value_after(&sent, "sent:", "):");
    assert!(dropped > 0.0, "{sent}");
    assert_eq!(
        value_after(&report, "received:", "decoded,"),
        dropped,
        "{report}"
    );
    assert_eq!(value_after(&report, "received:", "lost,"), 0.0, "{report}");
    // Fields: "... N lost, N late, N duplicates dropped, N reordered and repaired, ..."
    assert!(value_after(&report, "received:", "late,") > 0.0, "{report}");
    assert!(
        value_after(&report, "received:", "dropped,") > 0.0,
        "{report}"
    );
    assert_eq!(value(&report, "frames:"), 300.0, "{report}");
    assert!(value_after(&report, "frames:", "exact,") > 0.0, "{report}");
    assert!(std::fs::metadata(&out).unwrap().len() > 0);
}

/// Garbage, oversized and foreign datagrams are rejected and counted; the
/// stream behind them still decodes exactly.
#[test]
fn garbage_datagrams_are_rejected_and_counted() {
    let s = Scratch::new("net-garbage");
    let out = s.path("received.amc");
    let r = receive(&["-o", &out, "--idle-timeout", "3"]);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let stamped = |p: &[u8]| [&0u64.to_le_bytes()[..], p].concat();
    let mut flipped = packet::write(PacketKind::Segment, 0, 1, &[1, 2, 3], PacketCheck::Crc16);
    flipped[4] ^= 0x40;
    let foreign = packet::write(
        PacketKind::Segment,
        9,
        3,
        &[0, 3, 0, 1, 7],
        PacketCheck::Crc16,
    );
    let mut garbage: Vec<Vec<u8>> = vec![
        vec![1, 2, 3],
        vec![0xFF; 1500],
        stamped(b"hello, not a packet"),
        stamped(&flipped),
    ];
    // A flood of noise: rejected one by one, nothing kept.
    garbage.extend((0..500u32).map(|i| stamped(&i.to_le_bytes().repeat(20))));
    for (i, d) in garbage.iter().enumerate() {
        sock.send_to(d, &r.addr).unwrap();
        // Paced: a burst beyond the socket's receive buffer would be lost
        // before the receiver sees it, and the count would vary.
        if i % 50 == 49 {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    sock.send_to(&stamped(&foreign), &r.addr).unwrap();
    ok(&[
        "send",
        &amc(),
        "--asf",
        &asf(),
        "--fps",
        "30",
        "--to",
        &r.addr,
    ]);
    let report = r.finish();
    assert_eq!(
        value_after(&report, "received:", "repaired,"),
        garbage.len() as f64,
        "{report}"
    );
    assert_eq!(
        value_after(&report, "received:", "rejected,"),
        1.0,
        "{report}"
    );
    assert_eq!(value(&report, "frames:"), 3.0, "{report}");
    assert_eq!(value_after(&report, "frames:", "("), 3.0, "{report}");
    assert_eq!(value_after(&report, "frames:", "exact,"), 0.0, "{report}");
}

/// `net-bench`: several streams into one receiver over loopback, with loss
/// and reordering; every frame arrives, and every joint-frame marked decoded
/// equals the lossless decoding (the command fails otherwise).
#[test]
fn concurrent_streams_decode_exactly_outside_losses() {
    let clip = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/cmu/02_02.amc");
    for (loss, reorder) in [("0", "0"), ("0.05", "0.05"), ("0.2", "0")] {
        let out = ok(&[
            "net-bench",
            clip,
            "--fast",
            "--streams",
            "3",
            "--joints-per-packet",
            "8",
            "--loss",
            loss,
            "--reorder",
            reorder,
            "--seed",
            "3",
        ]);
        assert_eq!(value(&out, "frames:"), 3.0 * 298.0, "{out}");
        assert_eq!(value_after(&out, "frames:", "mismatched:"), 0.0, "{out}");
        assert!(out.contains("3 streams (3 ended)"), "{out}");
        if loss == "0" {
            assert_eq!(value_after(&out, "frames:", "exact, "), 0.0, "{out}");
        }
    }
}
