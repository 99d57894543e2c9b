//! Mixed entropy streams over a fixed layout. The first byte selects the mode
//! (bit 7) and the op count, two bytes per op follow (see
//! `mocap_fuzz::parse_script`).
//!
//! * Decode mode: the rest is a stream; pulling the script's ops from it must
//!   never panic and never return a block of the wrong length.
//! * Encode mode: the rest gives values for the ops; encoding them must
//!   succeed and decoding must return them exactly.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_fuzz::{decode_script, encode_script, parse_script};

fuzz_target!(|data: &[u8]| {
    let (head, ops, rest) = parse_script(data);
    if head & 0x80 == 0 {
        let _ = decode_script(&ops, rest);
    } else {
        let (stream, pushed) =
            encode_script(&ops, rest).unwrap_or_else(|e| panic!("encoding failed: {e}"));
        let got = decode_script(&ops, &stream)
            .unwrap_or_else(|e| panic!("decoding the encoder's stream failed: {e}"));
        assert_eq!(got, pushed, "round trip changed the values");
    }
});
