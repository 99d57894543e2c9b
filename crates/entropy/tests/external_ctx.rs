//! External (trained) context channels and the bare framing: round trips of arbitrary blocks
//! through models trained on other data, determinism, the serialized model format and its
//! validation, fingerprint mismatches, bare streams, and the size advantage of trained
//! tables on small blocks.

use mocap_entropy::{
    CategoricalModel, CtxChannel, CtxModelSet, CtxTrainer, Error, Limits, MixedDecoder,
    MixedEncoder, MixedLayout, ModelId, CTX_MODEL_FORMAT_VERSION, PRECISION,
};
use proptest::prelude::*;

mod common;
use common::XorShift;

/// Subband class of every value of a frame-major block of `frames` frames and 3 signals:
/// `[approx | detail_3 | detail_2 | detail_1]` (class 0 the approximation, 3 the finest).
fn subband_classes(frames: usize) -> Vec<u8> {
    let mut details = Vec::new();
    let mut len = frames;
    while details.len() < 3 && len >= 2 {
        details.push(len / 2);
        len = len.div_ceil(2);
    }
    let levels = details.len();
    let mut per_frame = vec![0u8; len];
    for (i, &d) in details.iter().enumerate().rev() {
        per_frame.extend(std::iter::repeat((levels - i) as u8).take(d));
    }
    per_frame.iter().flat_map(|&c| [c; 3]).collect()
}

/// A wavelet-like block: large approximation values, detail bands shrinking with the level.
fn wavelet_block(rng: &mut XorShift, frames: usize) -> (Vec<i32>, Vec<u8>) {
    let classes = subband_classes(frames);
    let values = classes
        .iter()
        .map(|&c| rng.laplace([20.0, 3.0, 1.0, 0.3][usize::from(c)]))
        .collect();
    (values, classes)
}

/// Trained models of a 4-class, stride-3 channel on wavelet-like blocks.
fn wavelet_models(seed: u64, blocks: usize) -> CtxModelSet {
    let mut rng = XorShift::new(seed);
    let mut trainer = CtxTrainer::new(4, 3).unwrap();
    for _ in 0..blocks {
        let frames = 8 + rng.below(60) as usize;
        let (values, classes) = wavelet_block(&mut rng, frames);
        trainer.observe(&values, &classes).unwrap();
    }
    trainer.build().unwrap()
}

/// A block of arbitrary shape: extremes, huge magnitudes, sparse or dense small values,
/// with random or run-structured classes below `classes`.
fn random_block(rng: &mut XorShift, classes: u8) -> (Vec<i32>, Vec<u8>) {
    let n = match rng.below(8) {
        0 => 0,
        1 => 1,
        2 => 1 + rng.below(600) as usize,
        _ => rng.below(80) as usize,
    };
    let shape = rng.below(4);
    let values = (0..n)
        .map(|_| match shape {
            0 => [i32::MIN, i32::MAX, i32::MIN + 1, -1, 0, 1, 3, -70_000][rng.below(8) as usize],
            1 => rng.next() as i32,
            2 => {
                if rng.below(20) == 0 {
                    rng.laplace(1000.0)
                } else {
                    0
                }
            }
            _ => rng.laplace(2.0),
        })
        .collect();
    let mut run = 0u8;
    let structured = rng.below(2) == 0;
    let classes = (0..n)
        .map(|_| {
            if !structured || rng.below(9) == 0 {
                run = rng.below(u64::from(classes)) as u8;
            }
            run
        })
        .collect();
    (values, classes)
}

/// A trainer of the given shape fed with a few small-valued blocks that only use class 0,
/// so most contexts and every large magnitude stay unseen.
fn narrow_models(classes: u8, stride: u8, seed: u64) -> CtxModelSet {
    let mut rng = XorShift::new(seed);
    let mut trainer = CtxTrainer::new(classes, stride).unwrap();
    for _ in 0..4 {
        let n = rng.below(50) as usize;
        let values: Vec<i32> = (0..n).map(|_| rng.laplace(0.7)).collect();
        trainer.observe(&values, &vec![0; n]).unwrap();
    }
    trainer.build().unwrap()
}

type Block = (Vec<i32>, Vec<u8>);

/// Encodes the blocks on one external context channel, interleaved with symbols of an
/// external categorical model, framed or bare.
fn encode_external(models: &CtxModelSet, blocks: &[Block], bare: bool) -> Vec<u8> {
    let mut enc = MixedEncoder::new();
    let ids = enc.add_external_model(ids_model());
    let ch = enc.add_external_ctx_channel(models.clone()).unwrap();
    for (i, (values, classes)) in blocks.iter().enumerate() {
        enc.push(ids, (i % 3) as u32).unwrap();
        enc.push_coeffs_ctx(ch, values, classes).unwrap();
    }
    if bare {
        enc.finish_bare().unwrap()
    } else {
        enc.finish().unwrap()
    }
}

fn ids_model() -> CategoricalModel {
    CategoricalModel::from_frequencies(&[5, 2, 1]).unwrap()
}

fn external_layout(models: &CtxModelSet) -> (MixedLayout, ModelId, CtxChannel) {
    let mut layout = MixedLayout::new();
    let ids = layout.add_external_model(ids_model());
    let ch = layout.add_external_ctx_channel(models.clone()).unwrap();
    (layout, ids, ch)
}

fn decode_external(
    bytes: &[u8],
    models: &CtxModelSet,
    blocks: &[Block],
    bare: bool,
) -> Result<Vec<Vec<i32>>, Error> {
    let (layout, ids, ch) = external_layout(models);
    let limits = Limits::default();
    let mut dec = if bare {
        MixedDecoder::new_bare(bytes, &layout, &limits)?
    } else {
        MixedDecoder::new(bytes, &layout, &limits)?
    };
    let mut out = Vec::new();
    for (i, (_, classes)) in blocks.iter().enumerate() {
        assert_eq!(dec.next(ids)?, (i % 3) as u32);
        let mut values = vec![7];
        dec.next_coeffs_ctx(ch, classes, &mut values)?;
        assert_eq!(values.remove(0), 7, "next_coeffs_ctx must append");
        out.push(values);
    }
    let len = dec.encoded_len();
    assert_eq!(dec.finish()?, len);
    Ok(out)
}

fn check_round_trip(models: &CtxModelSet, blocks: &[Block]) {
    for bare in [false, true] {
        let bytes = encode_external(models, blocks, bare);
        assert_eq!(
            bytes,
            encode_external(models, blocks, bare),
            "not deterministic"
        );
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0xa5, 0, 3]);
        let decoded = decode_external(&padded, models, blocks, bare).unwrap();
        let expected: Vec<Vec<i32>> = blocks.iter().map(|(v, _)| v.clone()).collect();
        assert_eq!(decoded, expected, "bare = {bare}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_blocks_round_trip_through_trained_models(
        seed in any::<u64>(),
        shape in 0usize..4,
        n_blocks in 0usize..6,
    ) {
        let (classes, stride) = [(1, 1), (4, 3), (5, 1), (16, 16)][shape];
        let models = narrow_models(classes, stride, seed ^ 0x5555);
        let mut rng = XorShift::new(seed);
        let blocks: Vec<Block> = (0..n_blocks).map(|_| random_block(&mut rng, classes)).collect();
        check_round_trip(&models, &blocks);
    }

    #[test]
    fn arbitrary_values_round_trip(
        values in proptest::collection::vec(any::<i32>(), 0..300),
        class_seed in any::<u64>(),
    ) {
        let models = wavelet_models(1, 20);
        let mut rng = XorShift::new(class_seed);
        let classes: Vec<u8> = values.iter().map(|_| rng.below(4) as u8).collect();
        check_round_trip(&models, &[(values, classes)]);
    }

    #[test]
    fn arbitrary_model_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..500)) {
        let _ = CtxModelSet::read_from(&body, &Limits::default());
        // With a valid header the tables and the fingerprint are what is tested.
        let mut framed = vec![CTX_MODEL_FORMAT_VERSION, 1 + body.first().map_or(0, |b| b % 16), 1];
        framed.extend_from_slice(&body);
        prop_assert!(CtxModelSet::read_from(&framed, &Limits::default()).is_err());
    }

    #[test]
    fn arbitrary_bare_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..300)) {
        let models = wavelet_models(2, 3);
        let classes = subband_classes(16);
        let (layout, ids, ch) = external_layout(&models);
        let Ok(mut dec) = MixedDecoder::new_bare(&body, &layout, &Limits::default()) else {
            return Ok(());
        };
        let mut out = Vec::new();
        for _ in 0..4 {
            if dec.next(ids).is_err() || dec.next_coeffs_ctx(ch, &classes, &mut out).is_err() {
                break;
            }
        }
        let _ = dec.finish();
    }
}

#[test]
fn unseen_contexts_and_extreme_values_round_trip() {
    // A trainer that saw nothing at all, and one that saw only class 0 and tiny values.
    let empty = CtxTrainer::new(16, 16).unwrap().build().unwrap();
    let narrow = narrow_models(16, 16, 9);
    let extremes = vec![
        i32::MIN,
        i32::MAX,
        i32::MIN + 1,
        i32::MAX - 1,
        0,
        -1,
        1,
        1 << 30,
    ];
    let n = extremes.len();
    let blocks: Vec<Block> = vec![
        (extremes.clone(), vec![15; n]),
        (extremes.clone(), (0..n as u8).collect()),
        (extremes.iter().rev().copied().collect(), vec![7; n]),
        (vec![i32::MIN; 40], (0..40).map(|i| (i / 3) as u8).collect()),
        (Vec::new(), Vec::new()),
    ];
    check_round_trip(&empty, &blocks);
    check_round_trip(&narrow, &blocks);
}

#[test]
fn models_read_back_code_identically() {
    let models = wavelet_models(3, 30);
    let mut bytes = Vec::new();
    models.write_to(&mut bytes);
    assert_eq!(bytes.len(), models.serialized_len());
    bytes.extend_from_slice(&[1, 2, 3]);
    let (read, used) = CtxModelSet::read_from(&bytes, &Limits::default()).unwrap();
    assert_eq!(used, models.serialized_len());
    assert_eq!(read, models);
    assert_eq!(read.fingerprint(), models.fingerprint());
    assert_eq!((read.classes(), read.stride()), (4, 3));
    let mut again = Vec::new();
    read.write_to(&mut again);
    assert_eq!(again, bytes[..used]);

    let mut rng = XorShift::new(4);
    let blocks: Vec<Block> = (0..5).map(|_| wavelet_block(&mut rng, 40)).collect();
    for bare in [false, true] {
        let a = encode_external(&models, &blocks, bare);
        let b = encode_external(&read, &blocks, bare);
        assert_eq!(a, b);
        let decoded = decode_external(&a, &read, &blocks, bare).unwrap();
        assert!(decoded.iter().zip(&blocks).all(|(d, (v, _))| d == v));
    }
}

/// 32-bit FNV-1a, as documented for the fingerprints.
fn fnv1a(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5u32, |h, &b| {
        (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
    })
}

#[test]
fn empty_trainer_gives_the_documented_uniform_tables() {
    // With no counts, add-one smoothing makes every binary table 1:1 and the magnitude
    // table the normalization of 70 ones: floor(2^16 / 70) = 936 each, the 16 units left
    // over going to the first 16 tokens (equal remainders, smaller token first).
    let models = CtxTrainer::new(2, 5).unwrap().build().unwrap();
    let half = (1u16 << (PRECISION - 1)).to_le_bytes();
    let mut expected = vec![CTX_MODEL_FORMAT_VERSION, 2, 5];
    for _ in 0..2 * 8 + 16 {
        expected.extend_from_slice(&half);
    }
    for token in 0..70 {
        let p: u16 = if token < 16 { 937 } else { 936 };
        expected.extend_from_slice(&p.to_le_bytes());
    }
    for _ in 0..9 {
        expected.extend_from_slice(&half);
    }
    let fingerprint = fnv1a(&expected[1..]);
    expected.extend_from_slice(&fingerprint.to_le_bytes());
    let mut bytes = Vec::new();
    models.write_to(&mut bytes);
    assert_eq!(bytes, expected);
    assert_eq!(models.fingerprint(), fingerprint);
}

#[test]
fn training_is_deterministic_and_mergeable() {
    let mut rng = XorShift::new(11);
    let blocks: Vec<Block> = (0..12).map(|_| wavelet_block(&mut rng, 32)).collect();
    let mut whole = CtxTrainer::new(4, 3).unwrap();
    let mut first = CtxTrainer::new(4, 3).unwrap();
    let mut second = CtxTrainer::new(4, 3).unwrap();
    for (i, (v, c)) in blocks.iter().enumerate() {
        whole.observe(v, c).unwrap();
        if i < 5 { &mut first } else { &mut second }
            .observe(v, c)
            .unwrap();
    }
    first.merge(&second).unwrap();
    assert_eq!(first, whole);
    assert_eq!(first.observed_values(), (12 * 32 * 3) as u64);
    let (a, b) = (whole.build().unwrap(), first.build().unwrap());
    assert_eq!(a, b);
    assert_eq!(a.fingerprint(), b.fingerprint());
    // Other data gives other tables and another fingerprint.
    let other = wavelet_models(12, 12);
    assert_ne!(other, a);
    assert_ne!(other.fingerprint(), a.fingerprint());
    // Shapes must agree.
    let wrong = CtxTrainer::new(4, 1).unwrap();
    assert!(matches!(first.merge(&wrong), Err(Error::InvalidModel(_))));
    assert!(matches!(
        CtxTrainer::new(5, 3).unwrap().merge(&whole),
        Err(Error::InvalidModel(_))
    ));
}

#[test]
fn trainer_rejects_bad_shapes_and_blocks() {
    for (classes, stride) in [(0, 1), (17, 1), (1, 0), (1, 17)] {
        assert!(matches!(
            CtxTrainer::new(classes, stride),
            Err(Error::InvalidModel(_))
        ));
    }
    let mut t = CtxTrainer::new(3, 1).unwrap();
    let before = t.clone();
    assert!(matches!(
        t.observe(&[1, 2], &[0]),
        Err(Error::LengthMismatch {
            values: 2,
            classes: 1
        })
    ));
    assert!(matches!(
        t.observe(&[1, 2], &[0, 3]),
        Err(Error::ClassOutOfRange {
            class: 3,
            classes: 3
        })
    ));
    assert_eq!(t, before, "a rejected block must not be counted");
    t.observe(&[], &[]).unwrap();
    assert_eq!(t.build().unwrap(), before.build().unwrap());
}

/// Recomputes the trailing fingerprint so that only the table validation can object.
fn reseal(bytes: &mut [u8]) {
    let n = bytes.len();
    let f = fnv1a(&bytes[1..n - 4]);
    bytes[n - 4..].copy_from_slice(&f.to_le_bytes());
}

#[test]
fn hostile_model_bytes_are_rejected() {
    let limits = Limits::default();
    let models = narrow_models(1, 2, 5);
    let mut good = Vec::new();
    models.write_to(&mut good);
    for len in 0..good.len() {
        assert!(
            matches!(
                CtxModelSet::read_from(&good[..len], &limits),
                Err(Error::Truncated(_))
            ),
            "truncation to {len} bytes"
        );
    }
    // Every change of a single byte, to every other value.
    for i in 0..good.len() {
        for mask in 1..=255u8 {
            let mut bad = good.clone();
            bad[i] ^= mask;
            assert!(
                CtxModelSet::read_from(&bad, &limits).is_err(),
                "byte {i} ^ {mask:#04x} accepted"
            );
        }
    }
    // A bigger model: one flip pattern per byte.
    let big = wavelet_models(6, 10);
    let mut good_big = Vec::new();
    big.write_to(&mut good_big);
    for i in 0..good_big.len() {
        for mask in [0x01, 0x80, 0xff] {
            let mut bad = good_big.clone();
            bad[i] ^= mask;
            assert!(CtxModelSet::read_from(&bad, &limits).is_err());
        }
    }

    // Forged tables with a correct fingerprint.
    let sig0 = 3;
    let mag0 = 3 + 2 * (8 + 16);
    let forge = |edit: &dyn Fn(&mut Vec<u8>)| {
        let mut bad = good.clone();
        edit(&mut bad);
        reseal(&mut bad);
        CtxModelSet::read_from(&bad, &limits)
    };
    // A binary table giving symbol 1 probability zero.
    let r = forge(&|b| b[sig0..sig0 + 2].copy_from_slice(&[0, 0]));
    assert!(matches!(r, Err(Error::InvalidModel(_))), "{r:?}");
    // A magnitude token with probability zero, its mass moved to the next token.
    let r = forge(&|b| {
        let p = u16::from_le_bytes([b[mag0], b[mag0 + 1]]);
        let q = u16::from_le_bytes([b[mag0 + 2], b[mag0 + 3]]);
        b[mag0..mag0 + 2].copy_from_slice(&[0, 0]);
        b[mag0 + 2..mag0 + 4].copy_from_slice(&(p + q).to_le_bytes());
    });
    assert!(matches!(r, Err(Error::InvalidModel(_))), "{r:?}");
    // A magnitude table summing to one unit more than 2^16.
    let r = forge(&|b| {
        let p = u16::from_le_bytes([b[mag0], b[mag0 + 1]]) + 1;
        b[mag0..mag0 + 2].copy_from_slice(&p.to_le_bytes());
    });
    assert!(matches!(r, Err(Error::InvalidModel(_))), "{r:?}");
    // Shapes out of range (the fingerprint fits; the bounds are checked first).
    for (at, value) in [(1, 0u8), (1, 17), (1, 255), (2, 0), (2, 17)] {
        let r = forge(&|b| b[at] = value);
        assert!(matches!(r, Err(Error::Malformed(_))), "{at}={value}: {r:?}");
    }
    // A class count claiming more tables than the bytes hold.
    let r = forge(&|b| b[1] = 16);
    assert!(matches!(r, Err(Error::Truncated(_))), "{r:?}");
    // Unknown version.
    let r = forge(&|b| b[0] = CTX_MODEL_FORMAT_VERSION + 1);
    assert!(matches!(r, Err(Error::UnsupportedVersion(_))), "{r:?}");
    // Limits too small for the magnitude alphabet.
    let tight = Limits {
        max_alphabet: 16,
        ..Limits::default()
    };
    assert!(matches!(
        CtxModelSet::read_from(&good, &tight),
        Err(Error::LimitExceeded { .. })
    ));
}

#[test]
fn other_models_give_model_mismatch() {
    let a = wavelet_models(20, 10);
    let b = wavelet_models(21, 10);
    let mut rng = XorShift::new(22);
    let blocks: Vec<Block> = (0..3).map(|_| wavelet_block(&mut rng, 24)).collect();
    let bytes = encode_external(&a, &blocks, false);
    let r = decode_external(&bytes, &b, &blocks, false);
    assert!(
        matches!(r, Err(Error::ModelMismatch { .. })),
        "{:?}",
        r.err()
    );

    // Only the external context channel, no external categorical model: the stream still
    // carries the layout fingerprint.
    let mut enc = MixedEncoder::new();
    let ch = enc.add_external_ctx_channel(a.clone()).unwrap();
    assert!(enc.layout().has_external_models());
    enc.push_coeffs_ctx(ch, &blocks[0].0, &blocks[0].1).unwrap();
    let bytes = enc.finish().unwrap();
    let mut other = MixedLayout::new();
    other.add_external_ctx_channel(b.clone()).unwrap();
    assert!(matches!(
        MixedDecoder::new(&bytes, &other, &Limits::default()),
        Err(Error::ModelMismatch { .. })
    ));
    let mut same = MixedLayout::new();
    same.add_external_ctx_channel(a.clone()).unwrap();
    let mut dec = MixedDecoder::new(&bytes, &same, &Limits::default()).unwrap();
    let mut out = Vec::new();
    dec.next_coeffs_ctx(ch, &blocks[0].1, &mut out).unwrap();
    assert_eq!(out, blocks[0].0);
    dec.finish().unwrap();

    // The layout fingerprint tells a data channel of the same shape and other models apart.
    let mut data = MixedLayout::new();
    data.add_ctx_channel_strided(4, 3).unwrap();
    let fingerprints = [data.fingerprint(), same.fingerprint(), other.fingerprint()];
    assert_ne!(fingerprints[0], fingerprints[1]);
    assert_ne!(fingerprints[0], fingerprints[2]);
    assert_ne!(fingerprints[1], fingerprints[2]);
    assert!(!data.has_external_models());
    assert_ne!(data, same);
    assert_ne!(same, other);
}

#[test]
fn data_and_external_ctx_channels_share_a_stream() {
    let trained = wavelet_models(30, 20);
    let mut rng = XorShift::new(31);
    let blocks: Vec<Block> = (0..6).map(|_| wavelet_block(&mut rng, 20)).collect();
    let mut enc = MixedEncoder::new();
    let lens = enc.add_data_model(64).unwrap();
    let data = enc.add_ctx_channel_strided(4, 3).unwrap();
    let ext = enc.add_external_ctx_channel(trained.clone()).unwrap();
    // A run/value channel in the same stream, where the reference coders are built.
    #[cfg(feature = "reference-coders")]
    let rv = enc.add_coeff_channel();
    for (i, (v, c)) in blocks.iter().enumerate() {
        enc.push(lens, i as u32).unwrap();
        enc.push_coeffs_ctx(if i % 2 == 0 { data } else { ext }, v, c)
            .unwrap();
        #[cfg(feature = "reference-coders")]
        enc.push_coeffs(rv, &v[..5]).unwrap();
    }
    assert!(!enc.layout().supports_bare());
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();

    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    for (i, (v, c)) in blocks.iter().enumerate() {
        assert_eq!(dec.next(lens).unwrap(), i as u32);
        let mut out = Vec::new();
        dec.next_coeffs_ctx(if i % 2 == 0 { data } else { ext }, c, &mut out)
            .unwrap();
        assert_eq!(&out, v);
        #[cfg(feature = "reference-coders")]
        {
            out.clear();
            dec.next_coeffs(rv, 5, &mut out).unwrap();
            assert_eq!(out, v[..5]);
        }
    }
    dec.finish().unwrap();
    // Hostile truncations of the mixed stream are errors.
    for len in 0..bytes.len() {
        assert!(
            MixedDecoder::new(&bytes[..len], &layout, &Limits::default())
                .and_then(|mut d| {
                    let mut out = Vec::new();
                    for (i, (_, c)) in blocks.iter().enumerate() {
                        d.next(lens)?;
                        d.next_coeffs_ctx(if i % 2 == 0 { data } else { ext }, c, &mut out)?;
                        #[cfg(feature = "reference-coders")]
                        d.next_coeffs(rv, 5, &mut out)?;
                    }
                    d.finish()
                })
                .is_err()
        );
    }
}

#[test]
fn bare_streams_round_trip_and_stay_small() {
    let models = wavelet_models(40, 20);
    let (layout, ids, ch) = external_layout(&models);
    assert!(layout.supports_bare());
    let limits = Limits::default();

    // Empty.
    let empty = MixedEncoder::with_layout(layout.clone())
        .finish_bare()
        .unwrap();
    let framed_empty = MixedEncoder::with_layout(layout.clone()).finish().unwrap();
    assert!(empty.len() < framed_empty.len());
    let dec = MixedDecoder::new_bare(&empty, &layout, &limits).unwrap();
    assert!(dec.is_empty());
    assert_eq!(dec.finish().unwrap(), empty.len());

    // One symbol, and one single-value block.
    let mut enc = MixedEncoder::with_layout(layout.clone());
    enc.push(ids, 0).unwrap();
    let one = enc.clone().finish_bare().unwrap();
    let one_framed = enc.finish().unwrap();
    assert!(
        one.len() + 6 <= one_framed.len(),
        "{one:?} vs {one_framed:?}"
    );
    let mut dec = MixedDecoder::new_bare(&one, &layout, &limits).unwrap();
    assert_eq!(dec.next(ids).unwrap(), 0);
    dec.finish().unwrap();

    let mut enc = MixedEncoder::with_layout(layout.clone());
    enc.push_coeffs_ctx(ch, &[0], &[3]).unwrap();
    let one_value = enc.finish_bare().unwrap();
    let mut dec = MixedDecoder::new_bare(&one_value, &layout, &limits).unwrap();
    let mut out = Vec::new();
    dec.next_coeffs_ctx(ch, &[3], &mut out).unwrap();
    assert_eq!(out, [0]);
    dec.finish().unwrap();
    // The documented sizes: 1 byte empty, 2 bytes for one symbol of lowest cumulative
    // frequency (symbol 0 here, a zero value there).
    assert_eq!(empty.len(), 1);
    assert!(one.len() <= 2 && one_value.len() <= 2);
    for symbol in 1..3 {
        let mut enc = MixedEncoder::with_layout(layout.clone());
        enc.push(ids, symbol).unwrap();
        let bytes = enc.finish_bare().unwrap();
        // At most the 16-bit model precision plus the 3-bit count and the length byte.
        assert!(bytes.len() <= 4, "symbol {symbol}: {bytes:?}");
        let mut dec = MixedDecoder::new_bare(&bytes, &layout, &limits).unwrap();
        assert_eq!(dec.next(ids).unwrap(), symbol);
        dec.finish().unwrap();
    }
    println!(
        "bare overhead: empty {} B (framed {}), one symbol {} B (framed {}), one zero value {} B",
        empty.len(),
        framed_empty.len(),
        one.len(),
        one_framed.len(),
        one_value.len()
    );

    // A packet-sized stream: bare saves at least the version, kind and fingerprint bytes
    // less one possible extra length byte.
    let mut rng = XorShift::new(41);
    let blocks: Vec<Block> = (0..3).map(|_| wavelet_block(&mut rng, 16)).collect();
    let bare = encode_external(&models, &blocks, true);
    let framed = encode_external(&models, &blocks, false);
    assert!(
        bare.len() + 5 <= framed.len(),
        "{} vs {}",
        bare.len(),
        framed.len()
    );
    println!(
        "packet of {} values: bare {} B, framed {} B",
        blocks.iter().map(|b| b.0.len()).sum::<usize>(),
        bare.len(),
        framed.len()
    );

    // Hostile bare input: truncations, a trailing zero byte, oversized lengths.
    for len in 0..bare.len() {
        let r = decode_external(&bare[..len], &models, &blocks, true);
        assert!(r.is_err(), "truncation to {len} bytes");
    }
    assert!(bare[0] < 0x7f, "the test needs a one-byte length");
    let mut zero_tail = bare.clone();
    zero_tail.push(0);
    zero_tail[0] += 1;
    assert!(matches!(
        MixedDecoder::new_bare(&zero_tail, &layout, &limits),
        Err(Error::Malformed(_))
    ));
    let tight = Limits {
        max_payload_bytes: 8,
        ..Limits::default()
    };
    assert!(matches!(
        MixedDecoder::new_bare(&bare, &layout, &tight),
        Err(Error::LimitExceeded { .. })
    ));
    let few = Limits {
        max_symbols: 10,
        ..Limits::default()
    };
    assert!(matches!(
        MixedDecoder::new_bare(&bare, &layout, &few),
        Err(Error::LimitExceeded { .. })
    ));
}

#[test]
fn unsized_bare_streams_are_the_bare_bytes_without_their_length() {
    let models = wavelet_models(40, 20);
    let (layout, ids, ch) = external_layout(&models);
    let limits = Limits::default();
    let mut rng = XorShift::new(43);
    let blocks: Vec<Block> = (0..3).map(|_| wavelet_block(&mut rng, 16)).collect();
    let mut enc = MixedEncoder::with_layout(layout.clone());
    enc.push(ids, 2).unwrap();
    for (values, classes) in &blocks {
        enc.push_coeffs_ctx(ch, values, classes).unwrap();
    }
    let sized = enc.clone().finish_bare().unwrap();
    let mut unsized_ = Vec::new();
    enc.finish_bare_unsized_into(&mut unsized_).unwrap();
    // The sized form adds a one-byte length (below 128) and the symbol count.
    assert!(sized[0] < 0x80);
    assert!(
        unsized_.len() + 2 <= sized.len(),
        "{} vs {}",
        unsized_.len(),
        sized.len()
    );
    let mut dec = MixedDecoder::new_bare_unsized(&unsized_, &layout, &limits).unwrap();
    assert_eq!(dec.next(ids).unwrap(), 2);
    let mut out = Vec::new();
    for (values, classes) in &blocks {
        out.clear();
        dec.next_coeffs_ctx(ch, classes, &mut out).unwrap();
        assert_eq!(&out, values);
    }
    assert_eq!(
        dec.len(),
        1 + blocks.iter().map(|b| b.0.len() as u64).sum::<u64>()
    );
    assert_eq!(dec.finish().unwrap(), unsized_.len());

    // Empty: no bytes at all.
    let mut empty = Vec::new();
    MixedEncoder::with_layout(layout.clone())
        .finish_bare_unsized_into(&mut empty)
        .unwrap();
    assert!(empty.is_empty());
    let dec = MixedDecoder::new_bare_unsized(&empty, &layout, &limits).unwrap();
    assert!(dec.is_empty());
    dec.finish().unwrap();
    // Symbols of cumulative frequency 0 leave the coder empty: no bytes, yet three symbols
    // to read (a count would have made the payload nonempty).
    let mut enc = MixedEncoder::with_layout(layout.clone());
    for _ in 0..3 {
        enc.push(ids, 0).unwrap();
    }
    let mut zeros = Vec::new();
    enc.finish_bare_unsized_into(&mut zeros).unwrap();
    assert!(zeros.is_empty(), "{zeros:?}");
    let mut dec = MixedDecoder::new_bare_unsized(&zeros, &layout, &limits).unwrap();
    for _ in 0..3 {
        assert_eq!(dec.next(ids).unwrap(), 0);
    }
    assert_eq!(dec.len(), 3);
    dec.finish().unwrap();

    // Hostile input: truncations never panic and mostly fail (without a count a few decode
    // to other values: the enclosing framing's checksum is what catches those), a zero tail
    // is malformed, the length is bounded by the limits.
    let mut failed = 0;
    for len in 0..unsized_.len() {
        let r = MixedDecoder::new_bare_unsized(&unsized_[..len], &layout, &limits).and_then(
            |mut dec| {
                dec.next(ids)?;
                let mut out = Vec::new();
                for (_, classes) in &blocks {
                    dec.next_coeffs_ctx(ch, classes, &mut out)?;
                }
                dec.finish()
            },
        );
        failed += usize::from(r.is_err());
    }
    assert!(
        failed * 4 >= unsized_.len() * 3,
        "{failed} of {} truncations failed",
        unsized_.len()
    );
    let mut zero_tail = unsized_.clone();
    zero_tail.push(0);
    assert!(matches!(
        MixedDecoder::new_bare_unsized(&zero_tail, &layout, &limits),
        Err(Error::Malformed(_))
    ));
    let tight = Limits {
        max_payload_bytes: 8,
        ..Limits::default()
    };
    assert!(matches!(
        MixedDecoder::new_bare_unsized(&unsized_, &layout, &tight),
        Err(Error::LimitExceeded { .. })
    ));
}

#[test]
fn bare_framing_needs_external_models_only() {
    let models = wavelet_models(50, 3);
    let with = |add: &dyn Fn(&mut MixedEncoder)| {
        let mut enc = MixedEncoder::new();
        enc.add_external_ctx_channel(models.clone()).unwrap();
        add(&mut enc);
        enc
    };
    let cases: &[&dyn Fn(&mut MixedEncoder)] = &[
        &|e| {
            e.add_data_model(4).unwrap();
        },
        #[cfg(feature = "reference-coders")]
        &|e| {
            e.add_coeff_channel();
        },
        &|e| {
            e.add_ctx_channel(2).unwrap();
        },
    ];
    for add in cases {
        let enc = with(*add);
        let layout = enc.layout().clone();
        assert!(!layout.supports_bare());
        let mut out = vec![9];
        assert!(matches!(
            enc.finish_bare_into(&mut out),
            Err(Error::BareLayout(_))
        ));
        assert_eq!(out, [9], "nothing may be appended on error");
        assert!(matches!(
            MixedDecoder::new_bare(&[0], &layout, &Limits::default()),
            Err(Error::BareLayout(_))
        ));
    }
    // External categorical models alone qualify, as does an empty layout.
    let mut only_ids = MixedLayout::new();
    only_ids.add_external_model(ids_model());
    assert!(only_ids.supports_bare());
    assert!(MixedLayout::new().supports_bare());
}

#[test]
fn trained_models_beat_data_models_on_small_blocks() {
    let models = wavelet_models(60, 300);
    let mut rng = XorShift::new(61);
    let (mut ext_total, mut data_total) = (0usize, 0usize);
    for _ in 0..8 {
        let (values, classes) = wavelet_block(&mut rng, 32);
        let mut ext = MixedEncoder::new();
        let ch = ext.add_external_ctx_channel(models.clone()).unwrap();
        ext.push_coeffs_ctx(ch, &values, &classes).unwrap();
        let ext = ext.finish().unwrap().len();
        let mut data = MixedEncoder::new();
        let ch = data.add_ctx_channel_strided(4, 3).unwrap();
        data.push_coeffs_ctx(ch, &values, &classes).unwrap();
        let data = data.finish().unwrap().len();
        // The framed external stream even pays a 4-byte fingerprint the data one does not.
        assert!(
            ext * 100 <= data * 103,
            "block: external {ext} B, data {data} B"
        );
        ext_total += ext;
        data_total += data;
    }
    assert!(ext_total < data_total);
    println!("8 blocks of 96 values: external {ext_total} B, data {data_total} B");
}
