//! Packet streams built against the stream decoder while fuzzing it (the
//! `packets` target in `fuzz/`), kept as ordinary tests. Each file's first
//! byte is the fuzz target's mode byte; the rest is a packet stream with valid
//! CRCs whose fields are forged: short periods in the middle, segments far
//! ahead, headers of wide skeletons, tiny streams that claim huge outages.
//! The decoder must reject or conceal, keep frames in order, and keep its
//! state bounded.

use std::path::Path;

use mocap_codec::stream::{Event, PacketReader, StreamDecoder};
use mocap_codec::{default_database, JointStatus, Limits};

fn input(name: &str) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/stream-fuzz")
        .join(format!("{name}.bin"));
    let b = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    b[1..].to_vec()
}

/// Pushes every packet, pulling frames after each; checks order (a jump
/// only where an outage of all joints was reported), state right after each
/// push, and channel-less joints. Returns the frames pulled.
fn push_all(bytes: &[u8], state_bound: usize) -> usize {
    let db = default_database().unwrap();
    let mut dec = StreamDecoder::new(Some(&db)).unwrap();
    let mut last: Option<usize> = None;
    let mut outage_ends = Vec::new();
    let mut frames = 0;
    let mut pull = |dec: &mut StreamDecoder<'_>, frames: &mut usize| {
        assert!(
            dec.state_bytes() <= state_bound,
            "state {} bytes",
            dec.state_bytes()
        );
        let joints = dec.skeleton().map_or(0, |s| s.joints.len());
        while let Some(e) = dec.next_event() {
            if let Event::Lost { frames, joints: j } = e {
                if j == (0..joints) {
                    outage_ends.push(frames.end);
                }
            }
        }
        while let Some(f) = dec.next_frame() {
            if let Some(l) = last {
                assert!(
                    f.index == l + 1 || (f.index > l && outage_ends.contains(&f.index)),
                    "frame {} after {l} without an outage",
                    f.index
                );
            }
            last = Some(f.index);
            *frames += 1;
            if let Some(s) = dec.skeleton() {
                for (j, joint) in s.joints.iter().enumerate() {
                    if joint.channels.is_empty() {
                        assert_eq!(f.status[j], JointStatus::Decoded, "channel-less joint {j}");
                    }
                }
            }
        }
    };
    for p in PacketReader::new(bytes, Limits::default().max_packet_bytes) {
        if let Ok(p) = p {
            let _ = dec.push_packet(p);
        }
        pull(&mut dec, &mut frames);
    }
    dec.finish().unwrap();
    pull(&mut dec, &mut frames);
    frames
}

#[test]
fn short_period_in_the_middle_is_rejected() {
    let b = input("short-period-jump");
    push_all(&b, 1 << 20);
    let db = default_database().unwrap();
    let d = StreamDecoder::new(Some(&db))
        .unwrap()
        .decode_all(&b)
        .unwrap();
    assert!(d.rejected >= 1);
    assert!(d.events.iter().any(|e| matches!(e, Event::Rejected(_))));
}

#[test]
fn rejected_packets_leave_no_state() {
    push_all(&input("pending-growth-8"), 1 << 20);
}

#[test]
fn one_forged_packet_conceals_a_bounded_outage() {
    // A 31-joint and a 400-joint skeleton, one segment a whole gap ahead.
    push_all(&input("wide-skeleton-gap-31"), 4 << 20);
    push_all(&input("wide-skeleton-gap-400"), 4 << 20);
}

#[test]
fn whole_stream_decode_is_bounded_by_the_limits() {
    let b = input("decode-all-amplification-250");
    let db = default_database().unwrap();
    let tight = Limits {
        max_values: 1 << 20,
        ..Limits::default()
    };
    let r = StreamDecoder::new(Some(&db))
        .unwrap()
        .with_limits(tight)
        .decode_all(&b);
    match r {
        Ok(d) => assert!(d.tracks.frames * d.skeleton.channel_count() <= 1 << 20),
        Err(e) => assert!(matches!(e, mocap_codec::Error::LimitExceeded { .. }), "{e}"),
    }
}

#[test]
fn end_packets_must_agree_with_a_short_last_period() {
    // Found by the fuzzer: a short period, then end packets claiming more
    // frames, made concealment continue after it (frame indices jumped).
    let b = input("end-after-short-period");
    push_all(&b, 1 << 20);
}
