//! The packet format.
//!
//! Every packet is self-delimiting and checked (little-endian; `varint` =
//! unsigned LEB128):
//!
//! ```text
//! sync 0xB5 | kind u8 | stream id varint (u32) | sequence number varint (u64)
//! body length varint | body | CRC-16 of everything before it, u16
//! ```
//!
//! The kind byte's bit `0x20` says the packet has this compact framing (what
//! encoders write by default, [`PacketCheck::Crc16`]); without it the packet
//! has the framing of earlier versions, which [`PacketCheck::Crc32`] still
//! writes: two sync bytes `0xB5 0x4D`, then the kind byte and the same
//! fields, and a CRC32 (IEEE), u32, at the end. A compact kind byte is never
//! `0x4D`, so the second byte tells the two apart. The CRC-16 is
//! CRC-16/CCITT-FALSE (polynomial `0x1021`, initial value `0xFFFF`), which
//! detects every error of up to 3 bits and every burst of up to 16 in a
//! packet of the sizes streams use (at most 4 KB). The kind byte's bit `0x10`
//! says the stream id is 0 and left out (what encoders write for stream 0,
//! the default); its low four bits are the kind.
//!
//! Bodies by kind:
//!
//! * `0` header: the stream's container header (a `MOCZ` container with
//!   frame count 0 and an empty payload: settings, database fingerprint,
//!   frame rate, skeleton or its fingerprint, body groups), length-prefixed;
//!   stream-models fingerprint u64; joints per packet varint. Repeated every
//!   `header_interval` periods so a receiver may join late.
//! * `4` segment, period form (what encoders write): period varint |
//!   group varint (only in streams of more than one joint group) | the bare
//!   mixed entropy stream of the group's segments (rotation, then
//!   translation, joint by joint, after one symbol choosing the class or
//!   the pooled models), coded with the stream models alone, to the end of
//!   the body (its length is the body's). The period has `S_M` frames. The stream header gives `S_M` and the groups, so the packet
//!   need not repeat its frame and joint ranges.
//! * `5` segment, period form of a short last period: as `4` with the
//!   frame count varint (1..S_M) after the group.
//! * `1` segment, ranges form (streams of earlier versions): first frame
//!   varint | frame count varint (1..=S_M) | first joint varint | joint
//!   count varint | the bare entropy stream with its byte length in front.
//! * `2` end: total frame count varint.
//! * `6` redundant copies (only with `StreamConfig::redundancy`; what
//!   encoders write): factor varint (the copies' `t_L` is that many times
//!   the stream's) | short u8 (1: the copies' period is the short last one)
//!   | copy count varint | per copy, a length-prefixed period-form body (as
//!   kind 5 when short, else as kind 4): the period's segment packets,
//!   every group's, coded again with the coarser bound, predicted from the
//!   stream's decoded frames before the period. Sent after the period's
//!   segment packets, before the next period's; a decoder uses a copy only
//!   where its segment packet was lost.
//! * `3` redundant copies of earlier versions: factor varint | copy count
//!   varint | per copy, a length-prefixed ranges-form segment body.
//!
//! A segment packet's frames are one *period* `p` (`first frame = p * S_M`);
//! its joints are one *group*: the skeleton's joints that have channels, in
//! order, cut into runs of `joints per packet`.

use std::ops::Range;

use crate::bytes::{ByteReader, ByteWriter};
use crate::error::{Error, Result};

/// The byte every packet starts with (lets a reader of a damaged packet
/// file find the next packet).
pub const SYNC_BYTE: u8 = 0xB5;

/// The two bytes packets of the earlier framing ([`PacketCheck::Crc32`])
/// start with.
pub const SYNC: [u8; 2] = [SYNC_BYTE, 0x4D];

/// Whether `bytes` start like a packet of either framing (the sync and a
/// kind byte that can follow it); [`parse`] says whether one is there.
pub fn starts_like_packet(bytes: &[u8]) -> bool {
    match bytes {
        [SYNC_BYTE, b, ..] => *b == SYNC[1] || b & COMPACT != 0,
        _ => false,
    }
}

/// How a packet is checked and framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum PacketCheck {
    /// One sync byte and a CRC-16 (the default): 3 bytes less per packet
    /// than [`Crc32`](Self::Crc32), 1-2 % of a default stream on the CMU
    /// clips. On UDP each datagram also has its own checksum; the CRC-16
    /// finds every error of up to 3 bits in a packet of up to 4 KB.
    #[default]
    Crc16,
    /// Two sync bytes and a CRC32: the framing of earlier versions, for
    /// links or files where a 16-bit check is too weak.
    Crc32,
}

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

/// Kind-byte flag: stream id 0, not written.
const NO_STREAM_ID: u8 = 0x10;

/// Kind-byte flag: the compact framing (one sync byte, CRC-16).
const COMPACT: u8 = 0x20;

/// CRC-16/CCITT-FALSE of `bytes`, table-driven.
pub fn crc16(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0xFFFF, |crc: u16, &b| {
        (crc << 8) ^ CRC16_TABLE[usize::from((crc >> 8) as u8 ^ b)]
    })
}

const CRC16_TABLE: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u16) << 8;
        let mut k = 0;
        while k < 8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x1021
            } else {
                c << 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// Wire kinds of a segment packet in the period form (whole, short).
const PERIOD_FORM: u8 = 4;
const SHORT_PERIOD_FORM: u8 = 5;
/// Wire kind of redundant copies whose bodies are in the period form.
const PERIOD_COPIES: u8 = 6;

/// How a segment packet's body names its frames and joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SegmentForm {
    /// A [`SegmentBody`]: frame and joint ranges (wire kind 1).
    Ranges,
    /// A [`PeriodBody`] of `S_M` frames (wire kind 4).
    Period,
    /// A [`PeriodBody`] of a short last period (wire kind 5).
    ShortPeriod,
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
    /// How a segment packet's body reads, or a redundant packet's copies
    /// (`Period` for either period form; `None` for other kinds).
    pub form: Option<SegmentForm>,
    /// How the packet is framed and checked.
    pub check: PacketCheck,
}

/// Writes a packet around `body` (a segment body in the ranges form,
/// [`SegmentBody`], for [`PacketKind::Segment`]).
pub fn write(
    kind: PacketKind,
    stream_id: u32,
    seq: u64,
    body: &[u8],
    check: PacketCheck,
) -> Vec<u8> {
    write_code(kind.code(), stream_id, seq, body, check)
}

/// Writes a redundant packet (wire kind 6) around `body`: the factor, the
/// short flag, the copy count and the length-prefixed period-form copies.
pub fn write_period_copies(stream_id: u32, seq: u64, body: &[u8], check: PacketCheck) -> Vec<u8> {
    write_code(PERIOD_COPIES, stream_id, seq, body, check)
}

/// Writes a segment packet around the bytes of a [`PeriodBody`], of a
/// short period when `short`.
pub fn write_period(
    stream_id: u32,
    seq: u64,
    short: bool,
    body: &[u8],
    check: PacketCheck,
) -> Vec<u8> {
    let code = if short {
        SHORT_PERIOD_FORM
    } else {
        PERIOD_FORM
    };
    write_code(code, stream_id, seq, body, check)
}

/// The packet `raw` again (same kind, form, check, sequence number and
/// body) as a packet of stream `stream_id`.
pub fn with_stream_id(raw: &RawPacket<'_>, stream_id: u32) -> Vec<u8> {
    let code = match (raw.kind, raw.form) {
        (PacketKind::Redundant, Some(SegmentForm::Period)) => PERIOD_COPIES,
        (PacketKind::Segment, Some(SegmentForm::Period)) => PERIOD_FORM,
        (PacketKind::Segment, Some(SegmentForm::ShortPeriod)) => SHORT_PERIOD_FORM,
        _ => raw.kind.code(),
    };
    write_code(code, stream_id, raw.seq, raw.body, raw.check)
}

fn write_code(code: u8, stream_id: u32, seq: u64, body: &[u8], check: PacketCheck) -> Vec<u8> {
    let mut w = ByteWriter::default();
    w.buf.reserve(body.len() + 16);
    let code = match check {
        PacketCheck::Crc16 => {
            w.u8(SYNC_BYTE);
            code | COMPACT
        }
        PacketCheck::Crc32 => {
            w.buf.extend_from_slice(&SYNC);
            code
        }
    };
    if stream_id == 0 {
        w.u8(code | NO_STREAM_ID);
    } else {
        w.u8(code);
        w.varint(u64::from(stream_id));
    }
    w.varint(seq);
    w.bytes(body);
    match check {
        PacketCheck::Crc16 => {
            let crc = crc16(&w.buf);
            w.buf.extend_from_slice(&crc.to_le_bytes());
        }
        PacketCheck::Crc32 => {
            let crc = crc32fast::hash(&w.buf);
            w.u32(crc);
        }
    }
    w.buf
}

/// Parses the packet at the start of `bytes` (which may continue past it)
/// and checks its CRC. `max_bytes` bounds the packet size.
pub fn parse(bytes: &[u8], max_bytes: usize) -> Result<RawPacket<'_>> {
    let mut r = ByteReader::new(bytes);
    if r.u8("packet sync")? != SYNC_BYTE {
        return Err(Error::malformed("no packet sync bytes"));
    }
    let mut byte = r.u8("packet kind")?;
    let check = if byte & COMPACT != 0 {
        byte &= !COMPACT;
        PacketCheck::Crc16
    } else if byte == SYNC[1] {
        byte = r.u8("packet kind")?;
        if byte & COMPACT != 0 {
            return Err(Error::Unsupported(format!("packet kind {byte}")));
        }
        PacketCheck::Crc32
    } else {
        return Err(Error::malformed("no packet sync bytes"));
    };
    let code = byte & !NO_STREAM_ID;
    let kind = match code {
        0 => PacketKind::Header,
        1 => PacketKind::Segment,
        2 => PacketKind::End,
        3 => PacketKind::Redundant,
        PERIOD_FORM | SHORT_PERIOD_FORM => PacketKind::Segment,
        PERIOD_COPIES => PacketKind::Redundant,
        k => return Err(Error::Unsupported(format!("packet kind {k}"))),
    };
    let stream_id = if byte & NO_STREAM_ID != 0 {
        0
    } else {
        r.bounded("stream id", u64::from(u32::MAX))? as u32
    };
    let seq = r.varint("sequence number")?;
    let body = r.bytes("packet body", max_bytes as u64)?;
    let end = r.pos();
    let stored = match check {
        PacketCheck::Crc16 => {
            let b = r.take(2, "packet CRC")?;
            u32::from(u16::from_le_bytes([b[0], b[1]]))
        }
        PacketCheck::Crc32 => r.u32("packet CRC")?,
    };
    let len = r.pos();
    if len > max_bytes {
        return Err(Error::LimitExceeded {
            what: "packet bytes",
            limit: max_bytes as u64,
            found: len as u64,
        });
    }
    let framed = bytes.get(..end).unwrap_or(&[]);
    let computed = match check {
        PacketCheck::Crc16 => u32::from(crc16(framed)),
        PacketCheck::Crc32 => crc32fast::hash(framed),
    };
    if stored != computed {
        return Err(Error::Checksum { stored, computed });
    }
    Ok(RawPacket {
        kind,
        stream_id,
        seq,
        body,
        len,
        form: match code {
            1 | 3 => Some(SegmentForm::Ranges),
            PERIOD_FORM | PERIOD_COPIES => Some(SegmentForm::Period),
            SHORT_PERIOD_FORM => Some(SegmentForm::ShortPeriod),
            _ => None,
        },
        check,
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
            if starts_like_packet(&self.bytes[i..])
                && parse(&self.bytes[i..], self.max_bytes).is_ok()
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

/// Body of a segment packet, parsed, with its frames and joints as ranges
/// (either form, see [`segment_body`]).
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
    /// Bare mixed entropy stream: with its byte length in front, or without
    /// it when `payload_to_end` (the period form, where it ends the body).
    pub payload: &'a [u8],
    /// Whether `payload` runs to the end of the body without a length.
    pub payload_to_end: bool,
}

impl<'a> SegmentBody<'a> {
    /// Writes the body in the ranges form (wire kind 1); `payload` is
    /// written as it is.
    pub fn write(&self, out: &mut Vec<u8>) {
        let mut w = ByteWriter::default();
        w.varint(self.first_frame as u64);
        w.varint(self.frames as u64);
        w.varint(self.first_joint as u64);
        w.varint(self.joints as u64);
        out.extend_from_slice(&w.buf);
        out.extend_from_slice(self.payload);
    }

    /// Parses a body of form `form` (a segment packet's, or one redundant
    /// copy's) of a stream of `s_m` frames per period and segment packet
    /// `groups`; counts are bounded by `max_frames` and `max_joints`.
    pub fn parse_form(
        body: &'a [u8],
        form: SegmentForm,
        s_m: usize,
        groups: &[Range<usize>],
        max_frames: usize,
        max_joints: usize,
    ) -> Result<Self> {
        match form {
            SegmentForm::Ranges => SegmentBody::parse(body, max_frames, max_joints),
            _ => PeriodBody::parse(body, form, s_m, max_frames, groups.len())?.resolve(s_m, groups),
        }
    }

    /// Parses a body in the ranges form; counts are bounded by the caller's
    /// limits.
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
            payload_to_end: false,
        })
    }
}

/// Body of a segment packet in the period form (wire kinds 4 and 5): one
/// period of one joint group, named by their indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeriodBody<'a> {
    /// Period (its first frame is `period * S_M`).
    pub period: usize,
    /// Joint group.
    pub group: usize,
    /// Frames when fewer than `S_M` (the stream's last period, wire kind 5),
    /// else `None`.
    pub short: Option<usize>,
    /// Bare mixed entropy stream, to the end of the body.
    pub payload: &'a [u8],
}

impl<'a> PeriodBody<'a> {
    /// Writes the body for a stream of `groups` joint groups (the group is
    /// written only when there are several). Wrap it with [`write_period`],
    /// short when `self.short` is.
    pub fn write(&self, groups: usize, out: &mut Vec<u8>) {
        let mut w = ByteWriter::default();
        w.varint(self.period as u64);
        if groups > 1 {
            w.varint(self.group as u64);
        }
        if let Some(n) = self.short {
            w.varint(n as u64);
        }
        out.extend_from_slice(&w.buf);
        out.extend_from_slice(self.payload);
    }

    /// Parses the body of a segment packet of form `form` (either period
    /// form) of a stream of `s_m` frames per period, at most `max_frames`
    /// frames and `groups` joint groups.
    pub fn parse(
        body: &'a [u8],
        form: SegmentForm,
        s_m: usize,
        max_frames: usize,
        groups: usize,
    ) -> Result<Self> {
        let mut r = ByteReader::new(body);
        let period = r.bounded("period", (max_frames / s_m.max(1)) as u64)? as usize;
        let group = if groups > 1 {
            r.bounded("group", groups as u64 - 1)? as usize
        } else {
            0
        };
        let short = match form {
            SegmentForm::ShortPeriod => {
                let n = r.bounded("frame count", s_m as u64)? as usize;
                // One representation: a whole period is never stated as short.
                if n == 0 || n >= s_m {
                    return Err(Error::malformed_at(
                        "short period frame count out of range",
                        format!("short period of {n} frames with S_M = {s_m}"),
                    ));
                }
                Some(n)
            }
            SegmentForm::Period => None,
            SegmentForm::Ranges => {
                return Err(Error::malformed("a ranges body read as a period body"))
            }
        };
        Ok(PeriodBody {
            period,
            group,
            short,
            payload: body.get(r.pos()..).unwrap_or(&[]),
        })
    }

    /// The frames and joints it covers in a stream of `s_m` frames per
    /// period and segment packet `groups`.
    pub fn resolve(&self, s_m: usize, groups: &[Range<usize>]) -> Result<SegmentBody<'a>> {
        let g = groups.get(self.group).ok_or_else(|| {
            Error::malformed_at(
                "segment group beyond the stream's groups",
                format!("group {} of {}", self.group, groups.len()),
            )
        })?;
        Ok(SegmentBody {
            first_frame: self.period.saturating_mul(s_m),
            frames: self.short.unwrap_or(s_m),
            first_joint: g.start,
            joints: g.len(),
            payload: self.payload,
            payload_to_end: true,
        })
    }
}

/// A value that the segment packets of one period share and no other
/// period's do, read without the stream header: the period in the period
/// form, the first frame in the ranges form (a stream uses one form).
/// `None` for other kinds and unreadable bodies.
pub fn period_key(raw: &RawPacket<'_>) -> Option<u64> {
    (raw.kind == PacketKind::Segment)
        .then(|| ByteReader::new(raw.body).varint("period").ok())
        .flatten()
}

/// The body of segment packet `raw` in either form, with its frames and
/// joints as ranges, for a stream of `s_m` frames per period and segment
/// packet `groups`; counts are bounded by `max_frames` and `max_joints`.
pub fn segment_body<'a>(
    raw: &RawPacket<'a>,
    s_m: usize,
    groups: &[Range<usize>],
    max_frames: usize,
    max_joints: usize,
) -> Result<SegmentBody<'a>> {
    let form = raw
        .form
        .ok_or_else(|| Error::malformed("not a segment packet"))?;
    SegmentBody::parse_form(raw.body, form, s_m, groups, max_frames, max_joints)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groups() -> Vec<Range<usize>> {
        vec![1..4, 4..9, 9..10]
    }

    #[test]
    fn period_bodies_round_trip_in_both_lengths() {
        let payload = [7u8, 1, 9];
        for (group, short, groups) in [(0, None, 1), (2, None, 3), (1, Some(5), 3), (0, Some(1), 1)]
        {
            let b = PeriodBody {
                period: 300,
                group,
                short,
                payload: &payload,
            };
            let mut body = Vec::new();
            b.write(groups, &mut body);
            // Period 2 B, the group only with several groups, the frames only when short.
            let expected = 2 + usize::from(groups > 1) + usize::from(short.is_some()) + 3;
            assert_eq!(body.len(), expected);
            let bytes = write_period(5, 77, short.is_some(), &body, PacketCheck::Crc16);
            let raw = parse(&bytes, 1 << 16).unwrap();
            assert_eq!(raw.kind, PacketKind::Segment);
            assert_eq!(period_key(&raw), Some(300));
            let form = raw.form.unwrap();
            let back = PeriodBody::parse(raw.body, form, 16, 1 << 20, groups).unwrap();
            assert_eq!(back, b);
            let gs = &groups_of(groups);
            let s = segment_body(&raw, 16, gs, 1 << 20, 64).unwrap();
            assert_eq!(s.first_frame, 300 * 16);
            assert_eq!(s.frames, short.unwrap_or(16));
            assert_eq!(s.first_joint..s.first_joint + s.joints, gs[group]);
            assert!(s.payload_to_end);
            assert_eq!(s.payload, &payload);
            // Copies in the period form keep their kind too.
            let copies = with_stream_id(
                &parse(
                    &write_period_copies(0, 3, &[2, 0, 0], PacketCheck::Crc32),
                    64,
                )
                .unwrap(),
                4,
            );
            let rc = parse(&copies, 64).unwrap();
            assert_eq!(
                (rc.kind, rc.form, rc.stream_id, rc.check),
                (
                    PacketKind::Redundant,
                    Some(SegmentForm::Period),
                    4,
                    PacketCheck::Crc32
                )
            );
            assert_eq!(period_key(&rc), None);
            // Another stream id keeps the form and the body.
            let again = with_stream_id(&raw, 9);
            let r2 = parse(&again, 1 << 16).unwrap();
            assert_eq!(
                (r2.stream_id, r2.form, r2.body, r2.seq),
                (9, raw.form, raw.body, 77)
            );
        }
    }

    fn groups_of(n: usize) -> Vec<Range<usize>> {
        if n == 1 {
            std::iter::once(0..10).collect()
        } else {
            groups()
        }
    }

    #[test]
    fn malformed_period_bodies_are_errors() {
        fn parse_body(bytes: &[u8], form: SegmentForm, groups: usize) -> Result<PeriodBody<'_>> {
            PeriodBody::parse(bytes, form, 16, 1 << 20, groups)
        }
        // A group beyond the stream's groups, in the body and when resolved.
        assert!(parse_body(&[3, 3, 1], SegmentForm::Period, 3).is_err());
        let b = parse_body(&[3, 1], SegmentForm::Period, 2).unwrap();
        assert!(b.resolve(16, &groups()[..1]).is_err());
        // A short period of 0 or of S_M frames or more.
        for n in [0u8, 16, 17] {
            assert!(
                parse_body(&[3, n, 1], SegmentForm::ShortPeriod, 1).is_err(),
                "{n}"
            );
        }
        // A period past the frame limit.
        assert!(PeriodBody::parse(&[0x80, 0x10, 1], SegmentForm::Period, 16, 1000, 1).is_err());
        // Truncated.
        assert!(parse_body(&[], SegmentForm::Period, 1).is_err());
        assert!(parse_body(&[3], SegmentForm::ShortPeriod, 1).is_err());
        // The ranges form is not a period body.
        assert!(parse_body(&[3, 1], SegmentForm::Ranges, 1).is_err());
    }

    #[test]
    fn stream_id_zero_is_a_flag_and_others_are_written() {
        for id in [0u32, 1, 300, u32::MAX] {
            for check in [PacketCheck::Crc16, PacketCheck::Crc32] {
                let bytes = write(PacketKind::End, id, 4, &[9], check);
                let raw = parse(&bytes, 64).unwrap();
                assert_eq!(
                    (raw.kind, raw.stream_id, raw.seq, raw.body, raw.check),
                    (PacketKind::End, id, 4, &[9][..], check)
                );
                assert_eq!(raw.form, None);
                let kind_at = if check == PacketCheck::Crc16 { 1 } else { 2 };
                assert_eq!(bytes[kind_at] & NO_STREAM_ID != 0, id == 0);
            }
        }
        // Stream 0 written out in full (as earlier encoders did) still reads.
        let mut old = SYNC.to_vec();
        old.extend_from_slice(&[2, 0, 4, 1, 9]);
        let crc = crc32fast::hash(&old);
        old.extend_from_slice(&crc.to_le_bytes());
        let raw = parse(&old, 64).unwrap();
        assert_eq!((raw.kind, raw.stream_id, raw.seq), (PacketKind::End, 0, 4));
        // Unknown kinds, with or without the flag, are unsupported.
        for code in [7u8, 0x17, 0x20, 0x30] {
            let mut b = SYNC.to_vec();
            b.extend_from_slice(&[code, 0, 1, 9]);
            let crc = crc32fast::hash(&b);
            b.extend_from_slice(&crc.to_le_bytes());
            assert!(
                matches!(parse(&b, 64), Err(Error::Unsupported(_))),
                "{code:#x}"
            );
        }
    }

    #[test]
    fn the_crc16_is_ccitt_false() {
        // The check value of the CRC catalogue: "123456789" -> 0x29B1.
        assert_eq!(crc16(b"123456789"), 0x29B1);
        assert_eq!(crc16(b""), 0xFFFF);
    }

    #[test]
    fn compact_framing_is_three_bytes_shorter_and_checked() {
        let body = [1u8, 2, 3, 4, 5];
        let short = write(PacketKind::End, 0, 9, &body, PacketCheck::Crc16);
        let long = write(PacketKind::End, 0, 9, &body, PacketCheck::Crc32);
        assert_eq!(long.len() - short.len(), 3);
        assert!(starts_like_packet(&short) && starts_like_packet(&long));
        assert_eq!(parse(&short, 64).unwrap().len, short.len());
        // Every single-bit and every two-bit error is found.
        for i in 0..short.len() * 8 {
            for j in i..short.len() * 8 {
                let mut b = short.clone();
                b[i / 8] ^= 1 << (i % 8);
                if j != i {
                    b[j / 8] ^= 1 << (j % 8);
                }
                if let Ok(raw) = parse(&b, 64) {
                    panic!("bits {i}, {j} flipped and still parsed: {raw:?}");
                }
            }
        }
        // A reader of concatenated packets of both framings finds them all, and resumes
        // after a damaged one.
        let mut file = [short.clone(), long.clone(), short.clone()].concat();
        assert_eq!(
            PacketReader::new(&file, 64).filter(|p| p.is_ok()).count(),
            3
        );
        file[short.len() + 4] ^= 0x40;
        let got: Vec<bool> = PacketReader::new(&file, 64).map(|p| p.is_ok()).collect();
        assert_eq!(got, [true, false, true]);
    }
}
