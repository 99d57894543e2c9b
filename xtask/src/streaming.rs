//! The streaming figures of a clip: packet sizes with and without intra
//! segments, against batch coding of the same settings, and concealment under
//! a fixed loss pattern.

use anyhow::Result;
use mocap_codec::stream::{
    JointStatus, Packet, PacketKind, StreamConfig, StreamDecoder, StreamEncoder, StreamInfo,
};
use mocap_codec::Settings;
use mocap_io::rotation::distance;
use mocap_io::smoothness::{self, Smoothness};
use mocap_io::tracks::Tracks;
use mocap_primitives::Database;

use crate::measure::{tracks_points_cm, Loaded};

/// Loss rate and seed of the concealment figures.
pub const LOSS: f64 = 0.05;
/// Seed of the loss pattern.
pub const LOSS_SEED: u64 = 0x5eed;
/// Joints per packet of the concealment figures.
pub const LOSS_JOINTS_PER_PACKET: usize = 8;

/// Sizes of one streamed encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamSizes {
    /// `Settings::intra_period`.
    pub intra_period: usize,
    /// Packets of every kind.
    pub packets: usize,
    /// Entropy-coded segment payloads.
    pub payload: usize,
    /// Packet framing of segment packets (everything but the payloads).
    pub framing: usize,
    /// Header and end packets.
    pub headers: usize,
    /// The first header packet (the one that embeds the skeleton).
    pub first_header: usize,
    /// Batch payload of the same settings.
    pub batch_payload: usize,
    /// The whole batch file of the same settings (container header and
    /// skeleton included).
    pub batch_total: usize,
    /// Smoothness of the decoded stream (equal to the batch decoding of the
    /// same settings without the in-loop filter) against the original,
    /// seams every `S_M` frames.
    pub smooth: Smoothness,
}

impl StreamSizes {
    /// Every byte of the stream.
    pub fn total(&self) -> usize {
        self.payload + self.framing + self.headers
    }
}

/// Concealment under random packet loss.
#[derive(Debug, Clone, PartialEq)]
pub struct LossFigures {
    /// Segment packets sent and dropped.
    pub sent: usize,
    /// Dropped.
    pub dropped: usize,
    /// Share of joint-frames concealed.
    pub concealed_share: f64,
    /// Largest and mean quaternion distance to the original on concealed
    /// joint-frames.
    pub max_error: f64,
    /// Mean of the same.
    pub mean_error: f64,
    /// Whether every joint-frame marked decoded equals the batch decoding.
    pub decoded_exact: bool,
    /// Smoothness of the decoding with concealment against the original
    /// (`None` when the decoding does not cover every frame).
    pub smooth: Option<Smoothness>,
}

/// Streaming figures of a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamRow {
    /// `t_L`.
    pub t_l: f64,
    /// With `intra_period` 1 and 0.
    pub sizes: Vec<StreamSizes>,
    /// Loss figures at `intra_period` 1.
    pub loss: LossFigures,
}

fn packets(
    clip: &Loaded,
    db: &Database,
    s: &Settings,
    config: StreamConfig,
) -> Result<Vec<Packet>> {
    let models = mocap_codec::stream::default_stream_models()?;
    Ok(StreamEncoder::with_options(
        Some(db),
        s.clone(),
        &clip.skeleton,
        StreamInfo::of(&clip.motion),
        config,
        &models,
    )?
    .encode_motion(&clip.motion)?)
}

/// Smoothness of decoded tracks against the clip, seams every `s_m` frames.
fn smooth(clip: &Loaded, tracks: &Tracks, s_m: usize) -> Result<Smoothness> {
    let pts = tracks_points_cm(clip, tracks)?;
    Ok(smoothness::measure(&clip.points_cm, &pts, s_m)?)
}

/// Measures a clip at `t_l`, against batch files of the stream's settings
/// (`S_M` 32 and the same intra period).
pub fn measure(clip: &Loaded, db: &Database, t_l: f64) -> Result<StreamRow> {
    let mut sizes = Vec::new();
    let mut batch_tracks = None;
    for intra in [1, 0] {
        let s = Settings::stream().with_t_l(t_l).with_intra_period(intra);
        let p = packets(clip, db, &s, StreamConfig::default())?;
        let mut row = StreamSizes {
            intra_period: intra,
            packets: p.len(),
            payload: 0,
            framing: 0,
            headers: 0,
            first_header: 0,
            batch_payload: 0,
            batch_total: 0,
            smooth: Smoothness::default(),
        };
        for q in &p {
            if q.kind == PacketKind::Segment {
                let raw = mocap_codec::stream::packet::parse(&q.bytes, usize::MAX)?;
                let groups = mocap_codec::stream::joint_groups(&clip.skeleton, 0);
                let body = mocap_codec::stream::packet::segment_body(
                    &raw,
                    s.segments.s_m,
                    &groups,
                    usize::MAX,
                    usize::MAX,
                )?;
                row.payload += body.payload.len();
                row.framing += q.bytes.len() - body.payload.len();
            } else {
                if q.kind == PacketKind::Header && row.first_header == 0 {
                    row.first_header = q.bytes.len();
                }
                row.headers += q.bytes.len();
            }
        }
        // Stream decoding equals the batch decoding of the same settings
        // without the in-loop filter (streams are not filtered) bit for bit,
        // so those tracks stand for the stream's; the sizes are of the batch
        // file of the same settings.
        let plain = mocap_codec::Encoder::new(Some(db), s.clone().with_smoothing(false))?
            .encode(&clip.skeleton, &clip.motion)?;
        row.smooth = smooth(clip, &plain.decoded, s.segments.s_m)?;
        let enc =
            mocap_codec::Encoder::new(Some(db), s.clone())?.encode(&clip.skeleton, &clip.motion)?;
        row.batch_total = enc.bytes.len();
        row.batch_payload = enc.report.payload_bytes;
        if intra == 1 {
            batch_tracks = Some(plain.decoded);
        }
        sizes.push(row);
    }
    let reference = batch_tracks.ok_or_else(|| anyhow::anyhow!("no batch reference"))?;
    let s = Settings::stream().with_t_l(t_l);
    let config = StreamConfig {
        joints_per_packet: LOSS_JOINTS_PER_PACKET,
        ..StreamConfig::default()
    };
    let p = packets(clip, db, &s, config)?;
    let mut rng = LOSS_SEED;
    let mut unit = || {
        // splitmix64
        rng = rng.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut kept = Vec::new();
    let (mut sent, mut dropped) = (0, 0);
    for q in &p {
        if q.kind == PacketKind::Segment {
            sent += 1;
            if unit() < LOSS {
                dropped += 1;
                continue;
            }
        }
        kept.extend_from_slice(&q.bytes);
    }
    let d = StreamDecoder::new(Some(db))?.decode_all(&kept)?;
    let (mut affected, mut total, mut worst, mut sum, mut exact) = (0, 0, 0.0f64, 0.0, true);
    for (j, track) in d.tracks.rotations.iter().enumerate() {
        for (f, q) in track.iter().enumerate() {
            total += 1;
            if d.status.get(f).and_then(|s| s.get(j)) == Some(&JointStatus::Decoded) {
                exact &= reference.rotations[j].get(f) == Some(q);
            } else {
                affected += 1;
                let e = distance(*q, clip.tracks.rotations[j][f]);
                worst = worst.max(e);
                sum += e;
            }
        }
    }
    exact &= d.tracks.frames == clip.motion.frame_count();
    let loss_smooth = if d.tracks.frames == clip.frames() {
        Some(smooth(clip, &d.tracks, s.segments.s_m)?)
    } else {
        None
    };
    Ok(StreamRow {
        t_l,
        sizes,
        loss: LossFigures {
            sent,
            dropped,
            concealed_share: affected as f64 / total.max(1) as f64,
            max_error: worst,
            mean_error: sum / affected.max(1) as f64,
            decoded_exact: exact,
            smooth: loss_smooth,
        },
    })
}
