//! The stream decoder.

use std::collections::VecDeque;
use std::ops::Range;

use glam::{DQuat, DVec3};
use mocap_entropy::MixedLayout;
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;

use crate::batch::decoder::resolve_database;
use crate::cache::PrimitiveCache;
use crate::container::{self, Header};
use crate::core::decode::SegScratch;
use crate::core::params::ClipParams;
use crate::core::refs::JointRefs;
use crate::core::report::JointStats;
use crate::core::symbols::{register_static, Symbols};
use crate::error::{Error, Result};
use crate::Limits;

use super::encoder::joint_groups;
use super::loss::{conceal_group, emit, mark_lost_through, max_gap_periods};
use super::models::{default_stream_models, legacy_stream_models, StreamModels};
use super::packet::{self, PacketKind, SegmentBody};
use super::segment::{
    account_losses, commit_segment, decode_segment, recover_segment, validate_segment,
};

/// How a joint's value on a frame was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointStatus {
    /// Decoded from its packet: exactly what the encoder reconstructed.
    Decoded,
    /// Its packet was lost or damaged: interpolated across the gap from the
    /// decoded motion on both sides (cubic Hermite), or, with nothing known
    /// after it, extrapolated from the motion before it with a decaying
    /// velocity.
    Concealed,
    /// Decoded, but predicted from concealed frames (only when
    /// `intra_period != 1`): approximate until the next intra segment.
    Drifted,
    /// Its packet was lost and replaced by its redundant copy (see
    /// `StreamConfig::redundancy`): within the copy's coarser bound.
    Recovered,
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame index in the stream (0 = first frame encoded).
    pub index: usize,
    /// Rotation of every skeleton joint (identity for joints without
    /// rotation channels).
    pub rotations: Vec<DQuat>,
    /// Translation of every joint (zero for joints without translation
    /// channels).
    pub translations: Vec<DVec3>,
    /// Per joint, how its value was obtained (joints without channels:
    /// [`JointStatus::Decoded`]).
    pub status: Vec<JointStatus>,
}

impl Frame {
    /// True when every joint was decoded exactly.
    pub fn is_exact(&self) -> bool {
        self.status.iter().all(|s| *s == JointStatus::Decoded)
    }
}

/// Something the decoder noticed; read them with
/// [`StreamDecoder::next_event`].
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Event {
    /// Packets are missing between two sequence numbers.
    SequenceGap {
        /// Sequence number expected next.
        expected: u64,
        /// Sequence number received.
        found: u64,
    },
    /// A packet was rejected (bad CRC, malformed body, ...); the text says why.
    Rejected(String),
    /// A period of a joint group never arrived; its frames are concealed.
    Lost {
        /// Frames concealed.
        frames: Range<usize>,
        /// Joints concealed (skeleton indices).
        joints: Range<usize>,
    },
    /// A segment packet arrived before any header and was dropped.
    NoHeader,
    /// A packet arrived for a period already emitted (late or duplicate).
    Late {
        /// Its first frame.
        frame: usize,
    },
    /// A packet of another stream id was ignored.
    OtherStream(u32),
    /// A lost period of a joint group was decoded from its redundant copy
    /// instead of concealed.
    Recovered {
        /// Frames recovered.
        frames: Range<usize>,
        /// Joints recovered (skeleton indices).
        joints: Range<usize>,
    },
}

/// What the decoder did with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Accepted {
    /// The stream header (first time or repeated).
    Header,
    /// A segment packet, decoded.
    Segment,
    /// The end packet.
    End,
    /// A redundant copy, used in place of its lost segment packet.
    Redundant,
    /// Ignored (see the events).
    Ignored,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum GroupState {
    Waiting,
    Decoded,
    /// Lost; concealed once the group's next packet (or the end) is known.
    Lost,
    Concealed,
}

#[derive(Debug)]
pub(super) struct PeriodBuf {
    pub(super) period: usize,
    /// Frame count, once any packet of the period told it.
    pub(super) frames: Option<usize>,
    pub(super) groups: Vec<GroupState>,
    pub(super) rot: Vec<Vec<DQuat>>,
    pub(super) trans: Vec<Vec<DVec3>>,
    pub(super) status: Vec<JointStatus>,
    /// Per joint, frames at the period's start whose status differs from
    /// `status` (a blended intra seam after a loss), and that status.
    pub(super) head: Vec<(usize, JointStatus)>,
}

#[derive(Debug)]
pub(super) struct Active<'d> {
    pub(super) header: Header,
    pub(super) header_body: Vec<u8>,
    /// The header's other form (the skeleton embedded or by fingerprint),
    /// once one has arrived and matched.
    pub(super) header_alt: Option<Vec<u8>>,
    pub(super) skeleton: Skeleton,
    pub(super) layout: MixedLayout,
    pub(super) symbols: Symbols,
    /// The cross-joint references of the skeleton's joints where the
    /// stream models code packets with them.
    pub(super) packet_refs: Option<JointRefs>,
    /// Per-joint constants derived from the header.
    pub(super) clip: ClipParams<'d>,
    pub(super) cache: Option<&'d PrimitiveCache>,
    pub(super) groups: Vec<Range<usize>>,
    /// (period, group) expected next.
    pub(super) next: (usize, usize),
    pub(super) pending: VecDeque<PeriodBuf>,
    /// Period of `pending[0]`.
    pub(super) base: usize,
    /// Per joint: the last finalized frames (the last two are the
    /// prediction state, the rest serve concealment).
    pub(super) last_rot: Vec<Vec<DQuat>>,
    pub(super) last_trans: Vec<Vec<DVec3>>,
    /// Per joint: predicted from concealed frames since the last intra segment.
    pub(super) tainted: Vec<bool>,
    pub(super) end_frames: Option<usize>,
    /// The header came after the stream's start (a repeated one).
    pub(super) late_join: bool,
    /// A segment packet has been seen.
    pub(super) started: bool,
    /// Newest period decoded.
    pub(super) newest: usize,
    /// The short (last) period once seen, and its frame count.
    pub(super) short_period: Option<usize>,
    pub(super) short_frames: usize,
    pub(super) stats: Vec<JointStats>,
    pub(super) sc: SegScratch,
    /// The constants of redundant copies, built for the first one's factor.
    pub(super) coarse: Option<(u32, ClipParams<'d>)>,
}

/// Decodes a stream packet by packet and hands out frames in order as soon as
/// every joint group has covered them (pull style: [`push_packet`], then
/// [`next_frame`] until `None`).
///
/// [`push_packet`]: StreamDecoder::push_packet
/// [`next_frame`]: StreamDecoder::next_frame
#[derive(Debug)]
pub struct StreamDecoder<'d> {
    db: Option<&'d Database>,
    cache: Option<&'d PrimitiveCache>,
    models: StreamModels,
    models_fp: u64,
    limits: Limits,
    skeleton: Option<Skeleton>,
    stream_id: Option<u32>,
    seq: Option<u64>,
    st: Option<Active<'d>>,
    events: VecDeque<Event>,
    /// Complete periods whose frames have not all been pulled, and the next
    /// frame within the first (frames are built on demand, so the decoder
    /// holds one copy of them).
    ready: VecDeque<PeriodBuf>,
    ready_pos: usize,
    finished: bool,
}

impl<'d> StreamDecoder<'d> {
    /// A decoder with the default stream models; `db` is the database streams
    /// may refer to.
    pub fn new(db: Option<&'d Database>) -> Result<Self> {
        Ok(Self::with_models(db, default_stream_models()?))
    }

    /// A decoder with explicit stream models.
    pub fn with_models(db: Option<&'d Database>, models: StreamModels) -> Self {
        let models_fp = models.fingerprint();
        StreamDecoder {
            db,
            cache: None,
            models,
            models_fp,
            limits: Limits::default(),
            skeleton: None,
            stream_id: None,
            seq: None,
            st: None,
            events: VecDeque::new(),
            ready: VecDeque::new(),
            ready_pos: 0,
            finished: false,
        }
    }

    /// Shares stretched primitives with other decoders (see
    /// [`PrimitiveCache`]); used when it was built for the stream's database
    /// and `S_M`. Saves the SLERP resampling of every primitive-predicted
    /// segment without per-stream memory.
    #[must_use]
    pub fn with_primitive_cache(mut self, cache: &'d PrimitiveCache) -> Self {
        self.cache = Some(cache);
        self
    }

    /// Sets the limits applied to packets.
    #[must_use]
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    /// The skeleton for streams that carry only its fingerprint.
    #[must_use]
    pub fn with_skeleton(mut self, skeleton: Skeleton) -> Self {
        self.skeleton = Some(skeleton);
        self
    }

    /// Decode only this stream id (default: the id of the first header).
    #[must_use]
    pub fn with_stream_id(mut self, id: u32) -> Self {
        self.stream_id = Some(id);
        self
    }

    /// The stream header, once one has arrived.
    pub fn header(&self) -> Option<&Header> {
        self.st.as_ref().map(|a| &a.header)
    }

    /// The joint groups of the stream's segment packets (skeleton joint
    /// index ranges), once a header has arrived.
    pub fn joint_groups(&self) -> &[Range<usize>] {
        self.st.as_ref().map_or(&[], |a| &a.groups)
    }

    /// The skeleton, once a header has arrived.
    pub fn skeleton(&self) -> Option<&Skeleton> {
        self.st.as_ref().map(|a| &a.skeleton)
    }

    /// Per-joint counts of the segments decoded so far.
    pub fn joint_stats(&self) -> &[JointStats] {
        self.st.as_ref().map_or(&[], |a| &a.stats)
    }

    /// The next event, oldest first.
    pub fn next_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// The next decoded frame, in order.
    pub fn next_frame(&mut self) -> Option<Frame> {
        let mut f = Frame {
            index: 0,
            rotations: Vec::new(),
            translations: Vec::new(),
            status: Vec::new(),
        };
        self.next_frame_into(&mut f).then_some(f)
    }

    /// Like [`next_frame`](Self::next_frame), reusing `frame`'s buffers;
    /// false when no frame is ready.
    pub fn next_frame_into(&mut self, frame: &mut Frame) -> bool {
        let s_m = self.st.as_ref().map_or(1, |a| a.header.s_m);
        loop {
            let Some(pb) = self.ready.front() else {
                return false;
            };
            let frames = pb.frames.unwrap_or(s_m);
            if self.ready_pos >= frames {
                self.ready.pop_front();
                self.ready_pos = 0;
                continue;
            }
            let f = self.ready_pos;
            frame.index = pb.period * s_m + f;
            frame.rotations.clear();
            frame.translations.clear();
            frame.status.clear();
            for (r, t) in pb.rot.iter().zip(&pb.trans) {
                frame
                    .rotations
                    .push(r.get(f).copied().unwrap_or(DQuat::IDENTITY));
                frame
                    .translations
                    .push(t.get(f).copied().unwrap_or(DVec3::ZERO));
            }
            frame.status.extend(pb.status.iter().zip(&pb.head).map(
                |(s, &(n, h))| {
                    if f < n {
                        h
                    } else {
                        *s
                    }
                },
            ));
            self.ready_pos += 1;
            return true;
        }
    }

    /// Bytes of per-stream state held (not the shared database or models).
    pub fn state_bytes(&self) -> usize {
        let q = std::mem::size_of::<DQuat>();
        let v = std::mem::size_of::<DVec3>();
        let mut n = std::mem::size_of::<Self>();
        let period = |p: &PeriodBuf| {
            std::mem::size_of::<PeriodBuf>()
                + p.rot.iter().map(|r| r.capacity() * q).sum::<usize>()
                + p.trans.iter().map(|t| t.capacity() * v).sum::<usize>()
                + p.rot.capacity() * std::mem::size_of::<Vec<DQuat>>()
                + p.trans.capacity() * std::mem::size_of::<Vec<DVec3>>()
                + p.status.len()
                + p.groups.len()
        };
        n += self.ready.iter().map(period).sum::<usize>();
        if let Some(a) = &self.st {
            n += std::mem::size_of::<Active<'_>>()
                + a.header_body.capacity()
                + a.header_alt.as_ref().map_or(0, Vec::capacity);
            n += a.skeleton.joints.len() * 256; // joints: names, channels, ASF fields
            n += a.clip.joints.len() * std::mem::size_of::<crate::core::params::JointParams>();
            n += a.pending.iter().map(period).sum::<usize>();
            n += (a.last_rot.len() * q + a.last_trans.len() * v) * super::loss::HISTORY;
        }
        n
    }

    /// Takes one packet. A damaged, foreign or out-of-place packet is
    /// reported (an [`Event`], and for damage also this error) and leaves the
    /// decoder ready for the next one; frames of lost packets are concealed.
    pub fn push_packet(&mut self, bytes: &[u8]) -> Result<Accepted> {
        if self.finished {
            return Err(Error::Misuse("packet after finish"));
        }
        let raw = match packet::parse(bytes, self.limits.max_packet_bytes) {
            Ok(p) => p,
            Err(e) => {
                self.events.push_back(Event::Rejected(e.to_string()));
                return Err(e);
            }
        };
        if raw.len != bytes.len() {
            let e = Error::malformed_at(
                "bytes after the packet",
                format!("{} bytes after the packet", bytes.len() - raw.len),
            );
            self.events.push_back(Event::Rejected(e.to_string()));
            return Err(e);
        }
        match self.stream_id {
            Some(id) if id != raw.stream_id => {
                self.events.push_back(Event::OtherStream(raw.stream_id));
                return Ok(Accepted::Ignored);
            }
            None if raw.kind == PacketKind::Header => self.stream_id = Some(raw.stream_id),
            None => {
                self.events.push_back(Event::NoHeader);
                return Ok(Accepted::Ignored);
            }
            _ => {}
        }
        if let Some(s) = self.seq {
            if raw.seq > s + 1 {
                self.events.push_back(Event::SequenceGap {
                    expected: s + 1,
                    found: raw.seq,
                });
            }
        }
        self.seq = Some(self.seq.map_or(raw.seq, |s| s.max(raw.seq)));
        let r = match raw.kind {
            PacketKind::Header => self.on_header(raw.body, raw.seq),
            PacketKind::Segment => self.on_segment(&raw),
            PacketKind::End => self.on_end(raw.body),
            PacketKind::Redundant => self.on_redundant(&raw),
        };
        if let Err(e) = &r {
            self.events.push_back(Event::Rejected(e.to_string()));
        }
        r
    }

    /// Ends the stream: conceals what is still missing (up to the end
    /// packet's frame count, or the last frame any packet covered) and
    /// releases every remaining frame.
    pub fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        let Some(a) = self.st.as_mut() else {
            return Ok(());
        };
        if a.late_join && !a.started {
            // Joined late and never placed in the stream: no frame is known.
            return Ok(());
        }
        let s_m = a.header.s_m;
        let groups = a.groups.len();
        let have = a.base + a.pending.len();
        // The last period: the end packet's, else the newest one seen.
        let last = match a.end_frames {
            Some(0) => None,
            Some(total) => Some(total.div_ceil(s_m) - 1),
            None => have.checked_sub(1),
        };
        if let Some(last) = last {
            if groups > 0
                && last >= a.base
                && last <= have + max_gap_periods(&self.limits, s_m, &a.groups)
            {
                mark_lost_through(a, (last, groups - 1), &mut self.events)?;
                if let (Some(total), Some(pb)) = (a.end_frames, a.pending.back_mut()) {
                    if pb.period == last && pb.frames.is_none() {
                        pb.frames = Some(total - last * s_m);
                    }
                }
            }
        }
        for g in 0..a.groups.len() {
            conceal_group(a, g, None)?;
        }
        emit(a, &mut self.ready, true);
        Ok(())
    }

    fn on_header(&mut self, body: &[u8], seq: u64) -> Result<Accepted> {
        if let Some(a) = &mut self.st {
            if a.header_body == body || a.header_alt.as_deref() == Some(body) {
                return Ok(Accepted::Header);
            }
            // The other form of the same header (skeleton embedded or by
            // fingerprint): checked once, then known by its bytes.
            if a.header_alt.is_none() {
                let (c, m, per) = super::read_header_body(body)?;
                let (_, m0, per0) = super::read_header_body(&a.header_body)?;
                let parsed = container::read(c, Some(&a.skeleton), &self.limits)?;
                let plain = |h: &Header| Header {
                    skeleton_embedded: false,
                    skeleton_bytes: 0,
                    amc_header: container::keyword_amc_lines(&h.amc_header),
                    ..h.clone()
                };
                if m == m0 && per == per0 && plain(&parsed.header) == plain(&a.header) {
                    a.header_alt = Some(body.to_vec());
                    // A receiver that started at a repeat takes the free-text
                    // lines from the header that embeds the skeleton.
                    if parsed.header.skeleton_embedded {
                        a.header.amc_header = parsed.header.amc_header;
                    }
                    return Ok(Accepted::Header);
                }
            }
            return Err(Error::Mismatch("stream header changed mid-stream".into()));
        }
        let (container_bytes, models_fp, per_packet) = super::read_header_body(body)?;
        // Streams of earlier default models decode with those.
        let legacy = if models_fp == self.models_fp {
            None
        } else {
            Some(legacy_stream_models(models_fp).ok_or_else(|| {
                Error::Mismatch(format!(
                    "stream coded with stream models {models_fp:016x}, decoder has {:016x}",
                    self.models_fp
                ))
            })?)
        };
        let parsed = container::read(container_bytes, self.skeleton.as_ref(), &self.limits)?;
        let h = parsed.header;
        if h.segmentation != crate::Segmentation::Fixed || h.frames != 0 {
            return Err(Error::malformed("stream header of a clip container"));
        }
        if h.smoothing {
            return Err(Error::Unsupported(
                "in-loop filtered rotation tracks in a stream".into(),
            ));
        }
        let skel = parsed.skeleton;
        let db = resolve_database(h.database, self.db)?;
        let clip = ClipParams::new(&h, &skel, db)?;
        let mut layout = MixedLayout::new();
        let models = legacy.as_ref().unwrap_or(&self.models);
        let classes = super::models::joint_classes(&skel, &h.groups);
        let symbols = register_static(&mut layout, models, db, &clip.db_map, &classes)?;
        let cache = self
            .cache
            .filter(|c| db.is_some_and(|d| c.serves(d)) && c.len() == h.s_m);
        let groups = joint_groups(&skel, per_packet);
        let n = skel.joints.len();
        let packet_refs = symbols.packet_refs.then(|| clip.all_joint_refs(&skel));
        self.st = Some(Active {
            header: h,
            header_body: body.to_vec(),
            header_alt: None,
            skeleton: skel,
            layout,
            symbols,
            packet_refs,
            clip,
            cache,
            groups,
            next: (0, 0),
            pending: VecDeque::new(),
            base: 0,
            last_rot: vec![Vec::new(); n],
            last_trans: vec![Vec::new(); n],
            tainted: vec![false; n],
            end_frames: None,
            late_join: seq > 0,
            started: false,
            newest: 0,
            short_period: None,
            short_frames: 0,
            stats: vec![JointStats::default(); n],
            sc: SegScratch::default(),
            coarse: None,
        });
        Ok(Accepted::Header)
    }

    fn on_end(&mut self, body: &[u8]) -> Result<Accepted> {
        let Some(a) = self.st.as_mut() else {
            self.events.push_back(Event::NoHeader);
            return Ok(Accepted::Ignored);
        };
        let total = super::parse_end_body(body, self.limits.max_frames)?;
        let covered = a.short_period.map_or(a.newest * a.header.s_m, |q| {
            q * a.header.s_m + a.short_frames
        });
        let exact = a.short_period.is_some();
        if (a.started && total < covered) || (exact && total != covered) {
            return Err(Error::malformed_at(
                "end packet frame count disagrees with the segments",
                format!("end packet says {total} frames, segments cover {covered}"),
            ));
        }
        if a.end_frames.is_some_and(|e| e != total) {
            return Err(Error::malformed_at(
                "end packets disagree on the frame count",
                format!(
                    "end packet says {total} frames, an earlier one {}",
                    a.end_frames.unwrap_or(0)
                ),
            ));
        }
        a.end_frames = Some(total);
        Ok(Accepted::End)
    }

    fn on_redundant(&mut self, raw: &packet::RawPacket<'_>) -> Result<Accepted> {
        let Some(a) = self.st.as_mut() else {
            self.events.push_back(Event::NoHeader);
            return Ok(Accepted::Ignored);
        };
        let mut r = crate::bytes::ByteReader::new(raw.body);
        let factor = r.bounded("redundancy factor", u64::from(super::MAX_REDUNDANCY))? as u32;
        if factor < 2 {
            return Err(Error::malformed("redundancy factor below 2"));
        }
        // Copies in the period form say once whether their period is short.
        let form = match raw.form {
            Some(packet::SegmentForm::Period) => match r.u8("short flag")? {
                0 => packet::SegmentForm::Period,
                1 => packet::SegmentForm::ShortPeriod,
                _ => return Err(Error::malformed("redundant copies' short flag above 1")),
            },
            _ => packet::SegmentForm::Ranges,
        };
        let n = a.groups.len();
        let count = r.bounded("redundant copies", n as u64)? as usize;
        // Parsed whole before any copy is used, so a damaged packet changes
        // nothing (a copy whose payload does not decode stops there).
        let mut copies = Vec::with_capacity(count);
        for _ in 0..count {
            let body = r.bytes("redundant copy", self.limits.max_packet_bytes as u64)?;
            let b = SegmentBody::parse_form(
                body,
                form,
                a.header.s_m,
                &a.groups,
                self.limits.max_frames,
                a.skeleton.joints.len(),
            )?;
            copies.push(b);
        }
        if r.remaining() != 0 {
            return Err(Error::malformed("bytes after the redundant copies"));
        }
        let mut used = false;
        for b in &copies {
            used |= recover_segment(
                a,
                b,
                factor,
                &self.limits,
                &mut self.events,
                &mut self.ready,
            )?;
        }
        Ok(if used {
            Accepted::Redundant
        } else {
            Accepted::Ignored
        })
    }

    fn on_segment(&mut self, raw: &packet::RawPacket<'_>) -> Result<Accepted> {
        let Some(a) = self.st.as_mut() else {
            self.events.push_back(Event::NoHeader);
            return Ok(Accepted::Ignored);
        };
        let b = packet::segment_body(
            raw,
            a.header.s_m,
            &a.groups,
            self.limits.max_frames,
            a.skeleton.joints.len(),
        )?;
        let Some((p, g)) = validate_segment(a, &b, &mut self.events)? else {
            return Ok(Accepted::Ignored);
        };
        let decoded = decode_segment(a, &b, p, g, &self.limits, None)?;
        // The packet is good: now account for what was lost before it, then
        // commit it.
        account_losses(a, p, g, &self.limits, &mut self.events, &mut self.ready)?;
        commit_segment(a, &b, p, g, decoded)?;
        emit(a, &mut self.ready, false);
        Ok(Accepted::Segment)
    }

    /// Pulls every ready frame into `frames`, within the limits on frames
    /// and frames x channels (a whole-stream decode keeps every frame).
    fn collect(&mut self, frames: &mut Vec<Frame>) -> Result<()> {
        let channels = self
            .st
            .as_ref()
            .map_or(1, |a| a.skeleton.channel_count().max(1));
        while let Some(f) = self.next_frame() {
            let first = frames.first().map_or(f.index, |g| g.index);
            let span = f.index.saturating_sub(first).saturating_add(1);
            if span > self.limits.max_frames
                || span.saturating_mul(channels) > self.limits.max_values
            {
                return Err(Error::LimitExceeded {
                    what: "frames x channels of a whole-stream decode",
                    limit: self.limits.max_values as u64,
                    found: (span as u64).saturating_mul(channels as u64),
                });
            }
            frames.push(f);
        }
        Ok(())
    }

    /// Decodes a whole packet byte string (a packet file): splits it,
    /// pushes every packet, finishes, and collects the frames. Every frame
    /// is kept, so memory is bounded by `Limits::max_values` (frames x
    /// channels) and `max_frames`; lower them for untrusted input.
    pub fn decode_all(mut self, bytes: &[u8]) -> Result<StreamDecoded> {
        let mut frames = Vec::new();
        let mut rejected = 0;
        let max = self.limits.max_packet_bytes;
        for p in packet::PacketReader::new(bytes, max) {
            let ok = match p {
                Ok(p) => self.push_packet(p).is_ok(),
                Err((_, e)) => {
                    self.events.push_back(Event::Rejected(e.to_string()));
                    false
                }
            };
            if !ok {
                rejected += 1;
            }
            self.collect(&mut frames)?;
        }
        self.finish()?;
        self.collect(&mut frames)?;
        let mut events: Vec<Event> = self.events.drain(..).collect();
        let a = self
            .st
            .take()
            .ok_or_else(|| Error::malformed("no stream header in the packets"))?;
        let n = a.skeleton.joints.len();
        let first = frames.first().map_or(0, |f| f.index);
        let first = if a.late_join { first } else { 0 };
        // Frames the streaming interface skips (an outage longer than
        // `max_gap_frames`, or a lost tail) are filled here by holding, up to
        // the end packet's count: a whole-stream decode has the memory anyway,
        // within the frames x channels limit.
        let end = a
            .end_frames
            .unwrap_or_else(|| frames.last().map_or(first, |f| f.index + 1));
        let channels = a.skeleton.channel_count().max(1);
        if end.saturating_sub(first).saturating_mul(channels) > self.limits.max_values {
            return Err(Error::LimitExceeded {
                what: "frames x channels",
                limit: self.limits.max_values as u64,
                found: (end.saturating_sub(first) as u64).saturating_mul(channels as u64),
            });
        }
        let held = |index: usize, like: Option<&Frame>| Frame {
            index,
            rotations: like.map_or_else(|| vec![DQuat::IDENTITY; n], |f| f.rotations.clone()),
            translations: like.map_or_else(|| vec![DVec3::ZERO; n], |f| f.translations.clone()),
            status: vec![JointStatus::Concealed; n],
        };
        let mut filled: Vec<Frame> = Vec::with_capacity(end.saturating_sub(first));
        for f in frames {
            if f.index < first + filled.len() {
                return Err(Error::malformed("frames out of order"));
            }
            while first + filled.len() < f.index {
                let h = held(first + filled.len(), filled.last());
                filled.push(h);
            }
            filled.push(f);
        }
        let tail = first + filled.len();
        while first + filled.len() < end {
            let h = held(first + filled.len(), filled.last());
            filled.push(h);
        }
        if tail < end {
            events.push(Event::Lost {
                frames: tail..end,
                joints: 0..n,
            });
        }
        let frames = filled;
        let mut tracks = Tracks {
            frames: frames.len(),
            fps: a.header.fps,
            rotations: vec![Vec::new(); n],
            translations: vec![Vec::new(); n],
        };
        for (j, joint) in a.skeleton.joints.iter().enumerate() {
            if joint.rotation_dofs() > 0 {
                tracks.rotations[j] = frames.iter().map(|f| f.rotations[j]).collect();
            }
            if joint.has_translation() {
                tracks.translations[j] = frames.iter().map(|f| f.translations[j]).collect();
            }
        }
        let motion = a.header.motion(&a.skeleton, &tracks, first)?;
        let status = frames.into_iter().map(|f| f.status).collect();
        Ok(StreamDecoded {
            header: a.header,
            skeleton: a.skeleton,
            first_frame: first,
            tracks,
            motion,
            status,
            events,
            rejected,
            joints: a.stats,
        })
    }
}

/// A whole decoded packet stream.
#[derive(Debug, Clone)]
pub struct StreamDecoded {
    /// The stream header.
    pub header: Header,
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Index of the first frame decoded (nonzero after a late join).
    pub first_frame: usize,
    /// Rotation and translation tracks.
    pub tracks: Tracks,
    /// The motion in the skeleton's DOFs.
    pub motion: Motion,
    /// Per frame, per joint status.
    pub status: Vec<Vec<JointStatus>>,
    /// Everything noticed, in order.
    pub events: Vec<Event>,
    /// Packets rejected (damaged or malformed).
    pub rejected: usize,
    /// Per-joint segment counts.
    pub joints: Vec<JointStats>,
}
