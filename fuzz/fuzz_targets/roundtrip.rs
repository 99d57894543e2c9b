//! The codec guarantee on arbitrary motions of the tiny skeleton: settings
//! and frames come from the input (see `mocap_fuzz::roundtrip_case`);
//! encoding and decoding must succeed, keep the frame count, and keep every
//! joint within its threshold and every translation within `t_pos_cm`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_fuzz::{check_roundtrip, roundtrip_case};

fuzz_target!(|data: &[u8]| {
    check_roundtrip(&roundtrip_case(data));
});
