//! Shared pieces of the fuzz targets: fixed skeletons and databases, the
//! byte-to-script mapping of the `entropy_mixed` target, the byte-to-motion
//! mapping of the `roundtrip` target, and checksum fix-ups that let mutated
//! containers and databases get past their integrity checks.
//!
//! Everything here is deterministic in the input bytes, so a crashing input
//! reproduces with the same bytes in an ordinary test.

use std::sync::OnceLock;

use mocap_codec::{Decoder, Encoder, ResidualMode, Segmentation, Settings, TrainingClip};
use mocap_entropy::{
    CategoricalModel, CoeffChannel, CtxChannel, MixedDecoder, MixedEncoder, MixedLayout, ModelId,
};
use mocap_io::rotation::distance;
use mocap_io::tracks::Tracks;
use mocap_io::{AngleUnit, Channel, Motion, Skeleton};
use mocap_primitives::{Database, TrainConfig};

/// The bundled five-bone ASF fixture (14 channels).
pub const TINY_ASF: &str = include_str!("../../fixtures/asf-amc/tiny.asf");

/// The tiny fixture skeleton, parsed once.
pub fn tiny_skeleton() -> &'static Skeleton {
    static S: OnceLock<Skeleton> = OnceLock::new();
    S.get_or_init(|| {
        mocap_io::asf::parse_str(TINY_ASF, &mocap_io::Limits::default())
            .expect("bundled tiny.asf parses")
    })
}

/// The codec's embedded default database, parsed once.
pub fn default_db() -> &'static Database {
    static D: OnceLock<Database> = OnceLock::new();
    D.get_or_init(|| mocap_codec::default_database().expect("embedded default database parses"))
}

/// A smooth synthetic motion for the tiny skeleton: every channel a sine of
/// its own frequency and phase, so segments are varied but predictable.
pub fn synthetic_motion(skel: &Skeleton, frames: usize, seed: u64) -> Motion {
    let mut m = Motion::new(skel.channel_count(), 30.0, AngleUnit::Degrees);
    let chans: Vec<Channel> = skel
        .joints
        .iter()
        .flat_map(|j| j.channels.iter().copied())
        .collect();
    let mut frame = vec![0.0; chans.len()];
    for f in 0..frames {
        for (c, (v, ch)) in frame.iter_mut().zip(&chans).enumerate() {
            let k = (c as u64).wrapping_add(seed) as f64;
            let t = f as f64 / 30.0;
            let amp = if ch.is_rotation() { 40.0 } else { 5.0 };
            *v = amp * (t * (0.7 + 0.13 * k) + 0.5 * k).sin();
        }
        m.push_frame(&frame)
            .expect("frame has the skeleton's channel count");
    }
    m
}

/// A small database trained for the tiny skeleton from synthetic motion, so
/// the roundtrip target reaches the primitive-prediction paths.
pub fn tiny_db() -> &'static Database {
    static D: OnceLock<Database> = OnceLock::new();
    D.get_or_init(|| {
        let skel = tiny_skeleton();
        let a = synthetic_motion(skel, 240, 0);
        let b = synthetic_motion(skel, 240, 7);
        let clips = [
            TrainingClip {
                name: "synthetic-a",
                skeleton: skel,
                motion: &a,
            },
            TrainingClip {
                name: "synthetic-b",
                skeleton: skel,
                motion: &b,
            },
        ];
        let config = TrainConfig {
            k_min: 2,
            k_max: 6,
            threads: 1,
            ..TrainConfig::default()
        };
        mocap_codec::train_database(&clips, &Settings::default(), &config)
            .expect("training on synthetic motion succeeds")
    })
}

/// Replaces the trailing CRC32 of a container with the CRC of the bytes
/// before it, or `None` when the input is too short or already consistent.
pub fn with_fixed_crc(bytes: &[u8]) -> Option<Vec<u8>> {
    if bytes.len() < 10 {
        return None;
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let computed = crc32(body).to_le_bytes();
    if computed == tail {
        return None;
    }
    let mut v = body.to_vec();
    v.extend_from_slice(&computed);
    Some(v)
}

/// CRC-32 (IEEE, reflected, as `crc32fast` computes it), bitwise: the
/// harness must not depend on the codec's own checksum code being right.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Rewrites the body-length and fingerprint fields of a database file to
/// match the bytes after its 20-byte header, or `None` when the input does not
/// start with the magic or already matches.
pub fn with_fixed_fingerprint(bytes: &[u8]) -> Option<Vec<u8>> {
    const HEADER: usize = mocap_primitives::format::HEADER_LEN;
    if bytes.len() < HEADER || bytes[..6] != mocap_primitives::MAGIC {
        return None;
    }
    let version = u16::from_le_bytes([bytes[6], bytes[7]]);
    let body = &bytes[HEADER..];
    let len = u32::try_from(body.len()).ok()?;
    let fp = mocap_primitives::format::fingerprint(version, body);
    let mut v = bytes.to_vec();
    v[8..16].copy_from_slice(&fp.to_le_bytes());
    v[16..20].copy_from_slice(&len.to_le_bytes());
    (v != bytes).then_some(v)
}

// ---------------------------------------------------------------------------
// entropy_mixed: a fixed layout driven by a script read from the input.

/// Alphabet sizes of the three categorical models of [`mixed_layout`].
pub const MIXED_ALPHABETS: [u32; 3] = [4, 16, 300];
/// Class counts and strides of the two context channels of [`mixed_layout`].
pub const MIXED_CTX: [(u8, u8); 2] = [(4, 1), (3, 3)];
/// Most operations a script holds.
pub const MAX_OPS: usize = 32;
/// Symbol limit of the decoder: far above anything a script can ask for, and
/// small enough that a hostile count cannot make a caller allocate much.
pub const MIXED_MAX_SYMBOLS: u64 = 1 << 20;

/// The fixed mixed-stream layout: one external model (alphabet 4), two data
/// models (16 and 300), two run/value channels and two context channels.
pub fn mixed_layout() -> MixedLayout {
    let mut l = MixedLayout::new();
    let ext = CategoricalModel::from_frequencies(&[5, 3, 1, 1]).expect("valid frequencies");
    l.add_external_model(ext);
    for &k in &MIXED_ALPHABETS[1..] {
        l.add_data_model(k).expect("alphabet within limits");
    }
    l.add_coeff_channel();
    l.add_coeff_channel();
    for (classes, stride) in MIXED_CTX {
        l.add_ctx_channel_strided(classes, stride)
            .expect("valid context channel");
    }
    l
}

/// One push/pull of a script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Op {
    /// A symbol under model `0..3`.
    Symbol(u16),
    /// A block of `len` values on run/value channel `0..2`.
    Coeffs(u16, usize),
    /// A block on context channel `0..2` with these classes.
    Ctx(u16, Vec<u8>),
}

/// Classes of a context block: a constant class, or subband-like ascending
/// classes over the block (constant per stride step).
fn ctx_classes(ch: usize, len: usize, sel: u8) -> Vec<u8> {
    let (classes, stride) = MIXED_CTX[ch];
    let stride = usize::from(stride);
    let steps = len.div_ceil(stride).max(1);
    (0..len)
        .map(|i| {
            if sel & 1 == 0 {
                (sel >> 1) % classes
            } else {
                ((i / stride) * usize::from(classes) / steps) as u8
            }
        })
        .collect()
}

/// Splits an input into the script (first byte: flags and op count, then two
/// bytes per op) and the rest.
pub fn parse_script(data: &[u8]) -> (u8, Vec<Op>, &[u8]) {
    let Some((&head, mut rest)) = data.split_first() else {
        return (0, Vec::new(), data);
    };
    let n = usize::from(head & 0x3f) % (MAX_OPS + 1);
    let mut ops = Vec::with_capacity(n);
    for _ in 0..n {
        let [a, b, tail @ ..] = rest else { break };
        rest = tail;
        let sel = a >> 2;
        ops.push(match a % 4 {
            0 => Op::Symbol(u16::from(sel % 3)),
            1 => Op::Coeffs(
                u16::from(sel & 1),
                usize::from(*b) * (usize::from(sel >> 1) % 4 + 1),
            ),
            _ => {
                let ch = usize::from(a % 4 - 2);
                Op::Ctx(ch as u16, ctx_classes(ch, usize::from(*b), sel))
            }
        });
    }
    (head, ops, rest)
}

/// Pulls every op of the script from `stream` in order, stopping at the first
/// error; returns the decoded values (symbols and coefficients, in order).
pub fn decode_script(ops: &[Op], stream: &[u8]) -> Result<Vec<i64>, mocap_entropy::Error> {
    let limits = mocap_entropy::Limits {
        max_symbols: MIXED_MAX_SYMBOLS,
        ..mocap_entropy::Limits::default()
    };
    let layout = mixed_layout();
    let mut dec = MixedDecoder::new(stream, &layout, &limits)?;
    let mut out = Vec::new();
    let mut block = Vec::new();
    for op in ops {
        block.clear();
        match op {
            Op::Symbol(m) => out.push(i64::from(dec.next(ModelId(*m))?)),
            Op::Coeffs(ch, n) => {
                dec.next_coeffs(CoeffChannel(*ch), *n, &mut block)?;
                if block.len() != *n {
                    panic!("next_coeffs gave {} values for a block of {n}", block.len());
                }
            }
            Op::Ctx(ch, classes) => {
                dec.next_coeffs_ctx(CtxChannel(*ch), classes, &mut block)?;
                if block.len() != classes.len() {
                    panic!(
                        "next_coeffs_ctx gave {} values for a block of {}",
                        block.len(),
                        classes.len()
                    );
                }
            }
        }
        out.extend(block.iter().map(|&v| i64::from(v)));
    }
    dec.finish()?;
    Ok(out)
}

/// Reads values for the script's ops from `data` (mostly small, an escape
/// byte gives a full `i32`), pushes them, and returns the stream and the
/// values in push order.
pub fn encode_script(ops: &[Op], data: &[u8]) -> Result<(Vec<u8>, Vec<i64>), mocap_entropy::Error> {
    let mut bytes = data.iter().copied();
    let mut next = || bytes.next().unwrap_or(0);
    let value = |next: &mut dyn FnMut() -> u8| -> i32 {
        match next() {
            0x7f => i32::from_le_bytes([next(), next(), next(), next()]),
            b if b & 0x80 != 0 => 0,
            b => i32::from(b as i8) - 0x3f,
        }
    };
    let mut enc = MixedEncoder::with_layout(mixed_layout());
    let mut pushed = Vec::new();
    for op in ops {
        match op {
            Op::Symbol(m) => {
                let k = MIXED_ALPHABETS[usize::from(*m)];
                let s = u32::from(u16::from_le_bytes([next(), next()])) % k;
                enc.push(ModelId(*m), s)?;
                pushed.push(i64::from(s));
            }
            Op::Coeffs(ch, n) => {
                let vals: Vec<i32> = (0..*n).map(|_| value(&mut next)).collect();
                enc.push_coeffs(CoeffChannel(*ch), &vals)?;
                pushed.extend(vals.iter().map(|&v| i64::from(v)));
            }
            Op::Ctx(ch, classes) => {
                let vals: Vec<i32> = (0..classes.len()).map(|_| value(&mut next)).collect();
                enc.push_coeffs_ctx(CtxChannel(*ch), &vals, classes)?;
                pushed.extend(vals.iter().map(|&v| i64::from(v)));
            }
        }
    }
    Ok((enc.finish()?, pushed))
}

// ---------------------------------------------------------------------------
// roundtrip: a motion for the tiny skeleton and settings from the input.

/// Longest motion the roundtrip target builds (keeps executions fast).
pub const MAX_ROUNDTRIP_FRAMES: usize = 96;
/// Slack on the guarantee for the float round trip through DOF angles.
pub const GUARANTEE_SLACK: f64 = 1e-9;

/// What the roundtrip target encodes.
#[derive(Debug, Clone)]
pub struct RoundtripCase {
    /// Encoder settings.
    pub settings: Settings,
    /// Whether to pass the tiny database to encoder and decoder.
    pub with_db: bool,
    /// The motion.
    pub motion: Motion,
}

/// Derives settings and a motion from bytes.
///
/// Byte 0 picks `t_L = 10^(-4 + 3 b / 255)`; byte 1 holds flags (bit 0
/// zero-crossing segmentation, bit 1 use the tiny database, bit 2 do not embed
/// the skeleton, bit 3 values are steps of a walk rather than raw values) and
/// an `S_M` choice (bits 4-7); the rest gives the frames, one byte per
/// channel value (bounded angles in degrees, translations in skeleton units).
pub fn roundtrip_case(data: &[u8]) -> RoundtripCase {
    const S_M: [usize; 16] = [2, 3, 4, 5, 6, 8, 11, 16, 17, 24, 31, 32, 33, 48, 64, 96];
    let skel = tiny_skeleton();
    let b0 = data.first().copied().unwrap_or(128);
    let b1 = data.get(1).copied().unwrap_or(0);
    let values = data.get(2..).unwrap_or(&[]);
    let t_l = 10f64.powf(-4.0 + 3.0 * f64::from(b0) / 255.0);
    let mut settings = Settings::with_t_l(t_l).with_s_m(S_M[usize::from(b1 >> 4)]);
    settings.segmentation = if b1 & 1 != 0 {
        Segmentation::ZeroCrossing
    } else {
        Segmentation::Fixed
    };
    settings.residual = ResidualMode::Bounded;
    settings.embed_skeleton = b1 & 4 == 0;
    let walk = b1 & 8 != 0;
    let chans: Vec<Channel> = skel
        .joints
        .iter()
        .flat_map(|j| j.channels.iter().copied())
        .collect();
    let frames = (values.len() / chans.len()).min(MAX_ROUNDTRIP_FRAMES);
    let mut motion = Motion::new(chans.len(), 30.0, AngleUnit::Degrees);
    let mut frame = vec![0.0f64; chans.len()];
    for f in 0..frames {
        let row = &values[f * chans.len()..(f + 1) * chans.len()];
        for ((v, &b), ch) in frame.iter_mut().zip(row).zip(&chans) {
            let x = f64::from(b as i8);
            *v = match (ch.is_rotation(), walk) {
                (true, false) => x * (180.0 / 128.0),
                (true, true) => (*v + x * 0.25 + 180.0).rem_euclid(360.0) - 180.0,
                (false, false) => x * 0.5,
                (false, true) => *v + x * 0.05,
            };
        }
        motion
            .push_frame(&frame)
            .expect("frame has the skeleton's channel count");
    }
    RoundtripCase {
        settings,
        with_db: b1 & 2 != 0,
        motion,
    }
}

/// Encodes and decodes a case and panics unless the codec's guarantee holds:
/// same frame count, decoder output equal to the encoder's reconstruction,
/// every joint rotation within `t_j + GUARANTEE_SLACK` and every translation
/// within `t_pos_cm + GUARANTEE_SLACK` after conversion to the joint's DOFs.
pub fn check_roundtrip(case: &RoundtripCase) {
    let skel = tiny_skeleton();
    let db = case.with_db.then(tiny_db);
    let st = &case.settings;
    let enc = Encoder::new(db, st.clone())
        .expect("derived settings are valid")
        .encode(skel, &case.motion)
        .unwrap_or_else(|e| panic!("encoding a valid motion failed: {e}"));
    let given = (!st.embed_skeleton).then_some(skel);
    let dec = Decoder::new(db)
        .decode(&enc.bytes, given)
        .unwrap_or_else(|e| panic!("decoding the encoder's own stream failed: {e}"));
    assert_eq!(
        dec.motion.frame_count(),
        case.motion.frame_count(),
        "frame count"
    );
    assert_eq!(dec.tracks, enc.decoded, "decoder disagrees with encoder");
    let a = Tracks::from_motion(skel, &case.motion).expect("original tracks");
    let b = Tracks::from_motion(skel, &dec.motion).expect("decoded tracks");
    let cm = st
        .cm_per_unit
        .or_else(|| skel.units.cm_per_unit())
        .unwrap_or(1.0);
    let defaults = Settings::default();
    for (j, joint) in skel.joints.iter().enumerate() {
        let t = st.threshold(defaults.body_map.group(j, &joint.name));
        assert_eq!(a.rotations[j].len(), b.rotations[j].len(), "{}", joint.name);
        for (f, (qa, qb)) in a.rotations[j].iter().zip(&b.rotations[j]).enumerate() {
            let d = distance(*qa, *qb);
            assert!(
                d <= t + GUARANTEE_SLACK,
                "joint `{}` frame {f}: distance {d:e} > t_j {t:e}",
                joint.name
            );
        }
        for (f, (pa, pb)) in a.translations[j].iter().zip(&b.translations[j]).enumerate() {
            let e = (*pa - *pb).length() * cm;
            assert!(
                e <= st.t_pos_cm + GUARANTEE_SLACK,
                "joint `{}` frame {f}: translation error {e:e} cm > {} cm",
                joint.name,
                st.t_pos_cm
            );
        }
    }
}
