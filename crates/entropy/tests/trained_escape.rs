//! Trained models a stream may replace by its own tables (`add_trained_model`,
//! `add_trained_ctx_channel`): round trips whatever the data, the trained tables chosen
//! where they fit (smaller than data models), the stream's own where they do not (at most a
//! few bits more than data models), layout fingerprints, bare framing refused, and
//! arbitrary bytes never panic.

use mocap_entropy::{
    CategoricalModel, CtxModelSet, CtxTrainer, Error, Limits, MixedDecoder, MixedEncoder,
    MixedLayout,
};
use proptest::prelude::*;

mod common;
use common::XorShift;

type Block = (Vec<i32>, Vec<u8>);

/// Blocks of `n` values of magnitude scale `scale` per class (4 classes, stride 3).
fn blocks(seed: u64, n: usize, scale: [f64; 4]) -> Vec<Block> {
    let mut rng = XorShift::new(seed);
    (0..n)
        .map(|_| {
            let frames = 4 + rng.below(40) as usize;
            let classes: Vec<u8> = (0..frames)
                .flat_map(|f| [(f * 4 / frames) as u8; 3])
                .collect();
            let values = classes
                .iter()
                .map(|&c| rng.laplace(scale[usize::from(c)]))
                .collect();
            (values, classes)
        })
        .collect()
}

fn trained(seed: u64, scale: [f64; 4]) -> CtxModelSet {
    let mut t = CtxTrainer::new(4, 3).unwrap();
    for (v, c) in blocks(seed, 200, scale) {
        t.observe(&v, &c).unwrap();
    }
    t.build().unwrap()
}

/// Symbols of a categorical model of 8 symbols, skewed towards `peak`.
fn symbols(seed: u64, n: usize, peak: u32) -> Vec<u32> {
    let mut rng = XorShift::new(seed);
    (0..n)
        .map(|_| {
            if rng.below(4) > 0 {
                peak
            } else {
                rng.below(8) as u32
            }
        })
        .collect()
}

fn model_of(syms: &[u32]) -> CategoricalModel {
    let mut f = vec![1u64; 8];
    for &s in syms {
        f[s as usize] += 1;
    }
    CategoricalModel::from_frequencies(&f).unwrap()
}

/// How the slots are registered.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    Data,
    External,
    Trained,
}

/// Registers the model and context channel of `kind` with a layout or an
/// encoder (the same calls on either).
macro_rules! register {
    ($r:expr, $kind:expr, $m:expr, $set:expr) => {
        match $kind {
            Kind::Data => (
                $r.add_data_model(8).unwrap(),
                $r.add_ctx_channel_strided(4, 3).unwrap(),
            ),
            Kind::External => (
                $r.add_external_model($m.clone()),
                $r.add_external_ctx_channel($set.clone()).unwrap(),
            ),
            Kind::Trained => (
                $r.add_trained_model($m.clone()),
                $r.add_trained_ctx_channel($set.clone()).unwrap(),
            ),
        }
    };
}

fn encode(
    kind: Kind,
    m: &CategoricalModel,
    set: &CtxModelSet,
    syms: &[u32],
    bl: &[Block],
) -> Vec<u8> {
    let mut e = MixedEncoder::new();
    let (id, ch) = register!(e, kind, m, set);
    for (i, (v, c)) in bl.iter().enumerate() {
        if let Some(&s) = syms.get(i) {
            e.push(id, s).unwrap();
        }
        e.push_coeffs_ctx(ch, v, c).unwrap();
    }
    for &s in syms.iter().skip(bl.len()) {
        e.push(id, s).unwrap();
    }
    e.finish().unwrap()
}

fn decode(
    bytes: &[u8],
    kind: Kind,
    m: &CategoricalModel,
    set: &CtxModelSet,
    syms: &[u32],
    bl: &[Block],
) -> Result<(Vec<u32>, Vec<Vec<i32>>), Error> {
    let mut l = MixedLayout::new();
    let (id, ch) = register!(l, kind, m, set);
    let mut d = MixedDecoder::new(bytes, &l, &Limits::default())?;
    let (mut s_out, mut b_out) = (Vec::new(), Vec::new());
    for (i, (_, c)) in bl.iter().enumerate() {
        if i < syms.len() {
            s_out.push(d.next(id)?);
        }
        let mut v = Vec::new();
        d.next_coeffs_ctx(ch, c, &mut v)?;
        b_out.push(v);
    }
    for _ in bl.len()..syms.len() {
        s_out.push(d.next(id)?);
    }
    d.finish()?;
    Ok((s_out, b_out))
}

const LIKE: [f64; 4] = [20.0, 3.0, 1.0, 0.3];
const UNLIKE: [f64; 4] = [0.2, 40.0, 0.1, 9.0];

#[test]
fn trained_tables_serve_data_like_the_training_and_own_tables_the_rest() {
    let set = trained(1, LIKE);
    let train_syms = symbols(2, 5000, 1);
    let m = model_of(&train_syms);
    for (name, scale, peak, n) in [
        ("like, short", LIKE, 1, 6),
        ("like, long", LIKE, 1, 300),
        ("unlike, short", UNLIKE, 6, 6),
        ("unlike, long", UNLIKE, 6, 300),
    ] {
        let bl = blocks(7, n, scale);
        let syms = symbols(8, n * 2, peak);
        let sizes: Vec<usize> = [Kind::Data, Kind::External, Kind::Trained]
            .iter()
            .map(|&k| {
                let b = encode(k, &m, &set, &syms, &bl);
                assert_eq!(b, encode(k, &m, &set, &syms, &bl), "deterministic");
                let (s, v) = decode(&b, k, &m, &set, &syms, &bl).unwrap();
                assert_eq!(s, syms, "{name} {k:?}");
                assert_eq!(v, bl.iter().map(|b| b.0.clone()).collect::<Vec<_>>());
                b.len()
            })
            .collect();
        let (data, external, trained) = (sizes[0], sizes[1], sizes[2]);
        println!("{name}: data {data} B, external {external} B, trained with escapes {trained} B");
        // Never much worse than the better of the two (a few choice bits and a word of
        // rounding), and for data like the training smaller than data models.
        assert!(trained <= data.min(external) + 8, "{name}: {sizes:?}");
        if scale == LIKE && n == 6 {
            assert!(trained < data, "{name}: {sizes:?}");
        }
        if scale == UNLIKE && n == 300 {
            assert!(trained < external, "{name}: {sizes:?}");
        }
    }
}

#[test]
fn an_empty_stream_and_unused_slots_round_trip() {
    let set = trained(3, LIKE);
    let m = model_of(&symbols(4, 100, 2));
    for (syms, bl) in [
        (vec![], vec![]),
        (vec![3, 3, 0], vec![]),
        (vec![], blocks(5, 3, UNLIKE)),
    ] {
        let b = encode(Kind::Trained, &m, &set, &syms, &bl);
        let (s, v) = decode(&b, Kind::Trained, &m, &set, &syms, &bl).unwrap();
        assert_eq!(s, syms);
        assert_eq!(v.len(), bl.len());
    }
}

#[test]
fn layouts_tell_trained_from_external_and_bare_is_refused() {
    let set = trained(3, LIKE);
    let m = model_of(&symbols(4, 100, 2));
    let mut a = MixedLayout::new();
    a.add_external_model(m.clone());
    let mut b = MixedLayout::new();
    b.add_trained_model(m.clone());
    assert_ne!(a.fingerprint(), b.fingerprint());
    let mut c = MixedLayout::new();
    c.add_external_ctx_channel(set.clone()).unwrap();
    let mut d = MixedLayout::new();
    d.add_trained_ctx_channel(set.clone()).unwrap();
    assert_ne!(c.fingerprint(), d.fingerprint());
    assert!(b.has_external_models() && d.has_external_models());
    assert!(!b.supports_bare() && !d.supports_bare());
    let mut e = MixedEncoder::with_layout(d.clone());
    e.push_coeffs_ctx(mocap_entropy::CtxChannel(0), &[1, 0, 2], &[0, 0, 0])
        .unwrap();
    assert!(matches!(e.finish_bare(), Err(Error::BareLayout(_))));
    // A stream of one layout does not open with the other.
    let syms = symbols(9, 50, 1);
    let bl = blocks(10, 4, LIKE);
    let bytes = encode(Kind::Trained, &m, &set, &syms, &bl);
    assert!(matches!(
        decode(&bytes, Kind::External, &m, &set, &syms, &bl),
        Err(Error::ModelMismatch { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..400)) {
        let set = trained(11, LIKE);
        let m = model_of(&symbols(12, 100, 2));
        let mut l = MixedLayout::new();
        let (id, ch) = register!(l, Kind::Trained, m, set);
        for bytes in [body.clone(), [&[1u8, 2][..], &body].concat()] {
            if let Ok(mut d) = MixedDecoder::new(&bytes, &l, &Limits::default()) {
                for _ in 0..8 {
                    let _ = d.next(id);
                    let mut v = Vec::new();
                    let _ = d.next_coeffs_ctx(ch, &[0, 1, 2, 3, 3, 3], &mut v);
                }
                let _ = d.finish();
            }
        }
    }

    #[test]
    fn arbitrary_data_round_trips(seed in any::<u64>(), n in 0usize..40, peak in 0u32..8) {
        let set = trained(13, LIKE);
        let m = model_of(&symbols(14, 300, 1));
        let scale = if seed % 2 == 0 { LIKE } else { UNLIKE };
        let bl = blocks(seed, n, scale);
        let syms = symbols(seed ^ 1, n + (seed % 5) as usize, peak);
        let b = encode(Kind::Trained, &m, &set, &syms, &bl);
        let (s, v) = decode(&b, Kind::Trained, &m, &set, &syms, &bl).unwrap();
        prop_assert_eq!(s, syms);
        prop_assert_eq!(v, bl.iter().map(|b| b.0.clone()).collect::<Vec<_>>());
    }
}
