//! The stream encoder.

use glam::{DQuat, DVec3};
use mocap_entropy::{MixedEncoder, MixedLayout};
use mocap_io::tracks::FrameConverter;
use mocap_io::{Motion, Skeleton};
use mocap_primitives::Database;

use crate::container;
use crate::core::encode::{Event, FilterInput, Scratch, SegmentEncoder, Sink};
use crate::core::params::{cm_per_unit, encoder_header, ClipInfo, ClipParams};
use crate::core::refs::JointRefs;
use crate::core::report::JointReport;
use crate::core::symbols::{register_static, Symbols};
use crate::core::tally::SymbolKind;
use crate::core::{keep_tail, last_two};
use crate::error::{Error, Result};
use crate::settings::{Segmentation, Settings};

use super::models::{default_stream_models, Recorder, StreamModels};
use super::packet::{self, Packet, PacketKind, PeriodBody};
use std::ops::Range;

/// How a stream is cut into packets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamConfig {
    /// Stream id (several characters may share one channel).
    pub stream_id: u32,
    /// Joints (with channels) per segment packet; 0 = all in one packet per
    /// period. Smaller groups make a loss touch fewer joints at ~16 bytes of
    /// framing per packet.
    pub joints_per_packet: usize,
    /// Repeat the header every this many periods (0: only at the start).
    pub header_interval: usize,
    /// Embed the skeleton in every this-many-th header (0: only the first);
    /// the others carry its fingerprint. A receiver that joins late takes
    /// the skeleton from a file it has or from the next header that embeds
    /// it. Ignored when the settings do not embed the skeleton at all.
    pub skeleton_interval: usize,
    /// Send each segment packet a second time, coded at this many times the
    /// stream's `t_L` (0: not at all; else 2 to 1000), one period later: a
    /// receiver that lost the packet decodes its frames from the copy
    /// (within the coarser bound, `JointStatus::Recovered`) instead of
    /// concealing them. Costs bandwidth (measured in `docs/streaming.md`).
    /// The copies of a period travel in one packet: a
    /// [`JitterBuffer`](super::JitterBuffer) told the packets per period
    /// should count it too.
    pub redundancy: u32,
    /// How packets are framed and checked: one sync byte and a CRC-16 (the
    /// default), or two sync bytes and a CRC32 as earlier versions wrote.
    pub packet_check: packet::PacketCheck,
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            stream_id: 0,
            joints_per_packet: 0,
            header_interval: 32,
            skeleton_interval: 8,
            redundancy: 0,
            packet_check: packet::PacketCheck::Crc16,
        }
    }
}

/// Metadata of a stream: the same as a clip's.
pub type StreamInfo = ClipInfo;

/// Per-joint state (the constants are in the clip parameters).
#[derive(Debug)]
struct JointEnc {
    /// Input frames of the open period.
    rot_in: Vec<DQuat>,
    trans_in: Vec<DVec3>,
    /// Last two decoded frames (the decoder's prediction state).
    rot_out: Vec<DQuat>,
    trans_out: Vec<DVec3>,
    last_step: Option<u32>,
    last_tstep: Option<u32>,
    report: JointReport,
}

/// Encodes frames as they arrive into self-contained packets (see the
/// module docs of [`crate::stream`]).
#[derive(Debug)]
pub struct StreamEncoder<'d> {
    db: Option<&'d Database>,
    cache: Option<&'d crate::cache::PrimitiveCache>,
    settings: Settings,
    config: StreamConfig,
    /// Channel values to rotations and translations, as batch coding converts them.
    conv: FrameConverter,
    channels: usize,
    joints: Vec<JointEnc>,
    /// Per-joint constants, as the decoder derives them from the header.
    clip: ClipParams<'d>,
    /// Joint groups: skeleton joint index ranges.
    groups: Vec<std::ops::Range<usize>>,
    header_body: Vec<u8>,
    /// The header with the skeleton's fingerprint instead of the skeleton
    /// (repeated headers); `None` when the skeleton is never embedded.
    header_ref_body: Option<Vec<u8>>,
    /// Header packets written so far.
    headers: usize,
    layout: MixedLayout,
    symbols: Symbols,
    /// The cross-joint references of the skeleton's joints where the
    /// stream models code packets with them.
    packet_refs: Option<JointRefs>,
    scratch: Scratch,
    out: Vec<Packet>,
    seq: u64,
    /// Frames pushed so far.
    frames: usize,
    /// Frames in the open period.
    open: usize,
    /// Centimetres per skeleton unit (reports).
    cm: f64,
    recorder: Option<Recorder>,
    payload_bytes: usize,
    finished: bool,
    /// The constants of the redundant copies (see
    /// [`StreamConfig::redundancy`]) and their scratch.
    coarse: Option<ClipParams<'d>>,
    coarse_scratch: Scratch,
    /// Segment bodies of the last period's redundant copies, per group,
    /// sent with the next period (frames and joints they cover).
    redundant: Vec<(Vec<u8>, Range<usize>, Range<usize>)>,
}

impl<'d> StreamEncoder<'d> {
    /// An encoder with the default stream models and packet layout. `db` is
    /// used when `settings.use_database` is set. Streams use fixed runs of
    /// `S_M` frames, so there is no look-ahead: a frame leaves in a packet
    /// at most `S_M - 1` frames after it arrives.
    pub fn new(
        db: Option<&'d Database>,
        settings: Settings,
        skeleton: &Skeleton,
        info: StreamInfo,
    ) -> Result<Self> {
        Self::with_options(
            db,
            settings,
            skeleton,
            info,
            StreamConfig::default(),
            &default_stream_models()?,
        )
    }

    /// An encoder with explicit packet layout and models.
    pub fn with_options(
        db: Option<&'d Database>,
        settings: Settings,
        skeleton: &Skeleton,
        info: StreamInfo,
        config: StreamConfig,
        models: &StreamModels,
    ) -> Result<Self> {
        settings.validate()?;
        if settings.search.compensation > 0.0 {
            return Err(Error::InvalidSettings(
                "search.compensation is for containers: a stream codes each period's joints \
                 without the others' decoded output"
                    .into(),
            ));
        }
        if settings.segments.rule != Segmentation::Fixed {
            return Err(Error::InvalidSettings(
                "streams use fixed-run segmentation (zero-crossing needs look-ahead and lengths)"
                    .into(),
            ));
        }
        skeleton.validate()?;
        info.check()?;
        let db = if settings.use_database { db } else { None };
        let mut header = encoder_header(&settings, skeleton, db, &info, 0);
        // A filtered frame waits for the next segment's first one, which a
        // packet does not have: streams are not filtered.
        header.smoothing = false;
        // A packet's joints are coded with the stream models, without
        // cross-joint contexts.
        header.joint_contexts = false;
        let clip = ClipParams::new(&header, skeleton, db)?.searching(settings.search);
        let conv = FrameConverter::new(skeleton, info.angle);
        let joints = clip
            .joints
            .iter()
            .map(|jp| JointEnc {
                rot_in: Vec::with_capacity(settings.segments.s_m),
                trans_in: Vec::new(),
                rot_out: Vec::with_capacity(2),
                trans_out: Vec::new(),
                last_step: None,
                last_tstep: None,
                report: JointReport::new(&jp.name, jp.group, jp.threshold),
            })
            .collect();
        let group_ranges = joint_groups(skeleton, config.joints_per_packet);
        let (container, _) = container::write(&header, skeleton, &[])?;
        let header_body = super::write_header_body(&container, models.fingerprint(), &config);
        let header_ref_body = if header.skeleton_embedded {
            // Free-text AMC lines ride only with the skeleton (they are
            // about 75 B of a repeat's 140 on a CMU clip).
            let by_ref = container::Header {
                skeleton_embedded: false,
                amc_header: container::keyword_amc_lines(&header.amc_header),
                ..header.clone()
            };
            let (c, _) = container::write(&by_ref, skeleton, &[])?;
            Some(super::write_header_body(&c, models.fingerprint(), &config))
        } else {
            None
        };
        let mut layout = MixedLayout::new();
        let classes = super::models::joint_classes(skeleton, &header.groups);
        let symbols = register_static(&mut layout, models, db, &clip.db_map, &classes)?;
        if config.redundancy == 1 || config.redundancy > super::MAX_REDUNDANCY {
            return Err(Error::InvalidSettings(format!(
                "redundancy = {} must be 0 (none) or 2..={}",
                config.redundancy,
                super::MAX_REDUNDANCY
            )));
        }
        let coarse = match config.redundancy {
            0 => None,
            k => Some(
                ClipParams::new(&super::redundant_header(&header, k), skeleton, db)?
                    .searching(settings.search),
            ),
        };
        let packet_refs = symbols.packet_refs.then(|| clip.all_joint_refs(skeleton));
        Ok(StreamEncoder {
            db,
            cache: None,
            cm: cm_per_unit(&settings, skeleton),
            settings,
            config,
            conv,
            channels: skeleton.channel_count(),
            joints,
            clip,
            groups: group_ranges,
            header_body,
            header_ref_body,
            headers: 0,
            layout,
            symbols,
            packet_refs,
            scratch: Scratch::default(),
            out: Vec::new(),
            seq: 0,
            frames: 0,
            open: 0,
            recorder: None,
            payload_bytes: 0,
            finished: false,
            coarse,
            coarse_scratch: Scratch::default(),
            redundant: Vec::new(),
        })
    }

    /// Shares stretched primitives with other encoders and decoders (see
    /// [`PrimitiveCache`](crate::PrimitiveCache)); used when it was built for
    /// this database and `S_M`.
    #[must_use]
    pub fn with_primitive_cache(mut self, cache: &'d crate::cache::PrimitiveCache) -> Self {
        let ok =
            self.db.is_some_and(|d| cache.serves(d)) && cache.len() == self.settings.segments.s_m;
        if ok {
            self.cache = Some(cache);
        }
        self
    }

    /// Records symbol statistics (for training stream models).
    pub(crate) fn record(&mut self) {
        self.recorder = Some(Recorder::default());
    }

    /// The recorded statistics.
    pub(crate) fn take_recorder(&mut self) -> Option<Recorder> {
        self.recorder.take()
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Channel values per frame (the skeleton's channels).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Frames held, waiting for their period to close (at most `S_M - 1`
    /// after a push returns).
    pub fn buffered_frames(&self) -> usize {
        self.open
    }

    /// Entropy-coded bytes emitted so far (segment payloads, without packet
    /// framing).
    pub fn payload_bytes(&self) -> usize {
        self.payload_bytes
    }

    /// Per-joint figures so far (estimated bits are not tracked: zero).
    pub fn joint_reports(&self) -> Vec<JointReport> {
        self.joints.iter().map(|j| j.report.clone()).collect()
    }

    /// Bytes of per-stream state held (buffers and constants, not the shared
    /// database or models).
    pub fn state_bytes(&self) -> usize {
        let q = std::mem::size_of::<DQuat>();
        let v = std::mem::size_of::<DVec3>();
        let mut n = std::mem::size_of::<Self>()
            + self.header_body.capacity()
            + self.header_ref_body.as_ref().map_or(0, Vec::capacity);
        for j in &self.joints {
            n += std::mem::size_of::<JointEnc>()
                + (j.rot_in.capacity() + j.rot_out.capacity()) * q
                + (j.trans_in.capacity() + j.trans_out.capacity()) * v
                + j.report.name.capacity();
        }
        n
    }

    /// The header packet (also sent before the first segment and every
    /// `header_interval` periods). Takes a sequence number. The first one,
    /// and every `skeleton_interval`-th after it, embeds the skeleton (when
    /// the settings embed it); the others carry its fingerprint.
    pub fn header_packet(&mut self) -> Packet {
        let every = self.config.skeleton_interval;
        let full = self.headers == 0 || (every > 0 && self.headers % every == 0);
        self.headers += 1;
        let body = match &self.header_ref_body {
            Some(r) if !full => r.clone(),
            _ => self.header_body.clone(),
        };
        self.packet(PacketKind::Header, body, 0..0, 0..0)
    }

    fn packet(
        &mut self,
        kind: PacketKind,
        body: Vec<u8>,
        frames: std::ops::Range<usize>,
        joints: std::ops::Range<usize>,
    ) -> Packet {
        let seq = self.seq;
        self.seq += 1;
        let check = self.config.packet_check;
        Packet {
            // Segment packets and copies name their period and group (the
            // period form).
            bytes: if kind == PacketKind::Segment {
                let short = frames.len() < self.settings.segments.s_m;
                packet::write_period(self.config.stream_id, seq, short, &body, check)
            } else if kind == PacketKind::Redundant {
                packet::write_period_copies(self.config.stream_id, seq, &body, check)
            } else {
                packet::write(kind, self.config.stream_id, seq, &body, check)
            },
            kind,
            stream_id: self.config.stream_id,
            seq,
            frames,
            joints,
        }
    }

    /// Adds one frame of channel values (skeleton channel order, the
    /// stream's angle unit) and returns the packets that became ready: none
    /// until a period of `S_M` frames closes, then one per joint group (after
    /// a header packet when one is due).
    pub fn push_frame(&mut self, values: &[f64]) -> Result<std::vec::Drain<'_, Packet>> {
        if self.finished {
            return Err(Error::Misuse("push after finish"));
        }
        check_frame(values, self.channels)?;
        for (k, j) in self.joints.iter_mut().enumerate() {
            j.rot_in.extend(self.conv.rotation(k, values));
            j.trans_in.extend(self.conv.translation(k, values));
        }
        self.frames += 1;
        self.open += 1;
        if self.open == self.settings.segments.s_m {
            self.close_period()?;
        }
        Ok(self.out.drain(..))
    }

    /// Encodes a whole motion frame by frame and returns every packet,
    /// ending with the end packet.
    pub fn encode_motion(mut self, motion: &Motion) -> Result<Vec<Packet>> {
        let mut all = Vec::new();
        for f in 0..motion.frame_count() {
            let fr = motion.frame(f).unwrap_or(&[]);
            all.extend(self.push_frame(fr)?);
        }
        all.extend(self.finish()?);
        Ok(all)
    }

    /// Closes the last, shorter period and returns the remaining packets and
    /// the end packet.
    pub fn finish(&mut self) -> Result<Vec<Packet>> {
        if self.finished {
            return Err(Error::Misuse("finish called twice"));
        }
        if self.open > 0 {
            self.close_period()?;
        }
        self.send_redundant();
        if self.seq == 0 {
            let h = self.header_packet();
            self.out.push(h);
        }
        let mut w = crate::bytes::ByteWriter::default();
        w.varint(self.frames as u64);
        let end = self.packet(PacketKind::End, w.buf, 0..0, 0..0);
        self.out.push(end);
        self.finished = true;
        Ok(std::mem::take(&mut self.out))
    }

    /// Sends the redundant copies of the last period, every group's in one
    /// packet (a copy packet per group would cost as much framing again).
    fn send_redundant(&mut self) {
        let copies = std::mem::take(&mut self.redundant);
        let (Some(first), Some(last)) = (copies.first(), copies.last()) else {
            return;
        };
        let frames = first.1.clone();
        let joints = first.2.start..last.2.end;
        let mut w = crate::bytes::ByteWriter::default();
        w.varint(u64::from(self.config.redundancy));
        // Whether the copies' period is short (their bodies say how short).
        w.u8(u8::from(frames.len() < self.settings.segments.s_m));
        w.varint(copies.len() as u64);
        for (body, _, _) in &copies {
            w.bytes(body);
        }
        let p = self.packet(PacketKind::Redundant, w.buf, frames, joints);
        self.out.push(p);
    }

    /// Codes the redundant copies of the open period's `len` frames of
    /// every joint group (before the period is coded: coding consumes the
    /// input frames).
    fn code_redundant(
        &mut self,
        groups: &[Range<usize>],
        len: usize,
        first: usize,
        period: usize,
    ) -> Result<()> {
        let Some(clip) = self.coarse.as_ref() else {
            return Ok(());
        };
        let coder = SegmentEncoder {
            clip,
            cache: None,
            symbols: &self.symbols,
        };
        let sc = &mut self.coarse_scratch;
        let intra = clip.is_intra(period);
        let s_m = self.settings.segments.s_m;
        for (gi, g) in groups.iter().enumerate() {
            let mut sink = Sink::new(MixedEncoder::with_layout(self.layout.clone()))
                .with_refs(self.packet_refs.as_ref().map(|r| r.within(g.clone())));
            // Copies are coded with the class models.
            if let Some((flag, _)) = &self.symbols.pooled {
                sink.push(SymbolKind::Mode, *flag, 0)?;
            }
            for j in g.clone() {
                let (Some(jp), Some(je)) = (clip.joints.get(j), self.joints.get(j)) else {
                    return Err(Error::internal("joint group beyond the skeleton"));
                };
                sink.joint = j;
                // A report nobody reads: the copies are not the stream.
                let mut rep = JointReport::new(&jp.name, jp.group, jp.threshold);
                // Predicted from the stream's own decoded frames.
                let (rprev, tprev) = je.prediction(intra);
                if jp.rot.is_some() {
                    sc.last_step = None;
                    let seg = &je.rot_in[..len.min(je.rot_in.len())];
                    let filt = stream_filter(None);
                    coder.rotation(j, seg, rprev, 0, &filt, &mut sink, sc, &mut rep)?;
                }
                if jp.translation {
                    sc.last_tstep = None;
                    let seg = &je.trans_in[..len.min(je.trans_in.len())];
                    coder.translation(seg, tprev, &mut sink, sc)?;
                }
            }
            let mut payload = Vec::new();
            sink.enc.finish_bare_unsized_into(&mut payload)?;
            let body = period_body(period, gi, groups.len(), len, s_m, &payload);
            self.redundant.push((body, first..first + len, g.clone()));
        }
        Ok(())
    }

    fn close_period(&mut self) -> Result<()> {
        // The previous period's copies go first: a receiver that lost one of
        // its packets has the copy before this period's packet of the group
        // makes it conceal.
        self.send_redundant();
        let period = (self.frames - self.open) / self.settings.segments.s_m;
        let due = self.seq == 0
            || (self.config.header_interval > 0 && period % self.config.header_interval == 0);
        if due {
            let h = self.header_packet();
            self.out.push(h);
        }
        let len = self.open;
        let first = self.frames - self.open;
        let groups = std::mem::take(&mut self.groups);
        if let Err(e) = self.code_redundant(&groups, len, first, period) {
            self.groups = groups;
            return Err(e);
        }
        // The first error in joint order, as coding joint by joint gives.
        let mut logs = Vec::with_capacity(self.joints.len());
        for l in self.encode_joints(&groups, len, period) {
            match l.transpose() {
                Ok(events) => logs.push(events),
                Err(e) => {
                    self.groups = groups;
                    return Err(e);
                }
            }
        }
        let s_m = self.settings.segments.s_m;
        for (gi, g) in groups.iter().enumerate() {
            let refs = || self.packet_refs.as_ref().map(|r| r.within(g.clone()));
            let mut sink =
                Sink::new(MixedEncoder::with_layout(self.layout.clone())).with_refs(refs());
            sink.rec = self.recorder.take();
            let pooled = self.symbols.pooled.as_ref();
            if let Some((flag, _)) = pooled {
                sink.push(SymbolKind::Mode, *flag, 0)?;
            }
            let mut events = Vec::with_capacity(g.len());
            for j in g.clone() {
                match logs.get(j) {
                    Some(Some(e)) => events.push((j, e)),
                    _ => return Err(Error::internal("joint group beyond the skeleton")),
                }
            }
            for &(j, e) in &events {
                sink.replay(j, e)?;
            }
            self.recorder = sink.rec.take();
            let mut payload = Vec::new();
            sink.enc.finish_bare_unsized_into(&mut payload)?;
            // The pooled models where they code the packet smaller (a
            // skeleton unlike the training clips').
            if let Some((flag, p)) = pooled {
                let mut alt =
                    Sink::new(MixedEncoder::with_layout(self.layout.clone())).with_refs(refs());
                alt.push(SymbolKind::Mode, *flag, 1)?;
                for &(j, e) in &events {
                    alt.replay_into(j, e, &self.symbols, p)?;
                }
                let mut other = Vec::new();
                alt.enc.finish_bare_unsized_into(&mut other)?;
                if other.len() < payload.len() {
                    payload = other;
                }
            }
            self.payload_bytes += payload.len();
            let body = period_body(period, gi, groups.len(), len, s_m, &payload);
            let p = self.packet(PacketKind::Segment, body, first..first + len, g.clone());
            self.out.push(p);
        }
        self.groups = groups;
        self.open = 0;
        Ok(())
    }

    /// Codes the open period of every joint in `groups` into a log of its
    /// symbols, per skeleton joint (`None`: in no group). Joints are coded
    /// independently, in parallel on the caller's rayon pool with the
    /// `parallel` feature; the logs are replayed in joint order, so the
    /// bytes do not depend on the pool.
    fn encode_joints(
        &mut self,
        groups: &[std::ops::Range<usize>],
        len: usize,
        period: usize,
    ) -> Vec<Option<Result<Vec<Event>>>> {
        let coder = SegmentEncoder {
            clip: &self.clip,
            cache: self.cache,
            symbols: &self.symbols,
        };
        let cm = self.cm;
        let grouped = |j: usize| groups.iter().any(|g| g.contains(&j));
        let work = |j: usize, je: &mut JointEnc, sc: &mut Scratch| {
            grouped(j).then(|| {
                let mut sink = Sink::logging();
                sink.joint = j;
                code_joint(&coder, j, je, len, period, cm, &mut sink, sc).map(|()| sink.into_log())
            })
        };
        #[cfg(feature = "parallel")]
        if rayon::current_num_threads() > 1 {
            use rayon::prelude::*;
            // Scratch buffers per worker; on one thread the encoder's own.
            return self
                .joints
                .par_iter_mut()
                .enumerate()
                .map_init(Scratch::default, |sc, (j, je)| work(j, je, sc))
                .collect();
        }
        let sc = &mut self.scratch;
        self.joints
            .iter_mut()
            .enumerate()
            .map(|(j, je)| work(j, je, sc))
            .collect()
    }
}

impl JointEnc {
    /// The prediction state of the joint's next period: its last two
    /// decoded rotations and translations, or an intra segment's.
    fn prediction(&self, intra: bool) -> ((DQuat, DQuat), (DVec3, DVec3)) {
        if intra {
            (
                (DQuat::IDENTITY, DQuat::IDENTITY),
                (DVec3::ZERO, DVec3::ZERO),
            )
        } else {
            (
                last_two(&self.rot_out, DQuat::IDENTITY),
                last_two(&self.trans_out, DVec3::ZERO),
            )
        }
    }
}

/// Checks one frame of channel values: `channels` finite values.
pub(crate) fn check_frame(values: &[f64], channels: usize) -> Result<()> {
    if values.len() != channels {
        return Err(Error::Mismatch(format!(
            "frame has {} values, skeleton {channels} channels",
            values.len(),
        )));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(Error::Mismatch(format!("non-finite channel value {v}")));
    }
    Ok(())
}

/// The seam inputs of a stream segment: streams are not filtered (see
/// `core::filter`); an intra segment's blend continues `blend_from`.
fn stream_filter(blend_from: Option<(DQuat, DQuat)>) -> FilterInput<'static> {
    FilterInput {
        prev: None,
        seam: false,
        orig_prev: DQuat::IDENTITY,
        blend_from,
    }
}

/// The period-form body of `len` frames of `period`, group `group` of
/// `groups`, in a stream of `s_m` frames per period.
fn period_body(
    period: usize,
    group: usize,
    groups: usize,
    len: usize,
    s_m: usize,
    payload: &[u8],
) -> Vec<u8> {
    let mut body = Vec::with_capacity(payload.len() + 4);
    PeriodBody {
        period,
        group,
        short: (len < s_m).then_some(len),
        payload,
    }
    .write(groups, &mut body);
    body
}

/// Codes joint `j`'s open period (rotation and translation) into `sink`,
/// updating its prediction state and report.
#[allow(clippy::too_many_arguments)]
fn code_joint(
    coder: &SegmentEncoder<'_, '_>,
    j: usize,
    je: &mut JointEnc,
    len: usize,
    period: usize,
    cm: f64,
    sink: &mut Sink,
    sc: &mut Scratch,
) -> Result<()> {
    let intra = coder.clip.is_intra(period);
    let jp = coder
        .clip
        .joints
        .get(j)
        .ok_or_else(|| Error::internal("joint group beyond the skeleton"))?;
    let (rprev, tprev) = je.prediction(intra);
    if jp.rot.is_some() {
        sc.last_step = je.last_step;
        let seg = &je.rot_in[..len.min(je.rot_in.len())];
        let blend = coder.clip.blend_frames(period);
        let filt = stream_filter(
            coder
                .clip
                .intra_blended(period)
                .then(|| last_two(&je.rot_out, DQuat::IDENTITY)),
        );
        coder.rotation(j, seg, rprev, blend, &filt, sink, sc, &mut je.report)?;
        je.last_step = sc.last_step;
        for (a, b) in je.rot_in.iter().zip(&sc.out) {
            je.report.max_distance = je
                .report
                .max_distance
                .max(mocap_io::rotation::distance(*a, *b));
        }
        keep_tail(&mut je.rot_out, &sc.out);
        je.rot_in.clear();
    }
    if jp.translation {
        sc.last_tstep = je.last_tstep;
        coder.translation(&je.trans_in[..len.min(je.trans_in.len())], tprev, sink, sc)?;
        je.last_tstep = sc.last_tstep;
        let worst = je
            .trans_in
            .iter()
            .zip(&sc.tout)
            .map(|(a, b)| (*a - *b).length() * cm)
            .fold(je.report.max_translation_cm.unwrap_or(0.0), f64::max);
        je.report.max_translation_cm = Some(worst);
        keep_tail(&mut je.trans_out, &sc.tout);
        je.trans_in.clear();
    }
    Ok(())
}

/// The joint groups of a skeleton: joints with channels, in order, in runs of
/// `per_packet` (0: all), as index ranges (a range may span channel-less
/// joints in between, which code nothing).
pub fn joint_groups(skel: &Skeleton, per_packet: usize) -> Vec<std::ops::Range<usize>> {
    let with: Vec<usize> = skel
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| !j.channels.is_empty())
        .map(|(i, _)| i)
        .collect();
    if with.is_empty() {
        return Vec::new();
    }
    let per = if per_packet == 0 {
        with.len()
    } else {
        per_packet
    };
    with.chunks(per)
        .map(|c| {
            let a = c.first().copied().unwrap_or(0);
            let b = c.last().copied().unwrap_or(0) + 1;
            a..b
        })
        .collect()
}
