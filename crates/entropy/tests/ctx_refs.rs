//! Context channels with reference states: round trips with data and trained tables, the
//! states' checks, the serialized form of trained models with states, and the saving when
//! the states predict significance.

use mocap_entropy::{CtxTrainer, Error, Limits, MixedDecoder, MixedEncoder, MixedLayout};

mod common;
use common::XorShift;

/// A block of `n` values with classes from position, and a reference block that is nonzero
/// where the block mostly is: the states say whether the reference is nonzero.
fn block_with_refs(rng: &mut XorShift, n: usize) -> (Vec<i32>, Vec<u8>, Vec<u8>) {
    let classes: Vec<u8> = (0..n).map(|i| (4 * i / n.max(1)) as u8).collect();
    let mut values = Vec::with_capacity(n);
    let mut refs = Vec::with_capacity(n);
    for _ in 0..n {
        let active = rng.below(4) == 0;
        let agree = rng.below(10) != 0;
        refs.push(u8::from(active == agree));
        values.push(if active { rng.laplace(3.0).max(1) } else { 0 });
    }
    (values, classes, refs)
}

fn round_trip(
    layout: &MixedLayout,
    blocks: &[(Vec<i32>, Vec<u8>, Vec<u8>)],
    with_refs: bool,
) -> usize {
    let mut enc = MixedEncoder::with_layout(layout.clone());
    let ch = mocap_entropy::CtxChannel(0);
    for (v, c, r) in blocks {
        let r: &[u8] = if with_refs { r } else { &[] };
        enc.push_coeffs_ctx_refs(ch, v, c, r).unwrap();
    }
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, layout, &Limits::default()).unwrap();
    for (v, c, r) in blocks {
        let r: &[u8] = if with_refs { r } else { &[] };
        let mut out = Vec::new();
        dec.next_coeffs_ctx_refs(ch, c, r, &mut out).unwrap();
        assert_eq!(&out, v);
    }
    dec.finish().unwrap();
    bytes.len()
}

#[test]
fn blocks_with_states_round_trip_and_the_states_pay() {
    let mut rng = XorShift::new(7);
    let blocks: Vec<_> = (0..200).map(|_| block_with_refs(&mut rng, 96)).collect();
    let mut with = MixedLayout::new();
    with.add_ctx_channel_with_refs(4, 3, 2).unwrap();
    let mut without = MixedLayout::new();
    without.add_ctx_channel_strided(4, 3).unwrap();
    let a = round_trip(&with, &blocks, true);
    let b = round_trip(&without, &blocks, false);
    // The states predict nine significance flags in ten.
    assert!(a * 10 < b * 9, "with states {a} B, without {b} B");
    // A channel with states codes blocks without them too (every state 0).
    round_trip(&with, &blocks, false);
}

#[test]
fn trained_models_with_states_round_trip_and_serialize() {
    let mut rng = XorShift::new(11);
    let mut trainer = CtxTrainer::with_refs(4, 3, 2).unwrap();
    for _ in 0..100 {
        let (v, c, r) = block_with_refs(&mut rng, 96);
        trainer.observe_refs(&v, &c, &r).unwrap();
    }
    let set = trainer.build().unwrap();
    assert_eq!((set.classes(), set.stride(), set.refs()), (4, 3, 2));
    let mut bytes = Vec::new();
    set.write_to(&mut bytes);
    assert_eq!(bytes.len(), set.serialized_len());
    assert_eq!(bytes.len(), 2 * (8 * 4 * 2 + 16 * 2 + 79) + 7);
    // The stride byte carries the states.
    assert_eq!(bytes[2], 3 | 32);
    let (back, used) = mocap_entropy::CtxModelSet::read_from(&bytes, &Limits::default()).unwrap();
    assert_eq!((back, used), (set.clone(), bytes.len()));
    let blocks: Vec<_> = (0..50).map(|_| block_with_refs(&mut rng, 96)).collect();
    for trained in [false, true] {
        let mut layout = MixedLayout::new();
        if trained {
            layout.add_trained_ctx_channel(set.clone()).unwrap();
        } else {
            layout.add_external_ctx_channel(set.clone()).unwrap();
        }
        round_trip(&layout, &blocks, true);
    }
    // A channel without states has the serialized form it always had.
    let plain = CtxTrainer::new(4, 3).unwrap().build().unwrap();
    let mut bytes = Vec::new();
    plain.write_to(&mut bytes);
    assert_eq!((bytes[2], bytes.len()), (3, 2 * (8 * 4 + 95) + 7));
}

#[test]
fn states_that_do_not_fit_are_errors() {
    assert!(matches!(
        MixedLayout::new().add_ctx_channel_with_refs(4, 3, 9),
        Err(Error::InvalidModel(_))
    ));
    assert!(matches!(
        MixedLayout::new().add_ctx_channel_with_refs(4, 3, 0),
        Err(Error::InvalidModel(_))
    ));
    let mut enc = MixedEncoder::new();
    let ch = enc.add_ctx_channel_with_refs(2, 1, 2).unwrap();
    assert!(matches!(
        enc.push_coeffs_ctx_refs(ch, &[1, 0], &[0, 1], &[0, 2]),
        Err(Error::RefOutOfRange {
            state: 2,
            states: 2
        })
    ));
    assert!(matches!(
        enc.push_coeffs_ctx_refs(ch, &[1, 0], &[0, 1], &[0]),
        Err(Error::LengthMismatch { .. })
    ));
    enc.push_coeffs_ctx_refs(ch, &[1, 0], &[0, 1], &[1, 1])
        .unwrap();
    let layout = enc.layout().clone();
    let bytes = enc.finish().unwrap();
    let mut dec = MixedDecoder::new(&bytes, &layout, &Limits::default()).unwrap();
    let mut out = Vec::new();
    assert!(matches!(
        dec.next_coeffs_ctx_refs(ch, &[0, 1], &[3, 0], &mut out),
        Err(Error::RefOutOfRange { .. })
    ));
    assert!(out.is_empty());
    dec.next_coeffs_ctx_refs(ch, &[0, 1], &[1, 1], &mut out)
        .unwrap();
    assert_eq!(out, [1, 0]);
    // A trainer checks them as the encoder does, and a shape byte with bit 7 is refused.
    let mut t = CtxTrainer::with_refs(2, 1, 2).unwrap();
    assert!(t.observe_refs(&[1], &[0], &[2]).is_err());
    let mut bytes = Vec::new();
    t.build().unwrap().write_to(&mut bytes);
    bytes[2] |= 0x80;
    assert!(mocap_entropy::CtxModelSet::read_from(&bytes, &Limits::default()).is_err());
}
