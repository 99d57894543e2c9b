//! Shared pieces of the fuzz targets: fixed skeletons and databases, the
//! byte-to-script mapping of the `entropy_mixed` target, the byte-to-motion
//! mapping of the `roundtrip` target, the checks of the `packets` target,
//! and checksum fix-ups that let mutated containers, databases and stream
//! packets get past their integrity checks.
//!
//! Everything here is deterministic in the input bytes, so a crashing input
//! reproduces with the same bytes in an ordinary test.

use std::sync::OnceLock;

use mocap_codec::stream::{
    packet, packet::PacketCheck, Event, Frame, JointStatus, Packet, PacketKind, PacketReader,
    StreamConfig, StreamInfo, StreamModels,
};
use mocap_codec::{
    Decoder, Encoder, ResidualMode, Segmentation, Settings, StreamDecoder, StreamEncoder,
    TrainingClip,
};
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

/// Alphabet sizes of the four categorical models of [`mixed_layout`].
pub const MIXED_ALPHABETS: [u32; 4] = [4, 16, 300, 6];
/// Class counts and strides of the three context channels of [`mixed_layout`].
pub const MIXED_CTX: [(u8, u8); 3] = [(4, 1), (3, 3), (3, 3)];
/// Most operations a script holds.
pub const MAX_OPS: usize = 32;
/// Symbol limit of the decoder: far above anything a script can ask for, and
/// small enough that a hostile count cannot make a caller allocate much.
pub const MIXED_MAX_SYMBOLS: u64 = 1 << 20;

/// The fixed mixed-stream layout: one external model (alphabet 4), two data
/// models (16 and 300), a trained model the stream may replace (alphabet 6,
/// two symbols of probability zero), two run/value channels, two data
/// context channels and a trained one with reference states whose tables the
/// stream may replace.
pub fn mixed_layout() -> MixedLayout {
    let mut l = MixedLayout::new();
    let ext = CategoricalModel::from_frequencies(&[5, 3, 1, 1]).expect("valid frequencies");
    l.add_external_model(ext);
    for &k in &MIXED_ALPHABETS[1..3] {
        l.add_data_model(k).expect("alphabet within limits");
    }
    let trained =
        CategoricalModel::from_frequencies(&[9, 0, 4, 2, 0, 1]).expect("valid frequencies");
    l.add_trained_model(trained);
    l.add_coeff_channel();
    l.add_coeff_channel();
    for (classes, stride) in &MIXED_CTX[..2] {
        l.add_ctx_channel_strided(*classes, *stride)
            .expect("valid context channel");
    }
    l.add_trained_ctx_channel(trained_ctx().clone())
        .expect("valid context channel");
    l
}

/// Reference states of the third context channel.
pub const MIXED_REFS: u8 = 4;

/// The reference states both sides give a block of the third context
/// channel: derived from its classes, so a script need not carry them.
pub fn mixed_refs(classes: &[u8]) -> Vec<u8> {
    classes
        .iter()
        .enumerate()
        .map(|(i, &c)| ((i * 7 + usize::from(c)) % usize::from(MIXED_REFS)) as u8)
        .collect()
}

/// Trained tables of the third context channel (with reference states):
/// from a few fixed blocks.
fn trained_ctx() -> &'static mocap_entropy::CtxModelSet {
    static SET: OnceLock<mocap_entropy::CtxModelSet> = OnceLock::new();
    SET.get_or_init(|| {
        let (classes, stride) = MIXED_CTX[2];
        let mut t =
            mocap_entropy::CtxTrainer::with_refs(classes, stride, MIXED_REFS).expect("valid shape");
        for n in [6usize, 24, 48] {
            let values: Vec<i32> = (0..n).map(|i| [0, 0, 1, -1, 0, 3, 0, -7][i % 8]).collect();
            let cls: Vec<u8> = (0..n)
                .map(|i| ((i / 3) * 3 / n.div_ceil(3)) as u8)
                .collect();
            t.observe_refs(&values, &cls, &mixed_refs(&cls))
                .expect("valid block");
        }
        t.build().expect("trained tables")
    })
}

/// One push/pull of a script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Op {
    /// A symbol under model `0..4`.
    Symbol(u16),
    /// A block of `len` values on run/value channel `0..2`.
    Coeffs(u16, usize),
    /// A block on context channel `0..3` with these classes.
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
            0 => Op::Symbol(u16::from(sel % 4)),
            1 => Op::Coeffs(
                u16::from(sel & 1),
                usize::from(*b) * (usize::from(sel >> 1) % 4 + 1),
            ),
            _ => {
                // Channel 0 or 1 by the op, the trained channel 2 by the
                // selector's top bit on channel 1.
                let ch = usize::from(a % 4 - 2) + usize::from(a % 4 == 3 && sel & 0x20 != 0);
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
                let refs = if *ch == 2 {
                    mixed_refs(classes)
                } else {
                    Vec::new()
                };
                dec.next_coeffs_ctx_refs(CtxChannel(*ch), classes, &refs, &mut block)?;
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
                // Symbols of probability zero under the trained model too:
                // the stream then codes with its own table.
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
                let refs = if *ch == 2 {
                    mixed_refs(classes)
                } else {
                    Vec::new()
                };
                enc.push_coeffs_ctx_refs(CtxChannel(*ch), &vals, classes, &refs)?;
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
/// Byte 0 picks `t_L = 10^(-4 + 3 b / 255)` and, odd, parent compensation
/// 0.5; byte 1 holds flags (bit 0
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
    let mut settings = Settings::default()
        .with_t_l(t_l)
        .with_s_m(S_M[usize::from(b1 >> 4)]);
    settings.segments.rule = if b1 & 1 != 0 {
        Segmentation::ZeroCrossing
    } else {
        Segmentation::Fixed
    };
    settings.residual = ResidualMode::Bounded;
    // The lowest bit of the t_L byte: parent compensation.
    settings.search.compensation = if b0 & 1 != 0 { 0.5 } else { 0.0 };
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
        .thresholds
        .cm_per_unit
        .or_else(|| skel.units.cm_per_unit())
        .unwrap_or(1.0);
    let defaults = Settings::default();
    for (j, joint) in skel.joints.iter().enumerate() {
        let t = st.threshold(defaults.thresholds.body_map.group(j, &joint.name));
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
                e <= st.thresholds.t_pos_cm + GUARANTEE_SLACK,
                "joint `{}` frame {f}: translation error {e:e} cm > {} cm",
                joint.name,
                st.thresholds.t_pos_cm
            );
        }
    }
}

// ---------------------------------------------------------------------------
// packets: the stream decoder on arbitrary packet bytes, and the stream round
// trip under packet loss.

/// Bound on `StreamDecoder::state_bytes` at every point of a packet stream.
/// The codec's own test sees under 64 KiB for a 31-joint CMU clip; a
/// decoder is meant to hold a few periods, so this is generous.
pub const MAX_STREAM_STATE_BYTES: usize = 4 << 20;

/// Bytes of the packet drop mask in a round-trip input.
pub const DROP_MASK_BYTES: usize = 8;

/// The codec's default stream models, parsed once.
pub fn stream_models() -> &'static StreamModels {
    static M: OnceLock<StreamModels> = OnceLock::new();
    M.get_or_init(|| {
        mocap_codec::stream::default_stream_models().expect("embedded stream models parse")
    })
}

/// Reads an unsigned LEB128 varint at `*pos` (at most 10 bytes).
fn read_varint(bytes: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for i in 0..10 {
        let b = *bytes.get(*pos)?;
        *pos += 1;
        v |= u64::from(b & 0x7f).checked_shl(7 * i)?;
        if b & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

/// Makes the checksums of the packet at the start of `bytes` consistent:
/// the container CRC32 inside a header packet's body, then the packet's own
/// check (CRC-16 or CRC32, by its framing). Returns the packet's bytes
/// (without what follows it), or `None` when `bytes` does not start with a
/// packet frame (sync, kind, stream id unless flagged 0, sequence number, a
/// complete length-prefixed body) or is already consistent.
pub fn with_fixed_packet_crc(bytes: &[u8]) -> Option<Vec<u8>> {
    if !packet::starts_like_packet(bytes) {
        return None;
    }
    // The compact framing (kind-byte bit 0x20) has one sync byte and a CRC-16.
    let compact = bytes[1] != packet::SYNC[1];
    let kind_at = if compact { 1 } else { 2 };
    let kind = *bytes.get(kind_at)?;
    let mut pos = kind_at + 1;
    if kind & 0x10 == 0 {
        read_varint(bytes, &mut pos)?;
    }
    read_varint(bytes, &mut pos)?;
    let len = usize::try_from(read_varint(bytes, &mut pos)?).ok()?;
    let end = pos.checked_add(len).filter(|&e| e <= bytes.len())?;
    let mut v = bytes[..end].to_vec();
    if kind & 0x0F == 0 {
        // Header body: length-prefixed container, then its own fields.
        let mut p = pos;
        if let Some(n) = read_varint(&v, &mut p).and_then(|n| usize::try_from(n).ok()) {
            if let Some(c_end) = p.checked_add(n).filter(|&e| e <= end) {
                if let Some(fixed) = with_fixed_crc(&v[p..c_end]) {
                    v[p..c_end].copy_from_slice(&fixed);
                }
            }
        }
    }
    if compact {
        v.extend_from_slice(&packet::crc16(&v).to_le_bytes());
    } else {
        v.extend_from_slice(&crc32(&v).to_le_bytes());
    }
    (bytes.get(..v.len()) != Some(&v[..])).then_some(v)
}

/// FNV-1a over 64-bit words: a digest of frames, so the decode mode need
/// not hold every frame to compare two decodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Digest(pub u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn floats(&mut self, v: impl IntoIterator<Item = f64>) {
        for x in v {
            self.word(x.to_bits());
        }
    }

    /// Adds one frame: index, statuses, and the values of the joints that
    /// have them (rotation channels, translation channels).
    fn frame(
        &mut self,
        skel: &Skeleton,
        index: usize,
        status: &[JointStatus],
        rot: impl Fn(usize) -> [f64; 4],
        trans: impl Fn(usize) -> [f64; 3],
    ) {
        self.word(index as u64);
        for s in status {
            self.word(match s {
                JointStatus::Decoded => 1,
                JointStatus::Concealed => 2,
                JointStatus::Drifted => 3,
                JointStatus::Recovered => 4,
            });
        }
        for (j, joint) in skel.joints.iter().enumerate() {
            if joint.rotation_dofs() > 0 {
                self.floats(rot(j));
            }
            if joint.has_translation() {
                self.floats(trans(j));
            }
        }
    }
}

/// Frames pulled from a stream decoder, with the checks that hold for any
/// input: one value and status per skeleton joint (identity rotation and
/// zero translation where the joint has no such channel), indices
/// consecutive except across an outage the decoder reported, state within
/// [`MAX_STREAM_STATE_BYTES`] after every push and pull.
#[derive(Debug, Default)]
pub struct Pulled {
    /// The frames, when kept (see [`Pulled::keeping`]).
    pub frames: Vec<Frame>,
    /// Whether frames are kept.
    pub keep: bool,
    /// Frames pulled.
    pub count: usize,
    /// Index of the first frame pulled.
    pub first: Option<usize>,
    /// Index of the last frame pulled.
    pub last: Option<usize>,
    /// Whether every index followed the previous one.
    pub consecutive: bool,
    /// Digest of the frames in pull order.
    pub digest: Digest,
    /// Frame ranges of `Lost` events that cover every joint (the decoder's
    /// report of an outage after which frame indices may jump).
    pub outages: Vec<std::ops::Range<usize>>,
}

impl Pulled {
    /// An empty record that keeps the frames.
    pub fn keeping() -> Self {
        Pulled {
            keep: true,
            consecutive: true,
            ..Pulled::default()
        }
    }

    /// An empty record that keeps only counts and the digest.
    pub fn counting() -> Self {
        Pulled {
            consecutive: true,
            ..Pulled::default()
        }
    }

    /// Checks the decoder's state size, then drains its events and frames.
    pub fn pull(&mut self, dec: &mut StreamDecoder<'_>) {
        check_state(dec);
        let joints = dec.skeleton().map(|s| s.joints.len());
        while let Some(e) = dec.next_event() {
            if let Event::Lost { frames, joints: j } = e {
                if j.start == 0 && Some(j.end) == joints && self.outages.len() < 1024 {
                    self.outages.push(frames);
                }
            }
        }
        while let Some(f) = dec.next_frame() {
            let skel = dec
                .skeleton()
                .unwrap_or_else(|| panic!("frame {} before any header", f.index));
            let n = skel.joints.len();
            assert_eq!(f.rotations.len(), n, "frame {}: rotations", f.index);
            assert_eq!(f.translations.len(), n, "frame {}: translations", f.index);
            assert_eq!(f.status.len(), n, "frame {}: statuses", f.index);
            for (j, joint) in skel.joints.iter().enumerate() {
                if joint.rotation_dofs() == 0 {
                    let q = f.rotations[j].to_array();
                    assert_eq!(q, [0.0, 0.0, 0.0, 1.0], "frame {} joint {j}", f.index);
                }
                if !joint.has_translation() {
                    let t = f.translations[j].to_array();
                    assert_eq!(t, [0.0; 3], "frame {} joint {j}", f.index);
                }
            }
            if let Some(prev) = self.last {
                let expected = prev + 1;
                let jump = f.index > expected && self.outages.contains(&(expected..f.index));
                assert!(
                    f.index == expected || jump,
                    "frame index {} follows {prev} with no outage reported",
                    f.index
                );
                self.consecutive &= !jump;
            }
            self.first.get_or_insert(f.index);
            self.last = Some(f.index);
            self.count += 1;
            self.digest.frame(
                skel,
                f.index,
                &f.status,
                |j| f.rotations[j].to_array(),
                |j| f.translations[j].to_array(),
            );
            if self.keep {
                self.frames.push(f);
            }
            check_state(dec);
        }
    }
}

fn check_state(dec: &StreamDecoder<'_>) {
    let n = dec.state_bytes();
    assert!(
        n <= MAX_STREAM_STATE_BYTES,
        "stream decoder holds {n} bytes of state"
    );
}

/// The packets of `bytes` as the decode mode pushes them, minus the damaged
/// spans: every packet [`PacketReader`] finds, and after each damaged span
/// its checksum-fixed packet when that parses. Decoding the result gives the
/// same frames as the decode mode.
pub fn fixed_packet_stream(bytes: &[u8]) -> Vec<u8> {
    let max = mocap_codec::Limits::default().max_packet_bytes;
    let mut out = Vec::new();
    for item in PacketReader::new(bytes, max) {
        match item {
            Ok(p) => out.extend_from_slice(p),
            Err((at, _)) => {
                if let Some(fixed) = with_fixed_packet_crc(&bytes[at..]) {
                    if packet::parse(&fixed, max).is_ok_and(|r| r.len == fixed.len()) {
                        out.extend_from_slice(&fixed);
                    }
                }
            }
        }
    }
    out
}

/// Decode mode of the `packets` target: splits `bytes` with
/// [`PacketReader`], pushes every packet into a [`StreamDecoder`] with the
/// default database (a damaged span as it is, then, when it has a packet
/// frame, again with its checksums fixed), pulls frames after every push and
/// after `finish`, and panics unless the [`Pulled`] checks hold, a packet
/// after `finish` is refused, and `decode_all` over the packets that passed
/// the packet-level parse gives the same frames (it may fail only without a
/// header or after an outage jump).
pub fn check_packet_stream(bytes: &[u8]) -> Pulled {
    let max = mocap_codec::Limits::default().max_packet_bytes;
    let mut dec = StreamDecoder::with_models(Some(default_db()), stream_models().clone());
    let mut out = Pulled::counting();
    // Packets that parse on their own, in push order: decode_all's input.
    let mut parsed = Vec::new();
    let mut push = |dec: &mut StreamDecoder<'_>, out: &mut Pulled, p: &[u8]| {
        let _ = dec.push_packet(p);
        if packet::parse(p, max).is_ok_and(|r| r.len == p.len()) {
            parsed.extend_from_slice(p);
        }
        out.pull(dec);
    };
    let mut reader = PacketReader::new(bytes, max);
    while let Some(item) = reader.next() {
        match item {
            Ok(p) => push(&mut dec, &mut out, p),
            Err((at, _)) => {
                let end = reader.position().clamp(at, bytes.len());
                push(&mut dec, &mut out, &bytes[at..end]);
                if let Some(fixed) = with_fixed_packet_crc(&bytes[at..]) {
                    push(&mut dec, &mut out, &fixed);
                }
            }
        }
    }
    let _ = dec.finish();
    out.pull(&mut dec);
    let again = packet::write(PacketKind::End, 0, 0, &[0], PacketCheck::Crc16);
    assert!(
        dec.push_packet(&again).is_err(),
        "packet accepted after finish"
    );
    let had_header = dec.header().is_some();
    let all =
        StreamDecoder::with_models(Some(default_db()), stream_models().clone()).decode_all(&parsed);
    match all {
        // decode_all also fills what the incremental decoder skips after an
        // outage beyond its gap limit (held frames), so it may hold more.
        Ok(d) if d.status.len() != out.count => {
            assert!(had_header, "decode_all decoded a stream without header");
            assert!(
                d.status.len() > out.count,
                "decode_all has fewer frames than the incremental decoder"
            );
            let frames = d.tracks.frames;
            assert!(frames == d.status.len() && d.motion.frame_count() == frames);
        }
        Ok(d) => {
            assert!(had_header, "decode_all decoded a stream without header");
            assert_eq!(d.status.len(), out.count, "decode_all frame count");
            assert_eq!(d.tracks.frames, out.count, "decode_all track frames");
            assert_eq!(d.motion.frame_count(), out.count, "decode_all motion");
            assert_eq!(
                d.first_frame,
                out.first.unwrap_or(0),
                "decode_all first frame"
            );
            let mut digest = Digest::default();
            for (k, status) in d.status.iter().enumerate() {
                digest.frame(
                    &d.skeleton,
                    d.first_frame + k,
                    status,
                    |j| d.tracks.rotations[j][k].to_array(),
                    |j| d.tracks.translations[j][k].to_array(),
                );
            }
            assert_eq!(digest, out.digest, "decode_all gives other frames");
        }
        Err(e) => assert!(
            !had_header || !out.consecutive,
            "decode_all failed on a stream that decodes incrementally: {e}"
        ),
    }
    out
}

/// What the round-trip mode of the `packets` target encodes and drops.
#[derive(Debug, Clone)]
pub struct StreamCase {
    /// Settings, database choice and motion (fixed-run segmentation,
    /// `intra_period` 1).
    pub case: RoundtripCase,
    /// Packet layout.
    pub config: StreamConfig,
    /// Packet `i` is dropped when bit `i % 64` of this mask is set.
    pub drop: u64,
    /// Whether header and end packets may be dropped too (otherwise only
    /// segment packets are).
    pub drop_any: bool,
    /// Whether every kept packet is pushed twice.
    pub duplicate: bool,
}

/// Derives a stream round-trip case from bytes: byte 0 holds joints per
/// packet (bits 0-2), a header interval choice (bits 3-5), "drop any packet"
/// (bit 6) and "push twice" (bit 7); the next [`DROP_MASK_BYTES`] bytes are
/// the drop mask (little-endian; its top bit also turns on redundant copies
/// at 5 `t_L`); the rest is a [`roundtrip_case`], whose
/// segmentation is forced to fixed runs (its `S_M` choice stays).
pub fn stream_case(data: &[u8]) -> StreamCase {
    const HEADER_INTERVAL: [usize; 8] = [0, 1, 2, 3, 4, 8, 16, 32];
    let b0 = data.first().copied().unwrap_or(0);
    let mut mask = [0u8; DROP_MASK_BYTES];
    for (m, b) in mask.iter_mut().zip(data.iter().skip(1)) {
        *m = *b;
    }
    let mut case = roundtrip_case(data.get(1 + DROP_MASK_BYTES..).unwrap_or(&[]));
    case.settings.segments.rule = Segmentation::Fixed;
    // Streams take no parent compensation.
    case.settings.search.compensation = 0.0;
    // Streams are never filtered: the batch reference must not be either.
    case.settings = case.settings.with_intra_period(1).with_smoothing(false);
    StreamCase {
        case,
        config: StreamConfig {
            stream_id: 0,
            joints_per_packet: usize::from(b0 & 7),
            header_interval: HEADER_INTERVAL[usize::from((b0 >> 3) & 7)],
            // Every other header embeds the skeleton: both forms occur.
            skeleton_interval: 2,
            // The drop mask's last bit also sends redundant copies.
            redundancy: if mask[DROP_MASK_BYTES - 1] & 0x80 != 0 {
                5
            } else {
                0
            },
            // Both framings occur, with and without each other option.
            packet_check: if (b0 ^ mask[0]) & 0x40 != 0 {
                PacketCheck::Crc32
            } else {
                PacketCheck::Crc16
            },
        },
        drop: u64::from_le_bytes(mask),
        drop_any: b0 & 0x40 != 0,
        duplicate: b0 & 0x80 != 0,
    }
}

/// Stream-encodes a case, drops packets by its mask, decodes what is left
/// and panics unless: encoding succeeds and yields header first, end last,
/// consecutive sequence numbers; every kept packet is accepted; the
/// [`Pulled`] checks hold; a joint is `Decoded` exactly on the frames whose
/// segment packet was kept, and then equals the batch `Decoder` output of
/// the same settings bit for bit; concealed values are finite; with the
/// first header and the end packet kept, every frame of the motion comes
/// out, from index 0; with the end packet kept, the last frame is the
/// motion's last.
pub fn check_stream_roundtrip(sc: &StreamCase) -> Pulled {
    let skel = tiny_skeleton();
    let case = &sc.case;
    let db = case.with_db.then(tiny_db);
    let st = &case.settings;
    let motion = &case.motion;
    let given = (!st.embed_skeleton).then_some(skel);
    let enc = Encoder::new(db, st.clone())
        .expect("derived settings are valid")
        .encode(skel, motion)
        .unwrap_or_else(|e| panic!("batch encoding a valid motion failed: {e}"));
    let reference = Decoder::new(db)
        .decode(&enc.bytes, given)
        .unwrap_or_else(|e| panic!("batch decoding the encoder's own stream failed: {e}"))
        .tracks;
    assert_eq!(
        reference, enc.decoded,
        "batch decoder disagrees with encoder"
    );

    let packets: Vec<Packet> = StreamEncoder::with_options(
        db,
        st.clone(),
        skel,
        StreamInfo::of(motion),
        sc.config,
        stream_models(),
    )
    .expect("stream encoder accepts the settings")
    .encode_motion(motion)
    .unwrap_or_else(|e| panic!("stream encoding a valid motion failed: {e}"));
    assert_eq!(packets.first().map(|p| p.kind), Some(PacketKind::Header));
    assert_eq!(packets.last().map(|p| p.kind), Some(PacketKind::End));
    for (i, p) in packets.iter().enumerate() {
        assert_eq!(p.seq, i as u64, "sequence numbers");
        assert!(p.frames.end <= motion.frame_count(), "packet past the end");
    }
    let all: Vec<u8> = packets
        .iter()
        .flat_map(|p| p.bytes.iter().copied())
        .collect();
    let split: Vec<&[u8]> = PacketReader::new(&all, usize::MAX)
        .map(|r| r.unwrap_or_else(|(at, e)| panic!("own packet at {at} unreadable: {e}")))
        .collect();
    assert_eq!(split.len(), packets.len(), "packet reader split");

    let dropped = |i: usize, p: &Packet| {
        (sc.drop_any || p.kind == PacketKind::Segment) && sc.drop >> (i % 64) & 1 != 0
    };
    let kept: Vec<&Packet> = packets
        .iter()
        .enumerate()
        .filter(|(i, p)| !dropped(*i, p))
        .map(|(_, p)| p)
        .collect();
    let mut dec = StreamDecoder::with_models(db, stream_models().clone());
    if let Some(s) = given {
        dec = dec.with_skeleton(s.clone());
    }
    // Headers a decoder without the skeleton can start at: those that embed
    // it (the others carry its fingerprint).
    let header_ordinal = |seq: u64| {
        packets
            .iter()
            .filter(|p| p.kind == PacketKind::Header && p.seq < seq)
            .count()
    };
    let usable = |p: &Packet| {
        let every = sc.config.skeleton_interval;
        let k = header_ordinal(p.seq);
        p.kind == PacketKind::Header && (given.is_some() || k == 0 || (every > 0 && k % every == 0))
    };
    let mut joined_yet = false;
    let mut out = Pulled::keeping();
    for p in &kept {
        for _ in 0..1 + usize::from(sc.duplicate) {
            match dec.push_packet(&p.bytes) {
                Ok(_) => joined_yet |= p.kind == PacketKind::Header,
                Err(mocap_codec::Error::SkeletonRequired(_)) if !joined_yet && !usable(p) => {}
                Err(e) => panic!("packet {} ({:?}) refused: {e}", p.seq, p.kind),
            }
            out.pull(&mut dec);
        }
    }
    dec.finish()
        .unwrap_or_else(|e| panic!("finish failed: {e}"));
    out.pull(&mut dec);

    assert!(out.consecutive, "frame indices jump in a short stream");
    let frames = motion.frame_count();
    let kept_seq = |seq: u64| kept.iter().any(|p| p.seq == seq);
    let end_kept = kept_seq(packets.len() as u64 - 1);
    if kept_seq(0) && end_kept {
        assert_eq!(out.frames.len(), frames, "frame count");
        assert_eq!(out.frames.first().map_or(0, |f| f.index), 0, "first frame");
    }
    if !kept.iter().any(|p| usable(p)) {
        assert!(out.frames.is_empty(), "frames without a header");
    }
    if let Some(last) = out.frames.last() {
        assert!(last.index < frames, "frame {} past the end", last.index);
        if end_kept {
            assert_eq!(last.index + 1, frames, "last frame");
        }
    }
    // Which (frame, joint) a kept segment packet carried (segments before
    // the first kept header cannot be decoded).
    let joined = kept.iter().find(|p| usable(p)).map_or(u64::MAX, |p| p.seq);
    let carried = |f: usize, j: usize| {
        kept.iter().any(|p| {
            p.kind == PacketKind::Segment
                && p.seq > joined
                && p.frames.contains(&f)
                && p.joints.contains(&j)
        })
    };
    for fr in &out.frames {
        let i = fr.index;
        for (j, joint) in skel.joints.iter().enumerate() {
            let status = fr.status[j];
            if joint.channels.is_empty() {
                assert_eq!(
                    status,
                    JointStatus::Decoded,
                    "channel-less joint `{}`",
                    joint.name
                );
                continue;
            }
            // A kept packet's frames are decoded, except its first
            // `seam_blend` ones where its blended seam follows frames that
            // were not (concealed with the gap); a lost packet's are
            // concealed, or recovered from its redundant copy.
            let s_m = case.settings.segments.s_m;
            let head = i % s_m < case.settings.seam_blend && i >= s_m;
            let ok = if carried(i, j) {
                status == JointStatus::Decoded || (head && status == JointStatus::Concealed)
            } else {
                matches!(status, JointStatus::Concealed | JointStatus::Recovered)
            };
            assert!(ok, "joint `{}` frame {i}: {status:?}", joint.name);
            let (q, t) = (fr.rotations[j], fr.translations[j]);
            if status == JointStatus::Decoded {
                if joint.rotation_dofs() > 0 {
                    assert_eq!(
                        Some(&q),
                        reference.rotations[j].get(i),
                        "joint {j} frame {i}"
                    );
                }
                if joint.has_translation() {
                    let r = reference.translations[j].get(i);
                    assert_eq!(Some(&t), r, "joint {j} frame {i} translation");
                }
            } else {
                assert!(
                    q.is_finite() && t.is_finite(),
                    "joint {j} frame {i} concealed"
                );
                assert!(
                    (q.length() - 1.0).abs() < 1e-9,
                    "joint {j} frame {i} not unit"
                );
            }
        }
    }
    out
}
