//! Round-trip tests for categorical and coefficient streams.

use mocap_entropy::{
    stream_kind, CategoricalDecoder, CategoricalEncoder, CategoricalModel, CoefficientDecoder,
    CoefficientEncoder, Error, Limits, StreamKind, MAX_ALPHABET, PRECISION,
};
use proptest::prelude::*;

mod common;
use common::XorShift;

/// Symbols over `0..k`: uniform, geometric-skewed, or constant depending on `mode`.
fn gen_symbols(k: u32, n: usize, mode: u8, seed: u64) -> Vec<u32> {
    let mut rng = XorShift(seed | 1);
    (0..n)
        .map(|_| {
            let r = rng.next();
            match mode % 3 {
                0 => (r % u64::from(k)) as u32,
                1 => (r.trailing_zeros() * 7 % k.max(1)).min(k - 1),
                _ => (seed % u64::from(k)) as u32,
            }
        })
        .collect()
}

/// Pulls all symbols with a mix of `next_symbol`, `decode_n` and `decode_into`.
fn decode_categorical_mixed(dec: &mut CategoricalDecoder, chunks: &[usize]) -> Vec<u32> {
    let mut out = Vec::new();
    let mut i = 0;
    while dec.remaining() > 0 {
        let want = (chunks.get(i % chunks.len().max(1)).copied().unwrap_or(1) as u64)
            .min(dec.remaining()) as usize;
        match i % 3 {
            0 => out.push(dec.next_symbol().unwrap().unwrap()),
            1 => dec.decode_n(want, &mut out).unwrap(),
            _ => {
                let mut buf = vec![u32::MAX; want];
                dec.decode_into(&mut buf).unwrap();
                out.extend_from_slice(&buf);
            }
        }
        i += 1;
    }
    assert_eq!(dec.next_symbol().unwrap(), None);
    out
}

fn decode_coefficients_mixed(dec: &mut CoefficientDecoder, chunks: &[usize]) -> Vec<i32> {
    let mut out = Vec::new();
    let mut i = 0;
    while dec.remaining() > 0 {
        let want = (chunks.get(i % chunks.len().max(1)).copied().unwrap_or(1) as u64)
            .min(dec.remaining()) as usize;
        match i % 3 {
            0 => out.push(dec.next_symbol().unwrap().unwrap()),
            1 => dec.decode_n(want, &mut out).unwrap(),
            _ => {
                let mut buf = vec![7; want];
                dec.decode_into(&mut buf).unwrap();
                out.extend_from_slice(&buf);
            }
        }
        i += 1;
    }
    assert_eq!(dec.next_symbol().unwrap(), None);
    out
}

fn coefficient_value() -> impl Strategy<Value = i32> {
    prop_oneof![
        6 => Just(0),
        3 => -3i32..=3,
        2 => -300i32..=300,
        1 => any::<i32>(),
        1 => prop_oneof![
            Just(i32::MIN),
            Just(i32::MAX),
            Just(i32::MIN + 1),
            Just(i32::MAX - 1),
            (0u32..31).prop_map(|n| 1i32 << n),
            (0u32..31).prop_map(|n| -(1i32 << n)),
            (1u32..31).prop_map(|n| (1i32 << n) - 1),
            (1u32..31).prop_map(|n| 1 - (1i32 << n)),
        ],
    ]
}

/// A coefficient stream as a list of pieces: single values or zero runs.
#[derive(Debug, Clone)]
enum Piece {
    Value(i32),
    Zeros(u64),
}

fn pieces() -> impl Strategy<Value = Vec<Piece>> {
    prop::collection::vec(
        prop_oneof![
            8 => coefficient_value().prop_map(Piece::Value),
            1 => (1u64..5000).prop_map(Piece::Zeros),
        ],
        0..600,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn categorical_embedded_round_trip(
        k in prop_oneof![1u32..=8, 1u32..=300, Just(MAX_ALPHABET)],
        n in 0usize..3000,
        mode in any::<u8>(),
        seed in any::<u64>(),
        chunks in prop::collection::vec(1usize..200, 1..6),
    ) {
        let symbols = gen_symbols(k, n, mode, seed);
        let mut enc = CategoricalEncoder::new(k).unwrap();
        for (i, &s) in symbols.iter().enumerate() {
            if i % 2 == 0 { enc.push(s).unwrap() } else { enc.extend_from_slice(&[s]).unwrap() }
        }
        prop_assert_eq!(enc.len(), n);
        let bytes = enc.clone().finish().unwrap();
        prop_assert_eq!(&enc.finish().unwrap(), &bytes, "encoding must be deterministic");
        prop_assert_eq!(stream_kind(&bytes).unwrap(), StreamKind::Categorical);

        // Trailing bytes belong to whatever follows in the container.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0xAA; 9]);
        let mut dec = CategoricalDecoder::new(&padded, &Limits::default()).unwrap();
        prop_assert_eq!(dec.encoded_len(), bytes.len());
        prop_assert_eq!(dec.len(), n as u64);
        prop_assert_eq!(dec.alphabet_size(), k);
        let decoded = decode_categorical_mixed(&mut dec, &chunks);
        prop_assert_eq!(&decoded, &symbols);
        prop_assert_eq!(dec.finish().unwrap(), bytes.len());
    }

    #[test]
    fn categorical_external_round_trip(
        freqs in prop::collection::vec(prop_oneof![2 => Just(0u64), 3 => 1u64..50, 1 => any::<u64>()], 1..260),
        n in 0usize..2000,
        seed in any::<u64>(),
        chunks in prop::collection::vec(1usize..100, 1..4),
    ) {
        prop_assume!(freqs.iter().any(|&f| f > 0));
        let model = CategoricalModel::from_frequencies(&freqs).unwrap();
        let probs = model.fixed_point_probabilities();
        prop_assert_eq!(probs.iter().map(|&p| u64::from(p)).sum::<u64>(), 1u64 << PRECISION);
        for (&f, &p) in freqs.iter().zip(probs) {
            prop_assert_eq!(f == 0, p == 0);
        }
        let allowed: Vec<u32> = (0..freqs.len() as u32).filter(|&s| freqs[s as usize] > 0).collect();
        let mut rng = XorShift(seed | 1);
        let symbols: Vec<u32> = (0..n).map(|_| allowed[(rng.next() % allowed.len() as u64) as usize]).collect();

        let mut enc = CategoricalEncoder::with_model(model.clone());
        enc.extend_from_slice(&symbols).unwrap();
        if let Some(bad) = (0..freqs.len() as u32).find(|&s| freqs[s as usize] == 0) {
            prop_assert_eq!(enc.push(bad), Err(Error::SymbolNotInModel(bad)));
        }
        prop_assert_eq!(
            enc.push(freqs.len() as u32),
            Err(Error::SymbolOutOfRange { symbol: freqs.len() as u32, alphabet_size: freqs.len() as u32 })
        );
        let bytes = enc.finish().unwrap();
        prop_assert_eq!(stream_kind(&bytes).unwrap(), StreamKind::CategoricalExternal);

        // The model survives its own serialization exactly.
        let mut model_bytes = Vec::new();
        model.write_to(&mut model_bytes);
        let (reread, used) = CategoricalModel::read_from(&model_bytes, &Limits::default()).unwrap();
        prop_assert_eq!(used, model_bytes.len());
        prop_assert_eq!(&reread, &model);
        prop_assert_eq!(reread.fingerprint(), model.fingerprint());

        let mut dec = CategoricalDecoder::with_model(&bytes, &reread, &Limits::default()).unwrap();
        let decoded = decode_categorical_mixed(&mut dec, &chunks);
        prop_assert_eq!(&decoded, &symbols);
        prop_assert_eq!(dec.finish().unwrap(), bytes.len());

        // Without the model the stream is refused, not misread.
        let refused = matches!(
            CategoricalDecoder::new(&bytes, &Limits::default()),
            Err(Error::WrongStreamKind { .. })
        );
        prop_assert!(refused);
    }

    #[test]
    fn coefficient_round_trip(
        pieces in pieces(),
        chunks in prop::collection::vec(1usize..3000, 1..6),
    ) {
        let mut enc = CoefficientEncoder::new();
        let mut expected = Vec::new();
        for p in &pieces {
            match *p {
                Piece::Value(v) => { enc.push(v).unwrap(); expected.push(v); }
                Piece::Zeros(z) => {
                    enc.push_zeros(z).unwrap();
                    expected.extend(std::iter::repeat(0).take(z as usize));
                }
            }
        }
        prop_assert_eq!(enc.len(), expected.len() as u64);
        let bytes = enc.clone().finish().unwrap();
        prop_assert_eq!(&enc.finish().unwrap(), &bytes);

        // Same values pushed one by one give the same bytes as with push_zeros.
        let mut one_by_one = CoefficientEncoder::new();
        one_by_one.extend_from_slice(&expected).unwrap();
        prop_assert_eq!(&one_by_one.finish().unwrap(), &bytes);

        let mut padded = bytes.clone();
        padded.push(0);
        let mut dec = CoefficientDecoder::new(&padded, &Limits::default()).unwrap();
        prop_assert_eq!(dec.encoded_len(), bytes.len());
        let decoded = decode_coefficients_mixed(&mut dec, &chunks);
        prop_assert_eq!(&decoded, &expected);
        prop_assert_eq!(dec.finish().unwrap(), bytes.len());
    }
}

#[test]
fn empty_streams() {
    let limits = Limits::default();
    let bytes = CategoricalEncoder::new(10).unwrap().finish().unwrap();
    assert_eq!(bytes, [1, 1, 0, 10]);
    let mut dec = CategoricalDecoder::new(&bytes, &limits).unwrap();
    assert!(dec.is_empty());
    assert_eq!(dec.alphabet_size(), 10);
    assert_eq!(dec.next_symbol().unwrap(), None);
    let mut out = vec![9];
    dec.decode_n(0, &mut out).unwrap();
    assert_eq!(out, [9]);
    assert_eq!(
        dec.decode_n(1, &mut out),
        Err(Error::EndOfStream {
            requested: 1,
            remaining: 0
        })
    );
    assert_eq!(dec.finish().unwrap(), 4);

    let bytes = CoefficientEncoder::new().finish().unwrap();
    assert_eq!(bytes, [1, 3, 0]);
    let mut dec = CoefficientDecoder::new(&bytes, &limits).unwrap();
    assert_eq!(dec.next_symbol().unwrap(), None);
    assert_eq!(dec.finish().unwrap(), 3);

    let model = CategoricalModel::from_frequencies(&[1, 2, 3]).unwrap();
    let bytes = CategoricalEncoder::with_model(model.clone())
        .finish()
        .unwrap();
    assert_eq!(bytes.len(), 7);
    let dec = CategoricalDecoder::with_model(&bytes, &model, &limits).unwrap();
    assert_eq!(dec.finish().unwrap(), 7);
}

#[test]
fn single_symbol_streams() {
    let limits = Limits::default();
    // One symbol once.
    let mut enc = CategoricalEncoder::new(5).unwrap();
    enc.push(4).unwrap();
    let bytes = enc.finish().unwrap();
    let mut dec = CategoricalDecoder::new(&bytes, &limits).unwrap();
    assert_eq!(dec.next_symbol().unwrap(), Some(4));
    assert_eq!(dec.next_symbol().unwrap(), None);
    dec.finish().unwrap();

    // A constant stream costs no payload at all: zero-bit symbols.
    let mut enc = CategoricalEncoder::new(5).unwrap();
    enc.extend_from_slice(&[2; 100_000]).unwrap();
    let bytes = enc.finish().unwrap();
    assert!(bytes.len() <= 12, "{} bytes", bytes.len());
    let mut dec = CategoricalDecoder::new(&bytes, &limits).unwrap();
    let mut out = Vec::new();
    dec.decode_n(100_000, &mut out).unwrap();
    assert!(out.iter().all(|&s| s == 2));
    dec.finish().unwrap();

    for v in [0, 1, -1, i32::MIN, i32::MAX] {
        let mut enc = CoefficientEncoder::new();
        enc.push(v).unwrap();
        let bytes = enc.finish().unwrap();
        let mut dec = CoefficientDecoder::new(&bytes, &limits).unwrap();
        assert_eq!(dec.next_symbol().unwrap(), Some(v));
        assert_eq!(dec.next_symbol().unwrap(), None);
        dec.finish().unwrap();
    }
}

#[test]
fn finish_reports_unread_symbols() {
    let mut enc = CoefficientEncoder::new();
    enc.extend_from_slice(&[1, 0, 0, 2]).unwrap();
    let bytes = enc.finish().unwrap();
    let mut dec = CoefficientDecoder::new(&bytes, &Limits::default()).unwrap();
    assert_eq!(dec.next_symbol().unwrap(), Some(1));
    assert_eq!(dec.next_symbol().unwrap(), Some(0));
    assert_eq!(dec.remaining(), 2);
    assert_eq!(dec.finish(), Err(Error::Incomplete { remaining: 2 }));
}

#[test]
fn external_model_mismatch_is_detected() {
    let a = CategoricalModel::from_frequencies(&[5, 1, 1]).unwrap();
    let b = CategoricalModel::from_frequencies(&[1, 1, 5]).unwrap();
    assert_ne!(a.fingerprint(), b.fingerprint());
    let mut enc = CategoricalEncoder::with_model(a.clone());
    enc.extend_from_slice(&[0, 0, 1, 2, 0]).unwrap();
    let bytes = enc.finish().unwrap();
    assert!(matches!(
        CategoricalDecoder::with_model(&bytes, &b, &Limits::default()),
        Err(Error::ModelMismatch { .. })
    ));
    // A stream that embeds its model is not decoded with an external one.
    let embedded = CategoricalEncoder::new(3).unwrap().finish().unwrap();
    assert!(matches!(
        CategoricalDecoder::with_model(&embedded, &a, &Limits::default()),
        Err(Error::WrongStreamKind { .. })
    ));
}

#[test]
fn external_model_from_symbols_matches_frequencies() {
    let symbols = [0u32, 2, 2, 3, 3, 3];
    let m1 = CategoricalModel::from_symbols(&symbols, 5).unwrap();
    let m2 = CategoricalModel::from_frequencies(&[1, 0, 2, 3, 0]).unwrap();
    assert_eq!(m1, m2);
    assert_eq!(m1.alphabet_size(), 5);
    assert_eq!(m1.probability(1), 0);
    assert_eq!(m1.probability(99), 0);
    assert_eq!(
        CategoricalModel::from_symbols(&[7], 5),
        Err(Error::SymbolOutOfRange {
            symbol: 7,
            alphabet_size: 5
        })
    );
    assert!(matches!(
        CategoricalModel::from_frequencies(&[0, 0]),
        Err(Error::InvalidModel(_))
    ));
    assert!(matches!(
        CategoricalModel::from_frequencies(&[]),
        Err(Error::InvalidModel(_))
    ));
    assert!(CategoricalModel::from_frequencies(&vec![1; MAX_ALPHABET as usize + 1]).is_err());
    assert!(CategoricalEncoder::new(0).is_err());
    assert!(CategoricalEncoder::new(MAX_ALPHABET + 1).is_err());
}

#[test]
fn known_bytes_are_stable() {
    // Pins the format: any change to normalization, token layout or header must be deliberate.
    let mut enc = CategoricalEncoder::new(4).unwrap();
    enc.extend_from_slice(&[0, 1, 1, 3, 1, 0, 1, 1]).unwrap();
    let bytes = enc.finish().unwrap();
    assert_eq!(&bytes[..11], &[1, 1, 8, 4, 3, 0, 2, 0, 5, 1, 1]);
    let mut enc = CoefficientEncoder::new();
    enc.extend_from_slice(&[0, 0, 0, 5, -1, 0, i32::MIN, i32::MAX])
        .unwrap();
    let bytes = enc.finish().unwrap();
    // version, kind, count 8; run table (gap, count): run 0 x2, run 1, run 3; value table:
    // +5 -> 4, MAX -> 69, -1 -> 70 + 0, MIN -> 70 + 69.
    assert_eq!(
        &bytes[..19],
        &[1, 3, 8, 3, 0, 2, 0, 1, 1, 1, 4, 4, 1, 64, 1, 0, 1, 68, 1]
    );
}
