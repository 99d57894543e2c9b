//! Database files found by the `db` fuzz target (`fuzz/`), kept as ordinary
//! tests. The target fixes up the header's length and fingerprint before
//! parsing, so these inputs carry consistent headers and reach the body
//! decoder and the value checks behind it.

use mocap_primitives::{Database, Error, Limits};

fn hex(s: &str) -> Vec<u8> {
    assert!(s.len() % 2 == 0, "odd hex length");
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex digit"))
        .collect()
}

fn parse(h: &str) -> mocap_primitives::Result<Database> {
    Database::from_bytes(&hex(h), &Limits::default())
}

/// The smallest database the fuzzer found accepted (no clips, no joints):
/// it must re-encode to exactly its own bytes.
#[test]
fn minimal_accepted_database_is_canonical() {
    let bytes = hex("4d43504442000100721081fa0216009d1000000020131414505b42000100193f01200000");
    let db = Database::from_bytes(&bytes, &Limits::default()).expect("accepted");
    assert_eq!(db.joint_count(), 0);
    assert_eq!(db.to_bytes(), bytes);
    assert_eq!(db.encoded_len(), bytes.len());
}

/// A body that decodes but has a byte after the last joint.
#[test]
fn trailing_body_byte_is_not_canonical() {
    let r = parse("4d435044420001005972cc21b4f4bec911000000616ef90000000000bbffb34006012c0000");
    assert!(matches!(r, Err(Error::NonCanonical)), "{r:?}");
}

/// A joint count far beyond the limit, checked before anything is allocated.
#[test]
fn joint_count_beyond_limit() {
    let r = parse("4d435044420001009e4063cdf7e1c32711000000067b14ae47e17a0000aee9703f0000813f");
    assert!(
        matches!(
            r,
            Err(Error::LimitExceeded {
                what: "joint count",
                ..
            })
        ),
        "{r:?}"
    );
}

/// A joint whose stored training error is NaN.
#[test]
fn nan_training_error() {
    let r = parse(
        "4d4350444200010084cd693d79d20e6b3000000001010101012b010141017c01010101010101010101\
         01010101010101ffffffffffffffffffffffff1a00150000000000",
    );
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
}

/// A primitive quaternion far from unit norm.
#[test]
fn primitive_quaternion_not_unit() {
    let r = parse(
        "4d435044420001009c109dcfc8aec9b134000000010101010101010101067a27010101010501010101\
         0101010101010101010101010101010101010106fffefe0101010126000000",
    );
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
}
