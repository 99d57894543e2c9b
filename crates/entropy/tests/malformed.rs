//! Hostile, truncated and corrupted input must produce errors, never panics or huge allocations.

use mocap_entropy::{
    stream_kind, CategoricalDecoder, CategoricalEncoder, CategoricalModel, CoefficientDecoder,
    CoefficientEncoder, Error, Limits,
};
use proptest::prelude::*;

/// Limits small enough that even garbage that opens successfully decodes quickly.
fn small_limits() -> Limits {
    Limits {
        max_symbols: 20_000,
        max_alphabet: 300,
        max_payload_bytes: 4096,
    }
}

/// Opens and fully drains every decoder on `bytes`; only errors are acceptable failures.
fn exercise_all_decoders(bytes: &[u8], model: &CategoricalModel) {
    let limits = small_limits();
    let _ = stream_kind(bytes);
    let _ = CategoricalModel::read_from(bytes, &limits);
    if let Ok(mut dec) = CategoricalDecoder::new(bytes, &limits) {
        assert!(dec.encoded_len() <= bytes.len());
        drain_categorical(&mut dec);
        let _ = dec.finish();
    }
    if let Ok(mut dec) = CategoricalDecoder::with_model(bytes, model, &limits) {
        drain_categorical(&mut dec);
        let _ = dec.finish();
    }
    if let Ok(mut dec) = CoefficientDecoder::new(bytes, &limits) {
        assert!(dec.encoded_len() <= bytes.len());
        let mut out = Vec::new();
        let mut steps = 0;
        while dec.remaining() > 0 && steps < 100_000 {
            let n = dec.remaining().min(97) as usize;
            if dec.decode_n(n, &mut out).is_err() {
                break;
            }
            steps += 1;
        }
        let _ = dec.next_symbol();
        let _ = dec.finish();
    }
}

fn drain_categorical(dec: &mut CategoricalDecoder) {
    let alphabet = dec.alphabet_size();
    let mut out = Vec::new();
    while dec.remaining() > 0 {
        let n = dec.remaining().min(50) as usize;
        if dec.decode_n(n, &mut out).is_err() {
            break;
        }
    }
    assert!(out.iter().all(|&s| s < alphabet));
}

fn sample_model() -> CategoricalModel {
    CategoricalModel::from_frequencies(&[9, 0, 3, 1, 1, 0, 7]).unwrap()
}

fn valid_streams() -> Vec<Vec<u8>> {
    let mut streams = Vec::new();
    let mut enc = CategoricalEncoder::new(7).unwrap();
    enc.extend_from_slice(&[0, 2, 3, 6, 6, 0, 4, 0, 2, 6, 0, 0])
        .unwrap();
    streams.push(enc.finish().unwrap());
    let mut enc = CategoricalEncoder::with_model(sample_model());
    enc.extend_from_slice(&[0, 2, 3, 6, 6, 0, 4, 0, 2, 6, 0, 0])
        .unwrap();
    streams.push(enc.finish().unwrap());
    let mut enc = CoefficientEncoder::new();
    enc.extend_from_slice(&[0, 0, 3, -1, i32::MIN, 0, 0, 0, 0, 12345, i32::MAX, 1])
        .unwrap();
    enc.push_zeros(900).unwrap();
    enc.push(-7).unwrap();
    streams.push(enc.finish().unwrap());
    streams
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        exercise_all_decoders(&bytes, &sample_model());
    }

    #[test]
    fn plausible_headers_never_panic(
        kind in 1u8..=3,
        tail in prop::collection::vec(any::<u8>(), 0..200),
    ) {
        // Valid version and kind so the fuzzing reaches the model and payload parsers.
        let mut bytes = vec![1, kind];
        bytes.extend_from_slice(&tail);
        exercise_all_decoders(&bytes, &sample_model());
    }

    #[test]
    fn corrupted_streams_never_panic(
        which in 0usize..3,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let mut bytes = valid_streams().swap_remove(which);
        for (i, b) in edits {
            let at = i.index(bytes.len());
            bytes[at] = b;
        }
        exercise_all_decoders(&bytes, &sample_model());
    }
}

/// LEB128, as in the stream format.
fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn table(bytes: &mut Vec<u8>, alphabet: u16, used: &[(u16, u16)]) {
    let mut entries: Vec<(u16, u16)> = used.iter().map(|&(s, f)| (s % alphabet, f)).collect();
    entries.sort_unstable();
    entries.dedup_by_key(|e| e.0);
    varint(bytes, entries.len() as u64);
    let mut next = 0u64;
    for &(symbol, freq) in &entries {
        varint(bytes, u64::from(symbol) - next);
        varint(bytes, u64::from(freq) + 1);
        next = u64::from(symbol) + 1;
    }
}

/// A structurally valid stream (correct header and model tables) with a random payload, so the
/// ANS decoder itself runs on garbage.
fn garbage_payload_stream(
    kind: u8,
    count: u64,
    used: &[(u16, u16)],
    values: &[(u16, u16)],
    words: &[u32],
) -> Vec<u8> {
    let mut bytes = vec![1, kind];
    varint(&mut bytes, count);
    if kind == 1 {
        varint(&mut bytes, 256);
        table(&mut bytes, 256, used);
    } else {
        table(&mut bytes, 72, used);
        table(&mut bytes, 140, values);
    }
    varint(&mut bytes, words.len() as u64);
    for w in words {
        bytes.extend_from_slice(&w.to_le_bytes());
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn garbage_payloads_never_panic(
        kind in prop_oneof![Just(1u8), Just(3u8)],
        count in 1u64..20_000,
        used in prop::collection::vec((any::<u16>(), any::<u16>()), 1..40),
        values in prop::collection::vec((any::<u16>(), any::<u16>()), 0..40),
        words in prop::collection::vec(any::<u32>(), 0..40),
    ) {
        let bytes = garbage_payload_stream(kind, count, &used, &values, &words);
        let limits = small_limits();
        // A payload ending in a zero word is the only way opening may fail here.
        let check = |e: Error| -> Result<(), TestCaseError> {
            prop_assert!(matches!(e, Error::Malformed(_)), "{:?}", e);
            Ok(())
        };
        if kind == 1 {
            match CategoricalDecoder::new(&bytes, &limits) {
                Ok(mut dec) => {
                    prop_assert_eq!(dec.encoded_len(), bytes.len());
                    drain_categorical(&mut dec);
                    prop_assert_eq!(dec.remaining(), 0);
                    let _ = dec.finish();
                }
                Err(e) => check(e)?,
            }
        } else {
            match CoefficientDecoder::new(&bytes, &limits) {
                Ok(dec) => prop_assert_eq!(dec.encoded_len(), bytes.len()),
                Err(e) => check(e)?,
            }
        }
        exercise_all_decoders(&bytes, &sample_model());
    }
}

#[test]
fn every_truncation_is_an_error() {
    let limits = Limits::default();
    let model = sample_model();
    for stream in valid_streams() {
        for cut in 0..stream.len() {
            let prefix = &stream[..cut];
            assert!(
                CategoricalDecoder::new(prefix, &limits).is_err(),
                "cut {cut}"
            );
            assert!(
                CategoricalDecoder::with_model(prefix, &model, &limits).is_err(),
                "cut {cut}"
            );
            assert!(
                CoefficientDecoder::new(prefix, &limits).is_err(),
                "cut {cut}"
            );
        }
    }
}

#[test]
fn header_fields_are_checked_against_limits() {
    let limits = small_limits();
    // Symbol count far beyond the limit.
    let huge_count = [1u8, 3, 0xff, 0xff, 0xff, 0xff, 0x0f];
    assert!(matches!(
        CoefficientDecoder::new(&huge_count, &limits),
        Err(Error::LimitExceeded {
            what: "symbol count",
            ..
        })
    ));
    // Alphabet beyond the limit.
    let huge_alphabet = [1u8, 1, 1, 0xff, 0xff, 0x03];
    assert!(matches!(
        CategoricalDecoder::new(&huge_alphabet, &limits),
        Err(Error::LimitExceeded {
            what: "alphabet size",
            ..
        })
    ));
    assert!(matches!(
        CategoricalModel::read_from(&[0xff, 0xff, 0x03], &limits),
        Err(Error::LimitExceeded { .. })
    ));
    // Payload length beyond the limit, then beyond the input.
    let mut big_payload = vec![1u8, 3, 1, 1, 0, 1, 0];
    big_payload.extend_from_slice(&[0x80, 0x80, 0x80, 0x80, 0x01]);
    assert!(matches!(
        CoefficientDecoder::new(&big_payload, &limits),
        Err(Error::LimitExceeded {
            what: "payload bytes",
            ..
        })
    ));
    let short_payload = [1u8, 3, 1, 1, 0, 1, 0, 3, 1, 2, 3, 4];
    assert!(matches!(
        CoefficientDecoder::new(&short_payload, &limits),
        Err(Error::Truncated(_))
    ));
}

#[test]
fn structural_errors_are_typed() {
    let limits = Limits::default();
    assert_eq!(
        CoefficientDecoder::new(&[2, 3, 0], &limits).err(),
        Some(Error::UnsupportedVersion(2))
    );
    assert_eq!(
        CoefficientDecoder::new(&[1, 1, 0, 4], &limits).err(),
        Some(Error::WrongStreamKind {
            found: 1,
            expected: 3
        })
    );
    assert!(matches!(stream_kind(&[1, 9]), Err(Error::Malformed(_))));
    assert!(matches!(stream_kind(&[]), Err(Error::Truncated(_))));
    // Model table: zero count, symbol past the alphabet, more symbols than the alphabet.
    for table in [
        &[1u8, 1, 1, 4, 1, 0, 0][..],
        &[1, 1, 1, 4, 1, 4, 1],
        &[1, 1, 1, 2, 3, 0, 1, 0, 1, 0, 1],
        &[1, 1, 1, 2, 0],
    ] {
        assert!(
            matches!(
                CategoricalDecoder::new(table, &limits),
                Err(Error::Malformed(_))
            ),
            "{table:?}"
        );
    }
    // Coefficient table naming a token past the alphabet.
    assert!(matches!(
        CoefficientDecoder::new(&[1, 3, 1, 1, 0xd4, 0x01, 1], &limits),
        Err(Error::Malformed(_))
    ));
    // Payload whose last word is zero cannot come from an encoder.
    assert!(matches!(
        CoefficientDecoder::new(&[1, 3, 1, 1, 0, 1, 0, 1, 0, 0, 0, 0], &limits),
        Err(Error::Malformed(_))
    ));
    // Non-canonical varint.
    assert!(matches!(
        CoefficientDecoder::new(&[1, 3, 0x80, 0x00], &limits),
        Err(Error::Malformed(_))
    ));
}

#[test]
fn semantic_garbage_is_rejected() {
    // A stream whose only value token is "positive magnitude 2^31" (token 69 with all extra
    // bits set) cannot be an i32; nor can a zero run longer than the stream.
    let limits = Limits::default();
    let mut enc = CoefficientEncoder::new();
    enc.push(i32::MAX).unwrap();
    let mut bytes = enc.finish().unwrap();
    // Single used run and value token, so the payload holds only the 29 raw extra bits (2^29 - 2 for MAX):
    // two words, the low 24-bit chunk in the low bits of the first word. Set its last bit.
    assert_eq!(&bytes[..10], &[1, 3, 1, 1, 0, 1, 1, 69, 1, 2]);
    assert_eq!(bytes[10], 0xfe);
    bytes[10] = 0xff;
    let mut dec = CoefficientDecoder::new(&bytes, &limits).unwrap();
    assert!(matches!(dec.next_symbol(), Err(Error::Malformed(_))));

    let mut enc = CoefficientEncoder::new();
    enc.push_zeros(40).unwrap();
    let mut bytes = enc.finish().unwrap();
    bytes[2] = 10; // claim 10 values, but the run token says 40
    let mut dec = CoefficientDecoder::new(&bytes, &limits).unwrap();
    assert!(matches!(dec.next_symbol(), Err(Error::Malformed(_))));
}

#[test]
fn leftover_payload_is_detected() {
    let mut enc = CategoricalEncoder::new(3).unwrap();
    enc.extend_from_slice(&[0, 1, 2, 1, 0, 1, 1, 2, 0, 0, 1])
        .unwrap();
    let mut bytes = enc.finish().unwrap();
    // Claim fewer symbols than were coded: decoding succeeds, finish() notices.
    assert_eq!(bytes[2], 11);
    bytes[2] = 5;
    let mut dec = CategoricalDecoder::new(&bytes, &Limits::default()).unwrap();
    let mut out = Vec::new();
    dec.decode_n(5, &mut out).unwrap();
    assert_eq!(out, [0, 1, 2, 1, 0]);
    assert!(matches!(dec.finish(), Err(Error::Malformed(_))));
}
