//! The packet format.
//!
//! Every packet is self-delimiting and checked (little-endian; `varint` =
//! unsigned LEB128):
//!
//! ```text
//! sync 0xB5 0x4D | kind u8 | stream id varint (u32) | sequence number varint (u64)
//! body length varint | body | CRC32 (IEEE) of everything before it, u32
//! ```
//!
//! Bodies by kind:
//!
//! * `0` header: the stream's container header (a `MOCZ` container with
//!   frame count 0 and an empty payload: settings, database fingerprint,
//!   frame rate, skeleton or its fingerprint, body groups), length-prefixed;
//!   stream-models fingerprint u64; joints per packet varint. Repeated every
//!   `header_interval` periods so a receiver may join late.
//! * `1` segment: first frame varint | frame count varint (1..=S_M) |
//!   first joint varint | joint count varint | the bare mixed entropy stream
//!   of those joints' segments (rotation, then translation, joint by joint),
//!   coded with the stream models alone.
//! * `2` end: total frame count varint.
//! * `3` redundant copies (only with `StreamConfig::redundancy`): factor
//!   varint (the copies' `t_L` is that many times the stream's) | copy
//!   count varint | per copy, a length-prefixed segment body as above: the
//!   period's segment packets, every group's, coded again with the coarser
//!   bound, predicted from the stream's decoded frames before the period.
//!   Sent after the period's segment packets, before the next period's; a
//!   decoder uses a copy only where its segment packet was lost.
//!
//! A segment packet's frames are one *period* `p` (`first frame = p * S_M`);
//! its joints are one *group*: the skeleton's joints that have channels, in
//! order, cut into runs of `joints per packet`.

use crate::bytes::{ByteReader, ByteWriter};
use crate::error::{Error, Result};

/// The two bytes every packet starts with (lets a reader of a damaged
/// packet file find the next packet).
pub const SYNC: [u8; 2] = [0xB5, 0x4D];

/// What a packet carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PacketKind {
    /// The stream header.
    Header,
    /// One period of one joint group.
    Segment,
    /// End of stream with the total frame count.
    End,
    /// A coarser copy of a segment packet, to replace it where it is lost.
    Redundant,
}

impl PacketKind {
    fn code(self) -> u8 {
        match self {
            PacketKind::Header => 0,
            PacketKind::Segment => 1,
            PacketKind::End => 2,
            PacketKind::Redundant => 3,
        }
    }
}

/// An encoded packet and what it covers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// The packet's bytes, ready to send.
    pub bytes: Vec<u8>,
    /// Kind.
    pub kind: PacketKind,
    /// Stream id.
    pub stream_id: u32,
    /// Sequence number within the stream (every packet, from 0).
    pub seq: u64,
    /// Frames covered (segment packets; empty otherwise).
    pub frames: std::ops::Range<usize>,
    /// Joints covered, as skeleton joint indices (segment packets).
    pub joints: std::ops::Range<usize>,
}

/// The frame of a parsed packet, borrowing its body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawPacket<'a> {
    /// Kind.
    pub kind: PacketKind,
    /// Stream id.
    pub stream_id: u32,
    /// Sequence number.
    pub seq: u64,
    /// Body.
    pub body: &'a [u8],
    /// Bytes the whole packet takes.
    pub len: usize,
}

/// Writes a packet around `body`.
pub fn write(kind: PacketKind, stream_id: u32, seq: u64, body: &[u8]) -> Vec<u8> {
    let mut w = ByteWriter::default();
    w.buf.reserve(body.len() + 16);
    w.buf.extend_from_slice(&SYNC);
    w.u8(kind.code());
    w.varint(u64::from(stream_id));
    w.varint(seq);
    w.bytes(body);
    let crc = crc32fast::hash(&w.buf);
    w.u32(crc);
    w.buf
}

/// Parses the packet at the start of `bytes` (which may continue past it)
/// and checks its CRC. `max_bytes` bounds the packet size.
pub fn parse(bytes: &[u8], max_bytes: usize) -> Result<RawPacket<'_>> {
    let mut r = ByteReader::new(bytes);
    if r.take(2, "packet sync")? != SYNC {
        return Err(Error::malformed("no packet sync bytes"));
    }
    let code = r.u8("packet kind")?;
    let kind = match code {
        0 => PacketKind::Header,
        1 => PacketKind::Segment,
        2 => PacketKind::End,
        3 => PacketKind::Redundant,
        k => return Err(Error::Unsupported(format!("packet kind {k}"))),
    };
    let stream_id = r.bounded("stream id", u64::from(u32::MAX))? as u32;
    let seq = r.varint("sequence number")?;
    let body = r.bytes("packet body", max_bytes as u64)?;
    let end = r.pos();
    let stored = r.u32("packet CRC")?;
    let len = r.pos();
    if len > max_bytes {
        return Err(Error::LimitExceeded {
            what: "packet bytes",
            limit: max_bytes as u64,
            found: len as u64,
        });
    }
    let computed = crc32fast::hash(bytes.get(..end).unwrap_or(&[]));
    if stored != computed {
        return Err(Error::Checksum { stored, computed });
    }
    Ok(RawPacket {
        kind,
        stream_id,
        seq,
        body,
        len,
    })
}

/// Splits a byte string of concatenated packets (a packet file). A damaged
/// packet yields its error once; the reader then resumes at the next sync
/// bytes that start a valid packet, so one bad byte costs one packet.
#[derive(Debug, Clone)]
pub struct PacketReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    max_bytes: usize,
}

impl<'a> PacketReader<'a> {
    /// A reader over `bytes`; packets above `max_bytes` are errors.
    pub fn new(bytes: &'a [u8], max_bytes: usize) -> Self {
        PacketReader {
            bytes,
            pos: 0,
            max_bytes,
        }
    }

    /// Byte offset of the next packet.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Next valid packet start at or after `from`.
    fn resync(&self, from: usize) -> usize {
        let mut i = from;
        while i + 1 < self.bytes.len() {
            if self.bytes[i..].starts_with(&SYNC) && parse(&self.bytes[i..], self.max_bytes).is_ok()
            {
                return i;
            }
            i += 1;
        }
        self.bytes.len()
    }
}

impl<'a> Iterator for PacketReader<'a> {
    /// A packet's bytes, or the error of damaged bytes at an offset.
    type Item = std::result::Result<&'a [u8], (usize, Error)>;

    fn next(&mut self) -> Option<Self::Item> {
        let rest = self.bytes.get(self.pos..)?;
        if rest.is_empty() {
            return None;
        }
        match parse(rest, self.max_bytes) {
            Ok(p) => {
                let out = &rest[..p.len];
                self.pos += p.len;
                Some(Ok(out))
            }
            Err(e) => {
                let at = self.pos;
                self.pos = self.resync(self.pos + 1);
                Some(Err((at, e)))
            }
        }
    }
}

/// Body of a segment packet, parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SegmentBody<'a> {
    /// First frame.
    pub first_frame: usize,
    /// Frames.
    pub frames: usize,
    /// First joint.
    pub first_joint: usize,
    /// Joints.
    pub joints: usize,
    /// Bare mixed entropy stream.
    pub payload: &'a [u8],
}

impl<'a> SegmentBody<'a> {
    /// Writes the body.
    pub fn write(&self, out: &mut Vec<u8>) {
        let mut w = ByteWriter::default();
        w.varint(self.first_frame as u64);
        w.varint(self.frames as u64);
        w.varint(self.first_joint as u64);
        w.varint(self.joints as u64);
        out.extend_from_slice(&w.buf);
        out.extend_from_slice(self.payload);
    }

    /// Parses a body; counts are bounded by the caller's limits.
    pub fn parse(body: &'a [u8], max_frames: usize, max_joints: usize) -> Result<Self> {
        let mut r = ByteReader::new(body);
        let first_frame = r.bounded("first frame", max_frames as u64)? as usize;
        let frames = r.bounded("frame count", max_frames as u64)? as usize;
        let first_joint = r.bounded("first joint", max_joints as u64)? as usize;
        let joints = r.bounded("joint count", max_joints as u64)? as usize;
        let payload = body.get(r.pos()..).unwrap_or(&[]);
        Ok(SegmentBody {
            first_frame,
            frames,
            first_joint,
            joints,
            payload,
        })
    }
}
