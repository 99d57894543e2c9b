//! Mixed streams: round trips over random interleavings, determinism, hostile input, errors,
//! and the size advantage over separate streams.

use mocap_entropy::{
    stream_kind, CategoricalEncoder, CategoricalModel, CoeffChannel, CoefficientEncoder, Error,
    Limits, MixedDecoder, MixedEncoder, MixedLayout, ModelId, StreamKind,
};
use proptest::prelude::*;

mod common;
use common::XorShift;

/// How one model or channel of a test layout is registered.
#[derive(Debug, Clone)]
enum Reg {
    External(Vec<u64>),
    Data(u32),
    Channel,
}

/// One pushed item, for replaying against the decoder.
#[derive(Debug, Clone, PartialEq)]
enum Op {
    Sym(ModelId, u32),
    Coeffs(CoeffChannel, Vec<i32>),
}

fn register(regs: &[Reg]) -> (MixedLayout, Vec<ModelId>, Vec<CoeffChannel>) {
    let mut layout = MixedLayout::new();
    let mut models = Vec::new();
    let mut channels = Vec::new();
    for reg in regs {
        match reg {
            Reg::External(freqs) => models.push(
                layout.add_external_model(CategoricalModel::from_frequencies(freqs).unwrap()),
            ),
            Reg::Data(k) => models.push(layout.add_data_model(*k).unwrap()),
            Reg::Channel => channels.push(layout.add_coeff_channel()),
        }
    }
    (layout, models, channels)
}

/// A coefficient block of one of several shapes, including extremes and long zero runs.
fn gen_block(rng: &mut XorShift) -> Vec<i32> {
    let n = match rng.below(8) {
        0 => 0,
        1 => 1 + rng.below(3000) as usize,
        _ => rng.below(24) as usize,
    };
    let shape = rng.below(5);
    (0..n)
        .map(|_| match shape {
            0 => 0,
            1 => [i32::MIN, i32::MAX, -1, 1, 0, i32::MIN + 1][rng.below(6) as usize],
            2 => {
                if rng.below(200) == 0 {
                    rng.next() as i32
                } else {
                    0
                }
            }
            _ => {
                let m = rng.small() as i32;
                if rng.below(2) == 0 {
                    m
                } else {
                    -m
                }
            }
        })
        .collect()
}

/// Random registrations (kinds interleaved) and a random push sequence over them.
fn gen_case(seed: u64, n_ops: usize) -> (Vec<Reg>, Vec<Op>) {
    let mut rng = XorShift(seed | 1);
    let mut regs = Vec::new();
    for _ in 0..rng.below(4) {
        let k = 1 + rng.below(20) as usize;
        let mut freqs: Vec<u64> = (0..k)
            .map(|_| {
                if rng.below(3) == 0 {
                    0
                } else {
                    rng.below(1000)
                }
            })
            .collect();
        let first = rng.below(k as u64) as usize;
        freqs[first] = freqs[first].max(1);
        regs.push(Reg::External(freqs));
    }
    for _ in 0..rng.below(4) {
        let k = [1, 2, 5, 64, 4096][rng.below(5) as usize];
        regs.push(Reg::Data(k));
    }
    for _ in 0..rng.below(4) {
        regs.push(Reg::Channel);
    }
    // Shuffle the registration order between kinds.
    for i in (1..regs.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        regs.swap(i, j);
    }
    let (_, models, channels) = register(&regs);
    let model_regs: Vec<&Reg> = regs.iter().filter(|r| !matches!(r, Reg::Channel)).collect();
    // Some models and channels stay unused.
    let live_models = rng.below(models.len() as u64 + 1) as usize;
    let live_channels = rng.below(channels.len() as u64 + 1) as usize;
    let mut ops = Vec::new();
    for _ in 0..n_ops {
        let pick_model = live_channels == 0 || (live_models > 0 && rng.below(2) == 0);
        if pick_model && live_models > 0 {
            let i = rng.below(live_models as u64) as usize;
            let symbol = match model_regs[i] {
                Reg::External(freqs) => {
                    let used: Vec<u32> = (0..freqs.len() as u32)
                        .filter(|&s| freqs[s as usize] > 0)
                        .collect();
                    used[rng.below(used.len() as u64) as usize]
                }
                Reg::Data(k) => (rng.small() * 3 + (i as u32)) % k,
                Reg::Channel => unreachable!(),
            };
            ops.push(Op::Sym(models[i], symbol));
        } else if live_channels > 0 {
            let i = rng.below(live_channels as u64) as usize;
            ops.push(Op::Coeffs(channels[i], gen_block(&mut rng)));
        }
    }
    (regs, ops)
}

fn encode(regs: &[Reg], ops: &[Op]) -> Vec<u8> {
    let mut enc = MixedEncoder::new();
    for reg in regs {
        match reg {
            Reg::External(freqs) => {
                enc.add_external_model(CategoricalModel::from_frequencies(freqs).unwrap());
            }
            Reg::Data(k) => {
                enc.add_data_model(*k).unwrap();
            }
            Reg::Channel => {
                enc.add_coeff_channel();
            }
        }
    }
    for op in ops {
        match op {
            Op::Sym(m, s) => enc.push(*m, *s).unwrap(),
            Op::Coeffs(ch, values) => enc.push_coeffs(*ch, values).unwrap(),
        }
    }
    enc.finish().unwrap()
}

fn decode(bytes: &[u8], layout: &MixedLayout, ops: &[Op]) -> Result<Vec<Op>, Error> {
    let mut dec = MixedDecoder::new(bytes, layout, &Limits::default())?;
    let total: u64 = ops
        .iter()
        .map(|op| match op {
            Op::Sym(..) => 1,
            Op::Coeffs(_, v) => v.len() as u64,
        })
        .sum();
    assert_eq!(dec.len(), total);
    let mut out = Vec::new();
    for op in ops {
        match op {
            Op::Sym(m, _) => out.push(Op::Sym(*m, dec.next(*m)?)),
            Op::Coeffs(ch, v) => {
                let mut values = vec![7];
                dec.next_coeffs(*ch, v.len(), &mut values)?;
                assert_eq!(values.first(), Some(&7), "next_coeffs must append");
                values.remove(0);
                out.push(Op::Coeffs(*ch, values));
            }
        }
    }
    assert_eq!(dec.remaining(), 0);
    assert!(matches!(
        dec.next(ModelId(0)),
        Err(Error::EndOfStream { .. } | Error::UnknownId { .. })
    ));
    let len = dec.encoded_len();
    assert_eq!(dec.finish()?, len);
    Ok(out)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_interleavings_round_trip(seed in any::<u64>(), n_ops in 0usize..120) {
        let (regs, ops) = gen_case(seed, n_ops);
        let bytes = encode(&regs, &ops);
        prop_assert_eq!(stream_kind(&bytes).unwrap(), StreamKind::Mixed);
        // The decoder's layout is built independently from the same registrations.
        let (layout, _, _) = register(&regs);
        prop_assert_eq!(decode(&bytes, &layout, &ops).unwrap(), ops.clone());
        // Self-delimiting: trailing bytes are ignored and not counted.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0xAB; 9]);
        let dec = MixedDecoder::new(&padded, &layout, &Limits::default()).unwrap();
        prop_assert_eq!(dec.encoded_len(), bytes.len());
        // Deterministic.
        prop_assert_eq!(encode(&regs, &ops), bytes);
    }

    #[test]
    fn arbitrary_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..300), calls in any::<u64>()) {
        let mut bytes = vec![1u8, 4];
        bytes.extend_from_slice(&body);
        drain_hostile(&bytes, calls);
        drain_hostile(&body, calls);
        // The same bytes as payload words of a well-formed envelope.
        let words = body.len() / 4;
        let mut framed = vec![1u8, 4, words as u8 & 0x7f];
        framed.extend_from_slice(&body[..4 * (words & 0x7f)]);
        drain_hostile(&framed, calls);
    }

    #[test]
    fn mutated_streams_never_panic(seed in any::<u64>(), flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 1..4)) {
        let (regs, ops) = gen_case(seed, 40);
        let mut bytes = encode(&regs, &ops);
        for &(pos, x) in &flips {
            let i = pos % bytes.len();
            bytes[i] ^= x;
        }
        let (layout, _, _) = register(&regs);
        // Either an error or (undetected corruption) some output; never a panic.
        let _ = decode_lenient(&bytes, &layout, &ops);
        drain_hostile(&bytes, seed);
    }
}

/// Replays the push sequence but tolerates errors (returns the first one).
fn decode_lenient(bytes: &[u8], layout: &MixedLayout, ops: &[Op]) -> Result<(), Error> {
    let mut dec = MixedDecoder::new(bytes, layout, &small_limits())?;
    let mut values = Vec::new();
    for op in ops {
        match op {
            Op::Sym(m, _) => {
                dec.next(*m)?;
            }
            Op::Coeffs(ch, v) => dec.next_coeffs(*ch, v.len(), &mut values)?,
        }
    }
    dec.finish().map(|_| ())
}

fn small_limits() -> Limits {
    Limits {
        max_symbols: 20_000,
        max_alphabet: 4096,
        max_payload_bytes: 4096,
    }
}

/// A fixed layout with every kind, drained with a call pattern derived from `calls`.
fn hostile_layout() -> (MixedLayout, Vec<ModelId>, Vec<CoeffChannel>) {
    register(&[
        Reg::Data(1),
        Reg::External(vec![5, 0, 3, 1]),
        Reg::Channel,
        Reg::Data(4096),
        Reg::Data(7),
        Reg::Channel,
    ])
}

/// Opens `bytes` under two layouts (one with an external model, one without, which gets past
/// the fingerprint) and drains them with a random call pattern; returns how many items were
/// decoded before the first error.
fn drain_hostile(bytes: &[u8], calls: u64) -> usize {
    let mut decoded = 0;
    for layout in [
        hostile_layout(),
        register(&[Reg::Data(3), Reg::Channel, Reg::Data(1)]),
    ] {
        let (layout, models, channels) = layout;
        let Ok(mut dec) = MixedDecoder::new(bytes, &layout, &small_limits()) else {
            continue;
        };
        assert!(dec.encoded_len() <= bytes.len());
        assert!(dec.len() <= small_limits().max_symbols);
        let mut rng = XorShift(calls | 1);
        let mut out = Vec::new();
        for _ in 0..200 {
            let r = if rng.below(2) == 0 {
                let m = models[rng.below(models.len() as u64) as usize];
                dec.next(m).map(|_| ())
            } else {
                let ch = channels[rng.below(channels.len() as u64) as usize];
                let n = [0, 1, 17, 5000, usize::MAX][rng.below(5) as usize];
                out.clear();
                let r = dec.next_coeffs(ch, n, &mut out);
                if r.is_ok() {
                    assert_eq!(out.len(), n);
                }
                r
            };
            if r.is_err() {
                break;
            }
            decoded += 1;
        }
        let _ = dec.finish();
    }
    decoded
}

/// Well-formed envelopes around random payload words reach the header and symbol decoding.
#[test]
fn random_payloads_are_decoded_or_rejected() {
    let mut rng = XorShift(77);
    let mut deep = 0;
    for _ in 0..2000 {
        let words = 1 + rng.below(12) as usize;
        let mut bytes = vec![1u8, 4, words as u8];
        for _ in 0..words {
            bytes.extend_from_slice(&(rng.next() as u32).to_le_bytes());
        }
        if drain_hostile(&bytes, rng.next()) > 0 {
            deep += 1;
        }
    }
    println!("random payloads decoded at least one item: {deep} of 2000");
    assert!(
        deep > 20,
        "hostile inputs never got past the header ({deep})"
    );
}

#[test]
fn every_truncation_is_an_error() {
    let (regs, ops) = gen_case(0x5eed, 60);
    let bytes = encode(&regs, &ops);
    let (layout, _, _) = register(&regs);
    for cut in 0..bytes.len() {
        assert!(
            MixedDecoder::new(&bytes[..cut], &layout, &Limits::default()).is_err(),
            "prefix of {cut} bytes opened"
        );
    }
}

#[test]
fn empty_streams_are_three_bytes() {
    let bytes = MixedEncoder::new().finish().unwrap();
    println!("empty mixed stream: {} bytes", bytes.len());
    assert_eq!(bytes, [1, 4, 0]);
    // Registered but unused models and channels cost nothing either.
    let (regs, _) = gen_case(3, 0);
    let bytes = encode(&regs, &[]);
    assert_eq!(bytes, [1, 4, 0]);
    let (layout, models, channels) = register(&regs);
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    assert!(dec.is_empty());
    for m in models {
        assert!(matches!(dec.next(m), Err(Error::EndOfStream { .. })));
    }
    let mut out = Vec::new();
    for ch in channels {
        dec.next_coeffs(ch, 0, &mut out).unwrap();
        assert!(matches!(
            dec.next_coeffs(ch, 1, &mut out),
            Err(Error::EndOfStream { .. })
        ));
    }
    assert_eq!(dec.finish().unwrap(), 3);
}

#[test]
fn unused_models_cost_about_a_bit() {
    let mut base = MixedEncoder::new();
    let m = base.add_data_model(16).unwrap();
    for s in [1, 2, 3, 1, 1, 5] {
        base.push(m, s).unwrap();
    }
    let mut more = base.clone();
    for _ in 0..40 {
        more.add_data_model(300).unwrap();
        more.add_coeff_channel();
    }
    let a = base.finish().unwrap().len();
    let b = more.finish().unwrap().len();
    println!("1 used model: {a} bytes; plus 40 unused models and 40 unused channels: {b} bytes");
    assert!(b <= a + 12, "{a} -> {b}");
}

#[test]
fn single_symbol_models_cost_nothing_per_symbol() {
    let size = |n: usize| {
        let mut enc = MixedEncoder::new();
        let m = enc.add_data_model(8).unwrap();
        let ch = enc.add_coeff_channel();
        for _ in 0..n {
            enc.push(m, 6).unwrap();
            enc.push_coeffs(ch, &[0; 12]).unwrap();
        }
        enc.finish().unwrap().len()
    };
    let (small, large) = (size(10), size(100_000));
    println!("constant data: 10 rounds {small} bytes, 100000 rounds {large} bytes");
    assert!(large <= small + 4, "{small} vs {large}");
}

#[test]
fn golden_bytes() {
    let mut enc = MixedEncoder::new();
    let ext = enc.add_external_model(CategoricalModel::from_frequencies(&[3, 1, 0, 4]).unwrap());
    let ch = enc.add_coeff_channel();
    let data = enc.add_data_model(10).unwrap();
    enc.push(data, 9).unwrap();
    enc.push(ext, 3).unwrap();
    enc.push_coeffs(ch, &[0, 0, 5, -1, 0, 0, 0]).unwrap();
    enc.push(data, 2).unwrap();
    enc.push(ext, 0).unwrap();
    enc.push_coeffs(ch, &[i32::MIN, 0]).unwrap();
    enc.push(data, 9).unwrap();
    let bytes = enc.finish().unwrap();
    // The format is fixed: the same input must give these bytes on every platform.
    assert_eq!(bytes, GOLDEN, "got {bytes:02x?}");
}

const GOLDEN: &[u8] = &[
    0x01, 0x04, 0x06, 0x8e, 0x5f, 0x35, 0xd7, 0x33, 0x63, 0xca, 0x04, 0x2a, 0x81, 0x8a, 0x09, 0x6a,
    0x89, 0x8e, 0x18, 0x25, 0x67, 0x67, 0xcc, 0xe9, 0xcc, 0x5f, 0x00,
];

#[test]
fn typed_errors() {
    let ext_model = CategoricalModel::from_frequencies(&[1, 0, 1]).unwrap();
    let mut enc = MixedEncoder::new();
    let ext = enc.add_external_model(ext_model.clone());
    let data = enc.add_data_model(4).unwrap();
    let ch = enc.add_coeff_channel();
    assert!(matches!(enc.add_data_model(0), Err(Error::InvalidModel(_))));
    assert!(matches!(
        enc.add_data_model(5000),
        Err(Error::LimitExceeded { .. })
    ));
    assert_eq!(enc.push(ext, 1), Err(Error::SymbolNotInModel(1)));
    assert!(matches!(
        enc.push(ext, 3),
        Err(Error::SymbolOutOfRange {
            symbol: 3,
            alphabet_size: 3
        })
    ));
    assert!(matches!(
        enc.push(data, 4),
        Err(Error::SymbolOutOfRange {
            symbol: 4,
            alphabet_size: 4
        })
    ));
    assert!(matches!(
        enc.push(ModelId(2), 0),
        Err(Error::UnknownId { id: 2, .. })
    ));
    assert!(matches!(
        enc.push_coeffs(CoeffChannel(1), &[1]),
        Err(Error::UnknownId { id: 1, .. })
    ));
    assert!(enc.is_empty(), "failed pushes must not be recorded");
    enc.push(ext, 2).unwrap();
    enc.push(data, 3).unwrap();
    enc.push_coeffs(ch, &[0, 4, 0]).unwrap();
    assert_eq!(enc.len(), 5);
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();

    // Wrong external model, or a different layout shape, is detected by the fingerprint.
    let mut wrong = MixedLayout::new();
    wrong.add_external_model(CategoricalModel::from_frequencies(&[1, 1, 1]).unwrap());
    wrong.add_data_model(4).unwrap();
    wrong.add_coeff_channel();
    assert!(matches!(
        MixedDecoder::new(&bytes, &wrong, &Limits::default()),
        Err(Error::ModelMismatch { .. })
    ));
    let mut wrong = MixedLayout::new();
    wrong.add_external_model(ext_model.clone());
    wrong.add_data_model(5).unwrap();
    wrong.add_coeff_channel();
    assert!(matches!(
        MixedDecoder::new(&bytes, &wrong, &Limits::default()),
        Err(Error::ModelMismatch { .. })
    ));
    // Channel registrations may fall anywhere between model registrations.
    let mut reordered = MixedLayout::new();
    reordered.add_coeff_channel();
    reordered.add_external_model(ext_model);
    reordered.add_data_model(4).unwrap();
    assert_eq!(reordered.fingerprint(), layout.fingerprint());

    let tight = Limits {
        max_symbols: 4,
        ..Limits::default()
    };
    assert!(matches!(
        MixedDecoder::new(&bytes, &layout, &tight),
        Err(Error::LimitExceeded {
            what: "symbol count",
            ..
        })
    ));
    let tight = Limits {
        max_alphabet: 3,
        ..Limits::default()
    };
    assert!(matches!(
        MixedDecoder::new(&bytes, &layout, &tight),
        Err(Error::LimitExceeded {
            what: "alphabet size",
            ..
        })
    ));
    let mut other = bytes.clone();
    other[1] = 3;
    assert!(matches!(
        MixedDecoder::new(&other, &layout, &Limits::default()),
        Err(Error::WrongStreamKind {
            found: 3,
            expected: 4
        })
    ));
    other[0] = 2;
    assert!(matches!(
        MixedDecoder::new(&other, &layout, &Limits::default()),
        Err(Error::UnsupportedVersion(2))
    ));

    let mut dec = MixedDecoder::new(&bytes, &reordered, &Limits::default()).unwrap();
    assert!(matches!(
        dec.next(ModelId(9)),
        Err(Error::UnknownId { id: 9, .. })
    ));
    let mut out = Vec::new();
    assert!(matches!(
        dec.next_coeffs(CoeffChannel(1), 1, &mut out),
        Err(Error::UnknownId { id: 1, .. })
    ));
    assert!(matches!(
        dec.next_coeffs(ch, 6, &mut out),
        Err(Error::EndOfStream {
            requested: 6,
            remaining: 5
        })
    ));
    assert!(matches!(
        dec.next_coeffs(ch, usize::MAX, &mut out),
        Err(Error::EndOfStream { .. })
    ));
    assert!(out.is_empty());
    assert_eq!(dec.next(ext).unwrap(), 2);
    assert_eq!(dec.next(data).unwrap(), 3);
    assert!(matches!(
        dec.clone().finish(),
        Err(Error::Incomplete { remaining: 3 })
    ));
    dec.next_coeffs(ch, 3, &mut out).unwrap();
    assert_eq!(out, [0, 4, 0]);
    assert_eq!(dec.finish().unwrap(), bytes.len());

    // Decoding with a data model that received nothing is an error, not a guess.
    let mut enc = MixedEncoder::new();
    let unused = enc.add_data_model(4).unwrap();
    let used = enc.add_data_model(4).unwrap();
    enc.push(used, 1).unwrap();
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    assert!(matches!(dec.next(unused), Err(Error::Malformed(_))));
}

#[test]
fn overfull_layouts_fail_cleanly() {
    let mut layout = MixedLayout::new();
    for i in 0..(1 << 16) {
        assert_eq!(layout.add_coeff_channel(), CoeffChannel(i as u16));
    }
    assert_eq!(layout.num_coeff_channels(), 1 << 16);
    let extra = layout.add_coeff_channel();
    let mut enc = MixedEncoder::with_layout(layout.clone());
    assert!(matches!(
        enc.push_coeffs(extra, &[1]),
        Err(Error::LimitExceeded { .. })
    ));
    assert!(matches!(enc.finish(), Err(Error::LimitExceeded { .. })));
    assert!(matches!(
        MixedDecoder::new(&[1, 4, 0], &layout, &Limits::default()),
        Err(Error::LimitExceeded { .. })
    ));

    let mut layout = MixedLayout::new();
    for _ in 0..(1 << 16) {
        layout.add_data_model(2).unwrap();
    }
    assert!(matches!(
        layout.add_data_model(2),
        Err(Error::LimitExceeded { .. })
    ));
    // A failed data-model registration leaves the layout usable.
    let mut enc = MixedEncoder::with_layout(layout.clone());
    enc.push(ModelId(u16::MAX), 1).unwrap();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    assert_eq!(dec.next(ModelId(u16::MAX)).unwrap(), 1);
    dec.finish().unwrap();
}

#[test]
fn coefficient_edge_cases_round_trip() {
    let blocks: Vec<Vec<i32>> = vec![
        vec![],
        vec![0],
        vec![i32::MIN],
        vec![i32::MAX, i32::MIN, 0, 0, -1, 1],
        vec![0; 100_000],
        {
            let mut v = vec![0; 70_000];
            v.push(-3);
            v
        },
        {
            let mut v = vec![5];
            v.extend(std::iter::repeat(0).take(65_536));
            v
        },
        (-40..40).collect(),
    ];
    let mut enc = MixedEncoder::new();
    let a = enc.add_coeff_channel();
    let b = enc.add_coeff_channel();
    for (i, block) in blocks.iter().enumerate() {
        enc.push_coeffs(if i % 2 == 0 { a } else { b }, block)
            .unwrap();
    }
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    for (i, block) in blocks.iter().enumerate() {
        let mut out = Vec::new();
        dec.next_coeffs(if i % 2 == 0 { a } else { b }, block.len(), &mut out)
            .unwrap();
        assert_eq!(&out, block, "block {i}");
    }
    dec.finish().unwrap();
    println!("coefficient edge cases: {} bytes", bytes.len());
    // Dominated by the 80 distinct values of the last block (about 6 bits each).
    assert!(bytes.len() < 160, "{} bytes", bytes.len());
}

/// Empirical (order-0) entropy of `symbols` in bits.
fn entropy_bits(symbols: &[u32]) -> f64 {
    let mut sorted = symbols.to_vec();
    sorted.sort_unstable();
    let n = sorted.len() as f64;
    sorted
        .chunk_by(|a, b| a == b)
        .map(|run| {
            let c = run.len() as f64;
            -c * (c / n).log2()
        })
        .sum()
}

#[test]
fn data_models_code_close_to_entropy() {
    let mut rng = XorShift(99);
    for n in [50usize, 2_000, 100_000] {
        let symbols: Vec<u32> = (0..n).map(|_| rng.small().min(11) * 2).collect();
        let mut enc = MixedEncoder::new();
        let m = enc.add_data_model(24).unwrap();
        for &s in &symbols {
            enc.push(m, s).unwrap();
        }
        let size = enc.finish().unwrap().len() as f64;
        let ideal = entropy_bits(&symbols) / 8.0;
        let mut single = CategoricalEncoder::new(24).unwrap();
        single.extend_from_slice(&symbols).unwrap();
        let single = single.finish().unwrap().len();
        println!(
            "{n} symbols: mixed {size} bytes, categorical stream {single} bytes, \
             order-0 entropy {ideal:.1} bytes"
        );
        assert!(size <= ideal * 1.004 + 20.0, "{size} vs {ideal}");
    }
}

/// A synthetic clip: 29 joints, each with a primitive id per segment under its own external
/// model, plus per-segment lengths, modes and step indices, and two coefficient channels.
#[test]
fn mixed_stream_beats_separate_streams() {
    const JOINTS: usize = 29;
    const SEGMENTS: usize = 6;
    let mut rng = XorShift(2024);
    let externals: Vec<CategoricalModel> = (0..JOINTS)
        .map(|_| {
            let freqs: Vec<u64> = (0..64).map(|_| 1 + rng.below(50) * rng.below(3)).collect();
            CategoricalModel::from_frequencies(&freqs).unwrap()
        })
        .collect();

    let mut enc = MixedEncoder::new();
    let lengths = enc.add_data_model(64).unwrap();
    let modes = enc.add_data_model(4).unwrap();
    let steps = enc.add_data_model(16).unwrap();
    let ext_ids: Vec<ModelId> = externals
        .iter()
        .map(|m| enc.add_external_model(m.clone()))
        .collect();
    let main = enc.add_coeff_channel();
    let fine = enc.add_coeff_channel();

    let mut sep_lengths = CategoricalEncoder::new(64).unwrap();
    let mut sep_modes = CategoricalEncoder::new(4).unwrap();
    let mut sep_steps = CategoricalEncoder::new(16).unwrap();
    let mut sep_ext: Vec<CategoricalEncoder> = externals
        .iter()
        .map(|m| CategoricalEncoder::with_model(m.clone()))
        .collect();
    let mut sep_main = CoefficientEncoder::new();
    let mut sep_fine = CoefficientEncoder::new();

    let mut ops = Vec::new();
    for _ in 0..SEGMENTS {
        let len = 20 + rng.below(30) as u32;
        let mode = rng.below(3) as u32;
        let step = rng.small().min(15);
        for (model, s, sep) in [
            (lengths, len, &mut sep_lengths),
            (modes, mode, &mut sep_modes),
            (steps, step, &mut sep_steps),
        ] {
            enc.push(model, s).unwrap();
            sep.push(s).unwrap();
            ops.push(Op::Sym(model, s));
        }
        for j in 0..JOINTS {
            let id = rng.below(64) as u32;
            enc.push(ext_ids[j], id).unwrap();
            sep_ext[j].push(id).unwrap();
            ops.push(Op::Sym(ext_ids[j], id));
            let block: Vec<i32> = (0..8)
                .map(|k| {
                    if rng.below(k + 2) == 0 {
                        rng.small() as i32 - 1
                    } else {
                        0
                    }
                })
                .collect();
            enc.push_coeffs(main, &block).unwrap();
            sep_main.extend_from_slice(&block).unwrap();
            ops.push(Op::Coeffs(main, block));
            if j % 3 == 0 {
                let block: Vec<i32> = (0..4).map(|_| (rng.below(3) as i32) - 1).collect();
                enc.push_coeffs(fine, &block).unwrap();
                sep_fine.extend_from_slice(&block).unwrap();
                ops.push(Op::Coeffs(fine, block));
            }
        }
    }
    let layout = enc.layout().clone();
    let mixed = enc.finish().unwrap();
    assert_eq!(decode(&mixed, &layout, &ops).unwrap(), ops);

    let mut separate = 0;
    for e in [sep_lengths, sep_modes, sep_steps]
        .into_iter()
        .chain(sep_ext)
    {
        separate += e.finish().unwrap().len();
    }
    separate += sep_main.finish().unwrap().len() + sep_fine.finish().unwrap().len();
    println!(
        "3 data models + 29 external models + 2 channels: mixed {} bytes, separate streams {} bytes",
        mixed.len(),
        separate
    );
    assert!(mixed.len() < separate, "{} vs {separate}", mixed.len());
}
