//! Trained payload models of containers: never a larger payload than the
//! container's own tables, the same decoded motion, on every shared clip;
//! containers of before still decode, and the setting off writes them.

mod common;

use common::{all_shared_amc, all_shared_bvh, data, db, load_amc_file, shared_bvh, Loaded};
use mocap_codec::{container, Decoder, Encoder, Search, Settings};

fn encode(c: &Loaded, s: Settings) -> mocap_codec::Encoded {
    Encoder::new(Some(db()), s)
        .unwrap()
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
}

/// Payload bytes with and without the trained models; checks both decode
/// to the same motion.
fn compare(c: &Loaded) -> (usize, usize, Option<container::PayloadModels>) {
    let own = encode(c, Settings::default().with_trained_tables(false));
    let now = encode(c, Settings::default());
    assert_eq!(
        own.decoded, now.decoded,
        "{}: the models change no value",
        c.name
    );
    let d = Decoder::new(Some(db())).decode(&now.bytes, None).unwrap();
    assert_eq!(d.tracks, now.decoded, "{}", c.name);
    let h = container::read(&now.bytes, None, &mocap_codec::Limits::default())
        .unwrap()
        .header;
    assert!(
        now.report.payload_bytes <= own.report.payload_bytes,
        "{}: {} > {}",
        c.name,
        now.report.payload_bytes,
        own.report.payload_bytes
    );
    (
        own.report.payload_bytes,
        now.report.payload_bytes,
        h.payload_models,
    )
}

#[test]
fn trained_payload_models_never_cost_and_decode_the_same() {
    let Some(data) = data() else { return };
    let mut clips: Vec<Loaded> = all_shared_amc(&data)
        .iter()
        .map(|(amc, asf)| load_amc_file(amc, asf))
        .collect();
    clips.extend(all_shared_bvh(&data).iter().map(|r| shared_bvh(&data, r)));
    let (mut own_all, mut now_all, mut raw) = (0usize, 0usize, 0u64);
    println!("| clip | payload B, own tables | with the payload models | change | models |");
    for c in &clips {
        let (own, now, models) = compare(c);
        let kind = match models {
            None => "own tables only",
            Some(m) if m.pooled => "pooled",
            Some(_) => "per joint class",
        };
        println!(
            "| {} | {own} | {now} | {:+.1} % | {kind} |",
            c.name,
            100.0 * (now as f64 / own as f64 - 1.0)
        );
        own_all += own;
        now_all += now;
        raw += c.motion.raw_bytes();
    }
    println!(
        "all {} clips: payload CR {:.2} -> {:.2} (raw {raw} B)",
        clips.len(),
        raw as f64 / own_all as f64,
        raw as f64 / now_all as f64
    );
    assert!(now_all < own_all);
}

#[test]
fn containers_of_own_tables_decode_and_are_still_written() {
    // Written by the codec before the payload models existed
    // (fixtures/compat), at the default settings.
    let old = common::compat_fixture("02_02-v2-own-tables.mcz");
    let c = common::bundled_02_02();
    // The search of then, too, and no cross-joint contexts.
    let then = common::earlier_defaults()
        .with_search(Search::EARLIER)
        .with_joint_contexts(false);
    let own = encode(&c, then.clone().with_trained_tables(false));
    assert!(
        own.bytes == old,
        "the setting off writes what the codec wrote"
    );
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert_eq!(d.tracks, own.decoded);
    let now = encode(&c, then);
    assert!(now.bytes.len() < old.len());
    assert_eq!(now.decoded, own.decoded);
    assert!(encode(&c, Settings::default()).bytes.len() < now.bytes.len());
}

#[test]
fn containers_of_the_first_payload_models_decode() {
    // Written by the codec before its refinement tried the finest band
    // first, with the payload models trained on that encoder (tag 1;
    // fixtures/compat).
    let old = common::compat_fixture("02_02-v2-payload-models-e17f.mcz");
    let h = container::read(&old, None, &mocap_codec::Limits::default())
        .expect("read")
        .header;
    assert_eq!(
        h.payload_models.map(|m| m.fingerprint),
        Some(container::BUILTIN_PAYLOAD_MODELS_V1)
    );
    assert_ne!(
        container::BUILTIN_PAYLOAD_MODELS,
        container::BUILTIN_PAYLOAD_MODELS_V1
    );
    let c = common::bundled_02_02();
    let then = encode(&c, common::earlier_defaults().with_search(Search::EARLIER));
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert_eq!(d.tracks, then.decoded, "the same motion as then");
    let h = container::read(&then.bytes, None, &mocap_codec::Limits::default())
        .unwrap()
        .header;
    assert_eq!(
        h.payload_models.map(|m| m.fingerprint),
        Some(container::BUILTIN_PAYLOAD_MODELS_V3),
        "the short-window models at S_M 32"
    );
}

#[test]
fn containers_of_the_second_payload_models_decode() {
    // Written by the codec before cross-joint contexts (container version
    // 2, payload models tag 2; fixtures/compat).
    let old = common::compat_fixture("02_02-v2-payload-models-5671.mcz");
    let limits = mocap_codec::Limits::default();
    let h = container::read(&old, None, &limits).expect("read").header;
    assert_eq!(old[4], 2);
    assert!(!h.joint_contexts);
    assert_eq!(
        h.payload_models.map(|m| m.fingerprint),
        Some(container::BUILTIN_PAYLOAD_MODELS_V2)
    );
    let c = common::bundled_02_02();
    // The contexts change the bytes, not the motion: the encoder's choices
    // do not depend on its entropy models.
    let now = encode(&c, common::earlier_defaults());
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert_eq!(d.tracks, now.decoded, "the same motion as today's");
    let h_now = container::read(&now.bytes, None, &limits).unwrap().header;
    assert_eq!(now.bytes[4], container::VERSION);
    assert!(h_now.joint_contexts);
    // The setting off writes that version and those models again.
    let off = encode(&c, common::earlier_defaults().with_joint_contexts(false));
    let h_off = container::read(&off.bytes, None, &limits).unwrap().header;
    assert_eq!(off.bytes[4], 2);
    assert_eq!(
        h_off.payload_models.map(|m| m.fingerprint),
        h.payload_models.map(|m| m.fingerprint)
    );
    assert_eq!(off.decoded, now.decoded);
    let back = Decoder::new(Some(db()))
        .decode(&off.bytes, None)
        .expect("decode");
    assert_eq!(back.tracks, now.decoded);
}

#[test]
fn containers_of_the_paper_window_decode_and_are_still_written() {
    // Written by the codec before containers took 64-frame windows: S_M 32,
    // the short-window payload models (tag 3; fixtures/compat).
    let old = common::compat_fixture("02_02-v3-s32.mcz");
    let limits = mocap_codec::Limits::default();
    let h = container::read(&old, None, &limits).expect("read").header;
    assert_eq!(h.s_m, mocap_codec::PAPER_S_M);
    assert_eq!(
        h.payload_models.map(|m| m.fingerprint),
        Some(container::BUILTIN_PAYLOAD_MODELS_V3)
    );
    let c = common::bundled_02_02();
    // `--sm 32` writes it byte for byte, and it decodes to that motion.
    let then = encode(&c, common::earlier_defaults());
    assert!(then.bytes == old, "S_M 32 writes what the codec wrote");
    let d = Decoder::new(Some(db())).decode(&old, None).expect("decode");
    assert_eq!(d.tracks, then.decoded);
    // Today's default: 64-frame windows, the default payload models.
    let now = encode(&c, Settings::default());
    let h_now = container::read(&now.bytes, None, &limits).unwrap().header;
    assert_eq!(h_now.s_m, mocap_codec::DEFAULT_S_M);
    assert_eq!(
        h_now.payload_models.map(|m| m.fingerprint),
        Some(container::BUILTIN_PAYLOAD_MODELS)
    );
    assert!(now.bytes.len() < old.len());
}
