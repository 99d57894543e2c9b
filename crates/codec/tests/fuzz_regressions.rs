//! Containers found by the `container` fuzz target (`fuzz/`), kept as
//! ordinary tests, and header mutations of the same kind built from the
//! bundled fixture. The target recomputes the trailing CRC32 before decoding,
//! so these inputs carry valid checksums and reach the header, skeleton and
//! payload decoders; each must end in a typed error, never a panic.

use mocap_codec::{default_database, Decoder, Encoder, Error, Settings};
use mocap_io::{amc, asf, Limits};

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex digit"))
        .collect()
}

fn decode(bytes: &[u8]) -> mocap_codec::Result<mocap_codec::Decoded> {
    let db = default_database().expect("default database");
    Decoder::new(Some(&db)).decode(bytes, None)
}

/// A frame count beyond `Limits::max_frames`, rejected before any allocation.
#[test]
fn frame_count_beyond_limit() {
    let r = decode(&hex(
        "4d4f435a01057b14ae47e17a843f0000000000000040894422914824923f10083be6064da103a374\
         0000000000005e401111111111119b7abbef951aa4d1864d",
    ));
    assert!(
        matches!(r, Err(Error::LimitExceeded { what: "frames", .. })),
        "{r:?}"
    );
}

/// A first AMC frame number whose varint does not fit 64 bits.
#[test]
fn first_frame_number_overflows() {
    let r = decode(&hex(
        "4d4f435a01017b14ae47e17a843f00000000000000409a9999999999b93f20100000000000000000\
         d12551f701003e409f4abcf20f11a13f3000babababababababababa678727cc",
    ));
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
}

/// An embedded skeleton whose deflate data is corrupt.
#[test]
fn embedded_skeleton_does_not_inflate() {
    let r = decode(&hex(
        "4d4f435a01017b15ae47e17a643f0000000000000040894422914824923f20103be6064da103a374\
         0000000000005e40111111111111813f30000100320a037db43ffdc959b79fb1a937f627",
    ));
    assert!(matches!(r, Err(Error::Malformed { .. })), "{r:?}");
}

/// A real stream (a short BVH clip) with payload bytes changed: found failing
/// inside the joint loop, on a context-coded block whose model is missing.
#[test]
fn payload_mutation_inside_joint_loop() {
    let r = decode(&hex(
        "4d4f435a01017b14ae47e17a843f00000000000000409a9999999999b93f20100000000000000000\
         d12551f701003e409f4abcf20f11a13f300001018311b803cd94dd6e823018868fe955f406685a0b\
         0576e60806f70389906dee6471b39b644c0cb2ec60e1de572a6899ce05dd124dd4cfc63c0fbc6fa9\
         3ff446fd91eb8fc1280c63e8278b25f8045a3818445e0c7b88da06b1a1811163d4843a7590e93006\
         34d7ef078177154106ef16d93229926c0ec7ebe97e33e5593191d3dd7a1a3713d02ec26110c32bfe\
         5c0835d084ba715364508821162b6b19fd0da7f02ee79c8b858ad82031d4898d0c4b42bb50156c7f\
         fe9a56dc1558255bc83157e44e68cd9b4f619414125a53152c45a457534b507f8877d944374a5e66\
         5bd9e9c7842789ff909ee49e5a7cee8c2f8b5676181ac8b40e8bce8d1ece6ffcaddc58033c70cfb9\
         599a4ef2add408c24c5c2c71c464b1eec96d04d12c7b4fa73cdf91a1896c52efa4ae7c45e0a58fd9\
         c76ab1c6abd5f710b61b434785e2b8cd93aaca9644b138c8eead255d2ded5da60a148385a8b53194\
         a0f55db6f7a0fa4cfc50affe37fd4ac59e827556698e6a582af6574c8eae584a4ea06362604c3ad6\
         1cf0a7d71d879e81f04147de0aeaf3c974e7a167565be6a03adb096cd568b46fbedc71ac96e03a8c\
         87610006f9e48d2fcfc47fe504e3e48d8b5f08d36f2ff0050080ff07ab0301046aaff567e1aa000c\
         a435b42e02340c4ce3ddc20f69b4af9e969447d183460fc7c1db85998cc5ff374f557d3eec5a80f9\
         de5dd7ea0301017f1e60e958320441cc42ca98adc56965fb27f9858cc86db7d5886fd7e2a92ee33d\
         7ce792fd4a9f211d2e1638240885cbd3d859d16cdc4dfbba231df217d0f2b8130ac7755ed56fcf0d\
         0c5a18c0a898106952410d152539827c95c19fb37d63b129a1bc38876e39321896f5342ff90325f4\
         3ec0b77243ced89689026113844a9ff56cb9745cfa0302f432ad1e0ce7c81c53c3a2491a8be9210a\
         78867a01965b5c8a3fc07d883e2ccc8625f55187d6a95d47f19ad17595e5f20527feef75183eeec6\
         aa29c3e56bcf7b8f920d34e369b9eec54293f0a7cd4462abb13df8c92aeea92b82386c409e3881a8\
         68c52d5ecdbc78ec5daa7c82b9a4189d90099315b4d55e9a6872e38226179e915c78c49bb840271c\
         25db6a9b1937da9452d28b1b9d26ff5f417e55950913268309137a223861c28c62462f0e4e306302\
         02795c8edc98f01c9ee0c20563c2e493c785331d5c3cc189f30417068ce0c489091ecf9909e127ac\
         95fccc222300e765c897764580610000009a55b741",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// The same stream with one payload byte changed: found decoding every block
/// and failing only on the payload left over at the end.
#[test]
fn payload_mutation_with_data_left_over() {
    let r = decode(&hex(
        "4d4f435a01017b14ae47e17a843f00000000000000409a9999999999b93f20100000000000000000\
         d12551f701003e409f4abcf20f11a13f300001018311b803cd94dd6e823018868fe955f406685a0b\
         0576e60806f70389906dee6471b39b644c0cb2ec60e1de572a6899ce05dd124dd4cfc63c0fbc6fa9\
         3ff446fd91eb8fc1280c63e8278b25f8045a3818445e0c7b88da06b1a1811163d4843a7590e93006\
         34d7ef078177154106ef16d93229926c0ec7ebe97e33e5593191d3dd7a1a3713d02ec26110c32bfe\
         5c0835d084ba715364508821162b6b19fd0da7f02ee79c8b858ad82031d4898d0c4b42bb50156c7f\
         fe9a56dc1558255bc83157e44e68cd9b4f619414125a53152c45a457534b507f8877d944374a5e66\
         5bd9e9c7842789ff909ee49e5a7cee8c2f8b5676181ac8b40e8bce8d1ece6ffcaddc58033c70cfb9\
         599a4ef2add408c24c5c2c71c464b1eec96d04d12c7b4fa73cdf91a1896c52efa4ae7c45e0a58fd9\
         c76ab1c6abd5f710b61b434785e2b8cd93aaca9644b138c8eead255d2ded5da60a148385a8b53194\
         a0f55db6f7a0fa4cfc50affe37fd4ac59e827556698e6a582af6574c8eae584a4ea06362604c3ad6\
         1cf0a7d71d879e81f04147de0aeaf3c974e7a167565be6a03adb096cd568b46fbedc71ac96e03a8c\
         87610006f9e48d2fcfc47fe504e3e48d8b5f08d36f2ff0050080ff07ab0301046aaff567e1aa000c\
         a439b42e02340c4ce3ddc20f69b4af9eb29447d183460fc7c1db85998cc5ff374f557d3eec5a80f9\
         de5dd7ea0301017f1e60e958320441cc42ca98adc56965fb27f9858cc86db7d5886fd7e2a92ee33d\
         7ce792fd4a9f211d2e1638240885cbd3d859d16cdc4dfbba231df217d0f2b8130ac7755ed56fcf0d\
         0c5ad4c0a898106952410d9525157cc139829fb37d63b129a1bc38876e39321896f5342ff90325f4\
         3ec0b77243ced89689026113844a9ff56cb9745cfa0302f432ad1e0ce7c81c53c3a249e91a8b210a\
         78867a01965b5c8a3fc07d883e2ccc8625f55187d6a95d47f19ad17595e5f20527feef75183eeec6\
         aa29c3e56bcf7b8f920d34e369b9eec54293f0a7cd4462abb13df8c92aeea92b82386c409e3881a8\
         68c52d5ecdbc78ec5daa7c82b9a4189d90099315b4d55e9a6872e38226179e915c78c49bb840271c\
         25db6a9b1937da9152d28b1b9d26ff5f417e55950913268309137a223861c28c62462f0e4e306302\
         02795c8edc98f01c9ee0c20563c2e493c785331d5c3cc189f30417068ce0c489091ecf9909e127ac\
         95fccc222300e765c89776458061000000678e8298",
    ));
    assert!(r.is_err(), "{r:?}");
}

/// The tiny fixture encoded, with its header's `t_u_ratio` replaced and the
/// CRC recomputed. The fuzzer found a subnormal ratio (`3.16e-322`) passing
/// the container's positivity check and reaching the residual stage as a
/// threshold it rejects; the other extremes must not panic either.
#[test]
fn extreme_header_thresholds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/asf-amc");
    let limits = Limits::default();
    let skel = asf::read(format!("{dir}/tiny.asf").as_ref(), &limits).expect("tiny.asf");
    let motion =
        amc::read(format!("{dir}/tiny.amc").as_ref(), &skel, 30.0, &limits).expect("tiny.amc");
    let enc = Encoder::new(None, Settings::default())
        .expect("settings")
        .encode(&skel, &motion)
        .expect("encode");
    // Layout: magic (4), version, flags, t_l f64 at 6, t_u_ratio f64 at 14.
    let patched = |offset: usize, value: f64| {
        let mut b = enc.bytes.clone();
        b[offset..offset + 8].copy_from_slice(&value.to_le_bytes());
        let n = b.len() - 4;
        let crc = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&crc.to_le_bytes());
        b
    };
    let subnormal = Decoder::new(None).decode(&patched(14, 3.16e-322), None);
    assert!(subnormal.is_err(), "{subnormal:?}");
    for offset in [6, 14] {
        for value in [5e-324, f64::MIN_POSITIVE, 1e-300, 1e300, f64::MAX] {
            // Ok or Err, but no panic.
            let _ = Decoder::new(None).decode(&patched(offset, value), None);
        }
    }
}
