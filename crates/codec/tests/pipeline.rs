//! The pipelined stream encoder: the same packets as the encoder on the
//! caller's thread, its errors on the caller's side, a bounded queue.

mod common;

use common::{data, db, shared_amc, stream_packets, tiny_amc, Loaded};
use mocap_codec::stream::{
    Packet, PacketKind, PipelinedEncoder, StreamConfig, StreamEncoder, StreamInfo,
};
use mocap_codec::{Error, Settings};

/// Encodes `c` on a coding thread, taking packets after every push; also
/// returns the most hand-offs ever pending and the encoder's reports.
fn pipelined(c: &Loaded, s: &Settings, config: StreamConfig) -> (Vec<Packet>, usize, usize) {
    let models = mocap_codec::stream::default_stream_models().unwrap();
    let enc = StreamEncoder::with_options(
        Some(db()),
        s.clone(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        config,
        &models,
    )
    .unwrap();
    std::thread::scope(|scope| {
        let mut p = PipelinedEncoder::spawn(scope, enc).unwrap();
        let (mut out, mut most) = (Vec::new(), 0);
        for f in 0..c.motion.frame_count() {
            p.push_frame(c.motion.frame(f).unwrap()).unwrap();
            assert!(p.buffered_frames() < s.segments.s_m);
            most = most.max(p.pending());
            while let Some(coded) = p.try_next().unwrap() {
                assert!(coded.ready_at >= coded.queued_at);
                out.extend(coded.packets);
            }
            // Now and then wait for the period just handed over.
            if f % 3 == 0 && p.buffered_frames() == 0 {
                let coded = p.wait_next(std::time::Duration::from_secs(60)).unwrap();
                out.extend(coded.expect("coded in time").packets);
            }
        }
        let (rest, enc) = p.finish().unwrap();
        out.extend(rest.into_iter().flat_map(|c| c.packets));
        (out, most, enc.frames())
    })
}

#[test]
fn pipelined_packets_are_the_encoders() {
    let c = tiny_amc();
    for s in [
        Settings::stream(),
        Settings::stream().with_intra_period(0).with_s_m(2),
    ] {
        let config = StreamConfig {
            redundancy: 3,
            ..StreamConfig::default()
        };
        let (got, _, frames) = pipelined(&c, &s, config);
        assert_eq!(got, stream_packets(&c, &s, config));
        assert_eq!(frames, c.motion.frame_count());
        assert_eq!(got.last().map(|p| p.kind), Some(PacketKind::End));
    }
}

#[test]
fn pipelined_packets_on_a_shared_clip() {
    let Some(data) = data() else { return };
    let c = shared_amc(&data, "05", "05_20");
    let s = Settings::stream();
    let config = StreamConfig {
        joints_per_packet: 8,
        ..StreamConfig::default()
    };
    let (got, most, _) = pipelined(&c, &s, config);
    let want = stream_packets(&c, &s, config);
    assert!(got == want, "pipelined and direct packets differ");
    // The queue, the period being coded, and one coded since the last look.
    assert!(
        most <= PipelinedEncoder::QUEUE + 2,
        "{most} hand-offs pending"
    );
    println!(
        "05_20: {} packets, at most {most} periods pending while pushing back to back",
        got.len()
    );
}

#[test]
fn bad_frames_are_refused_on_the_callers_side() {
    let c = tiny_amc();
    let enc = StreamEncoder::new(
        None,
        Settings::default(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
    )
    .unwrap();
    let channels = enc.channels();
    std::thread::scope(|scope| {
        let mut p = PipelinedEncoder::spawn(scope, enc).unwrap();
        assert!(matches!(p.push_frame(&[0.0]), Err(Error::Mismatch(_))));
        let mut nan = vec![0.0; channels];
        nan[0] = f64::NAN;
        assert!(matches!(p.push_frame(&nan), Err(Error::Mismatch(_))));
        // Refused frames leave the stream as it was.
        p.push_frame(c.motion.frame(0).unwrap()).unwrap();
        let (rest, enc) = p.finish().unwrap();
        assert_eq!(enc.frames(), 1);
        let kinds: Vec<PacketKind> = rest
            .iter()
            .flat_map(|c| &c.packets)
            .map(|p| p.kind)
            .collect();
        assert_eq!(
            kinds,
            [PacketKind::Header, PacketKind::Segment, PacketKind::End]
        );
    });
}

#[test]
fn an_encoder_with_frames_is_refused() {
    let c = tiny_amc();
    let mut enc = StreamEncoder::new(
        None,
        Settings::default(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
    )
    .unwrap();
    let _ = enc.push_frame(c.motion.frame(0).unwrap()).unwrap();
    std::thread::scope(|scope| {
        assert!(matches!(
            PipelinedEncoder::spawn(scope, enc),
            Err(Error::Misuse(_))
        ));
    });
}
