//! Packet files (concatenated stream packets): recognising them, splitting
//! them into packets and damaged stretches, and reading their headers.

use std::collections::BTreeMap;
use std::ops::Range;

use anyhow::{anyhow, Result};
use mocap_codec::container::{self, Header};
use mocap_codec::stream::packet::{self, PacketReader};
use mocap_codec::stream::{joint_groups, PacketKind};
use mocap_codec::Limits;
use mocap_io::Skeleton;

/// Whether `bytes` are a packet file: they start like a packet,
/// or (when damage hit the first packet) they are not a container and some
/// valid packet follows.
pub(crate) fn is_packet_file(bytes: &[u8]) -> bool {
    packet::starts_like_packet(bytes)
        || (!bytes.starts_with(&container::MAGIC)
            && PacketReader::new(bytes, Limits::default().max_packet_bytes).any(|p| p.is_ok()))
}

/// One valid packet of a packet file.
#[derive(Debug, Clone)]
pub(crate) struct Item {
    /// Byte range in the file.
    pub at: Range<usize>,
    /// Kind.
    pub kind: PacketKind,
    /// Stream id.
    pub stream_id: u32,
    /// Sequence number.
    pub seq: u64,
    /// Frames of a segment packet (empty otherwise).
    pub frames: Range<usize>,
    /// Joints of a segment packet (empty otherwise).
    pub joints: Range<usize>,
    /// Entropy-coded bytes of a segment packet (0 otherwise).
    pub payload: usize,
    /// Frame count of an end packet.
    pub end_frames: Option<usize>,
}

/// A stretch of bytes that is not a valid packet.
#[derive(Debug, Clone)]
pub(crate) struct Damaged {
    /// Byte range in the file.
    pub at: Range<usize>,
    /// Why the packet starting there was refused.
    pub why: String,
}

/// A packet file split into packets and damaged stretches, in file order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scan {
    /// Valid packets.
    pub packets: Vec<Item>,
    /// Damaged stretches.
    pub damaged: Vec<Damaged>,
}

/// Splits a packet file. A packet whose CRC holds but whose body does not
/// parse is still listed (with empty ranges); the decoder reports it.
pub(crate) fn scan(bytes: &[u8]) -> Scan {
    let limits = Limits::default();
    let mut out = Scan::default();
    let mut reader = PacketReader::new(bytes, limits.max_packet_bytes);
    // Per stream id, S_M and the joint groups of its first readable header:
    // what resolves a segment packet in the period form to frames and joints.
    let mut layouts: BTreeMap<u32, (usize, Vec<Range<usize>>)> = BTreeMap::new();
    loop {
        let start = reader.position();
        let Some(next) = reader.next() else { break };
        match next {
            Ok(p) => {
                let at = start..start + p.len();
                // The reader only yields packets that parse.
                let Ok(raw) = packet::parse(p, limits.max_packet_bytes) else {
                    continue;
                };
                let mut item = Item {
                    at,
                    kind: raw.kind,
                    stream_id: raw.stream_id,
                    seq: raw.seq,
                    frames: 0..0,
                    joints: 0..0,
                    payload: 0,
                    end_frames: None,
                };
                match raw.kind {
                    PacketKind::Header => {
                        if let std::collections::btree_map::Entry::Vacant(e) =
                            layouts.entry(raw.stream_id)
                        {
                            if let Ok(h) = read_header(p, None) {
                                let groups = joint_groups(&h.skeleton, h.joints_per_packet);
                                e.insert((h.header.s_m, groups));
                            }
                        }
                    }
                    PacketKind::Segment => {
                        let (s_m, groups) = layouts
                            .get(&raw.stream_id)
                            .map_or((1, &[][..]), |(s, g)| (*s, &g[..]));
                        if let Ok(b) = packet::segment_body(
                            &raw,
                            s_m,
                            groups,
                            limits.max_frames,
                            limits.max_joints,
                        ) {
                            item.frames = b.first_frame..b.first_frame.saturating_add(b.frames);
                            item.joints = b.first_joint..b.first_joint.saturating_add(b.joints);
                            item.payload = b.payload.len();
                        }
                    }
                    PacketKind::End => {
                        item.end_frames =
                            mocap_codec::stream::parse_end_body(raw.body, limits.max_frames).ok();
                    }
                    _ => {}
                }
                out.packets.push(item);
            }
            Err((at, e)) => out.damaged.push(Damaged {
                at: at..reader.position(),
                why: e.to_string(),
            }),
        }
    }
    out
}

impl Scan {
    /// Packets of one stream id.
    pub(crate) fn of_stream(&self, id: u32) -> impl Iterator<Item = &Item> {
        self.packets.iter().filter(move |p| p.stream_id == id)
    }

    /// The stream ids present, with their packet counts.
    pub(crate) fn stream_ids(&self) -> BTreeMap<u32, usize> {
        let mut ids = BTreeMap::new();
        for p in &self.packets {
            *ids.entry(p.stream_id).or_insert(0) += 1;
        }
        ids
    }

    /// The stream a command works on: `wanted`, else the first header's.
    pub(crate) fn choose_stream(&self, wanted: Option<u32>) -> Result<u32> {
        if let Some(id) = wanted {
            if !self.packets.iter().any(|p| p.stream_id == id) {
                return Err(anyhow!("no packet of stream id {id} in the file"));
            }
            return Ok(id);
        }
        self.packets
            .iter()
            .find(|p| p.kind == PacketKind::Header)
            .map(|p| p.stream_id)
            .ok_or_else(|| anyhow!("no intact stream header packet in the file"))
    }
}

/// Sequence gaps of one stream: (gaps, packets missing).
pub(crate) fn sequence_gaps<'a>(packets: impl Iterator<Item = &'a Item>) -> (usize, u64) {
    let (mut gaps, mut missing) = (0, 0u64);
    let mut last: Option<u64> = None;
    for p in packets {
        if let Some(l) = last {
            if p.seq > l + 1 {
                gaps += 1;
                missing += p.seq - l - 1;
            }
        }
        last = Some(last.map_or(p.seq, |l| l.max(p.seq)));
    }
    (gaps, missing)
}

/// A stream header packet, read.
pub(crate) struct StreamHeader {
    /// The container header inside (settings, fps, skeleton, groups).
    pub header: Header,
    /// The skeleton (embedded, or the one supplied).
    pub skeleton: Skeleton,
    /// Fingerprint of the stream models the packets are coded with.
    pub models: u64,
    /// Joints with channels per segment packet (0 = all).
    pub joints_per_packet: usize,
}

/// Reads the header packet `bytes` (format: see `mocap_codec::stream::packet`).
pub(crate) fn read_header(
    bytes: &[u8],
    skeleton: Option<&Skeleton>,
) -> mocap_codec::Result<StreamHeader> {
    let limits = Limits::default();
    let raw = packet::parse(bytes, limits.max_packet_bytes)?;
    let body = mocap_codec::stream::HeaderBody::parse(raw.body)?;
    let parsed = container::read(body.container, skeleton, &limits)?;
    Ok(StreamHeader {
        header: parsed.header,
        skeleton: parsed.skeleton,
        models: body.models_fingerprint,
        joints_per_packet: body.joints_per_packet,
    })
}

/// `0..32, 64..96, ...` with at most `max` items shown.
pub(crate) fn list<T: std::fmt::Display>(items: &[T], max: usize) -> String {
    let mut s: Vec<String> = items.iter().take(max).map(ToString::to_string).collect();
    if items.len() > max {
        s.push(format!("... ({} more)", items.len() - max));
    }
    if s.is_empty() {
        "-".into()
    } else {
        s.join(", ")
    }
}
