//! `mocap stream-bench`: per-frame latency, throughput, bytes and state of
//! the stream encoder and decoder on a clip, for one or many streams.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::primitives::Database;
use mocap_codec::stream::{
    default_stream_models, Frame, Packet, PacketKind, PipelinedEncoder, StreamConfig,
    StreamDecoder, StreamEncoder, StreamInfo, StreamModels,
};
use mocap_codec::{PrimitiveCache, Settings};

use crate::codec_args::{header_note, CodecArgs, HeaderArgs, Target};
use crate::common::{self, num, ratio};

/// Largest `--streams`.
const MAX_STREAMS: usize = 10_000;
/// Largest `--streams` with `--pipelined` (a coding thread each).
const MAX_PIPELINED: usize = 64;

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
    /// Code each stream on its own thread (`PipelinedEncoder`): a push only
    /// copies the frame, the packets come back when coded.
    #[arg(long)]
    pipelined: bool,
    // Last: its help heading would also cover any option declared after it.
    #[command(flatten)]
    codec: CodecArgs,
}

/// A stream encoder, on the caller's thread or its own.
enum Enc<'s, 'd> {
    Direct(Box<StreamEncoder<'d>>),
    Piped(PipelinedEncoder<'s, 'd>),
    /// Finished (the pipelined encoder is consumed by finishing).
    Done,
}

/// One stream: its encoder, decoder and figures.
struct Lane<'s, 'd> {
    enc: Enc<'s, 'd>,
    dec: StreamDecoder<'d>,
    out: Vec<Packet>,
    frame: Frame,
    packets: usize,
    bytes: usize,
    decoded: usize,
    exact: usize,
    /// Largest encoder state seen (bytes).
    enc_state: usize,
}

/// Keeps a coding thread's packets in `out` and their timings.
fn took(out: &mut Vec<Packet>, c: mocap_codec::stream::Coded, pipe: &mut PipeTimes) {
    pipe.coding.push(c.ready_at - c.queued_at);
    pipe.taken.push(c.ready_at.elapsed());
    out.extend(c.packets);
}

/// A lane's figures.
struct Tally {
    packets: usize,
    bytes: usize,
    decoded: usize,
    exact: usize,
    enc_state: usize,
}

/// Pipelined coding figures: hand-off to packets ready, and ready to taken.
#[derive(Default)]
struct PipeTimes {
    coding: Samples,
    taken: Samples,
}

impl<'s, 'd: 's> Lane<'s, 'd> {
    /// Pushes one frame; whether the push closed a period.
    fn push(&mut self, values: &[f64], pipe: &mut PipeTimes) -> Result<bool> {
        match &mut self.enc {
            Enc::Direct(e) => {
                self.out.extend(e.push_frame(values)?);
                self.enc_state = self.enc_state.max(e.state_bytes());
                Ok(!self.out.is_empty())
            }
            Enc::Piped(e) => {
                e.push_frame(values)?;
                let closed = e.buffered_frames() == 0;
                self.take(pipe)?;
                Ok(closed)
            }
            Enc::Done => bail!("push after finish"),
        }
    }

    /// Waits until `until` for a coding thread's next packets; whether
    /// some came (a direct encoder has none to wait for).
    fn wait(&mut self, until: Instant, pipe: &mut PipeTimes) -> Result<bool> {
        let Enc::Piped(e) = &mut self.enc else {
            return Ok(false);
        };
        let Some(left) = until.checked_duration_since(Instant::now()) else {
            return Ok(false);
        };
        match e.wait_next(left)? {
            Some(c) => {
                took(&mut self.out, c, pipe);
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Takes the packets a coding thread has ready.
    fn take(&mut self, pipe: &mut PipeTimes) -> Result<()> {
        if let Enc::Piped(e) = &mut self.enc {
            while let Some(c) = e.try_next()? {
                took(&mut self.out, c, pipe);
            }
        }
        Ok(())
    }

    /// Ends the stream: its remaining packets go to `out`.
    fn finish(&mut self, pipe: &mut PipeTimes) -> Result<()> {
        let enc = match std::mem::replace(&mut self.enc, Enc::Done) {
            Enc::Direct(mut e) => {
                self.out.extend(e.finish()?);
                *e
            }
            Enc::Piped(p) => {
                let (rest, e) = p.finish()?;
                for c in rest {
                    pipe.coding.push(c.ready_at - c.queued_at);
                    self.out.extend(c.packets);
                }
                e
            }
            Enc::Done => bail!("finish twice"),
        };
        self.enc_state = self.enc_state.max(enc.state_bytes());
        Ok(())
    }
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
    if a.pipelined && a.streams > MAX_PIPELINED {
        bail!(
            "--pipelined takes at most {MAX_PIPELINED} streams (a thread each), got {}",
            a.streams
        );
    }
    let mut enc_all = Samples::default();
    let mut enc_closing = Samples::default();
    let mut enc_finish = Samples::default();
    let mut dec_packet = DecodeTimes::default();
    let mut dec_finish = Samples::default();
    let mut pipe = PipeTimes::default();
    let mut dec_state = 0usize;
    let mut late = 0usize;
    // The loader guarantees a positive frame rate; a zero duration is the
    // harmless fallback.
    let secs = |x: f64| Duration::try_from_secs_f64(x).unwrap_or(Duration::ZERO);
    let period = secs(1.0 / fps);
    let fail = || format!("cannot encode {}", a.input.display());
    let (lanes, start) = std::thread::scope(|scope| -> Result<_> {
        let mut lanes = Vec::with_capacity(a.streams);
        for id in 0..a.streams {
            let (enc, dec) = lane(a, db, cache.as_ref(), &settings, &c, &models, id)?;
            let enc = if a.pipelined {
                Enc::Piped(
                    PipelinedEncoder::spawn(scope, enc).context("cannot start a coding thread")?,
                )
            } else {
                Enc::Direct(Box::new(enc))
            };
            lanes.push(Lane {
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
                enc_state: 0,
            });
        }
        let start = Instant::now();
        for f in 0..frames {
            if a.realtime {
                let due = start + secs(f as f64 / fps);
                let now = Instant::now();
                if due > now {
                    // One pipelined stream waits for its packets instead
                    // of sleeping, and so takes them as soon as they are coded.
                    if let [l] = lanes.as_mut_slice() {
                        while l.wait(due, &mut pipe).with_context(fail)? {
                            deliver(l, &mut dec_packet, &mut dec_state)?;
                        }
                    }
                    if let Some(rest) = due.checked_duration_since(Instant::now()) {
                        std::thread::sleep(rest);
                    }
                } else if now - due > period {
                    late += 1;
                }
            }
            let values = motion.frame(f).unwrap_or(&[]);
            for l in &mut lanes {
                let t = Instant::now();
                let closed = l.push(values, &mut pipe).with_context(fail)?;
                let dt = t.elapsed();
                enc_all.push(dt);
                if closed {
                    enc_closing.push(dt);
                }
                deliver(l, &mut dec_packet, &mut dec_state)?;
            }
        }
        for l in &mut lanes {
            let t = Instant::now();
            l.finish(&mut pipe).with_context(fail)?;
            let dt = t.elapsed();
            enc_all.push(dt);
            enc_finish.push(dt);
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
        // The figures outlive the scope; the encoders do not.
        let tallies: Vec<Tally> = lanes
            .iter()
            .map(|l| Tally {
                packets: l.packets,
                bytes: l.bytes,
                decoded: l.decoded,
                exact: l.exact,
                enc_state: l.enc_state,
            })
            .collect();
        Ok((tallies, start))
    })?;
    let enc_state = lanes.iter().map(|l| l.enc_state).max().unwrap_or(0);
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
        "            calls that {} ({closing}, {:.1}%): {}",
        if a.pipelined {
            "closed a period and handed it to the coding thread"
        } else {
            "emitted packets"
        },
        100.0 * closing as f64 / pushes.max(1) as f64,
        enc_closing.summary()
    );
    if a.pipelined {
        println!(
            "            coding thread, hand-off to packets ready ({} periods): {}",
            pipe.coding.0.len(),
            pipe.coding.summary()
        );
        println!(
            "            packets ready to taken ({}): {}",
            pipe.taken.0.len(),
            pipe.taken.summary()
        );
    }
    println!(
        "            finish ({}): {}",
        enc_finish.0.len(),
        enc_finish.summary()
    );
    println!(
        "            busy {:.3} s{} for {} frames: {} over all streams ({:.1} µs per frame)",
        enc_busy.as_secs_f64(),
        if a.pipelined {
            " in push_frame and finish (the coding threads not counted)"
        } else {
            ""
        },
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
        "run:        {:.3} s wall time on one thread{}{behind}; timings are this machine's, under its current load",
        wall.as_secs_f64(),
        if a.pipelined {
            " and a coding thread per stream"
        } else {
            ""
        }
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
) -> Result<(StreamEncoder<'d>, StreamDecoder<'d>)> {
    let stream_id = u32::try_from(id).context("stream id")?;
    let config = StreamConfig {
        stream_id,
        joints_per_packet: a.joints_per_packet,
        header_interval: a.header.header_interval,
        skeleton_interval: a.header.skeleton_interval,
        redundancy: a.header.redundancy,
        packet_check: crate::codec_args::packet_check(a.header.crc32),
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
    let dec = StreamDecoder::with_models(db, models.clone()).with_stream_id(stream_id);
    Ok(match cache {
        Some(c) => (enc.with_primitive_cache(c), dec.with_primitive_cache(c)),
        None => (enc, dec),
    })
}

/// Hands a lane's new packets to its decoder, timing each packet with the
/// frames it releases.
fn deliver(l: &mut Lane<'_, '_>, times: &mut DecodeTimes, state: &mut usize) -> Result<()> {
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
