//! glTF (GLB) bytes: the reader must never panic, and an accepted file must
//! survive the writer (write, re-read: the same frame count; the joint count
//! may drop where a joint leaf turns out to be an end point once its
//! non-joint children are gone).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_gltf::{read_glb, write_glb, ReadOptions, WriteOptions};

fuzz_target!(|data: &[u8]| {
    let mut opts = ReadOptions::default();
    // Small bounds: resampling a hostile timeline may not take the fuzzer's memory.
    opts.limits.max_frames = 100_000;
    opts.limits.max_values = 10_000_000;
    let Ok(c) = read_glb(data, &opts) else {
        return;
    };
    if let Ok(out) = write_glb(&c.skeleton, &c.motion, &WriteOptions::default()) {
        let again =
            read_glb(&out, &opts).unwrap_or_else(|e| panic!("rewritten glTF does not read: {e}"));
        assert_eq!(again.motion.frame_count(), c.motion.frame_count());
    }
});
