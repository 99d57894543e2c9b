//! The jitter buffer in front of a stream decoder: reordering within the
//! window decodes exactly as in-order delivery; beyond it packets count as
//! lost; duplicates are dropped.

mod common;

use common::{db, stream_packets, tiny_amc, Loaded, Rng};
use mocap_codec::stream::{
    Frame, JitterBuffer, JitterConfig, Packet, Pushed, StreamConfig, StreamDecoder,
};
use mocap_codec::Settings;

/// The fixture stretched to 40 frames (each frame nudged so periods differ).
fn long_clip() -> Loaded {
    let mut c = tiny_amc();
    let ch = c.motion.channels;
    let base = c.motion.values.clone();
    let frames = base.len() / ch;
    c.motion.values = (0..40)
        .flat_map(|f| {
            let src = &base[(f % frames) * ch..(f % frames + 1) * ch];
            src.iter()
                .map(move |v| v + 0.05 * f as f64)
                .collect::<Vec<_>>()
        })
        .collect();
    c
}

/// Packets of the clip: S_M = 4, two joints per packet.
fn packets(c: &Loaded) -> (Vec<Packet>, usize) {
    let settings = Settings::default()
        .with_t_l(0.01)
        .with_s_m(4)
        .with_intra_period(1);
    let config = StreamConfig {
        joints_per_packet: 2,
        header_interval: 3,
        ..StreamConfig::default()
    };
    let groups = mocap_codec::stream::joint_groups(&c.skeleton, 2).len();
    (stream_packets(c, &settings, config), groups)
}

/// Frames decoded from datagrams arriving in `order`, through a jitter
/// buffer (or straight, for the reference).
fn decode(packets: &[Packet], order: &[usize], jitter: Option<JitterConfig>) -> Vec<Frame> {
    let mut dec = StreamDecoder::new(Some(db())).expect("decoder");
    let mut frames = Vec::new();
    let mut jb = jitter.map(JitterBuffer::new);
    let mut feed = |dec: &mut StreamDecoder, bytes: &[u8]| {
        let _ = dec.push_packet(bytes);
        while let Some(f) = dec.next_frame() {
            frames.push(f);
        }
    };
    for &i in order {
        match jb.as_mut() {
            Some(j) => {
                j.push(&packets[i].bytes, 0).expect("valid packet");
                while let Some(p) = j.pop() {
                    feed(&mut dec, &p.bytes);
                }
            }
            None => feed(&mut dec, &packets[i].bytes),
        }
    }
    if let Some(j) = jb.as_mut() {
        j.flush();
        while let Some(p) = j.pop() {
            feed(&mut dec, &p.bytes);
        }
    }
    dec.finish().expect("finish");
    while let Some(f) = dec.next_frame() {
        frames.push(f);
    }
    frames
}

/// An arrival order where no packet arrives after one `max_shift` or more
/// sequence numbers later: sorted by sequence number plus a random shift.
fn shuffled(n: usize, max_shift: u64, rng: &mut Rng) -> Vec<usize> {
    let mut keyed: Vec<(u64, usize)> = (0..n)
        .map(|i| (i as u64 * 1000 + rng.next() % (max_shift * 1000), i))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[test]
fn reordering_within_the_window_decodes_as_in_order() {
    let c = long_clip();
    let (ps, groups) = packets(&c);
    assert!(
        groups > 1 && ps.len() > 30,
        "{groups} groups, {} packets",
        ps.len()
    );
    let in_order: Vec<usize> = (0..ps.len()).collect();
    let want = decode(&ps, &in_order, None);
    assert_eq!(want.len(), 40);
    assert!(want.iter().all(Frame::is_exact));
    let config = JitterConfig {
        packets_per_period: Some(groups),
        ..JitterConfig::default()
    };
    let window = JitterBuffer::new(config).window_packets();
    let mut rng = Rng(0x9E37_79B9);
    for trial in 0..200 {
        let order = shuffled(ps.len(), window, &mut rng);
        let got = decode(&ps, &order, Some(config));
        assert_eq!(got, want, "trial {trial}: order {order:?}");
    }
    // Without being told, the buffer learns the groups; shifts below one
    // period plus one packet are repaired from the start.
    for trial in 0..100 {
        let order = shuffled(ps.len(), 2, &mut rng);
        let got = decode(&ps, &order, Some(JitterConfig::default()));
        assert_eq!(got, want, "trial {trial}: order {order:?}");
    }
}

#[test]
fn beyond_the_window_counts_as_lost_and_duplicates_are_dropped() {
    let c = long_clip();
    let (ps, groups) = packets(&c);
    let config = JitterConfig {
        packets_per_period: Some(groups),
        ..JitterConfig::default()
    };
    let mut j = JitterBuffer::new(config);
    let w = j.window_packets() as usize;
    // Packet 5 arrives after the packet a window past it, then twice more;
    // every other packet is sent twice.
    let mut order: Vec<usize> = (0..ps.len()).filter(|&i| i != 5).collect();
    let at = order.iter().position(|&i| i == 5 + w).unwrap() + 1;
    order.insert(at, 5);
    order.insert(at + 1, 5);
    let mut released = Vec::new();
    let mut outcomes = Vec::new();
    for &i in &order {
        outcomes.push(j.push(&ps[i].bytes, i as u64).unwrap());
        if i % 2 == 0 {
            outcomes.push(j.push(&ps[i].bytes, i as u64).unwrap());
        }
        while let Some(p) = j.pop() {
            assert_eq!(p.tag, p.seq, "tags travel with their packets");
            released.push(p.seq as usize);
        }
    }
    j.flush();
    while let Some(p) = j.pop() {
        released.push(p.seq as usize);
    }
    let want: Vec<usize> = (0..ps.len()).filter(|&i| i != 5).collect();
    assert_eq!(released, want);
    let s = j.stats();
    assert_eq!(s.lost, 1);
    assert_eq!(s.late, 2);
    assert_eq!(s.duplicates as usize, ps.len().div_ceil(2));
    assert!(outcomes.contains(&Pushed::Late) && outcomes.contains(&Pushed::Duplicate));

    // The decoder conceals exactly the lost packet's frames and joints
    // (with S_M = 4 intra seams are not blended: a 4-frame blend would
    // reach the frames the next blend continues).
    let frames = decode(&ps, &order, Some(config));
    assert_eq!(frames.len(), 40);
    let concealed = frames.iter().filter(|f| !f.is_exact()).count();
    assert!((1..=4).contains(&concealed), "{concealed} frames concealed");
}
