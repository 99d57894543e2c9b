//! Cross-joint coefficient contexts: the same decoded motion with and
//! without them, never a larger payload, a measurable saving over the
//! shared clips, and random access that agrees with the batch decoder.

mod common;

use common::{all_shared_amc, all_shared_bvh, data, db, load_amc_file, shared_bvh, Loaded};
use mocap_codec::{container, Decoder, Encoder, Settings};

fn encode(c: &Loaded, s: Settings) -> mocap_codec::Encoded {
    Encoder::new(Some(db()), s)
        .unwrap()
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
}

#[test]
fn joint_contexts_never_cost_and_decode_the_same() {
    let Some(data) = data() else { return };
    let amc: Vec<Loaded> = all_shared_amc(&data)
        .iter()
        .map(|(amc, asf)| load_amc_file(amc, asf))
        .collect();
    let bvh: Vec<Loaded> = all_shared_bvh(&data)
        .iter()
        .map(|r| shared_bvh(&data, r))
        .collect();
    let limits = mocap_codec::Limits::default();
    println!("| clip | payload B without | with | change | version |");
    for (set, clips) in [("AMC", &amc), ("BVH", &bvh)] {
        let (mut off_all, mut on_all) = (0usize, 0usize);
        for c in clips.iter() {
            let on = encode(c, Settings::default());
            let off = encode(c, Settings::default().with_joint_contexts(false));
            assert_eq!(
                on.decoded, off.decoded,
                "{}: the contexts change no value",
                c.name
            );
            let d = Decoder::new(Some(db())).decode(&on.bytes, None).unwrap();
            assert_eq!(d.tracks, on.decoded, "{}", c.name);
            assert_eq!(off.bytes[4], 2, "{}", c.name);
            let h = container::read(&on.bytes, None, &limits).unwrap().header;
            assert_eq!(h.joint_contexts, on.bytes[4] == 3, "{}", c.name);
            let (a, b) = (off.report.payload_bytes, on.report.payload_bytes);
            // The encoder keeps the smaller of both forms.
            assert!(b <= a, "{}: {b} > {a}", c.name);
            println!(
                "| {} | {a} | {b} | {:+.1} % | {} |",
                c.name,
                100.0 * (b as f64 / a as f64 - 1.0),
                on.bytes[4]
            );
            off_all += a;
            on_all += b;
        }
        println!(
            "{set}, {} clips: payload {off_all} -> {on_all} B ({:+.2} %)",
            clips.len(),
            100.0 * (on_all as f64 / off_all as f64 - 1.0)
        );
        // Measured at 2.6 % (AMC) and 1.6 % (BVH) when introduced.
        assert!(on_all * 100 <= off_all * 99, "{set}: {on_all} vs {off_all}");
    }
}

#[test]
fn random_access_reads_the_contexts_as_the_decoder_does() {
    let c = common::bundled_02_02();
    for intra in [0, 1] {
        let enc = encode(&c, Settings::default().with_intra_period(intra));
        assert_eq!(enc.bytes[4], container::VERSION, "intra {intra}");
        let dec = Decoder::new(Some(db()));
        let mut s = dec.sampler(&enc.bytes, None).expect("sampler");
        for f in [0, 31, 32, 100, enc.decoded.frames - 1] {
            let pose = s.sample(f).expect("sample");
            for (j, r) in pose.rotations.iter().enumerate() {
                if let Some(want) = enc.decoded.rotations[j].get(f) {
                    assert_eq!(r, want, "intra {intra}, frame {f}, joint {j}");
                }
            }
        }
    }
}
