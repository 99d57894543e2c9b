//! Random access (`Decoder::sampler`): every sampled pose equals the batch
//! decoder's tracks bit for bit, in any order, for every intra period,
//! with seam blending and with zero-crossing segments; a frame past the end
//! is an error.

mod common;

use common::{db, load_amc_file, workspace, Loaded, Rng};
use mocap_codec::{Decoder, Encoder, Error, PrimitiveCache, Segmentation, Settings};

fn fixture_02_02() -> Loaded {
    let dir = workspace().join("fixtures/cmu");
    load_amc_file(&dir.join("02_02.amc"), &dir.join("02.asf"))
}

/// Samples every frame of `bytes` in order, in reverse and in a random
/// order, and compares with `decode_tracks` bit for bit.
fn check_sampler(name: &str, bytes: &[u8]) {
    let dec = Decoder::new(Some(db()));
    let want = dec.decode_tracks(bytes, None).expect("decode");
    let t = &want.tracks;
    let mut s = dec.sampler(bytes, None).expect("sampler");
    assert_eq!(s.frames(), t.frames);
    let n = t.frames;
    let mut order: Vec<usize> = (0..n).chain((0..n).rev()).collect();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    order.extend((0..n).map(|_| (rng.next() % n as u64) as usize));
    let bits_q = |q: glam::DQuat| q.to_array().map(f64::to_bits);
    let bits_v = |v: glam::DVec3| v.to_array().map(f64::to_bits);
    let mut pose = mocap_codec::SampledPose::default();
    for f in order {
        s.sample_into(f, &mut pose).expect("sample");
        assert_eq!(pose.frame, f);
        for j in 0..t.rotations.len() {
            if let Some(q) = t.rotations[j].get(f) {
                assert_eq!(
                    bits_q(pose.rotations[j]),
                    bits_q(*q),
                    "{name}: joint {j} frame {f}"
                );
            }
            if let Some(v) = t.translations[j].get(f) {
                assert_eq!(
                    bits_v(pose.translations[j]),
                    bits_v(*v),
                    "{name}: joint {j} frame {f}"
                );
            }
        }
    }
    assert!(matches!(
        s.sample(n),
        Err(Error::FrameOutOfRange { frame, frames }) if frame == n && frames == n
    ));
    assert!(s.sample(usize::MAX).is_err());
    // The pose after an error is still right.
    let again = s.sample(n - 1).expect("sample");
    assert_eq!(
        again.rotations[0],
        *t.rotations[0].last().unwrap_or(&again.rotations[0])
    );
}

fn encode(c: &Loaded, s: Settings) -> Vec<u8> {
    Encoder::new(Some(db()), s)
        .expect("settings")
        .encode(&c.skeleton, &c.motion)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name))
        .bytes
}

#[test]
fn sampled_poses_equal_the_decoded_tracks() {
    let c = fixture_02_02();
    for intra in [1, 2, 3, 0] {
        let bytes = encode(&c, Settings::default().with_intra_period(intra));
        check_sampler(&format!("02_02 intra {intra}"), &bytes);
    }
    // Short segments (1-frame segments at the end of runs) and no blend.
    let bytes = encode(
        &c,
        Settings::default()
            .with_s_m(7)
            .with_intra_period(2)
            .with_seam_blend(0),
    );
    check_sampler("02_02 S_M 7", &bytes);
    let bytes = encode(
        &c,
        Settings::default()
            .with_segmentation(Segmentation::ZeroCrossing)
            .with_intra_period(3),
    );
    check_sampler("02_02 zero-crossing", &bytes);
}

#[test]
fn sampler_with_a_shared_cache_and_on_the_shared_clip() {
    let Some(data) = common::data() else {
        return;
    };
    let c = common::shared_amc(&data, "61", "61_04");
    let bytes = encode(&c, Settings::default().with_intra_period(1));
    let cache = PrimitiveCache::new(db(), 32);
    let dec = Decoder::new(Some(db())).with_cache(&cache);
    let want = dec.decode_tracks(&bytes, None).expect("decode");
    let mut s = dec.sampler(&bytes, None).expect("sampler");
    for f in [0, 1, 31, 32, 1000, want.tracks.frames - 1, 5] {
        let p = s.sample(f).expect("sample");
        for (j, r) in want.tracks.rotations.iter().enumerate() {
            if let Some(q) = r.get(f) {
                assert_eq!(
                    p.rotations[j].to_array(),
                    q.to_array(),
                    "joint {j} frame {f}"
                );
            }
        }
    }
    check_sampler("61_04 intra 1", &bytes);
}

#[test]
fn damaged_containers_are_errors_not_panics() {
    let c = fixture_02_02();
    let bytes = encode(&c, Settings::default().with_intra_period(1));
    let dec = Decoder::new(Some(db()));
    let mut rng = Rng(0xdead_beef_0bad_f00d);
    for _ in 0..200 {
        let mut b = bytes.clone();
        let at = (rng.next() % b.len() as u64) as usize;
        b[at] ^= 1 << (rng.next() % 8);
        if let Ok(mut s) = dec.sampler(&b, None) {
            // Only a flip the checksum cannot see gets here; sampling must
            // still not panic.
            for f in 0..s.frames() {
                let _ = s.sample(f);
            }
        }
    }
    for len in [0, 1, 10, bytes.len() / 2, bytes.len() - 1] {
        assert!(
            dec.sampler(&bytes[..len], None).is_err(),
            "truncated to {len}"
        );
    }
}
