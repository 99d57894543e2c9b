//! Real-time streaming: a bounded-delay encoder that turns frames into
//! self-contained packets as they arrive, and a decoder that survives lost
//! and damaged packets.
//!
//! The stream uses fixed runs of `S_M` frames (no look-ahead). Each run is a
//! *period*; when a period closes, the encoder codes every joint's segment
//! exactly as the batch [`Encoder`](crate::Encoder) does (same predictors,
//! same quantizer search, same reconstruction, so a stream decodes to
//! bit-identical values) and emits one packet per joint group. A frame
//! therefore leaves at most `S_M - 1` frames after it arrives (0.26 s at
//! 120 fps for `S_M = 32`).
//!
//! Packets carry no coder state from one to the next: each is a bare ANS
//! stream coded with static models trained offline ([`StreamModels`]),
//! framed with stream id, sequence number, period (and joint group) and a
//! CRC-16 ([`packet`]; a CRC32 on request). With [`Settings::intra_period`](crate::Settings::intra_period)
//! `= 1` no segment is predicted from an earlier packet either, so a lost
//! packet costs the frames and joints it carries and, where the next
//! packet's seam is blended from it
//! ([`Settings::intra_blend`](crate::Settings::intra_blend)), that packet's
//! first `seam_blend` frames of those joints, concealed with the gap; with
//! larger periods a loss drifts into later packets until the next intra
//! segment.
//! The header packet (settings, skeleton or its fingerprint, database and
//! models fingerprints) is repeated so a receiver may join late.
//!
//! The push that closes a period codes all its joints (milliseconds); a
//! caller that must not stall wraps the encoder in a [`PipelinedEncoder`],
//! which codes on a thread of its own with the same bytes.
//!
//! ```
//! use mocap_codec::stream::{StreamDecoder, StreamEncoder, StreamInfo};
//! use mocap_codec::Settings;
//! use mocap_io::{amc, asf, Limits};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/asf-amc");
//! let skel = asf::read(format!("{dir}/tiny.asf").as_ref(), &Limits::default())?;
//! let motion = amc::read(format!("{dir}/tiny.amc").as_ref(), &skel, 30.0, &Limits::default())?;
//!
//! let settings = Settings::stream().with_t_l(0.01);
//! let mut enc = StreamEncoder::new(None, settings, &skel, StreamInfo::of(&motion))?;
//! let mut dec = StreamDecoder::new(None)?;
//! let mut frames = 0;
//! for f in 0..motion.frame_count() {
//!     for packet in enc.push_frame(motion.frame(f).unwrap_or(&[]))? {
//!         dec.push_packet(&packet.bytes)?; // or send it anywhere
//!     }
//!     while let Some(frame) = dec.next_frame() {
//!         assert!(frame.is_exact());
//!         frames += 1;
//!     }
//! }
//! for packet in enc.finish()? {
//!     dec.push_packet(&packet.bytes)?;
//! }
//! dec.finish()?;
//! while dec.next_frame().is_some() {
//!     frames += 1;
//! }
//! assert_eq!(frames, motion.frame_count());
//! # Ok(())
//! # }
//! ```

pub mod decoder;
pub mod encoder;
pub mod jitter;
mod loss;
pub mod models;
pub mod packet;
pub mod pipeline;
mod segment;

pub use decoder::{Accepted, Event, Frame, JointStatus, StreamDecoded, StreamDecoder};
pub use encoder::{joint_groups, StreamConfig, StreamEncoder, StreamInfo};
pub use jitter::{JitterBuffer, JitterConfig, JitterStats, Pushed, Released};
pub use models::{
    default_payload_models, default_stream_models, legacy_stream_models, payload_models,
    train_payload_models, train_stream_models, StreamModels,
};
pub use packet::{Packet, PacketKind, PacketReader};
pub use pipeline::{Coded, PipelinedEncoder};

use crate::bytes::{ByteReader, ByteWriter};
use crate::error::{Error, Result};

/// Largest [`StreamConfig::redundancy`] factor.
pub const MAX_REDUNDANCY: u32 = 1000;

/// The header whose clip constants code the redundant copies of a stream
/// with header `h` at `factor` times its `t_L`: each copy predicted from
/// the stream's decoded frames before it (what a receiver that lost only
/// that packet has), unblended.
pub(crate) fn redundant_header(
    h: &crate::container::Header,
    factor: u32,
) -> crate::container::Header {
    crate::container::Header {
        t_l: h.t_l * f64::from(factor),
        intra_period: 0,
        seam_blend: 0,
        intra_blend: false,
        ..h.clone()
    }
}

/// Largest container header a header packet may carry (the skeleton is
/// bounded separately by the decoder's limits).
const MAX_HEADER_CONTAINER: u64 = 64 << 20;

/// Writes a header packet body.
pub(crate) fn write_header_body(container: &[u8], models: u64, config: &StreamConfig) -> Vec<u8> {
    let mut w = ByteWriter::default();
    w.bytes(container);
    w.u64(models);
    w.varint(config.joints_per_packet as u64);
    w.buf
}

/// The body of a header packet, parsed (see [`packet`] for the layout).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeaderBody<'a> {
    /// The `MOCZ` container header (frame count 0, empty payload); read it
    /// with [`container::read`](crate::container::read).
    pub container: &'a [u8],
    /// Fingerprint of the stream models the packets are coded with.
    pub models_fingerprint: u64,
    /// Joints with channels per segment packet (0 = all).
    pub joints_per_packet: usize,
}

impl<'a> HeaderBody<'a> {
    /// Parses a header packet's body.
    pub fn parse(body: &'a [u8]) -> Result<Self> {
        let (container, models_fingerprint, joints_per_packet) = read_header_body(body)?;
        Ok(HeaderBody {
            container,
            models_fingerprint,
            joints_per_packet,
        })
    }
}

/// Parses an end packet's body: the total frame count (bounded by
/// `max_frames`).
pub fn parse_end_body(body: &[u8], max_frames: usize) -> Result<usize> {
    let mut r = ByteReader::new(body);
    let n = r.bounded("frame count", max_frames as u64)? as usize;
    if r.remaining() != 0 {
        return Err(Error::malformed("bytes after the end packet's frame count"));
    }
    Ok(n)
}

/// Parses a header packet body: container bytes, models fingerprint, joints
/// per packet.
pub(crate) fn read_header_body(body: &[u8]) -> Result<(&[u8], u64, usize)> {
    let mut r = ByteReader::new(body);
    let c = r.bytes("header container", MAX_HEADER_CONTAINER)?;
    let m = r.u64("stream models fingerprint")?;
    let per = r.bounded("joints per packet", 1 << 16)? as usize;
    if r.remaining() != 0 {
        return Err(Error::malformed_at(
            "bytes after the stream header",
            format!("{} bytes after the stream header", r.remaining()),
        ));
    }
    Ok((c, m, per))
}
