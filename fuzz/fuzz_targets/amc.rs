//! AMC text against the fixed tiny skeleton: the parser must never panic,
//! and an accepted motion must convert to tracks and poses and survive the
//! writer (rewrite, re-parse, compare).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_fuzz::tiny_skeleton;
use mocap_io::tracks::Tracks;
use mocap_io::{amc, fk, text, Format, Limits};

const FPS: f64 = 120.0;

fuzz_target!(|data: &[u8]| {
    let skel = tiny_skeleton();
    let Ok(text) = text::decode_utf8(data, Format::Amc) else {
        return;
    };
    let limits = Limits::default();
    let Ok(motion) = amc::parse_str(text, skel, FPS, &limits) else {
        return;
    };
    assert_eq!(motion.channels, skel.channel_count(), "channel count");
    let _ = Tracks::from_motion(skel, &motion);
    let _ = fk::poses(skel, &motion);
    if let Ok(out) = amc::write(skel, &motion) {
        let again = amc::parse_str(&out, skel, FPS, &limits)
            .unwrap_or_else(|e| panic!("rewritten AMC does not parse: {e}\n{out}"));
        assert_eq!(again, motion, "AMC rewrite changed the motion");
    }
});
