//! ASF text: the parser must never panic, and a skeleton it accepts must be
//! usable downstream and survive the writer (rewrite, re-parse, compare).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_io::{asf, text, Format, Limits};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = text::decode_utf8(data, Format::Asf) else {
        return;
    };
    let limits = Limits::default();
    let Ok(skel) = asf::parse_str(text, &limits) else {
        return;
    };
    let _ = skel.validate();
    let _ = skel.children();
    let _ = skel.channel_offsets();
    if let Ok(out) = asf::write(&skel) {
        let again = asf::parse_str(&out, &limits)
            .unwrap_or_else(|e| panic!("rewritten ASF does not parse: {e}\n{out}"));
        assert_eq!(again, skel, "ASF rewrite changed the skeleton");
    }
});
