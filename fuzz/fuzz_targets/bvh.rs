//! BVH text: the parser must never panic, and an accepted file must convert
//! to tracks and poses and survive the writer (rewrite, re-parse, compare).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_io::tracks::Tracks;
use mocap_io::{bvh, fk, text, Format, Limits};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = text::decode_utf8(data, Format::Bvh) else {
        return;
    };
    let limits = Limits::default();
    let Ok(parsed) = bvh::parse_str(text, &limits) else {
        return;
    };
    let (skel, motion) = (&parsed.skeleton, &parsed.motion);
    let _ = skel.validate();
    let _ = Tracks::from_motion(skel, motion);
    let _ = fk::poses(skel, motion);
    if let Ok(out) = bvh::write(skel, motion) {
        let again = bvh::parse_str(&out, &limits)
            .unwrap_or_else(|e| panic!("rewritten BVH does not parse: {e}\n{out}"));
        assert_eq!(&again.skeleton, skel, "BVH rewrite changed the skeleton");
        assert_eq!(&again.motion, motion, "BVH rewrite changed the motion");
    }
});
