//! Streaming: stream decoding equals batch decoding, the delay bound, loss
//! and corruption concealment, late join, several streams in one channel.

mod common;

use common::{
    batch_tracks, data, db, shared_amc, stream_decode, stream_packets, tiny_amc, Loaded, Rng,
};
use mocap_codec::stream::{
    Event, JointStatus, Packet, PacketKind, StreamConfig, StreamDecoded, StreamDecoder,
    StreamEncoder, StreamInfo,
};
use mocap_codec::{Encoder, Search, Settings};
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;

#[test]
fn tiny_stream_round_trip() {
    let c = tiny_amc();
    let s = Settings::stream();
    let packets = stream_packets(&c, &s, StreamConfig::default());
    assert_eq!(packets.first().map(|p| p.kind), Some(PacketKind::Header));
    assert_eq!(packets.last().map(|p| p.kind), Some(PacketKind::End));
    let d = stream_decode(&packets.iter().collect::<Vec<_>>());
    assert_eq!(d.tracks, batch_tracks(&c, &s));
    assert!(d.events.is_empty(), "{:?}", d.events);
}

#[test]
fn stream_equals_batch_on_every_shared_clip() {
    let Some(data) = data() else { return };
    for (amc, asf) in common::all_shared_amc(&data) {
        let c = common::load_amc_file(&amc, &asf);
        for intra in [1, 0] {
            let s = Settings::stream().with_intra_period(intra);
            let packets = stream_packets(&c, &s, StreamConfig::default());
            let d = stream_decode(&packets.iter().collect::<Vec<_>>());
            assert_eq!(d.tracks.frames, c.motion.frame_count(), "{}", c.name);
            assert!(
                d.tracks == batch_tracks(&c, &s),
                "{} intra {intra}: stream and batch decoding differ",
                c.name
            );
            assert!(d
                .status
                .iter()
                .flatten()
                .all(|s| *s == JointStatus::Decoded));
            let payload: usize = packets.iter().map(|p| p.bytes.len()).sum();
            println!(
                "{} intra_period {intra}: {} packets, {} B with framing, CR {:.1}:1 vs raw {} B",
                c.name,
                packets.len(),
                payload,
                c.motion.raw_bytes() as f64 / payload as f64,
                c.motion.raw_bytes()
            );
        }
    }
}

#[test]
fn delay_is_at_most_s_m_minus_one_frames() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "61", "61_04");
    for s_m in [16, 32] {
        let s = Settings::default().with_s_m(s_m).with_intra_period(1);
        let mut enc =
            StreamEncoder::new(Some(db()), s, &c.skeleton, StreamInfo::of(&c.motion)).unwrap();
        let mut worst = 0;
        for f in 0..c.motion.frame_count() {
            let out: Vec<Packet> = enc
                .push_frame(c.motion.frame(f).unwrap())
                .unwrap()
                .collect();
            assert!(enc.buffered_frames() < s_m);
            for p in out.iter().filter(|p| p.kind == PacketKind::Segment) {
                assert_eq!(
                    p.frames.end,
                    f + 1,
                    "a packet leaves when its last frame arrives"
                );
                worst = worst.max(f - p.frames.start);
            }
        }
        assert_eq!(worst, s_m - 1, "S_M {s_m}");
        println!(
            "S_M {s_m}: worst delay {worst} frames = {:.3} s at {} fps",
            worst as f64 / c.motion.fps,
            c.motion.fps
        );
    }
}

/// Decodes `packets` with each packet dropped with probability `loss`;
/// checks frame count and exactness of undamaged joints, returns (share of
/// joint-frames concealed, max and mean error on concealed joint-frames).
fn lossy(c: &Loaded, s: &Settings, packets: &[Packet], loss: f64, seed: u64) -> (f64, f64, f64) {
    let reference = batch_tracks(c, s);
    let original = Tracks::from_motion(&c.skeleton, &c.motion).unwrap();
    let mut rng = Rng(seed);
    let kept: Vec<&Packet> = packets
        .iter()
        .filter(|p| p.kind != PacketKind::Segment || rng.unit() >= loss)
        .collect();
    let d = stream_decode(&kept);
    assert_eq!(
        d.tracks.frames,
        c.motion.frame_count(),
        "{} loss {loss}",
        c.name
    );
    let (mut affected, mut total, mut worst, mut sum) = (0usize, 0usize, 0.0f64, 0.0f64);
    for (j, track) in d.tracks.rotations.iter().enumerate() {
        for (f, q) in track.iter().enumerate() {
            total += 1;
            match d.status[f][j] {
                JointStatus::Decoded => assert_eq!(
                    *q, reference.rotations[j][f],
                    "{}: joint {j} frame {f} marked decoded differs",
                    c.name
                ),
                _ => {
                    affected += 1;
                    let e = distance(*q, original.rotations[j][f]);
                    worst = worst.max(e);
                    sum += e;
                }
            }
        }
    }
    let lost_events = d
        .events
        .iter()
        .filter(|e| matches!(e, Event::Lost { .. }))
        .count();
    assert_eq!(
        lost_events,
        packets.len() - kept.len(),
        "every lost packet is reported"
    );
    (
        affected as f64 / total as f64,
        worst,
        sum / affected.max(1) as f64,
    )
}

#[test]
fn random_loss_is_concealed() {
    let Some(data) = data() else { return };
    for (subject, name) in [("61", "61_04"), ("135", "135_04")] {
        let c = shared_amc(&data, subject, name);
        let s = Settings::stream();
        let config = StreamConfig {
            joints_per_packet: 8,
            ..StreamConfig::default()
        };
        let packets = stream_packets(&c, &s, config);
        for (loss, seed) in [(0.01, 1), (0.05, 2), (0.20, 3)] {
            let (share, worst, mean) = lossy(&c, &s, &packets, loss, seed);
            println!(
                "{name} loss {:.0} %: {:.1} % of joint-frames concealed, error there max {worst:.4} mean {mean:.4}",
                loss * 100.0,
                share * 100.0
            );
            assert!(
                share <= loss * 3.0 + 0.01,
                "concealment spread too far: {share}"
            );
        }
    }
}

#[test]
fn loss_with_intra_period_drifts_until_the_next_intra_segment() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "02", "02_02");
    let s = Settings::stream().with_intra_period(4);
    let packets = stream_packets(&c, &s, StreamConfig::default());
    // Drop the segment packet of period 1: periods 2 and 3 drift, 4 is
    // intra; its first frames, a blended intra seam whose previous frames
    // drifted, are concealed.
    let kept: Vec<&Packet> = packets
        .iter()
        .filter(|p| !(p.kind == PacketKind::Segment && p.frames.start == 32))
        .collect();
    let d = stream_decode(&kept);
    assert_eq!(d.tracks.frames, c.motion.frame_count());
    let root = 0;
    assert_eq!(d.status[31][root], JointStatus::Decoded);
    assert_eq!(d.status[32][root], JointStatus::Concealed);
    assert_eq!(d.status[64][root], JointStatus::Drifted);
    assert_eq!(d.status[127][root], JointStatus::Drifted);
    let head = s.seam_blend;
    assert_eq!(d.status[128][root], JointStatus::Concealed);
    assert_eq!(d.status[128 + head - 1][root], JointStatus::Concealed);
    assert_eq!(d.status[128 + head][root], JointStatus::Decoded);
    let reference = batch_tracks(&c, &s);
    for f in 128 + head..d.tracks.frames {
        assert_eq!(d.tracks.rotations[root][f], reference.rotations[root][f]);
    }
}

#[test]
fn flipped_bytes_cost_only_their_packets() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "05", "05_20");
    let s = Settings::stream();
    let packets = stream_packets(&c, &s, StreamConfig::default());
    let reference = batch_tracks(&c, &s);
    let mut bytes: Vec<u8> = packets.iter().flat_map(|p| p.bytes.clone()).collect();
    // Flip one byte inside each of a few segment packets (not the header or end).
    let mut offset = 0;
    let mut flipped = 0;
    for (i, p) in packets.iter().enumerate() {
        if p.kind == PacketKind::Segment && i % 5 == 2 {
            bytes[offset + p.bytes.len() / 2] ^= 0x5a;
            flipped += 1;
        }
        offset += p.bytes.len();
    }
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&bytes)
        .unwrap();
    assert_eq!(d.tracks.frames, c.motion.frame_count());
    assert_eq!(d.rejected, flipped);
    let mut concealed_frames = 0;
    for f in 0..d.tracks.frames {
        if d.status[f].iter().all(|s| *s == JointStatus::Decoded) {
            for (j, t) in d.tracks.rotations.iter().enumerate() {
                assert_eq!(
                    t.get(f),
                    reference.rotations[j].get(f),
                    "joint {j} frame {f}"
                );
            }
        } else {
            concealed_frames += 1;
        }
    }
    println!("05_20: {flipped} packets damaged, {concealed_frames} frames concealed");
    // A damaged period, and the next period's blended first frames.
    assert!(concealed_frames <= flipped * (s.segments.s_m + s.seam_blend));
}

#[test]
fn late_join_starts_at_a_repeated_header() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "02", "02_02");
    let s = Settings::stream();
    // Headers at periods 0 (skeleton), 2 (fingerprint), 4 (skeleton), ...
    let config = StreamConfig {
        header_interval: 2,
        skeleton_interval: 2,
        ..StreamConfig::default()
    };
    let packets = stream_packets(&c, &s, config);
    let headers: Vec<usize> = packets
        .iter()
        .enumerate()
        .filter(|(_, p)| p.kind == PacketKind::Header)
        .map(|(i, _)| i)
        .collect();
    assert!(headers.len() >= 3);
    assert!(packets[headers[1]].bytes.len() + 200 < packets[headers[0]].bytes.len());
    let body = |i: usize| {
        mocap_codec::stream::packet::parse(&packets[i].bytes, 1 << 20)
            .unwrap()
            .body
            .to_vec()
    };
    assert_eq!(body(headers[2]), body(headers[0]));
    let reference = batch_tracks(&c, &s);
    let check = |d: &StreamDecoded, from: usize| {
        let first = packets[from + 1].frames.start;
        assert_eq!(d.first_frame, first);
        assert_eq!(d.tracks.frames, c.motion.frame_count() - first);
        // The first period's blended first frames continue frames the
        // receiver never had: concealed; everything after is exact.
        let head = s.seam_blend;
        assert!(d.status[head - 1].contains(&JointStatus::Concealed));
        assert!(d.status[head].iter().all(|s| *s == JointStatus::Decoded));
        for (j, t) in d.tracks.rotations.iter().enumerate() {
            if t.is_empty() {
                continue;
            }
            assert_eq!(t[head..], reference.rotations[j][first + head..]);
        }
    };
    let bytes = |from: usize| -> Vec<u8> {
        packets[from..]
            .iter()
            .flat_map(|p| p.bytes.clone())
            .collect()
    };
    // Without the skeleton: the fingerprint header is refused, decoding
    // starts at the next header that embeds the skeleton.
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&bytes(headers[1]))
        .unwrap();
    assert_eq!(d.rejected, 1);
    check(&d, headers[2]);
    // With it (from a file): at the fingerprint header.
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .with_skeleton(c.skeleton.clone())
        .decode_all(&bytes(headers[1]))
        .unwrap();
    assert_eq!(d.rejected, 0);
    check(&d, headers[1]);
    // The free-text AMC lines come with the next header that embeds the
    // skeleton; a receiver with no such header has the keyword lines alone.
    assert_eq!(d.motion.amc_header, c.motion.amc_header);
    assert!(c.motion.amc_header.iter().any(|l| l.starts_with('#')));
    // Up to the next header embedding the skeleton.
    let cut: usize = packets[headers[1]..headers[2]]
        .iter()
        .map(|p| p.bytes.len())
        .sum();
    let d = StreamDecoder::new(Some(db()))
        .unwrap()
        .with_skeleton(c.skeleton.clone())
        .decode_all(&bytes(headers[1])[..cut])
        .unwrap();
    assert_eq!(
        d.motion.amc_header,
        mocap_codec::container::keyword_amc_lines(&c.motion.amc_header)
    );
    assert!(!d.motion.amc_header.iter().any(|l| l.starts_with('#')));
    // From the start both forms are one header.
    let d = stream_decode(&packets.iter().collect::<Vec<_>>());
    assert_eq!(d.rejected, 0);
    assert_eq!(d.tracks, reference);
}

#[test]
fn two_streams_share_a_channel() {
    let Some(data) = data() else { return };
    let a = shared_amc(&data, "02", "02_02");
    let b = tiny_amc();
    let s = Settings::stream();
    let pa = stream_packets(&a, &s, StreamConfig::default());
    let pb = stream_packets(
        &b,
        &s,
        StreamConfig {
            stream_id: 7,
            ..StreamConfig::default()
        },
    );
    // Interleave packet by packet.
    let mut bytes = Vec::new();
    let n = pa.len().max(pb.len());
    for i in 0..n {
        for p in [pa.get(i), pb.get(i)].into_iter().flatten() {
            bytes.extend_from_slice(&p.bytes);
        }
    }
    let da = StreamDecoder::new(Some(db()))
        .unwrap()
        .with_stream_id(0)
        .decode_all(&bytes)
        .unwrap();
    let dbb = StreamDecoder::new(Some(db()))
        .unwrap()
        .with_stream_id(7)
        .decode_all(&bytes)
        .unwrap();
    assert_eq!(da.tracks, batch_tracks(&a, &s));
    assert_eq!(dbb.tracks, batch_tracks(&b, &s));
}

#[test]
fn decoder_state_is_small() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "61", "61_04");
    let s = Settings::stream();
    let packets = stream_packets(&c, &s, StreamConfig::default());
    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    let mut worst = 0;
    let mut frames = 0;
    for p in &packets {
        dec.push_packet(&p.bytes).unwrap();
        worst = worst.max(dec.state_bytes());
        while dec.next_frame().is_some() {
            frames += 1;
        }
        worst = worst.max(dec.state_bytes());
    }
    dec.finish().unwrap();
    while dec.next_frame().is_some() {
        frames += 1;
    }
    assert_eq!(frames, c.motion.frame_count());
    println!("61_04 decoder state: at most {worst} bytes");
    assert!(worst <= 64 * 1024, "decoder state {worst} bytes");
    // While losses are concealed, a lost group holds back the periods after
    // it until its next packet: more state, still bounded.
    let config = StreamConfig {
        joints_per_packet: 8,
        ..StreamConfig::default()
    };
    let lossy_packets = stream_packets(&c, &s, config);
    let mut rng = Rng(11);
    let mut dec = StreamDecoder::new(Some(db())).unwrap();
    let mut lossy_worst = 0;
    for p in &lossy_packets {
        if p.kind == PacketKind::Segment && rng.unit() < 0.05 {
            continue;
        }
        dec.push_packet(&p.bytes).unwrap();
        lossy_worst = lossy_worst.max(dec.state_bytes());
        while dec.next_frame().is_some() {}
    }
    println!("61_04 decoder state at 5 % loss, 8 joints per packet: at most {lossy_worst} bytes");
    assert!(
        lossy_worst <= 256 * 1024,
        "decoder state {lossy_worst} bytes under loss"
    );
    let mut enc =
        StreamEncoder::new(Some(db()), s, &c.skeleton, StreamInfo::of(&c.motion)).unwrap();
    let mut eworst = 0;
    for f in 0..c.motion.frame_count() {
        let _ = enc.push_frame(c.motion.frame(f).unwrap()).unwrap().count();
        eworst = eworst.max(enc.state_bytes());
    }
    println!("61_04 encoder state: at most {eworst} bytes");
}

#[test]
fn stream_equals_batch_on_every_shared_bvh() {
    let Some(data) = data() else { return };
    let files = common::all_shared_bvh(&data);
    assert!(!files.is_empty(), "no BVH under the shared data");
    let s = Settings::stream();
    for rel in &files {
        let c = common::shared_bvh(&data, rel);
        let packets = stream_packets(&c, &s, StreamConfig::default());
        let d = stream_decode(&packets.iter().collect::<Vec<_>>());
        assert_eq!(d.tracks.frames, c.motion.frame_count(), "{rel}");
        assert!(
            d.tracks == batch_tracks(&c, &s),
            "{rel}: stream and batch decoding differ"
        );
    }
    println!(
        "{} BVH files: stream decoding equals batch decoding",
        files.len()
    );
}

/// Other intra periods and joint groups on a few skeletons.
#[test]
fn stream_equals_batch_on_bvh_skeletons() {
    let Some(data) = data() else { return };
    for rel in [
        "cmu/bvh/cgspeed-mb/05_20.bvh",
        "cmu/bvh/cgspeed-max/131_01.bvh",
        "other-bvh/perfume/A_test.bvh",
        "other-bvh/brekel/Jackson.bvh",
        "other-bvh/bvh_anim/test_simple.bvh",
        "other-bvh/rgbdacquisition/makehuman.bvh",
    ] {
        let c = common::shared_bvh(&data, rel);
        for (intra, per) in [(1, 0), (3, 5)] {
            let s = Settings::stream().with_intra_period(intra);
            let config = StreamConfig {
                joints_per_packet: per,
                ..StreamConfig::default()
            };
            let packets = stream_packets(&c, &s, config);
            let d = stream_decode(&packets.iter().collect::<Vec<_>>());
            assert_eq!(d.tracks.frames, c.motion.frame_count(), "{rel}");
            assert!(
                d.tracks == batch_tracks(&c, &s),
                "{rel} intra {intra}: stream and batch decoding differ"
            );
            assert_eq!(d.motion.channels, c.motion.channels);
        }
    }
}

#[test]
fn a_shared_primitive_cache_changes_nothing() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "05", "05_20");
    let s = Settings::stream();
    let cache = mocap_codec::PrimitiveCache::new(db(), s.segments.s_m);
    let plain = stream_packets(&c, &s, StreamConfig::default());
    let cached = StreamEncoder::new(
        Some(db()),
        s.clone(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
    )
    .unwrap()
    .with_primitive_cache(&cache)
    .encode_motion(&c.motion)
    .unwrap();
    assert_eq!(plain, cached, "packets with and without the cache");
    let bytes: Vec<u8> = plain.iter().flat_map(|p| p.bytes.clone()).collect();
    let a = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&bytes)
        .unwrap();
    let b = StreamDecoder::new(Some(db()))
        .unwrap()
        .with_primitive_cache(&cache)
        .decode_all(&bytes)
        .unwrap();
    assert_eq!(a.tracks, b.tracks);
    assert!(cache.bytes() > 0, "the cache was used");
}

/// What a default stream costs against the batch file at the same settings
/// (intra period 1), per shared clip: headers (the first embeds the
/// skeleton, repeats carry its fingerprint), framing, payload.
#[test]
fn stream_total_against_batch_total() {
    let Some(data) = data() else { return };
    let s = Settings::stream();
    println!("| clip | raw B | batch total B | stream total B | CR batch | CR stream | ratio | headers B (first / repeats) | framing B | payload B |");
    for (amc, asf) in common::all_shared_amc(&data) {
        let c = common::load_amc_file(&amc, &asf);
        let packets = stream_packets(&c, &s, StreamConfig::default());
        let batch = Encoder::new(Some(db()), s.clone())
            .unwrap()
            .encode(&c.skeleton, &c.motion)
            .unwrap()
            .bytes
            .len();
        let total: usize = packets.iter().map(|p| p.bytes.len()).sum();
        let headers: Vec<usize> = packets
            .iter()
            .filter(|p| p.kind == PacketKind::Header)
            .map(|p| p.bytes.len())
            .collect();
        let payload: usize = packets
            .iter()
            .filter(|p| p.kind == PacketKind::Segment)
            .map(|p| {
                let raw = mocap_codec::stream::packet::parse(&p.bytes, 1 << 20).unwrap();
                let groups = mocap_codec::stream::joint_groups(&c.skeleton, 0);
                mocap_codec::stream::packet::segment_body(
                    &raw,
                    s.segments.s_m,
                    &groups,
                    usize::MAX,
                    usize::MAX,
                )
                .unwrap()
                .payload
                .len()
            })
            .sum();
        let raw = c.motion.raw_bytes() as f64;
        let ratio = (raw / total as f64) / (raw / batch as f64);
        let h: usize = headers.iter().sum();
        println!(
            "| {} | {raw} | {batch} | {total} | {:.1} | {:.1} | {ratio:.3} | {h} ({} / {}) | {} | {payload} |",
            c.name,
            raw / batch as f64,
            raw / total as f64,
            headers.first().copied().unwrap_or(0),
            headers.get(1..).unwrap_or(&[]).iter().sum::<usize>(),
            total - h - payload,
        );
        // The target: a default stream costs at most 1 / 0.9 of the batch file.
        assert!(ratio >= 0.9, "{}: stream CR {ratio} of batch", c.name);
    }
}

#[test]
fn redundant_copies_are_used_only_for_lost_packets() {
    let c = common::bundled_02_02();
    let s = Settings::stream();
    let with = |redundancy| StreamConfig {
        redundancy,
        ..StreamConfig::default()
    };
    let plain = stream_packets(&c, &s, with(0));
    let packets = stream_packets(&c, &s, with(5));
    let copies = packets
        .iter()
        .filter(|p| p.kind == PacketKind::Redundant)
        .count();
    let segments = plain
        .iter()
        .filter(|p| p.kind == PacketKind::Segment)
        .count();
    assert_eq!(copies, segments, "one copy per segment packet");
    // Nothing lost: the copies change nothing.
    let all: Vec<&Packet> = packets.iter().collect();
    let base: Vec<&Packet> = plain.iter().collect();
    let (d, d0) = (stream_decode(&all), stream_decode(&base));
    assert_eq!(d.tracks, d0.tracks);
    assert!(d
        .status
        .iter()
        .flatten()
        .all(|s| *s == JointStatus::Decoded));
    // The segment packet of period 3 lost: its frames come from the copy,
    // within 5 times the bound; the rest is as without the loss except the
    // next period's blended first frames (concealed).
    let lost = 3 * s.segments.s_m;
    let kept: Vec<&Packet> = packets
        .iter()
        .filter(|p| !(p.kind == PacketKind::Segment && p.frames.start == lost))
        .collect();
    let d = stream_decode(&kept);
    let original = Tracks::from_motion(&c.skeleton, &c.motion).expect("tracks");
    for f in 0..d.tracks.frames {
        for (j, t) in d.tracks.rotations.iter().enumerate() {
            let Some(q) = t.get(f) else { continue };
            match d.status[f][j] {
                JointStatus::Decoded => assert_eq!(*q, d0.tracks.rotations[j][f], "{j} {f}"),
                JointStatus::Recovered => {
                    assert!((lost..lost + s.segments.s_m).contains(&f), "frame {f}");
                    let e = distance(*q, original.rotations[j][f]);
                    assert!(
                        e <= 5.0 * 2.0 * s.thresholds.t_l,
                        "joint {j} frame {f}: {e}"
                    );
                }
                JointStatus::Concealed => {
                    let next = lost + s.segments.s_m;
                    assert!((next..next + s.seam_blend).contains(&f), "frame {f}");
                }
                JointStatus::Drifted => panic!("drift at intra period 1"),
            }
        }
    }
    assert!(d.status[lost].contains(&JointStatus::Recovered));
    assert!(d
        .events
        .iter()
        .any(|e| matches!(e, Event::Recovered { .. })));
    // A forged copy (factor 1) is an error; the decoder goes on.
    let copy = packets
        .iter()
        .find(|p| p.kind == PacketKind::Redundant)
        .expect("a copy");
    let raw = mocap_codec::stream::packet::parse(&copy.bytes, 1 << 20).expect("parse");
    let mut body = raw.body.to_vec();
    body[0] = 1;
    let forged = mocap_codec::stream::packet::write_period_copies(0, raw.seq, &body, raw.check);
    let mut dec = StreamDecoder::new(Some(db())).expect("decoder");
    dec.push_packet(&packets[0].bytes).expect("header");
    assert!(dec.push_packet(&forged).is_err());
    assert!(dec.push_packet(&packets[1].bytes).is_ok());
    // Refused settings.
    let bad = StreamEncoder::with_options(
        Some(db()),
        s.clone(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        with(1),
        &mocap_codec::stream::default_stream_models().expect("models"),
    );
    assert!(bad.is_err());
}

/// A packet file written before segment packets took the period form
/// (ranges form, symbol counts, the single-class stream models; see
/// fixtures/compat) decodes to the frames today's stream of the clip decodes
/// to, and today's stream is smaller.
#[test]
fn streams_of_the_ranges_form_still_decode() {
    let c = common::bundled_02_02();
    let old = common::compat_fixture("02_02-stream-ranges.mcs");
    let forms: Vec<_> = mocap_codec::stream::PacketReader::new(&old, 1 << 20)
        .map(|p| mocap_codec::stream::packet::parse(p.unwrap(), 1 << 20).unwrap())
        .filter(|p| p.kind == PacketKind::Segment)
        .map(|p| p.form)
        .collect();
    assert!(!forms.is_empty());
    assert!(forms
        .iter()
        .all(|f| *f == Some(mocap_codec::stream::packet::SegmentForm::Ranges)));
    let d_old = mocap_codec::stream::StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&old)
        .expect("the earlier stream decodes");
    // The search of the encoder that wrote it.
    let s = Settings::stream().with_search(Search::EARLIER);
    let new = stream_packets(&c, &s, StreamConfig::default());
    let d_new = stream_decode(&new.iter().collect::<Vec<_>>());
    assert_eq!(d_old.tracks, d_new.tracks);
    assert!(d_old
        .status
        .iter()
        .flatten()
        .all(|s| *s == JointStatus::Decoded));
    assert_eq!(d_old.motion.amc_header, c.motion.amc_header);
    let new_bytes: usize = new.iter().map(|p| p.bytes.len()).sum();
    assert!(
        new_bytes < old.len(),
        "{new_bytes} B now, {} B before",
        old.len()
    );
}

/// Redundant copies written before they took the period form (kind 3;
/// fixtures/compat): with the same segment packet lost, the earlier stream
/// and today's recover the same frames from their copies.
#[test]
fn copies_of_the_ranges_form_still_recover() {
    let c = common::bundled_02_02();
    let old = common::compat_fixture("02_02-stream-copies-ranges.mcs");
    let s = Settings::stream().with_search(Search::EARLIER);
    let config = StreamConfig {
        redundancy: 5,
        ..StreamConfig::default()
    };
    let new: Vec<Vec<u8>> = stream_packets(&c, &s, config)
        .into_iter()
        .map(|p| p.bytes)
        .collect();
    let old: Vec<Vec<u8>> = mocap_codec::stream::PacketReader::new(&old, 1 << 20)
        .map(|p| p.expect("packet").to_vec())
        .collect();
    let kinds =
        |v: &[Vec<u8>]| -> Vec<(PacketKind, Option<mocap_codec::stream::packet::SegmentForm>)> {
            v.iter()
                .map(|b| {
                    let r = mocap_codec::stream::packet::parse(b, 1 << 20).unwrap();
                    (r.kind, r.form)
                })
                .collect()
        };
    let (ko, kn) = (kinds(&old), kinds(&new));
    assert_eq!(ko.len(), kn.len());
    assert!(ko.contains(&(
        PacketKind::Redundant,
        Some(mocap_codec::stream::packet::SegmentForm::Ranges)
    )));
    // Drop the third segment packet of each: its copy follows one period later.
    let third = |k: &[(PacketKind, Option<mocap_codec::stream::packet::SegmentForm>)]| {
        k.iter()
            .enumerate()
            .filter(|(_, k)| k.0 == PacketKind::Segment)
            .nth(2)
            .map(|(i, _)| i)
            .unwrap()
    };
    let decode = |v: &[Vec<u8>], drop: usize| {
        let bytes: Vec<u8> = v
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != drop)
            .flat_map(|(_, b)| b.clone())
            .collect();
        StreamDecoder::new(Some(db()))
            .unwrap()
            .decode_all(&bytes)
            .expect("decode")
    };
    let (a, b) = (decode(&old, third(&ko)), decode(&new, third(&kn)));
    assert!(a
        .status
        .iter()
        .flatten()
        .any(|s| *s == JointStatus::Recovered));
    assert_eq!(a.status, b.status);
    assert_eq!(a.tracks, b.tracks);
    let (so, sn): (usize, usize) = (
        old.iter().map(Vec::len).sum(),
        new.iter().map(Vec::len).sum(),
    );
    assert!(sn < so, "{sn} B now, {so} B before");
}

/// A stream of the period form coded with the stream models before their
/// retraining for the finest-first refinement (fingerprint
/// `fa1722eff771f6a4`; fixtures/compat) decodes to the frames today's
/// stream of the clip decodes to with the search of then, and
/// today's default stream is smaller.
#[test]
fn streams_of_the_earlier_stream_models_still_decode() {
    let c = common::bundled_02_02();
    let old = common::compat_fixture("02_02-stream-period.mcs");
    let d_old = decode_earlier_stream(&old, 0xfa17_22ef_f771_f6a4u64);
    let s = Settings::stream();
    let then = stream_packets(
        &c,
        &s.clone().with_search(Search::EARLIER),
        StreamConfig::default(),
    );
    assert_eq!(
        d_old.tracks,
        stream_decode(&then.iter().collect::<Vec<_>>()).tracks
    );
    let now: usize = stream_packets(&c, &s, StreamConfig::default())
        .iter()
        .map(|p| p.bytes.len())
        .sum();
    assert!(now < old.len(), "{now} B now, {} B before", old.len());
}

/// Decodes a stream of earlier stream models after checking that its header
/// names the models with fingerprint `fp`, which are not today's.
fn decode_earlier_stream(old: &[u8], fp: u64) -> mocap_codec::stream::StreamDecoded {
    let header = mocap_codec::stream::PacketReader::new(old, 1 << 20)
        .map(|p| mocap_codec::stream::packet::parse(p.unwrap(), 1 << 20).unwrap())
        .find(|p| p.kind == PacketKind::Header)
        .expect("a header");
    assert!(
        header.body.windows(8).any(|w| w == fp.to_le_bytes()),
        "the header names the earlier models"
    );
    assert_ne!(
        mocap_codec::stream::models::default_stream_models()
            .unwrap()
            .fingerprint(),
        fp
    );
    StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(old)
        .expect("the earlier stream decodes")
}

/// A stream of the codec before packets were coded in cross-joint contexts
/// (fixtures/compat: stream models d6d7849196d8fa89, no reference states)
/// decodes to the frames today's stream of the clip decodes to (the
/// contexts change the bytes, not the motion), and today's is smaller.
#[test]
fn streams_without_cross_joint_contexts_still_decode() {
    let c = common::bundled_02_02();
    let old = common::compat_fixture("02_02-stream-d6d7.mcs");
    let d_old = decode_earlier_stream(&old, 0xd6d7_8491_96d8_fa89u64);
    let s = Settings::stream();
    let now = stream_packets(&c, &s, StreamConfig::default());
    assert_eq!(
        d_old.tracks,
        stream_decode(&now.iter().collect::<Vec<_>>()).tracks
    );
    let bytes: usize = now.iter().map(|p| p.bytes.len()).sum();
    assert!(bytes < old.len(), "{bytes} B now, {} B before", old.len());
}

/// A stream of the release before the compact packet framing
/// (fixtures/compat: two sync bytes and a CRC32 per packet) decodes to the
/// frames of today's stream of the clip, `PacketCheck::Crc32` still writes
/// it byte for byte, and today's default framing is 3 bytes less per packet.
#[test]
fn streams_of_the_crc32_framing_still_decode_and_are_still_written() {
    use mocap_codec::stream::packet::PacketCheck;
    let c = common::bundled_02_02();
    let old = common::compat_fixture("02_02-stream-crc32.mcs");
    let s = Settings::stream();
    let crc32 = stream_packets(
        &c,
        &s,
        StreamConfig {
            packet_check: PacketCheck::Crc32,
            ..StreamConfig::default()
        },
    );
    let written: Vec<u8> = crc32.iter().flat_map(|p| p.bytes.clone()).collect();
    assert_eq!(written, old, "the CRC32 framing writes the earlier stream");
    let d_old = StreamDecoder::new(Some(db()))
        .unwrap()
        .decode_all(&old)
        .expect("the earlier stream decodes");
    let now = stream_packets(&c, &s, StreamConfig::default());
    assert_eq!(
        d_old.tracks,
        stream_decode(&now.iter().collect::<Vec<_>>()).tracks
    );
    let bytes: usize = now.iter().map(|p| p.bytes.len()).sum();
    assert_eq!(bytes + 3 * now.len(), old.len());
}
