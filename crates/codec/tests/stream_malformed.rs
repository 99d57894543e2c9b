//! Hostile packets: arbitrary bytes, mutated streams and forged fields give
//! errors or concealment, never a panic or a large allocation.

mod common;

use common::{db, tiny_amc};
use mocap_codec::stream::packet::{
    self, PacketCheck, PacketKind, PeriodBody, SegmentBody, SegmentForm,
};
use mocap_codec::stream::{Event, Packet, StreamConfig, StreamDecoder, StreamEncoder, StreamInfo};
use mocap_codec::{Error, Limits, Settings};
use proptest::prelude::*;

fn tiny_packets(intra: usize) -> Vec<Packet> {
    let c = tiny_amc();
    let models = mocap_codec::stream::default_stream_models().unwrap();
    StreamEncoder::with_options(
        Some(db()),
        Settings::stream().with_intra_period(intra),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        StreamConfig::default(),
        &models,
    )
    .unwrap()
    .encode_motion(&c.motion)
    .unwrap()
}

/// A synthetic 70-frame motion of the tiny skeleton (several periods).
fn longer_packets() -> Vec<Packet> {
    let c = tiny_amc();
    let mut m = c.motion.clone();
    let n = m.channels;
    m.values.clear();
    for f in 0..70 {
        for k in 0..n {
            m.values.push(((f * 7 + k * 13) % 50) as f64 * 0.5 - 12.0);
        }
    }
    StreamEncoder::new(
        Some(db()),
        Settings::stream().with_s_m(16),
        &c.skeleton,
        StreamInfo::of(&m),
    )
    .unwrap()
    .encode_motion(&m)
    .unwrap()
}

fn header_bytes(p: &[Packet]) -> Vec<u8> {
    p.iter()
        .find(|p| p.kind == PacketKind::Header)
        .unwrap()
        .bytes
        .clone()
}

#[test]
fn forged_frame_number_allocates_nothing_large() {
    let p = longer_packets();
    let seg = p.iter().find(|p| p.kind == PacketKind::Segment).unwrap();
    let raw = packet::parse(&seg.bytes, 1 << 20).unwrap();
    assert_eq!(
        raw.form,
        Some(SegmentForm::Period),
        "encoders write the period form"
    );
    let body = PeriodBody::parse(raw.body, SegmentForm::Period, 16, usize::MAX, 1).unwrap();
    let payload = body.payload;
    let mut sized = Vec::new();
    // The same segment in the ranges form: its payload with the length in front.
    write_varint(&mut sized, payload.len());
    sized.extend_from_slice(payload);
    for ranges in [false, true] {
        let mut dec = StreamDecoder::new(Some(db())).unwrap();
        dec.push_packet(&header_bytes(&p)).unwrap();
        for period in [1000, 600_000, 1_000_000_000] {
            let mut b = Vec::new();
            let bytes = if ranges {
                SegmentBody {
                    first_frame: period * 16,
                    frames: 16,
                    first_joint: seg.joints.start,
                    joints: seg.joints.len(),
                    payload: &sized,
                    payload_to_end: false,
                }
                .write(&mut b);
                packet::write(PacketKind::Segment, 0, raw.seq + 1, &b, raw.check)
            } else {
                PeriodBody { period, ..body }.write(1, &mut b);
                packet::write_period(0, raw.seq + 1, false, &b, raw.check)
            };
            let _ = dec.push_packet(&bytes);
            assert!(
                dec.state_bytes() < 256 * 1024,
                "state {} after a forged period {period} (ranges form: {ranges})",
                dec.state_bytes()
            );
            while dec.next_frame().is_some() {}
        }
    }
}

fn write_varint(out: &mut Vec<u8>, mut v: usize) {
    while v >= 0x80 {
        out.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

#[test]
fn oversized_and_foreign_packets_are_typed_errors() {
    let p = tiny_packets(1);
    let tight = Limits {
        max_packet_bytes: 64,
        ..Limits::default()
    };
    let mut dec = StreamDecoder::new(Some(db())).unwrap().with_limits(tight);
    let e = dec.push_packet(&header_bytes(&p)).unwrap_err();
    assert!(
        matches!(e, Error::LimitExceeded { .. }),
        "header over the packet limit: {e}"
    );

    // Another database: the header names the default one.
    let mut dec = StreamDecoder::new(None).unwrap();
    let e = dec.push_packet(&header_bytes(&p)).unwrap_err();
    assert!(matches!(e, Error::DatabaseMismatch { .. }), "{e}");

    // Other stream models.
    let models = mocap_codec::stream::StreamModels::untrained().unwrap();
    let mut dec = StreamDecoder::with_models(Some(db()), models);
    let e = dec.push_packet(&header_bytes(&p)).unwrap_err();
    assert!(matches!(e, Error::Mismatch(_)), "{e}");

    // Trailing bytes after a packet.
    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    let mut h = header_bytes(&p);
    h.push(0);
    assert!(matches!(dec.push_packet(&h), Err(Error::Malformed { .. })));
    // ... and the decoder goes on.
    dec.push_packet(&header_bytes(&p)).unwrap();
}

#[test]
fn every_byte_flip_of_a_stream_is_handled() {
    let p = tiny_packets(1);
    let bytes: Vec<u8> = p.iter().flat_map(|p| p.bytes.clone()).collect();
    let frames = tiny_amc().motion.frame_count();
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x20;
        match StreamDecoder::new(Some(db())).unwrap().decode_all(&b) {
            Ok(d) => {
                assert!(d.tracks.frames <= frames, "flip at {i}");
                assert!(d.rejected >= 1 || d.tracks.frames == frames, "flip at {i}");
            }
            // Only the header can make the whole stream undecodable.
            Err(_) => assert!(i < p[0].bytes.len(), "flip at {i} outside the header"),
        }
    }
}

#[test]
fn segment_before_header_and_other_streams_are_reported() {
    let p = tiny_packets(1);
    let mut dec = StreamDecoder::new(Some(db())).unwrap().with_stream_id(3);
    for q in &p {
        dec.push_packet(&q.bytes).unwrap();
    }
    assert!(matches!(dec.next_event(), Some(Event::OtherStream(0))));
    assert!(dec.next_frame().is_none());

    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    let seg = p.iter().find(|q| q.kind == PacketKind::Segment).unwrap();
    dec.push_packet(&seg.bytes).unwrap();
    assert_eq!(dec.next_event(), Some(Event::NoHeader));
}

fn fixed_crc(mut b: Vec<u8>) -> Vec<u8> {
    if b.len() >= 4 {
        let n = b.len() - 4;
        let crc = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&crc.to_le_bytes());
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_packets_never_panic(body in proptest::collection::vec(any::<u8>(), 0..400)) {
        let p = tiny_packets(1);
        let mut dec = StreamDecoder::new(Some(db())).unwrap();
        let _ = dec.push_packet(&body);
        dec.push_packet(&header_bytes(&p)).unwrap();
        let _ = dec.push_packet(&body);
        // The same bytes framed as a valid packet of each kind.
        for kind in [PacketKind::Segment, PacketKind::End, PacketKind::Header] {
            let _ = dec.push_packet(&packet::write(kind, 0, 5, &body, PacketCheck::Crc16));
        }
        let _ = dec.finish();
        while dec.next_frame().is_some() {}
    }

    #[test]
    fn mutated_streams_never_panic(
        flips in proptest::collection::vec((any::<u16>(), any::<u8>()), 1..8),
    ) {
        let p = longer_packets();
        let mut dec = StreamDecoder::new(Some(db())).unwrap();
        let mut last = None;
        for (k, q) in p.iter().enumerate() {
            let mut b = q.bytes.clone();
            for (pos, x) in &flips {
                if usize::from(*pos) % p.len() == k {
                    let i = usize::from(*pos) % b.len();
                    b[i] ^= x | 1;
                }
            }
            let _ = dec.push_packet(&fixed_crc(b));
            while let Some(f) = dec.next_frame() {
                // In order; a jump only after an outage beyond the gap limit.
                if let Some(l) = last {
                    prop_assert!(f.index > l);
                }
                last = Some(f.index);
            }
        }
        let _ = dec.finish();
        while let Some(f) = dec.next_frame() {
            if let Some(l) = last {
                prop_assert!(f.index > l);
            }
            last = Some(f.index);
        }
    }
}

/// A synthetic motion of the tiny skeleton with `frames` frames.
fn long_motion(frames: usize) -> (mocap_io::Skeleton, mocap_io::Motion) {
    let c = tiny_amc();
    let mut m = c.motion.clone();
    let n = m.channels;
    m.values.clear();
    for f in 0..frames {
        for k in 0..n {
            m.values
                .push(((f as f64) * 0.01 * (k + 1) as f64).sin() * 20.0);
        }
    }
    (c.skeleton, m)
}

#[test]
fn outages_longer_than_the_gap_limit_still_give_every_frame() {
    let (skel, m) = long_motion(6000);
    let s = Settings::stream();
    let packets = StreamEncoder::new(Some(db()), s, &skel, StreamInfo::of(&m))
        .unwrap()
        .encode_motion(&m)
        .unwrap();
    let all: Vec<u8> = packets.iter().flat_map(|p| p.bytes.clone()).collect();
    let reference = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&all)
        .unwrap();
    // A 5160-frame outage in the middle (longer than max_gap_frames).
    let mid: Vec<u8> = packets
        .iter()
        .filter(|p| {
            !(p.kind == PacketKind::Segment && p.frames.start >= 640 && p.frames.end <= 5800)
        })
        .flat_map(|p| p.bytes.clone())
        .collect();
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&mid)
        .unwrap();
    assert_eq!(d.tracks.frames, 6000);
    for f in (0..640).chain(5824..6000) {
        assert!(
            d.status[f]
                .iter()
                .all(|s| *s == mocap_codec::JointStatus::Decoded),
            "frame {f}"
        );
        for (j, t) in reference.tracks.rotations.iter().enumerate() {
            assert_eq!(
                d.tracks.rotations[j].get(f),
                t.get(f),
                "joint {j} frame {f}"
            );
        }
    }
    assert!(d.status[3000]
        .iter()
        .all(|s| *s == mocap_codec::JointStatus::Concealed));
    // Every segment lost: the end packet still gives the frame count.
    let none: Vec<u8> = packets
        .iter()
        .filter(|p| p.kind != PacketKind::Segment)
        .flat_map(|p| p.bytes.clone())
        .collect();
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&none)
        .unwrap();
    assert_eq!(d.tracks.frames, 6000);
    assert!(d.events.iter().any(|e| matches!(e, Event::Lost { .. })));
}

#[test]
fn concealment_leaves_channel_less_joints_alone() {
    // tiny.asf: joint 1 (`hip`) has no channels and falls inside the first
    // group of two joints with channels (root, thigh).
    let (skel, m) = long_motion(100);
    assert!(skel.joints[1].channels.is_empty());
    let s = Settings::stream().with_s_m(16);
    let models = mocap_codec::stream::default_stream_models().unwrap();
    let config = StreamConfig {
        joints_per_packet: 2,
        ..StreamConfig::default()
    };
    let packets =
        StreamEncoder::with_options(Some(db()), s, &skel, StreamInfo::of(&m), config, &models)
            .unwrap()
            .encode_motion(&m)
            .unwrap();
    let kept: Vec<u8> = packets
        .iter()
        .filter(|p| !(p.kind == PacketKind::Segment && p.joints.start == 0 && p.frames.start == 16))
        .flat_map(|p| p.bytes.clone())
        .collect();
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&kept)
        .unwrap();
    assert_eq!(d.tracks.frames, 100);
    assert_eq!(d.status[20][0], mocap_codec::JointStatus::Concealed);
    assert!(d
        .status
        .iter()
        .all(|s| s[1] == mocap_codec::JointStatus::Decoded));
}

#[test]
fn end_packets_must_agree_with_the_segments() {
    let p = longer_packets(); // 70 frames at S_M 16: the last period has 6
    let end = |n: u64| {
        let mut b = Vec::new();
        let mut v = n;
        loop {
            let byte = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                b.push(byte);
                break;
            }
            b.push(byte | 0x80);
        }
        packet::write(PacketKind::End, 0, 99, &b, PacketCheck::Crc16)
    };
    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    for q in p.iter().filter(|q| q.kind != PacketKind::End) {
        dec.push_packet(&q.bytes).unwrap();
    }
    assert!(matches!(
        dec.push_packet(&end(80)),
        Err(Error::Malformed { .. })
    ));
    assert!(matches!(
        dec.push_packet(&end(64)),
        Err(Error::Malformed { .. })
    ));
    dec.push_packet(&end(70)).unwrap();
    assert!(matches!(
        dec.push_packet(&end(71)),
        Err(Error::Malformed { .. })
    ));
    dec.finish().unwrap();
    let mut n = 0;
    while dec.next_frame().is_some() {
        n += 1;
    }
    assert_eq!(n, 70);
}

#[test]
fn a_late_join_without_segments_emits_no_frames() {
    // Found by the fuzzer: the first header lost, a repeated one received,
    // then no segment: the decoder does not know where it is in the stream.
    let c = tiny_amc();
    let (_, m) = long_motion(100);
    let config = StreamConfig {
        header_interval: 2,
        skeleton_interval: 1,
        ..StreamConfig::default()
    };
    let models = mocap_codec::stream::default_stream_models().unwrap();
    let p = StreamEncoder::with_options(
        Some(db()),
        Settings::stream().with_s_m(16),
        &c.skeleton,
        StreamInfo::of(&m),
        config,
        &models,
    )
    .unwrap()
    .encode_motion(&m)
    .unwrap();
    let second_header = p
        .iter()
        .enumerate()
        .filter(|(_, q)| q.kind == PacketKind::Header)
        .nth(1)
        .map(|(i, _)| i)
        .unwrap();
    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    for q in &p[second_header..] {
        if q.kind != PacketKind::Segment {
            dec.push_packet(&q.bytes).unwrap();
        }
    }
    dec.finish().unwrap();
    assert!(dec.next_frame().is_none());
}
