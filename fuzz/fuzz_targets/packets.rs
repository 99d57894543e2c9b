//! Stream packets. Byte 0 picks the mode (bit 0):
//!
//! * 0, decode: the rest is a packet stream, split with `PacketReader` and
//!   pushed packet by packet into a `StreamDecoder` (default database),
//!   damaged packets again with their checksums fixed. No panic; frames
//!   carry one value and status per joint, with consecutive indices; the
//!   decoder state stays bounded; `decode_all` agrees
//!   (`mocap_fuzz::check_packet_stream`).
//! * 1, round trip: a motion of the tiny skeleton and a packet layout from
//!   the rest (`mocap_fuzz::stream_case`), stream-encoded with
//!   `intra_period` 1, packets dropped by a mask, decoded: frame count kept
//!   when header and end survive, every decoded joint equal to the batch
//!   decoder's output (`mocap_fuzz::check_stream_roundtrip`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_fuzz::{check_packet_stream, check_stream_roundtrip, stream_case};

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode & 1 == 0 {
        check_packet_stream(rest);
    } else {
        check_stream_roundtrip(&stream_case(rest));
    }
});
