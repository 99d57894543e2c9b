//! The stream encoder.

use glam::{DQuat, DVec3};
use mocap_entropy::{MixedEncoder, MixedLayout};
use mocap_io::tracks::FrameConverter;
use mocap_io::{AngleUnit, Motion, Skeleton};
use mocap_primitives::Database;
use mocap_residual::StepGrid;

use crate::container::{self, Header};
use crate::encoder::{
    check_motion_header, encode_rotation_segment, encode_translation_segment, last_two, last_two_v,
    JointReport, RotCtx, Scratch, Sink, MARGIN,
};
use crate::error::{Error, Result};
use crate::joint::{grid_for, Dofs};
use crate::settings::{BodyGroup, Segmentation, Settings};
use crate::streams::{database_map, register_static, Streams};

use super::models::{default_stream_models, Recorder, StreamModels};
use super::packet::{self, Packet, PacketKind, SegmentBody};

/// Frame rate and the metadata the decoded file should carry.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    /// Frames per second.
    pub fps: f64,
    /// Seconds per frame as the source states it.
    pub frame_time: f64,
    /// Angle unit of the pushed values.
    pub angle: AngleUnit,
    /// First AMC frame number.
    pub first_frame_number: u64,
    /// AMC header lines.
    pub amc_header: Vec<String>,
}

impl StreamInfo {
    /// The metadata of a motion (its frames are not used).
    pub fn of(m: &Motion) -> Self {
        StreamInfo {
            fps: m.fps,
            frame_time: m.frame_time,
            angle: m.angle,
            first_frame_number: m.first_frame_number,
            amc_header: m.amc_header.clone(),
        }
    }

    /// Plain metadata: `fps`, degrees, AMC frame numbers from 1.
    pub fn with_fps(fps: f64) -> Self {
        StreamInfo {
            fps,
            frame_time: 1.0 / fps,
            angle: AngleUnit::Degrees,
            first_frame_number: 1,
            amc_header: Vec::new(),
        }
    }
}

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
}

impl Default for StreamConfig {
    fn default() -> Self {
        StreamConfig {
            stream_id: 0,
            joints_per_packet: 0,
            header_interval: 32,
        }
    }
}

/// Per-joint constants and state.
#[derive(Debug)]
struct JointEnc {
    dofs: Option<Dofs>,
    has_trans: bool,
    threshold: f64,
    grid: StepGrid,
    db_joint: Option<usize>,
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
    /// Joint groups: skeleton joint index ranges.
    groups: Vec<std::ops::Range<usize>>,
    header_body: Vec<u8>,
    layout: MixedLayout,
    streams: Streams,
    scratch: Scratch,
    out: Vec<Packet>,
    seq: u64,
    /// Frames pushed so far.
    frames: usize,
    /// Frames in the open period.
    open: usize,
    t_pos: f64,
    /// Quantizer grid of translation residuals.
    trans_grid: StepGrid,
    cm: f64,
    recorder: Option<Recorder>,
    payload_bytes: usize,
    finished: bool,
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
        if settings.segmentation != Segmentation::Fixed {
            return Err(Error::InvalidSettings(
                "streams use fixed-run segmentation (zero-crossing needs look-ahead and lengths)"
                    .into(),
            ));
        }
        skeleton.validate()?;
        let mut probe = Motion::new(skeleton.channel_count(), info.fps, info.angle);
        probe.frame_time = info.frame_time;
        probe.amc_header.clone_from(&info.amc_header);
        check_motion_header(&probe)?;
        let db = if settings.use_database { db } else { None };
        let map = database_map(skeleton, db);
        let cm = settings
            .cm_per_unit
            .or_else(|| skeleton.units.cm_per_unit())
            .unwrap_or(1.0);
        let t_pos = settings.t_pos_cm / cm;
        let groups: Vec<BodyGroup> = skeleton
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| settings.body_map.group(i, &j.name))
            .collect();
        let conv = FrameConverter::new(skeleton, info.angle);
        let mut joints = Vec::with_capacity(skeleton.joints.len());
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let threshold = settings.threshold(groups[j]);
            joints.push(JointEnc {
                dofs: conv
                    .has_rotation(j)
                    .then(|| Dofs::new(joint.rotation_axes(), skeleton.convention)),
                has_trans: conv.has_translation(j),
                threshold,
                grid: grid_for(threshold)?,
                db_joint: map[j],
                rot_in: Vec::with_capacity(settings.s_m),
                trans_in: Vec::new(),
                rot_out: Vec::with_capacity(2),
                trans_out: Vec::new(),
                last_step: None,
                last_tstep: None,
                report: JointReport::new(&joint.name, groups[j], threshold),
            });
        }
        let group_ranges = joint_groups(skeleton, config.joints_per_packet);
        let header = Header {
            t_l: settings.t_l,
            t_u_ratio: settings.t_u_ratio,
            t_pos,
            s_m: settings.s_m,
            s_min: settings.s_min,
            residual: settings.residual,
            segmentation: settings.segmentation,
            intra_period: settings.intra_period,
            database: db.map_or(0, Database::fingerprint),
            fps: info.fps,
            frame_time: info.frame_time,
            frames: 0,
            angle: info.angle,
            first_frame_number: info.first_frame_number,
            skeleton_fingerprint: 0,
            skeleton_embedded: settings.embed_skeleton,
            skeleton_bytes: 0,
            amc_header: info.amc_header.clone(),
            groups,
        };
        let (container, _) = container::write(&header, skeleton, &[])?;
        let header_body = super::write_header_body(&container, models.fingerprint(), &config);
        let mut layout = MixedLayout::new();
        let streams = register_static(&mut layout, models, db, &map)?;
        Ok(StreamEncoder {
            db,
            cache: None,
            settings,
            config,
            conv,
            channels: skeleton.channel_count(),
            joints,
            groups: group_ranges,
            header_body,
            layout,
            streams,
            scratch: Scratch::default(),
            out: Vec::new(),
            seq: 0,
            frames: 0,
            open: 0,
            t_pos,
            trans_grid: grid_for(t_pos)?,
            cm,
            recorder: None,
            payload_bytes: 0,
            finished: false,
        })
    }

    /// Shares stretched primitives with other encoders and decoders (see
    /// [`PrimitiveCache`](crate::PrimitiveCache)); used when it was built for
    /// this database and `S_M`.
    #[must_use]
    pub fn with_primitive_cache(mut self, cache: &'d crate::cache::PrimitiveCache) -> Self {
        let ok = self.db.is_some_and(|d| cache.serves(d)) && cache.len() == self.settings.s_m;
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
        let mut n = std::mem::size_of::<Self>() + self.header_body.capacity();
        for j in &self.joints {
            n += std::mem::size_of::<JointEnc>()
                + (j.rot_in.capacity() + j.rot_out.capacity()) * q
                + (j.trans_in.capacity() + j.trans_out.capacity()) * v
                + j.report.name.capacity();
        }
        n
    }

    /// The header packet (also sent before the first segment and every
    /// `header_interval` periods). Takes a sequence number.
    pub fn header_packet(&mut self) -> Packet {
        self.packet(PacketKind::Header, self.header_body.clone(), 0..0, 0..0)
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
        Packet {
            bytes: packet::write(kind, self.config.stream_id, seq, &body),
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
            return Err(Error::Mismatch("push after finish".into()));
        }
        if values.len() != self.channels {
            return Err(Error::Mismatch(format!(
                "frame has {} values, skeleton {} channels",
                values.len(),
                self.channels
            )));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(Error::Mismatch(format!("non-finite channel value {v}")));
        }
        for (k, j) in self.joints.iter_mut().enumerate() {
            j.rot_in.extend(self.conv.rotation(k, values));
            j.trans_in.extend(self.conv.translation(k, values));
        }
        self.frames += 1;
        self.open += 1;
        if self.open == self.settings.s_m {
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
            return Err(Error::Mismatch("finish called twice".into()));
        }
        if self.open > 0 {
            self.close_period()?;
        }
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

    fn close_period(&mut self) -> Result<()> {
        let period = (self.frames - self.open) / self.settings.s_m;
        let due = self.seq == 0
            || (self.config.header_interval > 0 && period % self.config.header_interval == 0);
        if due {
            let h = self.header_packet();
            self.out.push(h);
        }
        let len = self.open;
        let first = self.frames - self.open;
        let intra = self.settings.is_intra(period);
        let groups = std::mem::take(&mut self.groups);
        for g in &groups {
            let mut sink = Sink {
                enc: MixedEncoder::with_layout(self.layout.clone()),
                tally: None,
                rec: self.recorder.take(),
                joint: 0,
            };
            for j in g.clone() {
                self.encode_joint(j, len, intra, &mut sink)?;
            }
            self.recorder = sink.rec.take();
            let mut payload = Vec::new();
            sink.enc.finish_bare_into(&mut payload)?;
            self.payload_bytes += payload.len();
            let mut body = Vec::with_capacity(payload.len() + 8);
            SegmentBody {
                first_frame: first,
                frames: len,
                first_joint: g.start,
                joints: g.len(),
                payload: &payload,
            }
            .write(&mut body);
            let p = self.packet(PacketKind::Segment, body, first..first + len, g.clone());
            self.out.push(p);
        }
        self.groups = groups;
        self.open = 0;
        Ok(())
    }

    fn encode_joint(&mut self, j: usize, len: usize, intra: bool, sink: &mut Sink) -> Result<()> {
        let db = self.db;
        let cache = self.cache;
        let residual = self.settings.residual;
        let (t_pos, cm, trans_grid) = (self.t_pos, self.cm, self.trans_grid);
        let sc = &mut self.scratch;
        let streams = &self.streams;
        let je = self
            .joints
            .get_mut(j)
            .ok_or_else(|| Error::Mismatch(format!("joint {j}")))?;
        sink.joint = j;
        if let Some(dofs) = &je.dofs {
            let ctx = RotCtx {
                dofs,
                send_lengths: false,
                bound: je.threshold - MARGIN,
                db_joint: je.db_joint.and_then(|k| Some((db?, k))),
                cache,
                residual,
                grid: je.grid,
            };
            let (prev, prev2) = if intra {
                (DQuat::IDENTITY, DQuat::IDENTITY)
            } else {
                last_two(&je.rot_out)
            };
            sc.last_step = je.last_step;
            encode_rotation_segment(
                &ctx,
                streams,
                j,
                &je.rot_in[..len.min(je.rot_in.len())],
                prev,
                prev2,
                sink,
                sc,
                &mut je.report,
            )?;
            je.last_step = sc.last_step;
            for (a, b) in je.rot_in.iter().zip(&sc.out) {
                je.report.max_distance = je
                    .report
                    .max_distance
                    .max(mocap_io::rotation::distance(*a, *b));
            }
            super::keep_tail(&mut je.rot_out, &sc.out);
            je.rot_in.clear();
        }
        if je.has_trans {
            let (prev, prev2) = if intra {
                (DVec3::ZERO, DVec3::ZERO)
            } else {
                last_two_v(&je.trans_out)
            };
            sc.last_tstep = je.last_tstep;
            let mut out = Vec::with_capacity(len);
            encode_translation_segment(
                &je.trans_in[..len.min(je.trans_in.len())],
                prev,
                prev2,
                t_pos - MARGIN * t_pos,
                &trans_grid,
                residual,
                streams,
                sink,
                sc,
                &mut out,
            )?;
            je.last_tstep = sc.last_tstep;
            let worst = je
                .trans_in
                .iter()
                .zip(&out)
                .map(|(a, b)| (*a - *b).length() * cm)
                .fold(je.report.max_translation_cm.unwrap_or(0.0), f64::max);
            je.report.max_translation_cm = Some(worst);
            super::keep_tail(&mut je.trans_out, &out);
            je.trans_in.clear();
        }
        Ok(())
    }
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
