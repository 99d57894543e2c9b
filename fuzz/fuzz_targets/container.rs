//! Codec containers: `Decoder::decode` (with the embedded default database)
//! must never panic or allocate beyond its limits. Each input is tried as
//! given and again with its trailing CRC32 recomputed, so mutations reach the
//! header, skeleton and payload decoders past the checksum.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_codec::Decoder;
use mocap_fuzz::{default_db, with_fixed_crc};

fn check(bytes: &[u8]) {
    let Ok(dec) = Decoder::new(Some(default_db())).decode(bytes, None) else {
        return;
    };
    assert_eq!(dec.motion.frame_count(), dec.header.frames, "frame count");
    assert_eq!(dec.tracks.frames, dec.header.frames, "track frames");
    assert_eq!(
        dec.motion.channels,
        dec.skeleton.channel_count(),
        "channel count"
    );
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Some(fixed) = with_fixed_crc(data) {
        check(&fixed);
    }
});
