//! `mocap encode`: a clip into an `.mcz` container or, with `--stream`, a
//! packet file, with its size and error figures.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use mocap_codec::primitives::Database;
use mocap_codec::settings::BodyGroup;
use mocap_codec::stream::{
    default_stream_models, joint_groups, Packet, PacketKind, StreamConfig, StreamEncoder,
    StreamInfo,
};
use mocap_codec::SymbolKind as Kind;
use mocap_codec::{
    Encoder, JointReport, Report, ResidualMode, Settings, StreamDecoder, WorstErrors,
};
use mocap_io::clip;
use mocap_io::smoothness;
use mocap_io::tracks::Tracks;

use crate::batch::{self, BatchArgs};
use crate::batch_cmds;
use crate::codec_args::{CodecArgs, Target};
use crate::common::{self, bits_per_frame, num, percent, ratio};
use crate::packets;

/// Options of `mocap encode`.
#[derive(Args, Debug)]
pub(crate) struct EncodeArgs {
    /// Input `.amc`, `.bvh`, `.glb` or `.gltf`; several files or
    /// directories (walked for those extensions) select batch mode.
    #[arg(required = true, value_name = "INPUT")]
    pub(crate) inputs: Vec<PathBuf>,
    /// Output: an `.mcz` container, or with `--stream` a packet file; in
    /// batch mode a directory that mirrors the input tree.
    #[arg(short, long, value_name = "OUT")]
    pub(crate) output: PathBuf,
    /// Skeleton of an AMC input (default: found next to it).
    #[arg(long)]
    pub(crate) asf: Option<PathBuf>,
    /// Frame rate of an AMC input (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    pub(crate) fps: Option<f64>,
    /// The animation of a glTF input (`.glb`, `.gltf`), by name or index
    /// (default: the first).
    #[arg(long, value_name = "NAME|INDEX")]
    pub(crate) animation: Option<String>,
    /// Also print where the bits go: per joint (segments, share of segments
    /// with a residual and with a primitive predictor, estimated bits per
    /// frame and share) and per kind of symbol. Bits are the encoder's
    /// estimates from its symbol statistics; the real payload is shown next
    /// to their total.
    #[arg(long, conflicts_with = "stream")]
    pub(crate) report: bool,
    /// Write a packet file (the real-time stream: header, segment and end
    /// packets, concatenated) instead of a container.
    #[arg(long)]
    pub(crate) stream: bool,
    /// Joints (with channels) per segment packet; 0 = all joints in one
    /// packet per period.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "stream")]
    joints_per_packet: usize,
    /// Repeat the header packet every N periods so a receiver may join late
    /// (0: only at the start).
    #[arg(
        long,
        value_name = "N",
        default_value_t = StreamConfig::default().header_interval,
        requires = "stream"
    )]
    header_interval: usize,
    /// Embed the skeleton in every N-th header packet (0: only the first);
    /// the others carry its fingerprint.
    #[arg(
        long,
        value_name = "N",
        default_value_t = StreamConfig::default().skeleton_interval,
        requires = "stream"
    )]
    skeleton_interval: usize,
    /// Send every segment packet again one period later, coded at K times
    /// t_L, so a receiver that lost it decodes the copy instead of
    /// concealing (0: off; costs bandwidth, see docs/streaming.md).
    #[arg(
        long,
        value_name = "K",
        default_value_t = StreamConfig::default().redundancy,
        requires = "stream"
    )]
    redundancy: u32,
    /// Frame packets with two sync bytes and a CRC32, as earlier versions
    /// did, instead of one sync byte and a CRC-16 (3 bytes more per packet).
    #[arg(long, requires = "stream")]
    crc32: bool,
    /// Stream id written in every packet.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "stream")]
    stream_id: u32,
    /// Threads that code one clip's joints (0: one per core). The output
    /// is the same for any count; in batch mode clips run on `--jobs`
    /// threads and their joints share them.
    #[arg(long, value_name = "N", default_value_t = 0)]
    threads: usize,
    #[command(flatten)]
    pub(crate) batch: BatchArgs,
    // Last: its help heading would also cover any option declared after it.
    #[command(flatten)]
    pub(crate) codec: CodecArgs,
}

impl EncodeArgs {
    /// The input of single-file mode.
    fn input(&self) -> &Path {
        &self.inputs[0]
    }
}

pub(crate) fn run(a: &EncodeArgs) -> Result<()> {
    if batch::is_batch(&a.inputs, &a.output) {
        return batch_cmds::encode(a);
    }
    a.batch.check_single()?;
    let c = common::load_with(a.input(), a.asf.as_deref(), a.fps, a.animation.as_deref())?;
    let (skel, motion) = (&c.skeleton, &c.motion);
    let (cm, cm_origin) = common::cm_per_unit(a.codec.cm_per_unit, skel)?;
    let chosen = common::choose_database(&a.codec.db)?;
    let (db, db_line) = common::fitted_database(&chosen, skel, a.input())?;
    let settings = a.codec.settings(if a.stream {
        Target::Stream
    } else {
        Target::Container
    })?;
    let scale = Scale {
        cm,
        origin: cm_origin,
    };
    if a.stream {
        return run_stream(a, &c, db, settings, &db_line, &scale);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start the encoder's threads")?;
    let enc = Encoder::new(db, settings.clone()).context("bad encoder settings")?;
    let enc = pool
        .install(|| enc.encode(skel, motion))
        .with_context(|| format!("cannot encode {}", a.input().display()))?;
    std::fs::write(&a.output, &enc.bytes)
        .with_context(|| format!("cannot write {}", a.output.display()))?;

    let r = &enc.report;
    print_input(a, &c, r.frames, &db_line, r.raw_bytes);
    println!(
        "payload:   {} B, ratio {} vs raw, {:.1} bits/frame",
        r.payload_bytes,
        ratio(r.raw_bytes, r.payload_bytes),
        bits_per_frame(r.payload_bytes, r.frames)
    );
    let skel_note = if settings.embed_skeleton {
        format!("skeleton embedded, {} B", r.skeleton_bytes)
    } else {
        "skeleton by fingerprint".to_string()
    };
    println!(
        "total:     {} B, ratio {} vs raw, {:.1} bits/frame ({skel_note})",
        r.total_bytes,
        ratio(r.raw_bytes, r.total_bytes),
        bits_per_frame(r.total_bytes, r.frames)
    );
    if settings.intra_period > 0 {
        println!("intra:     {}", intra_note(settings.intra_period));
    }
    let translation = r
        .joints
        .iter()
        .any(|j| j.max_translation_cm.is_some())
        .then_some(r.max_translation_cm);
    print_errors(
        &settings,
        r.max_distance_lower,
        r.max_distance_upper,
        translation,
        &scale,
    );
    print_smoothness(&c, &enc.decoded, &settings, &scale)?;
    if a.report {
        print_report(r);
    }
    println!("wrote {}", a.output.display());
    Ok(())
}

/// Centimetres per skeleton unit and where the figure came from.
struct Scale {
    cm: f64,
    origin: &'static str,
}

/// The lines every encoding starts with: input, database, raw size.
fn print_input(a: &EncodeArgs, c: &clip::Clip, frames: usize, db_line: &str, raw: u64) {
    let skel = &c.skeleton;
    println!(
        "input:     {} ({}, {} joints, {frames} frames at {} fps)",
        a.input().display(),
        c.format,
        skel.joints.len(),
        num(c.motion.fps)
    );
    println!("database:  {db_line}");
    println!(
        "raw:       {raw} B ({} DOF values x 4 B x {frames} frames)",
        skel.channel_count()
    );
}

/// What an intra period means for losses.
fn intra_note(period: usize) -> String {
    match period {
        0 => "only the first segment of a track is coded on its own (intra period 0)".into(),
        1 => "every segment coded on its own (intra period 1): a lost packet costs only its frames"
            .into(),
        n => format!(
            "every {n}th segment coded on its own (intra period {n}): a loss drifts into \
             later segments until the next one"
        ),
    }
}

/// The largest errors per body group, with the bounds they are held to.
fn print_errors(
    settings: &Settings,
    lower: f64,
    upper: f64,
    translation_cm: Option<f64>,
    scale: &Scale,
) {
    let bounded = settings.residual == ResidualMode::Bounded;
    let bound = |b: String| {
        if bounded {
            b
        } else {
            format!("{b}, not enforced")
        }
    };
    println!(
        "max d lower: {lower:.6} (t_L {})",
        bound(format!("{}", settings.thresholds.t_l))
    );
    println!(
        "max d upper: {upper:.6} (t_U {})",
        bound(format!("{}", settings.threshold(BodyGroup::Upper)))
    );
    if let Some(t) = translation_cm {
        println!(
            "max translation: {t:.6} cm (t_pos {}; {} cm per unit from {})",
            bound(format!("{} cm", settings.thresholds.t_pos_cm)),
            num(scale.cm),
            scale.origin
        );
    }
}

/// `mocap encode --stream`: frames pushed one by one into a stream encoder,
/// the packets concatenated into a packet file.
fn run_stream(
    a: &EncodeArgs,
    c: &clip::Clip,
    db: Option<&Database>,
    settings: Settings,
    db_line: &str,
    scale: &Scale,
) -> Result<()> {
    let (skel, motion) = (&c.skeleton, &c.motion);
    let (packets, payload, reports) = stream_packets(a, a.input(), c, db, &settings)?;
    let bytes: Vec<u8> = packets
        .iter()
        .flat_map(|p| p.bytes.iter().copied())
        .collect();
    std::fs::write(&a.output, &bytes)
        .with_context(|| format!("cannot write {}", a.output.display()))?;

    let frames = motion.frame_count();
    let raw = motion.raw_bytes();
    print_input(a, c, frames, db_line, raw);
    let count = |k: PacketKind| packets.iter().filter(|p| p.kind == k).count();
    let (headers, segments, ends) = (
        count(PacketKind::Header),
        count(PacketKind::Segment),
        count(PacketKind::End),
    );
    let groups = joint_groups(skel, a.joints_per_packet).len();
    let layout = if a.joints_per_packet == 0 {
        "all joints in one packet per period".to_string()
    } else {
        format!(
            "{} joints per packet, {} per period",
            a.joints_per_packet,
            common::plural(groups, "packet")
        )
    };
    let repeat = crate::codec_args::header_note(a.header_interval);
    println!(
        "packets:   {} ({headers} header, {segments} segment, {ends} end), stream id {}; {layout}; {repeat}",
        packets.len(),
        a.stream_id
    );
    let header_bytes: usize = packets
        .iter()
        .filter(|p| p.kind == PacketKind::Header)
        .map(|p| p.bytes.len())
        .sum();
    let total = bytes.len();
    let framing = total.saturating_sub(payload + header_bytes);
    println!(
        "payload:   {payload} B in segment packets, ratio {} vs raw, {:.1} bits/frame",
        ratio(raw, payload),
        bits_per_frame(payload, frames)
    );
    println!(
        "total:     {total} B, ratio {} vs raw, {:.1} bits/frame",
        ratio(raw, total),
        bits_per_frame(total, frames)
    );
    let first = packets.first().map(|p| p.bytes.as_slice()).unwrap_or(&[]);
    let skel_note = match packets::read_header(first, Some(skel)) {
        Ok(h) if h.header.skeleton_embedded => {
            format!("skeleton embedded, {} B of each", h.header.skeleton_bytes)
        }
        _ => "skeleton by fingerprint".to_string(),
    };
    println!(
        "bytes:     segments {payload} B (entropy-coded payload), headers {header_bytes} B \
         ({}; {skel_note}), framing {framing} B (sync, kind, ids, lengths, \
         periods, CRC; end packet)",
        common::plural(headers, "packet")
    );
    println!("intra:     {}", intra_note(settings.intra_period));
    println!(
        "delay:     a frame leaves at most S_M - 1 = {} frames ({:.3} s at {} fps) after it arrives",
        settings.segments.s_m - 1,
        (settings.segments.s_m - 1) as f64 / motion.fps,
        num(motion.fps)
    );
    let worst = WorstErrors::of(&reports);
    print_errors(
        &settings,
        worst.lower,
        worst.upper,
        worst.translation_cm,
        scale,
    );
    // Measured on what a receiver decodes from the packets just written;
    // without an embedded skeleton they do not decode on their own.
    match StreamDecoder::new(db).and_then(|d| d.decode_all(&bytes)) {
        Ok(decoded) => print_smoothness(c, &decoded.tracks, &settings, scale)?,
        Err(e) => println!("smoothness: not measured (the packets do not decode alone: {e})"),
    }
    println!("wrote {}", a.output.display());
    Ok(())
}

/// The packets of a clip pushed frame by frame through a stream encoder,
/// the payload bytes and the per-joint figures.
pub(crate) fn stream_packets(
    a: &EncodeArgs,
    input: &Path,
    c: &clip::Clip,
    db: Option<&Database>,
    settings: &Settings,
) -> Result<(Vec<Packet>, usize, Vec<JointReport>)> {
    let (skel, motion) = (&c.skeleton, &c.motion);
    let config = StreamConfig {
        stream_id: a.stream_id,
        joints_per_packet: a.joints_per_packet,
        header_interval: a.header_interval,
        skeleton_interval: a.skeleton_interval,
        redundancy: a.redundancy,
        packet_check: crate::codec_args::packet_check(a.crc32),
    };
    let models = default_stream_models().context("cannot load the stream models")?;
    let mut enc = StreamEncoder::with_options(
        db,
        settings.clone(),
        skel,
        StreamInfo::of(motion),
        config,
        &models,
    )
    .context("bad stream settings")?;
    let mut packets: Vec<Packet> = Vec::new();
    let fail = || format!("cannot encode {}", input.display());
    for f in 0..motion.frame_count() {
        let frame = motion.frame(f).unwrap_or(&[]);
        packets.extend(enc.push_frame(frame).with_context(fail)?);
    }
    packets.extend(enc.finish().with_context(fail)?);
    Ok((packets, enc.payload_bytes(), enc.joint_reports()))
}

/// Acceleration and error-jump figures of the decoded tracks against the
/// original (world joint origins and tips, `cm` per unit), seams every
/// `s_m` frames.
pub(crate) fn measure_smoothness(
    c: &clip::Clip,
    decoded: &Tracks,
    s_m: usize,
    cm: f64,
) -> Result<smoothness::Smoothness> {
    let original = smoothness::points(&c.skeleton, &c.motion, cm)?;
    let points = smoothness::points_of_tracks(&c.skeleton, decoded, cm)?;
    smoothness::measure(&original, &points, s_m).context("cannot measure the decoded motion")
}

/// Prints [`measure_smoothness`].
fn print_smoothness(
    c: &clip::Clip,
    decoded: &Tracks,
    settings: &Settings,
    scale: &Scale,
) -> Result<()> {
    let s = measure_smoothness(c, decoded, settings.segments.s_m, scale.cm)?;
    let a = &s.accel.all;
    println!(
        "accel p99:   ratio {:.4} (decoded {:.4} / original {:.4} cm/frame^2; seams {:.4}, inside {:.4})",
        a.ratio(),
        a.decoded_p99,
        a.original_p99,
        s.accel.seams.ratio(),
        s.accel.inside.ratio()
    );
    let j = &s.jump;
    println!(
        "error jump:  p99 {:.4} cm (seams {:.4} / inside {:.4}), max {:.4} cm; seam/inside {:.3} \
         (mean largest jump per frame, seams every {} frames)",
        j.all.p99,
        j.seams.p99,
        j.inside.p99,
        j.all.max,
        s.seam_inside_ratio(),
        settings.segments.s_m
    );
    Ok(())
}

/// The per-joint and per-kind tables of estimated bits.
fn print_report(r: &Report) {
    let frames = r.frames.max(1) as f64;
    let est_total: f64 = r
        .joints
        .iter()
        .map(|j| j.estimated_bits.iter().sum::<f64>())
        .sum();
    let width = r
        .joints
        .iter()
        .map(|j| j.name.len())
        .max()
        .unwrap_or(5)
        .max(5);
    println!();
    println!(
        "{:<width$}  {:<5}  {:>8}  {:>8}  {:>9}  {:>8}  {:>10}  {:>6}",
        "joint", "group", "segments", "residual", "primitive", "filtered", "bits/frame", "share"
    );
    for j in &r.joints {
        let bits: f64 = j.estimated_bits.iter().sum();
        if j.segments == 0 && bits == 0.0 {
            continue; // no channels: nothing coded
        }
        let group = match j.group {
            BodyGroup::Lower => "lower",
            BodyGroup::Upper => "upper",
        };
        let segs = j.segments as f64;
        println!(
            "{:<width$}  {group:<5}  {:>8}  {:>8}  {:>9}  {:>8}  {:>10.2}  {:>6}",
            j.name,
            j.segments,
            percent(j.residual_segments as f64, segs),
            percent(j.primitive_segments as f64, segs),
            percent(j.filtered_segments as f64, segs),
            bits / frames,
            percent(bits, est_total)
        );
    }
    println!();
    println!(
        "{:<24}  {:>12}  {:>10}  {:>6}",
        "kind", "est. bits", "bits/frame", "share"
    );
    for (k, kind) in Kind::ALL.iter().enumerate() {
        let bits: f64 = r
            .joints
            .iter()
            .map(|j| j.estimated_bits.get(k).copied().unwrap_or(0.0))
            .sum();
        println!(
            "{:<24}  {:>12.0}  {:>10.2}  {:>6}",
            kind.label(),
            bits,
            bits / frames,
            percent(bits, est_total)
        );
    }
    println!(
        "{:<24}  {:>12.0}  {:>10.2}  (actual payload {} bits)",
        "estimated total",
        est_total,
        est_total / frames,
        r.payload_bytes * 8
    );
    println!();
}
