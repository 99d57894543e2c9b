//! Codec containers: `Decoder::decode` (with the embedded default database)
//! must never panic or allocate beyond its limits, and where it decodes, the
//! random-access sampler gives the same bits at a few frames. Each input is
//! tried as given and again with its trailing CRC32 recomputed, so mutations
//! reach the header, skeleton and payload decoders past the checksum.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_codec::Decoder;
use mocap_fuzz::{default_db, with_fixed_crc};

fn check(bytes: &[u8]) {
    let decoder = Decoder::new(Some(default_db()));
    let Ok(dec) = decoder.decode(bytes, None) else {
        return;
    };
    assert_eq!(dec.motion.frame_count(), dec.header.frames, "frame count");
    assert_eq!(dec.tracks.frames, dec.header.frames, "track frames");
    assert_eq!(
        dec.motion.channels,
        dec.skeleton.channel_count(),
        "channel count"
    );
    let mut sampler = decoder
        .sampler(bytes, None)
        .expect("a container that decodes opens");
    let n = dec.tracks.frames;
    let bits = |q: [f64; 4]| q.map(f64::to_bits);
    for f in [0, n / 3, n / 2, n.saturating_sub(1)]
        .into_iter()
        .filter(|&f| f < n)
    {
        let pose = sampler.sample(f).expect("a decoded frame samples");
        for (j, track) in dec.tracks.rotations.iter().enumerate() {
            if let Some(q) = track.get(f) {
                let want = q.to_array();
                assert_eq!(
                    bits(pose.rotations[j].to_array()),
                    bits(want),
                    "joint {j} frame {f}"
                );
            }
        }
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Some(fixed) = with_fixed_crc(data) {
        check(&fixed);
    }
});
