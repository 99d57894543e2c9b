//! Context-coded coefficient channels of mixed streams: round trips interleaved with every
//! other kind of item, hostile input, typed errors, a pinned byte layout, and the size
//! advantage over run/value channels on wavelet-like data.

use mocap_entropy::{
    CategoricalModel, CoeffChannel, CtxChannel, Error, Limits, MixedDecoder, MixedEncoder,
    MixedLayout, ModelId,
};
use proptest::prelude::*;

mod common;
use common::XorShift;

/// Subband class of every value of a frame-major block of `frames` frames and 3 channels
/// after a 4-level Mallat decomposition: 0 the approximation, then 1 (coarsest detail) to
/// 4 (finest), as `[approx | detail_4 | ... | detail_1]` with the level count capped so that
/// every level runs on at least 2 samples.
fn subband_classes(frames: usize) -> Vec<u8> {
    let max_levels = if frames <= 1 {
        0
    } else {
        (usize::BITS - (frames - 1).leading_zeros()) as usize
    };
    let levels = max_levels.min(4);
    let mut details = Vec::new();
    let mut len = frames;
    for _ in 0..levels {
        details.push(len / 2);
        len = len.div_ceil(2);
    }
    let mut per_frame = vec![0u8; len];
    for (i, &d) in details.iter().enumerate().rev() {
        per_frame.extend(std::iter::repeat((levels - i) as u8).take(d));
    }
    per_frame.iter().flat_map(|&c| [c; 3]).collect()
}

/// One level of the CDF 5/3 lifting transform with symmetric extension, `[approx | detail]`.
fn lift53(x: &mut [f64], tmp: &mut Vec<f64>) {
    let n = x.len();
    if n < 2 {
        return;
    }
    let at = |x: &[f64], i: isize| {
        let m = n as isize - 1;
        let j = if i < 0 {
            -i
        } else if i > m {
            2 * m - i
        } else {
            i
        };
        x[j as usize]
    };
    for i in (1..n).step_by(2) {
        x[i] -= 0.5 * (at(x, i as isize - 1) + at(x, i as isize + 1));
    }
    for i in (0..n).step_by(2) {
        x[i] += 0.25 * (at(x, i as isize - 1) + at(x, i as isize + 1));
    }
    tmp.clear();
    tmp.extend(x.iter().step_by(2));
    tmp.extend(x.iter().skip(1).step_by(2));
    x.copy_from_slice(tmp);
}

/// Residual-like blocks as a wavelet codec produces them: three smooth, correlated channels
/// (drift, a bump, noise, a jump at the segment end), 4-level CDF 5/3 per channel, stored
/// frame-major, quantized with a dead zone and coarser steps in finer bands, with the step
/// chosen so that a block keeps about `target` nonzero values.
fn realistic_blocks(seed: u64, blocks: usize, target: f64) -> Vec<Vec<i32>> {
    let mut rng = XorShift(seed | 1);
    let mut tmp = Vec::new();
    (0..blocks)
        .map(|_| {
            let frames = if rng.below(4) == 0 {
                16 + rng.below(16) as usize
            } else {
                32
            };
            let classes = subband_classes(frames);
            let mut coeffs = vec![0.0; 3 * frames];
            let common = rng.normal();
            for c in 0..3 {
                let scale = [1.0, 0.6, 0.7][c];
                let slope = (common + 0.5 * rng.normal()) * scale;
                let curve = rng.normal() * scale;
                let jump = if rng.below(3) == 0 {
                    rng.normal() * 2.0
                } else {
                    0.0
                };
                let mut x: Vec<f64> = (0..frames)
                    .map(|f| {
                        let t = f as f64 / frames as f64;
                        let end = if f + 2 >= frames { jump } else { 0.0 };
                        8.0 * (slope * t + curve * t * t) + end + 0.15 * rng.normal()
                    })
                    .collect();
                let mut len = frames;
                for _ in 0..4 {
                    if len < 2 {
                        break;
                    }
                    lift53(&mut x[..len], &mut tmp);
                    len = len.div_ceil(2);
                }
                for (f, v) in x.into_iter().enumerate() {
                    coeffs[3 * f + c] = v;
                }
            }
            // Step multipliers per class, like a codec's band weights.
            let weight = |class: u8| [1.0, 1.0, 1.5, 2.0, 3.0][usize::from(class)];
            let mut sorted: Vec<f64> = coeffs
                .iter()
                .zip(&classes)
                .map(|(v, &k)| v.abs() / weight(k))
                .collect();
            sorted.sort_by(|a, b| b.total_cmp(a));
            let keep = (target * (0.5 + rng.unit())) as usize;
            let step = sorted[keep.min(sorted.len() - 1)].max(1e-9) * 1.05;
            coeffs
                .iter()
                .zip(&classes)
                .map(|(v, &k)| {
                    let s = step * weight(k);
                    if v.abs() < 0.75 * s {
                        0
                    } else {
                        (v / s).round() as i32
                    }
                })
                .collect()
        })
        .collect()
}

/// Synthetic sparse blocks: per class a nonzero rate and a Laplacian-like magnitude scale,
/// both decreasing towards finer classes, and sticky zeros (long zero stretches) in fine
/// classes. Classes are the subband layout of 32-frame blocks.
fn laplacian_blocks(seed: u64, blocks: usize) -> Vec<Vec<i32>> {
    let mut rng = XorShift(seed | 1);
    let classes = subband_classes(32);
    let rate = [0.55, 0.35, 0.15, 0.05, 0.015];
    let mean = [5.0, 3.0, 2.0, 1.5, 1.2];
    (0..blocks)
        .map(|_| {
            let activity = 0.5 + rng.unit();
            let mut was_nonzero = false;
            classes
                .iter()
                .map(|&k| {
                    let k = usize::from(k);
                    // Zeros stay zero more often in fine classes.
                    let p = if was_nonzero {
                        rate[k] * 2.0
                    } else {
                        rate[k] / (1.0 + k as f64 * 0.3)
                    };
                    was_nonzero = rng.unit() < (p * activity).min(0.95);
                    if !was_nonzero {
                        return 0;
                    }
                    // Geometric magnitude with the class mean, plus a rare large outlier.
                    let q = 1.0 - 1.0 / (mean[k] * activity);
                    let mut m = 1i32;
                    while m < 1000 && rng.unit() < q {
                        m += 1;
                    }
                    if rng.below(200) == 0 {
                        m += rng.below(5000) as i32;
                    }
                    if rng.below(2) == 0 {
                        m
                    } else {
                        -m
                    }
                })
                .collect()
        })
        .collect()
}

/// Empirical order-0 entropy of the values, in bits.
fn order0_bits(values: &[i32]) -> f64 {
    let mut sorted = values.to_vec();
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

/// Sizes of the blocks as one run/value channel and as one context channel (stride 3 and 1),
/// each in its own mixed stream; checks that the context streams decode back.
fn sizes(blocks: &[Vec<i32>]) -> (usize, usize, usize) {
    let mut rv = MixedEncoder::new();
    let ch = rv.add_coeff_channel();
    for b in blocks {
        rv.push_coeffs(ch, b).unwrap();
    }
    let rv = rv.finish().unwrap().len();
    let mut ctx_sizes = [0; 2];
    for (size, stride) in ctx_sizes.iter_mut().zip([3, 1]) {
        let mut enc = MixedEncoder::new();
        let ch = enc.add_ctx_channel_strided(5, stride).unwrap();
        for b in blocks {
            enc.push_coeffs_ctx(ch, b, &subband_classes(b.len() / 3))
                .unwrap();
        }
        let layout = enc.layout().clone();
        let bytes = enc.finish().unwrap();
        let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
        let mut out = Vec::new();
        for b in blocks {
            out.clear();
            dec.next_coeffs_ctx(ch, &subband_classes(b.len() / 3), &mut out)
                .unwrap();
            assert_eq!(&out, b);
        }
        assert_eq!(dec.finish().unwrap(), bytes.len());
        *size = bytes.len();
    }
    (rv, ctx_sizes[0], ctx_sizes[1])
}

fn report(name: &str, blocks: &[Vec<i32>]) -> (usize, usize, usize, f64) {
    let values: Vec<i32> = blocks.iter().flatten().copied().collect();
    let nonzero = values.iter().filter(|&&v| v != 0).count();
    let (rv, ctx3, ctx1) = sizes(blocks);
    let o0 = order0_bits(&values);
    println!(
        "{name}: {} blocks, {} values, {nonzero} nonzero: run/value {} bits, context channel \
         {} bits ({:+.1}%; stride 1: {} bits), order-0 entropy {:.0} bits",
        blocks.len(),
        values.len(),
        rv * 8,
        ctx3 * 8,
        100.0 * (ctx3 as f64 / rv as f64 - 1.0),
        ctx1 * 8,
        o0
    );
    (rv, ctx3, ctx1, o0)
}

#[test]
fn context_channel_beats_run_value_on_laplacian_data() {
    for (seed, blocks) in [(11u64, 150usize), (12, 2000)] {
        let data = laplacian_blocks(seed, blocks);
        let (rv, ctx3, ctx1, o0) = report(&format!("laplacian seed {seed}"), &data);
        assert!(ctx3 < rv, "{ctx3} vs {rv}");
        assert!(ctx1 < rv, "{ctx1} vs {rv}");
        assert!(((ctx3 * 8) as f64) < o0, "{ctx3} bytes vs {o0} bits");
    }
}

#[test]
fn context_channel_beats_run_value_on_realistic_data() {
    for (seed, blocks) in [(21u64, 120usize), (22, 1500)] {
        let data = realistic_blocks(seed, blocks, 10.0);
        let (rv, ctx3, _, o0) = report(&format!("realistic seed {seed}"), &data);
        assert!(ctx3 < rv, "{ctx3} vs {rv}");
        assert!(((ctx3 * 8) as f64) < o0, "{ctx3} bytes vs {o0} bits");
        if blocks >= 1000 {
            // With enough data the header is amortized and the context models pay off clearly.
            assert!(ctx3 * 100 < rv * 95, "{ctx3} vs {rv}");
        }
    }
}

/// How one model or channel of a test layout is registered.
#[derive(Debug, Clone)]
enum Reg {
    External(Vec<u64>),
    Data(u32),
    Channel,
    Ctx(u8, u8),
}

/// One pushed item, for replaying against the decoder.
#[derive(Debug, Clone, PartialEq)]
enum Op {
    Sym(ModelId, u32),
    Coeffs(CoeffChannel, Vec<i32>),
    Ctx(CtxChannel, Vec<i32>, Vec<u8>),
}

#[derive(Debug, Default)]
struct Ids {
    models: Vec<ModelId>,
    channels: Vec<CoeffChannel>,
    ctx: Vec<CtxChannel>,
}

fn register_layout(regs: &[Reg]) -> (MixedLayout, Ids) {
    let mut layout = MixedLayout::new();
    let mut ids = Ids::default();
    for reg in regs {
        match reg {
            Reg::External(f) => ids
                .models
                .push(layout.add_external_model(CategoricalModel::from_frequencies(f).unwrap())),
            Reg::Data(k) => ids.models.push(layout.add_data_model(*k).unwrap()),
            Reg::Channel => ids.channels.push(layout.add_coeff_channel()),
            Reg::Ctx(k, s) => ids
                .ctx
                .push(layout.add_ctx_channel_strided(*k, *s).unwrap()),
        }
    }
    (layout, ids)
}

fn encode(regs: &[Reg], ops: &[Op]) -> Vec<u8> {
    let mut enc = MixedEncoder::new();
    for reg in regs {
        match reg {
            Reg::External(f) => {
                enc.add_external_model(CategoricalModel::from_frequencies(f).unwrap());
            }
            Reg::Data(k) => {
                enc.add_data_model(*k).unwrap();
            }
            Reg::Channel => {
                enc.add_coeff_channel();
            }
            Reg::Ctx(k, 1) => {
                enc.add_ctx_channel(*k).unwrap();
            }
            Reg::Ctx(k, s) => {
                enc.add_ctx_channel_strided(*k, *s).unwrap();
            }
        }
    }
    for op in ops {
        match op {
            Op::Sym(m, s) => enc.push(*m, *s).unwrap(),
            Op::Coeffs(ch, v) => enc.push_coeffs(*ch, v).unwrap(),
            Op::Ctx(ch, v, c) => enc.push_coeffs_ctx(*ch, v, c).unwrap(),
        }
    }
    enc.finish().unwrap()
}

fn decode(
    bytes: &[u8],
    layout: &MixedLayout,
    ops: &[Op],
    limits: &Limits,
) -> Result<Vec<Op>, Error> {
    let mut dec = MixedDecoder::new(bytes, layout, limits)?;
    let mut out = Vec::new();
    for op in ops {
        out.push(match op {
            Op::Sym(m, _) => Op::Sym(*m, dec.next(*m)?),
            Op::Coeffs(ch, v) => {
                let mut values = Vec::new();
                dec.next_coeffs(*ch, v.len(), &mut values)?;
                Op::Coeffs(*ch, values)
            }
            Op::Ctx(ch, _, classes) => {
                let mut values = vec![-5];
                dec.next_coeffs_ctx(*ch, classes, &mut values)?;
                assert_eq!(values.remove(0), -5, "next_coeffs_ctx must append");
                Op::Ctx(*ch, values, classes.clone())
            }
        });
    }
    assert_eq!(dec.remaining(), 0);
    let len = dec.encoded_len();
    assert_eq!(dec.finish()?, len);
    Ok(out)
}

/// A block of one of several shapes (empty, extremes, sparse, wavelet-like, long) with
/// random or subband classes.
fn gen_ctx_block(rng: &mut XorShift, classes: u8) -> (Vec<i32>, Vec<u8>) {
    let shape = rng.below(6);
    if shape == 0 {
        let frames = 1 + rng.below(40) as usize;
        let mut b = realistic_blocks(rng.next(), 1, 1.0 + rng.below(20) as f64).remove(0);
        b.truncate(3 * frames);
        let mut c = subband_classes(b.len() / 3);
        c.iter_mut().for_each(|k| *k %= classes);
        c.truncate(b.len());
        return (b, c);
    }
    let n = match rng.below(10) {
        0 => 0,
        1 => 1 + rng.below(2000) as usize,
        _ => rng.below(100) as usize,
    };
    let values = (0..n)
        .map(|_| match shape {
            1 => [i32::MIN, i32::MAX, -1, 1, 0, i32::MIN + 1, 2, -3][rng.below(8) as usize],
            2 => {
                if rng.below(100) == 0 {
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
        .collect();
    let class_mode = rng.below(3);
    let mut run_class = 0u8;
    let classes = (0..n)
        .map(|i| match class_mode {
            0 => rng.below(u64::from(classes)) as u8,
            1 => (i * usize::from(classes) / n.max(1)) as u8,
            _ => {
                if rng.below(7) == 0 {
                    run_class = rng.below(u64::from(classes)) as u8;
                }
                run_class
            }
        })
        .collect();
    (values, classes)
}

fn gen_case(seed: u64, n_ops: usize) -> (Vec<Reg>, Vec<Op>) {
    let mut rng = XorShift(seed | 1);
    let mut regs = Vec::new();
    for _ in 0..rng.below(3) {
        let k = 1 + rng.below(10) as usize;
        let mut f: Vec<u64> = (0..k).map(|_| rng.below(3) * rng.below(100)).collect();
        f[0] = f[0].max(1);
        regs.push(Reg::External(f));
    }
    for _ in 0..rng.below(3) {
        regs.push(Reg::Data([1, 3, 64][rng.below(3) as usize]));
    }
    for _ in 0..rng.below(3) {
        regs.push(Reg::Channel);
    }
    for _ in 0..1 + rng.below(3) {
        let classes = [1, 2, 5, 16][rng.below(4) as usize];
        let stride = [1, 1, 3, 16][rng.below(4) as usize];
        regs.push(Reg::Ctx(classes, stride));
    }
    for i in (1..regs.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        regs.swap(i, j);
    }
    let (_, ids) = register_layout(&regs);
    let model_regs: Vec<&Reg> = regs
        .iter()
        .filter(|r| matches!(r, Reg::External(_) | Reg::Data(_)))
        .collect();
    let ctx_regs: Vec<(u8, u8)> = regs
        .iter()
        .filter_map(|r| match r {
            Reg::Ctx(k, s) => Some((*k, *s)),
            _ => None,
        })
        .collect();
    let mut ops = Vec::new();
    for _ in 0..n_ops {
        match rng.below(4) {
            0 if !ids.models.is_empty() => {
                let i = rng.below(ids.models.len() as u64) as usize;
                let s = match model_regs[i] {
                    Reg::External(f) => {
                        let used: Vec<u32> =
                            (0..f.len() as u32).filter(|&s| f[s as usize] > 0).collect();
                        used[rng.below(used.len() as u64) as usize]
                    }
                    Reg::Data(k) => rng.small() % k,
                    _ => unreachable!(),
                };
                ops.push(Op::Sym(ids.models[i], s));
            }
            1 if !ids.channels.is_empty() => {
                let i = rng.below(ids.channels.len() as u64) as usize;
                let (values, _) = gen_ctx_block(&mut rng, 1);
                ops.push(Op::Coeffs(ids.channels[i], values));
            }
            _ => {
                let i = rng.below(ids.ctx.len() as u64) as usize;
                let (values, classes) = gen_ctx_block(&mut rng, ctx_regs[i].0);
                ops.push(Op::Ctx(ids.ctx[i], values, classes));
            }
        }
    }
    (regs, ops)
}

fn small_limits() -> Limits {
    Limits {
        max_symbols: 20_000,
        max_alphabet: 4096,
        max_payload_bytes: 4096,
    }
}

/// Drains `bytes` under a fixed layout with a context channel of each shape, with a call
/// pattern derived from `calls`; returns how many items decoded before the first error.
fn drain_hostile(bytes: &[u8], calls: u64) -> usize {
    let mut decoded = 0;
    let layouts = [
        vec![Reg::Ctx(5, 3), Reg::Data(4), Reg::Channel, Reg::Ctx(1, 1)],
        vec![Reg::Ctx(16, 16)],
        vec![Reg::External(vec![3, 0, 1]), Reg::Ctx(2, 1)],
    ];
    for regs in layouts {
        let (layout, ids) = register_layout(&regs);
        let Ok(mut dec) = MixedDecoder::new(bytes, &layout, &small_limits()) else {
            continue;
        };
        assert!(dec.encoded_len() <= bytes.len());
        let mut rng = XorShift(calls | 1);
        let mut out = Vec::new();
        for _ in 0..100 {
            let r = match rng.below(3) {
                0 if !ids.models.is_empty() => dec.next(ids.models[0]).map(|_| ()),
                1 if !ids.channels.is_empty() => {
                    out.clear();
                    dec.next_coeffs(ids.channels[0], rng.below(200) as usize, &mut out)
                }
                _ => {
                    let ch = ids.ctx[rng.below(ids.ctx.len() as u64) as usize];
                    let n = [0, 1, 30, 96, 5000][rng.below(5) as usize];
                    let classes: Vec<u8> = (0..n).map(|i| (i * 7 / n.max(1)) as u8 % 2).collect();
                    out.clear();
                    let r = dec.next_coeffs_ctx(ch, &classes, &mut out);
                    if r.is_ok() {
                        assert_eq!(out.len(), n);
                    }
                    r
                }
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_interleavings_round_trip(seed in any::<u64>(), n_ops in 0usize..60) {
        let (regs, ops) = gen_case(seed, n_ops);
        let bytes = encode(&regs, &ops);
        let (layout, _) = register_layout(&regs);
        prop_assert_eq!(decode(&bytes, &layout, &ops, &Limits::default()).unwrap(), ops.clone());
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0x5A; 7]);
        prop_assert_eq!(
            MixedDecoder::new(&padded, &layout, &Limits::default()).unwrap().encoded_len(),
            bytes.len()
        );
        prop_assert_eq!(encode(&regs, &ops), bytes);
    }

    #[test]
    fn arbitrary_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..300), calls in any::<u64>()) {
        let mut bytes = vec![1u8, 4];
        bytes.extend_from_slice(&body);
        drain_hostile(&bytes, calls);
        let words = body.len() / 4;
        let mut framed = vec![1u8, 4, words as u8 & 0x7f];
        framed.extend_from_slice(&body[..4 * (words & 0x7f)]);
        drain_hostile(&framed, calls);
    }

    #[test]
    fn mutated_streams_never_panic(seed in any::<u64>(), flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 1..4)) {
        let (regs, ops) = gen_case(seed, 20);
        let mut bytes = encode(&regs, &ops);
        for &(pos, x) in &flips {
            let i = pos % bytes.len();
            bytes[i] ^= x;
        }
        let (layout, _) = register_layout(&regs);
        let _ = decode_lenient(&bytes, &layout, &ops);
        drain_hostile(&bytes, seed);
    }
}

/// Replays the push sequence but stops at the first error.
fn decode_lenient(bytes: &[u8], layout: &MixedLayout, ops: &[Op]) -> Result<(), Error> {
    let mut dec = MixedDecoder::new(bytes, layout, &small_limits())?;
    let mut values = Vec::new();
    for op in ops {
        match op {
            Op::Sym(m, _) => {
                dec.next(*m)?;
            }
            Op::Coeffs(ch, v) => dec.next_coeffs(*ch, v.len(), &mut values)?,
            Op::Ctx(ch, _, c) => dec.next_coeffs_ctx(*ch, c, &mut values)?,
        }
    }
    dec.finish().map(|_| ())
}

#[test]
fn random_payloads_are_decoded_or_rejected() {
    let mut rng = XorShift(0xC7);
    let mut deep = 0;
    for _ in 0..1500 {
        let words = 1 + rng.below(16) as usize;
        let mut bytes = vec![1u8, 4, words as u8];
        for _ in 0..words {
            bytes.extend_from_slice(&(rng.next() as u32).to_le_bytes());
        }
        if drain_hostile(&bytes, rng.next()) > 0 {
            deep += 1;
        }
    }
    println!("random payloads decoded at least one item: {deep} of 1500");
    assert!(
        deep > 10,
        "hostile inputs never got past the header ({deep})"
    );
}

#[test]
fn every_truncation_is_an_error() {
    let (regs, ops) = gen_case(0xbeef, 30);
    let bytes = encode(&regs, &ops);
    let (layout, _) = register_layout(&regs);
    for cut in 0..bytes.len() {
        assert!(
            MixedDecoder::new(&bytes[..cut], &layout, &Limits::default()).is_err(),
            "prefix of {cut} bytes opened"
        );
    }
}

#[test]
fn edge_values_round_trip() {
    let blocks: Vec<(Vec<i32>, Vec<u8>)> = vec![
        (vec![], vec![]),
        (vec![0], vec![3]),
        (vec![i32::MIN], vec![0]),
        (
            vec![i32::MAX, i32::MIN, 0, 1, -1, 2, -2, 3, -3],
            vec![0, 0, 0, 1, 1, 1, 2, 2, 2],
        ),
        (vec![0; 50_000], vec![4; 50_000]),
        (
            (-60..60).collect(),
            (0..120).map(|i| (i / 24) as u8).collect(),
        ),
        (
            (0..3000)
                .map(|i| if i % 97 == 0 { -i } else { 0 })
                .collect(),
            vec![2; 3000],
        ),
    ];
    let mut enc = MixedEncoder::new();
    let a = enc.add_ctx_channel_strided(5, 3).unwrap();
    let b = enc.add_ctx_channel(5).unwrap();
    for (i, (v, c)) in blocks.iter().enumerate() {
        enc.push_coeffs_ctx(if i % 2 == 0 { a } else { b }, v, c)
            .unwrap();
    }
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    for (i, (v, c)) in blocks.iter().enumerate() {
        let mut out = Vec::new();
        dec.next_coeffs_ctx(if i % 2 == 0 { a } else { b }, c, &mut out)
            .unwrap();
        assert_eq!(&out, v, "block {i}");
    }
    dec.finish().unwrap();
    println!("context channel edge cases: {} bytes", bytes.len());
}

#[test]
fn zero_blocks_and_unused_channels_are_cheap() {
    let size = |blocks: usize, extra_channels: usize| {
        let mut enc = MixedEncoder::new();
        let ch = enc.add_ctx_channel_strided(5, 3).unwrap();
        for _ in 0..extra_channels {
            enc.add_ctx_channel(16).unwrap();
        }
        let classes = subband_classes(32);
        for _ in 0..blocks {
            enc.push_coeffs_ctx(ch, &[0; 96], &classes).unwrap();
        }
        enc.finish().unwrap().len()
    };
    let (one, many, wide) = (size(1, 0), size(10_000, 0), size(1, 40));
    println!("all-zero blocks: 1 block {one} bytes, 10000 blocks {many} bytes; 40 unused context channels add {} bytes", wide - one);
    // Every context codes "zero" in zero bits, so the size does not grow with the data.
    assert!(many <= one + 4, "{one} vs {many}");
    // An unused context channel costs one header bit.
    assert!(wide <= one + 8, "{one} vs {wide}");
}

#[test]
fn typed_errors() {
    let mut enc = MixedEncoder::new();
    assert!(matches!(
        enc.add_ctx_channel(0),
        Err(Error::InvalidModel(_))
    ));
    assert!(matches!(
        enc.add_ctx_channel(17),
        Err(Error::InvalidModel(_))
    ));
    assert!(matches!(
        enc.add_ctx_channel_strided(4, 0),
        Err(Error::InvalidModel(_))
    ));
    assert!(matches!(
        enc.add_ctx_channel_strided(4, 17),
        Err(Error::InvalidModel(_))
    ));
    let ch = enc.add_ctx_channel_strided(4, 3).unwrap();
    assert_eq!(ch, CtxChannel(0));
    assert_eq!(enc.layout().num_ctx_channels(), 1);
    assert_eq!(
        enc.push_coeffs_ctx(ch, &[1, 2], &[0]),
        Err(Error::LengthMismatch {
            values: 2,
            classes: 1
        })
    );
    assert_eq!(
        enc.push_coeffs_ctx(ch, &[1, 2], &[0, 4]),
        Err(Error::ClassOutOfRange {
            class: 4,
            classes: 4
        })
    );
    assert!(matches!(
        enc.push_coeffs_ctx(CtxChannel(1), &[1], &[0]),
        Err(Error::UnknownId { id: 1, .. })
    ));
    assert!(enc.is_empty(), "failed pushes must not be recorded");
    enc.push_coeffs_ctx(ch, &[0, 7, 0, -1], &[0, 0, 1, 3])
        .unwrap();
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();

    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    let mut out = Vec::new();
    assert!(matches!(
        dec.next_coeffs_ctx(CtxChannel(1), &[0], &mut out),
        Err(Error::UnknownId { id: 1, .. })
    ));
    assert!(matches!(
        dec.next_coeffs_ctx(ch, &[0; 5], &mut out),
        Err(Error::EndOfStream {
            requested: 5,
            remaining: 4
        })
    ));
    assert_eq!(
        dec.next_coeffs_ctx(ch, &[0, 9, 0, 0], &mut out),
        Err(Error::ClassOutOfRange {
            class: 9,
            classes: 4
        })
    );
    assert!(out.is_empty());
    dec.next_coeffs_ctx(ch, &[0, 0, 1, 3], &mut out).unwrap();
    assert_eq!(out, [0, 7, 0, -1]);
    dec.finish().unwrap();

    // An encoder built on a prepared layout uses its context channels.
    let mut prepared = MixedLayout::new();
    let ch = prepared.add_ctx_channel(2).unwrap();
    let mut enc = MixedEncoder::with_layout(prepared.clone());
    enc.push_coeffs_ctx(ch, &[0, -4], &[1, 1]).unwrap();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &prepared, &Limits::default()).unwrap();
    out.clear();
    dec.next_coeffs_ctx(ch, &[1, 1], &mut out).unwrap();
    assert_eq!(out, [0, -4]);
    dec.finish().unwrap();

    // A context channel that received nothing cannot produce values.
    let mut enc = MixedEncoder::new();
    let unused = enc.add_ctx_channel(2).unwrap();
    let used = enc.add_ctx_channel(2).unwrap();
    enc.push_coeffs_ctx(used, &[1], &[1]).unwrap();
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    assert!(matches!(
        dec.next_coeffs_ctx(unused, &[0], &mut out),
        Err(Error::Malformed(_))
    ));
}

#[test]
fn layout_fingerprint_covers_context_channels() {
    let ext = CategoricalModel::from_frequencies(&[2, 1]).unwrap();
    let mut enc = MixedEncoder::new();
    let m = enc.add_external_model(ext.clone());
    let ch = enc.add_ctx_channel_strided(5, 3).unwrap();
    enc.push(m, 1).unwrap();
    enc.push_coeffs_ctx(ch, &[3, 0, 0], &[0, 0, 0]).unwrap();
    let bytes = enc.finish().unwrap();
    for (classes, stride) in [(4, 3), (5, 1)] {
        let mut other = MixedLayout::new();
        other.add_external_model(ext.clone());
        other.add_ctx_channel_strided(classes, stride).unwrap();
        assert!(matches!(
            MixedDecoder::new(&bytes, &other, &Limits::default()),
            Err(Error::ModelMismatch { .. })
        ));
    }
    // Layouts without context channels keep their fingerprint.
    let mut plain = MixedLayout::new();
    plain.add_external_model(ext.clone());
    let before = plain.fingerprint();
    let mut with = plain.clone();
    with.add_ctx_channel(1).unwrap();
    assert_ne!(with.fingerprint(), before);
    assert_eq!(plain.fingerprint(), before);
}

#[test]
fn golden_bytes() {
    let mut enc = MixedEncoder::new();
    let data = enc.add_data_model(6).unwrap();
    let ctx = enc.add_ctx_channel_strided(3, 3).unwrap();
    let rv = enc.add_coeff_channel();
    enc.push(data, 5).unwrap();
    enc.push_coeffs_ctx(
        ctx,
        &[4, -2, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0],
        &[0, 0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2],
    )
    .unwrap();
    enc.push_coeffs(rv, &[0, 3]).unwrap();
    enc.push_coeffs_ctx(ctx, &[-70_000, 0, 2], &[0, 0, 0])
        .unwrap();
    enc.push(data, 1).unwrap();
    let bytes = enc.finish().unwrap();
    // The format is fixed: the same input must give these bytes on every platform.
    assert_eq!(bytes, GOLDEN, "got {bytes:02x?}");
}

const GOLDEN: &[u8] = &[
    0x01, 0x04, 0x07, 0x00, 0x9a, 0x3c, 0x71, 0x49, 0x80, 0x0c, 0x1a, 0x01, 0x5b, 0x01, 0x20, 0xa2,
    0x4f, 0x0d, 0x7a, 0xa1, 0x81, 0x0a, 0xa5, 0x65, 0x79, 0x4b, 0x28, 0x46, 0x35, 0x00, 0x00,
];
