//! `mocap stream-bench`: per-frame latency, throughput, bytes and state of
//! the stream encoder and decoder on a clip, for one or many streams.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::primitives::Database;
use mocap_codec::stream::{
    default_stream_models, Frame, Packet, PacketKind, StreamConfig, StreamDecoder, StreamEncoder,
    StreamInfo, StreamModels,
};
use mocap_codec::{PrimitiveCache, Settings};

use crate::codec_args::{header_note, CodecArgs, HeaderArgs, Target};
use crate::common::{self, num, ratio};

/// Largest `--streams`.
const MAX_STREAMS: usize = 10_000;

/// Options of `mocap stream-bench`.
#[derive(Args, Debug)]
pub(crate) struct BenchArgs {
    /// Input `.amc` or `.bvh`.
    input: PathBuf,
    /// Skeleton of an AMC input (default: found next to it).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Frame rate of an AMC input (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    /// Joints (with channels) per segment packet; 0 = all.
    #[arg(long, value_name = "N", default_value_t = 0)]
    joints_per_packet: usize,
    #[command(flatten)]
    header: HeaderArgs,
    /// Independent streams of the clip (ids 0..N), interleaved frame by
    /// frame on one thread.
    #[arg(long, value_name = "N", default_value_t = 1)]
    streams: usize,
    /// Push each frame at its capture time (the clip's frame rate) instead
    /// of back to back; the run then takes the clip's duration.
    #[arg(long)]
    realtime: bool,
    // Last: its help heading would also cover any option declared after it.
    #[command(flatten)]
    codec: CodecArgs,
}

/// One stream: its encoder, decoder and figures.
struct Lane<'d> {
    enc: StreamEncoder<'d>,
    dec: StreamDecoder<'d>,
    out: Vec<Packet>,
    frame: Frame,
    packets: usize,
    bytes: usize,
    decoded: usize,
    exact: usize,
}

/// Timings in nanoseconds.
#[derive(Default)]
struct Samples(Vec<u64>);

impl Samples {
    fn push(&mut self, d: Duration) {
        self.0.push(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    }

    fn total(&self) -> Duration {
        Duration::from_nanos(self.0.iter().sum())
    }

    /// `median X µs, p99 Y µs, max Z µs` (nearest-rank percentiles).
    fn summary(&mut self) -> String {
        if self.0.is_empty() {
            return "no samples".into();
        }
        self.0.sort_unstable();
        let n = self.0.len();
        let rank = |p: f64| {
            let k = ((p / 100.0) * n as f64).ceil() as usize;
            self.0[k.clamp(1, n) - 1]
        };
        let us = |ns: u64| format!("{:.1} µs", ns as f64 / 1000.0);
        if n == 1 {
            return us(self.0[0]);
        }
        format!(
            "median {}, p99 {}, max {}",
            us(rank(50.0)),
            us(rank(99.0)),
            us(self.0[n - 1])
        )
    }
}

/// Decode timings by packet kind.
#[derive(Default)]
struct DecodeTimes {
    segment: Samples,
    other: Samples,
}

/// Frames per second of `frames` processed in `busy`.
fn rate(frames: usize, busy: Duration) -> String {
    let s = busy.as_secs_f64();
    if s > 0.0 {
        format!("{:.0} frames/s", frames as f64 / s)
    } else {
        "- frames/s".into()
    }
}

pub(crate) fn run(a: &BenchArgs) -> Result<()> {
    if a.streams == 0 || a.streams > MAX_STREAMS {
        bail!("--streams must be in 1..={MAX_STREAMS}, got {}", a.streams);
    }
    let c = common::load(&a.input, a.asf.as_deref(), a.fps)?;
    let (skel, motion) = (&c.skeleton, &c.motion);
    let chosen = common::choose_database(&a.codec.db)?;
    let (db, db_line) = common::fitted_database(&chosen, skel, &a.input)?;
    let settings = a.codec.settings(Target::Stream)?;
    let models = default_stream_models().context("cannot load the stream models")?;
    let frames = motion.frame_count();
    let fps = motion.fps;

    // One cache of stretched primitives for all streams, as a process serving
    // many characters would share it.
    let cache = db.map(|d| PrimitiveCache::new(d, settings.segments.s_m));
    let mut lanes = Vec::with_capacity(a.streams);
    for id in 0..a.streams {
        lanes.push(lane(a, db, cache.as_ref(), &settings, &c, &models, id)?);
    }
    let mut enc_all = Samples::default();
    let mut enc_closing = Samples::default();
    let mut enc_finish = Samples::default();
    let mut dec_packet = DecodeTimes::default();
    let mut dec_finish = Samples::default();
    let (mut enc_state, mut dec_state) = (0usize, 0usize);
    let mut late = 0usize;
    // The loader guarantees a positive frame rate; a zero duration is the
    // harmless fallback.
    let secs = |x: f64| Duration::try_from_secs_f64(x).unwrap_or(Duration::ZERO);
    let period = secs(1.0 / fps);
    let fail = || format!("cannot encode {}", a.input.display());
    let start = Instant::now();
    for f in 0..frames {
        if a.realtime {
            let due = start + secs(f as f64 / fps);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            } else if now - due > period {
                late += 1;
            }
        }
        let values = motion.frame(f).unwrap_or(&[]);
        for l in &mut lanes {
            let t = Instant::now();
            l.out.extend(l.enc.push_frame(values).with_context(fail)?);
            let dt = t.elapsed();
            enc_all.push(dt);
            if !l.out.is_empty() {
                enc_closing.push(dt);
            }
            enc_state = enc_state.max(l.enc.state_bytes());
            deliver(l, &mut dec_packet, &mut dec_state)?;
        }
    }
    for l in &mut lanes {
        let t = Instant::now();
        l.out.extend(l.enc.finish().with_context(fail)?);
        let dt = t.elapsed();
        enc_all.push(dt);
        enc_finish.push(dt);
        enc_state = enc_state.max(l.enc.state_bytes());
        deliver(l, &mut dec_packet, &mut dec_state)?;
        let t = Instant::now();
        l.dec.finish().context("stream decoder")?;
        while l.dec.next_frame_into(&mut l.frame) {
            l.decoded += 1;
            l.exact += usize::from(l.frame.is_exact());
        }
        dec_finish.push(t.elapsed());
        dec_state = dec_state.max(l.dec.state_bytes());
    }
    let wall = start.elapsed();

    // Figures.
    let n = a.streams;
    let raw = motion.raw_bytes();
    println!(
        "clip:       {} ({}, {} joints, {} DOFs, {frames} frames at {} fps, {:.3} s)",
        a.input.display(),
        c.format,
        skel.joints.len(),
        skel.channel_count(),
        num(fps),
        motion.duration()
    );
    let per = if a.joints_per_packet == 0 {
        "all joints per packet".to_string()
    } else {
        format!("{} joints per packet", a.joints_per_packet)
    };
    let header = header_note(a.header.header_interval);
    println!(
        "parameters: t_L {}, t_U {} x t_L, t_pos {} cm, S_M {}, intra period {}, {per}, {header}, \
         {}, {}",
        settings.thresholds.t_l,
        settings.thresholds.t_u_ratio,
        settings.thresholds.t_pos_cm,
        settings.segments.s_m,
        settings.intra_period,
        common::plural(n, "stream"),
        if a.realtime {
            "real time (each frame pushed at its capture time)"
        } else {
            "back to back (no waiting between frames)"
        }
    );
    println!("database:   {db_line}");
    let (packets, bytes) = (lanes[0].packets, lanes[0].bytes);
    println!(
        "stream:     {packets} packets, {bytes} B per stream, ratio {} vs raw {raw} B \
         ({} DOF values x 4 B x {frames} frames); {} B for all streams",
        ratio(raw, bytes),
        skel.channel_count(),
        lanes.iter().map(|l| l.bytes).sum::<usize>()
    );
    println!(
        "delay:      a frame waits up to S_M - 1 = {} frames ({:.3} s) for its packet",
        settings.segments.s_m - 1,
        (settings.segments.s_m - 1) as f64 / fps
    );
    let pushes = enc_all.0.len();
    let closing = enc_closing.0.len();
    let enc_busy = enc_all.total();
    println!(
        "encode:     latency per push_frame and finish ({pushes} calls over all streams): {}",
        enc_all.summary()
    );
    println!(
        "            calls that emitted packets ({closing}, {:.1}%): {}",
        100.0 * closing as f64 / pushes.max(1) as f64,
        enc_closing.summary()
    );
    println!(
        "            finish ({}): {}",
        enc_finish.0.len(),
        enc_finish.summary()
    );
    println!(
        "            busy {:.3} s for {} frames: {} over all streams ({:.1} µs per frame)",
        enc_busy.as_secs_f64(),
        frames * n,
        rate(frames * n, enc_busy),
        enc_busy.as_secs_f64() * 1e6 / (frames * n).max(1) as f64
    );
    let decoded: usize = lanes.iter().map(|l| l.decoded).sum();
    let exact: usize = lanes.iter().map(|l| l.exact).sum();
    let dec_busy = dec_packet.segment.total() + dec_packet.other.total() + dec_finish.total();
    println!(
        "decode:     per segment packet, push_packet and the frames it releases ({} packets): {}",
        dec_packet.segment.0.len(),
        dec_packet.segment.summary()
    );
    println!(
        "            header and end packets ({}): {}",
        dec_packet.other.0.len(),
        dec_packet.other.summary()
    );
    println!(
        "            busy {:.3} s for {decoded} frames ({exact} exact): {} over all streams \
         ({:.1} µs per frame)",
        dec_busy.as_secs_f64(),
        rate(decoded, dec_busy),
        dec_busy.as_secs_f64() * 1e6 / decoded.max(1) as f64
    );
    println!(
        "state:      encoder at most {enc_state} B, decoder at most {dec_state} B per stream \
         (buffers and constants; the shared database and models not counted)"
    );
    let behind = if a.realtime {
        format!(", {late} frames started more than one frame period late")
    } else {
        String::new()
    };
    println!(
        "run:        {:.3} s wall time on one thread{behind}; timings are this machine's, under its current load",
        wall.as_secs_f64()
    );
    if decoded != frames * n {
        println!(
            "note:       {decoded} frames decoded, {} pushed",
            frames * n
        );
    }
    Ok(())
}

/// A stream's encoder and decoder.
fn lane<'d>(
    a: &BenchArgs,
    db: Option<&'d Database>,
    cache: Option<&'d PrimitiveCache>,
    settings: &Settings,
    c: &mocap_io::clip::Clip,
    models: &StreamModels,
    id: usize,
) -> Result<Lane<'d>> {
    let stream_id = u32::try_from(id).context("stream id")?;
    let config = StreamConfig {
        stream_id,
        joints_per_packet: a.joints_per_packet,
        header_interval: a.header.header_interval,
        skeleton_interval: a.header.skeleton_interval,
        redundancy: a.header.redundancy,
    };
    let enc = StreamEncoder::with_options(
        db,
        settings.clone(),
        &c.skeleton,
        StreamInfo::of(&c.motion),
        config,
        models,
    )
    .context("bad stream settings")?;
    let mut dec = StreamDecoder::with_models(db, models.clone()).with_stream_id(stream_id);
    let enc = match cache {
        Some(c) => {
            dec = dec.with_primitive_cache(c);
            enc.with_primitive_cache(c)
        }
        None => enc,
    };
    Ok(Lane {
        enc,
        dec,
        out: Vec::new(),
        frame: Frame {
            index: 0,
            rotations: Vec::new(),
            translations: Vec::new(),
            status: Vec::new(),
        },
        packets: 0,
        bytes: 0,
        decoded: 0,
        exact: 0,
    })
}

/// Hands a lane's new packets to its decoder, timing each packet with the
/// frames it releases.
fn deliver(l: &mut Lane<'_>, times: &mut DecodeTimes, state: &mut usize) -> Result<()> {
    for p in l.out.drain(..) {
        l.packets += 1;
        l.bytes += p.bytes.len();
        let t = Instant::now();
        l.dec.push_packet(&p.bytes).context("stream decoder")?;
        while l.dec.next_frame_into(&mut l.frame) {
            l.decoded += 1;
            l.exact += usize::from(l.frame.is_exact());
        }
        let dt = t.elapsed();
        if p.kind == PacketKind::Segment {
            times.segment.push(dt);
        } else {
            times.other.push(dt);
        }
        *state = (*state).max(l.dec.state_bytes());
    }
    Ok(())
}
