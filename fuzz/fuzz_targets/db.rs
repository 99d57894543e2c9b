//! Primitive database files: `Database::from_bytes` must never panic or
//! allocate beyond its limits. Each input is tried as given and, when it
//! starts with the magic, again with its length and fingerprint fields made
//! consistent, so mutations reach the body decoder past the integrity check.
//! An accepted database must re-encode to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mocap_fuzz::with_fixed_fingerprint;
use mocap_primitives::{Database, Limits};

fn check(bytes: &[u8]) {
    if let Ok(db) = Database::from_bytes(bytes, &Limits::default()) {
        assert_eq!(db.to_bytes(), bytes, "accepted database is not canonical");
        assert_eq!(db.encoded_len(), bytes.len(), "encoded_len");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Some(fixed) = with_fixed_fingerprint(data) {
        check(&fixed);
    }
});
