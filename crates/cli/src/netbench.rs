//! `mocap net-bench`: streams of one clip over loopback UDP into one
//! receiver, end to end (encoder, impairments, socket, jitter buffer,
//! decoder), with the figures `send` / `receive` give for one stream and
//! the exactness of every frame checked against the lossless decoding.
//!
//! The clip is encoded once; stream `k` sends the same packets under stream
//! id `k` (reframed, so sequence numbers and CRCs are those of a real
//! stream), each with its own seeded impairments. The receiver is one
//! thread with one socket and, per stream id, a jitter buffer and a
//! decoder, as `receive` has for one.

use std::collections::{HashMap, VecDeque};
use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::stream::packet::{self, PacketKind};
use mocap_codec::stream::{
    JitterBuffer, JitterConfig, JointStatus, StreamConfig, StreamDecoded, StreamDecoder,
};
use mocap_codec::Limits;

use crate::codec_args::{CodecArgs, Target};
use crate::common::{self, num};
use crate::net::{envelope, now_micros, Histogram, ENVELOPE};
use crate::simulate::{check_probability, SplitMix};

/// Options of `mocap net-bench`.
#[derive(Args, Debug)]
pub(crate) struct NetBenchArgs {
    /// Input `.amc` or `.bvh`.
    input: PathBuf,
    /// Skeleton of an AMC input (default: found next to it).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Frame rate of an AMC input (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    /// Concurrent streams (stream ids 0..N) into the one receiver.
    #[arg(long, value_name = "N", default_value_t = 1)]
    streams: u32,
    /// Send as fast as possible instead of each packet when its last frame
    /// would have been captured.
    #[arg(long)]
    fast: bool,
    /// Joints (with channels) per segment packet; 0 = all.
    #[arg(long, value_name = "N", default_value_t = 0)]
    joints_per_packet: usize,
    /// Impairment: probability of dropping each segment packet (0..=1).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    loss: f64,
    /// Impairment: probability of holding a packet back behind the next one
    /// or two of its stream (0..=1).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    reorder: f64,
    /// Seed of the impairments (stream `k` uses its own sequence from it).
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// Reordering repaired, in periods.
    #[arg(long, value_name = "PERIODS", default_value_t = 2)]
    jitter_window: usize,
    /// Longest a packet waits behind a gap (milliseconds; default: the
    /// jitter window's duration).
    #[arg(long, value_name = "MS")]
    hold_ms: Option<u64>,
    #[command(flatten)]
    codec: CodecArgs,
}

/// One stream at the receiver.
struct Rx<'d> {
    jitter: JitterBuffer,
    dec: StreamDecoder<'d>,
    stalled: Option<Instant>,
    ended: bool,
    frames: u64,
    exact: u64,
    concealed: u64,
    /// Joint-frames marked decoded that differ from the lossless decoding.
    mismatched: u64,
    /// Bytes of state (decoder and jitter buffer) after the last packet.
    state: usize,
}

/// What the receiver measured.
struct Measured {
    frames: u64,
    exact: u64,
    concealed: u64,
    mismatched: u64,
    lost: u64,
    late: u64,
    garbage: u64,
    datagrams: u64,
    latency: Histogram,
    peak_state: usize,
    busy: Duration,
    elapsed: Duration,
    streams: usize,
    ended: usize,
}

/// Joints marked decoded on `f` that differ from the reference frame.
fn check_frame(f: &mocap_codec::Frame, reference: &StreamDecoded) -> u64 {
    let mut bad = 0;
    for (j, s) in f.status.iter().enumerate() {
        if *s != JointStatus::Decoded {
            continue;
        }
        let r = reference
            .tracks
            .rotations
            .get(j)
            .and_then(|t| t.get(f.index));
        let t = reference
            .tracks
            .translations
            .get(j)
            .and_then(|t| t.get(f.index));
        let rot_ok = r.map_or(true, |q| f.rotations.get(j) == Some(q));
        let tr_ok = t.map_or(true, |v| f.translations.get(j) == Some(v));
        if !(rot_ok && tr_ok) {
            bad += 1;
        }
    }
    bad
}

impl Rx<'_> {
    /// Takes every frame the decoder has ready, counting and checking it.
    fn take_frames(&mut self, frame: &mut mocap_codec::Frame, reference: &StreamDecoded) {
        while self.dec.next_frame_into(frame) {
            self.frames += 1;
            self.mismatched += check_frame(frame, reference);
            if frame.is_exact() {
                self.exact += 1;
            } else {
                self.concealed += 1;
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn receiver(
    socket: &UdpSocket,
    streams: u32,
    groups: usize,
    db: Option<&mocap_codec::primitives::Database>,
    reference: &StreamDecoded,
    window: usize,
    hold: Duration,
    sending: &AtomicBool,
) -> Result<Measured> {
    let limits = Limits::default();
    let mut rx: HashMap<u32, Rx<'_>> = HashMap::new();
    let mut buf = vec![0u8; 65_536];
    let mut frame = mocap_codec::Frame {
        index: 0,
        rotations: Vec::new(),
        translations: Vec::new(),
        status: Vec::new(),
    };
    let mut m = Measured {
        frames: 0,
        exact: 0,
        concealed: 0,
        mismatched: 0,
        lost: 0,
        late: 0,
        garbage: 0,
        datagrams: 0,
        latency: Histogram::new(),
        peak_state: 0,
        busy: Duration::ZERO,
        elapsed: Duration::ZERO,
        streams: 0,
        ended: 0,
    };
    let mut total_state = 0usize;
    let start = Instant::now();
    let mut last_arrival = Instant::now();
    let idle = Duration::from_secs(2);
    loop {
        let got = match socket.recv_from(&mut buf) {
            Ok((n, _)) => Some(n),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                None
            }
            Err(e) => return Err(e).context("cannot receive"),
        };
        let t0 = Instant::now();
        let mut touched: Option<u32> = None;
        if let Some(n) = got {
            last_arrival = t0;
            m.datagrams += 1;
            let d = &buf[..n];
            let parsed = (n > ENVELOPE)
                .then(|| packet::parse(&d[ENVELOPE..], limits.max_packet_bytes).ok())
                .flatten();
            match parsed {
                Some(p) if p.stream_id < streams => {
                    let id = p.stream_id;
                    let s = match rx.entry(id) {
                        std::collections::hash_map::Entry::Occupied(o) => o.into_mut(),
                        std::collections::hash_map::Entry::Vacant(v) => {
                            let dec = StreamDecoder::new(db)
                                .context("cannot load the stream models")?
                                .with_stream_id(id);
                            let jitter = JitterBuffer::new(JitterConfig {
                                window_periods: window,
                                packets_per_period: Some(groups),
                                stream_id: Some(id),
                                ..JitterConfig::default()
                            });
                            v.insert(Rx {
                                jitter,
                                dec,
                                stalled: None,
                                ended: false,
                                frames: 0,
                                exact: 0,
                                concealed: 0,
                                mismatched: 0,
                                state: 0,
                            })
                        }
                    };
                    let mut t = [0u8; ENVELOPE];
                    t.copy_from_slice(&d[..ENVELOPE]);
                    if s.jitter
                        .push(&d[ENVELOPE..], u64::from_le_bytes(t))
                        .is_err()
                    {
                        m.garbage += 1;
                    }
                    touched = Some(id);
                }
                _ => m.garbage += 1,
            }
        }
        // Release what is ready: the stream just fed, and any stream whose
        // packets have waited behind a gap for `hold`.
        for (id, s) in rx.iter_mut() {
            let fed = touched == Some(*id);
            let due = s.jitter.held() > 0 && s.stalled.is_some_and(|t| t.elapsed() >= hold);
            if !(fed || due) {
                continue;
            }
            for pass in 0..2 {
                let mut progress = false;
                while let Some(p) = s.jitter.pop() {
                    progress = true;
                    let r = s.dec.push_packet(&p.bytes);
                    if r.is_err() {
                        m.garbage += 1;
                    }
                    if p.kind == PacketKind::Segment && r.is_ok() {
                        m.latency.add(now_micros().saturating_sub(p.tag));
                    }
                    if matches!(r, Ok(mocap_codec::stream::Accepted::End)) {
                        s.ended = true;
                    }
                    s.take_frames(&mut frame, reference);
                }
                if progress || s.jitter.held() == 0 {
                    s.stalled = None;
                }
                let since = *s.stalled.get_or_insert_with(Instant::now);
                if pass == 0 && s.jitter.held() > 0 && since.elapsed() >= hold {
                    s.jitter.flush();
                } else {
                    break;
                }
            }
            let now = s.dec.state_bytes() + s.jitter.held_bytes();
            total_state = total_state.saturating_sub(s.state) + now;
            s.state = now;
            m.peak_state = m.peak_state.max(total_state);
        }
        if got.is_some() {
            m.busy += t0.elapsed();
        }
        let all_ended = rx.len() == streams as usize && rx.values().all(|s| s.ended);
        if all_ended || (!sending.load(Ordering::Relaxed) && last_arrival.elapsed() >= idle) {
            break;
        }
    }
    m.elapsed = start.elapsed();
    for s in rx.values_mut() {
        s.jitter.flush();
        while let Some(p) = s.jitter.pop() {
            if s.dec.push_packet(&p.bytes).is_err() {
                m.garbage += 1;
            }
        }
        s.dec.finish().ok();
        s.take_frames(&mut frame, reference);
        let st = s.jitter.stats();
        m.lost += st.lost;
        m.late += st.late;
        m.frames += s.frames;
        m.exact += s.exact;
        m.concealed += s.concealed;
        m.mismatched += s.mismatched;
        m.ended += usize::from(s.ended);
    }
    m.streams = rx.len();
    Ok(m)
}

/// Peak resident memory of this process (Linux), in bytes.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub(crate) fn run(a: &NetBenchArgs) -> Result<()> {
    check_probability("--loss", a.loss)?;
    check_probability("--reorder", a.reorder)?;
    if a.streams == 0 || a.streams > 10_000 {
        bail!("--streams must be in 1..=10000, got {}", a.streams);
    }
    let c = common::load(&a.input, a.asf.as_deref(), a.fps)?;
    let chosen = common::choose_database(&a.codec.db)?;
    let (db, db_line) = common::fitted_database(&chosen, &c.skeleton, &a.input)?;
    let settings = a.codec.settings(Target::Stream)?;
    let config = StreamConfig {
        joints_per_packet: a.joints_per_packet,
        ..StreamConfig::default()
    };
    let timed = crate::net::encode(&c, db, &settings, config)?;
    let groups = mocap_codec::stream::joint_groups(&c.skeleton, a.joints_per_packet)
        .len()
        .max(1);
    let all: Vec<u8> = timed
        .iter()
        .flat_map(|t| t.packet.bytes.iter().copied())
        .collect();
    let reference = StreamDecoder::new(db)
        .context("cannot load the stream models")?
        .decode_all(&all)
        .context("cannot decode the stream")?;
    let fps = c.motion.fps;
    let frames = c.motion.frame_count() as u64;
    let hold = Duration::from_millis(a.hold_ms.unwrap_or_else(|| {
        let secs = a.jitter_window as f64 * settings.segments.s_m as f64 / fps;
        (secs * 1000.0).clamp(1.0, 10_000.0) as u64
    }));
    println!(
        "input:     {} ({frames} frames at {} fps), database {db_line}; {} streams x {} packets",
        a.input.display(),
        num(fps),
        a.streams,
        timed.len()
    );

    // Every stream's datagrams, in sending order, with their due time (us).
    // Independent captures do not close their periods on the same frame:
    // stream k starts k / N of a period after stream 0, so N streams do not
    // burst N packets at once (which a default-sized socket buffer would
    // drop).
    let period = settings.segments.s_m as f64;
    let mut schedule: Vec<(u64, u32, usize)> = Vec::new();
    for id in 0..a.streams {
        let offset = period * f64::from(id) / f64::from(a.streams);
        for (i, t) in timed.iter().enumerate() {
            let due = (t.at_frame as f64 + offset) / fps * 1e6;
            schedule.push((due as u64, id, i));
        }
    }
    schedule.sort_unstable();
    let reframed = |id: u32, i: usize| -> Result<Vec<u8>> {
        let raw = packet::parse(&timed[i].packet.bytes, usize::MAX)?;
        Ok(packet::with_stream_id(&raw, id))
    };

    let socket = UdpSocket::bind("127.0.0.1:0").context("cannot open the receiving socket")?;
    socket
        .set_read_timeout(Some(Duration::from_millis(5)))
        .context("cannot set the socket timeout")?;
    let to = socket.local_addr()?;
    let sending = Arc::new(AtomicBool::new(true));
    let (mut sent, mut dropped, mut reordered) = (0u64, 0u64, 0u64);
    let measured = std::thread::scope(|scope| -> Result<Measured> {
        let flag = Arc::clone(&sending);
        let (socket, reference) = (&socket, &reference);
        let rx = scope.spawn(move || {
            receiver(
                socket,
                a.streams,
                groups,
                db,
                reference,
                a.jitter_window,
                hold,
                &flag,
            )
        });
        let out = UdpSocket::bind("127.0.0.1:0").context("cannot open the sending socket")?;
        out.connect(to)?;
        let mut rngs: Vec<SplitMix> = (0..a.streams)
            .map(|id| SplitMix(a.seed ^ u64::from(id).wrapping_mul(0xD6E8_FEB8_6659_FD93)))
            .collect();
        // Per stream: packets held back (packets of the stream still to
        // pass, datagram).
        let mut held: Vec<VecDeque<(usize, Vec<u8>)>> = vec![VecDeque::new(); a.streams as usize];
        let start = Instant::now();
        let send = |d: &[u8], sent: &mut u64| -> Result<()> {
            match out.send(d) {
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(e).context("cannot send"),
            }
            *sent += 1;
            Ok(())
        };
        for &(at, id, i) in &schedule {
            if !a.fast {
                let due = Duration::from_micros(at);
                if let Some(wait) = due.checked_sub(start.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            let rng = &mut rngs[id as usize];
            let (u_drop, u_reorder, shift) = (rng.unit(), rng.unit(), rng.next() % 2);
            let p = reframed(id, i)?;
            let h = &mut held[id as usize];
            if timed[i].packet.kind == PacketKind::Segment && u_drop < a.loss {
                dropped += 1;
            } else if u_reorder < a.reorder {
                reordered += 1;
                h.push_back((1 + shift as usize, p));
                continue;
            } else {
                send(&envelope(&p), &mut sent)?;
            }
            for x in h.iter_mut() {
                x.0 -= 1;
            }
            while let Some(k) = h.iter().position(|x| x.0 == 0) {
                if let Some((_, p)) = h.remove(k) {
                    send(&envelope(&p), &mut sent)?;
                }
            }
        }
        for h in &mut held {
            while let Some((_, p)) = h.pop_front() {
                send(&envelope(&p), &mut sent)?;
            }
        }
        sending.store(false, Ordering::Relaxed);
        rx.join()
            .map_err(|_| anyhow::anyhow!("the receiver thread panicked"))?
    })?;
    let m = measured;
    let ms = |q: f64| {
        m.latency
            .quantile_ms(q)
            .map_or("-".into(), |v| format!("{v:.2} ms"))
    };
    println!(
        "sent:      {sent} datagrams ({dropped} dropped, {reordered} held back; seed {})",
        a.seed
    );
    println!(
        "received:  {} datagrams, {} streams ({} ended), {} lost, {} late, {} rejected",
        m.datagrams, m.streams, m.ended, m.lost, m.late, m.garbage
    );
    if m.datagrams < sent {
        println!(
            "warning:   {} datagrams sent were never received (socket buffer overflow)",
            sent - m.datagrams
        );
    }
    println!(
        "frames:    {} of {} ({} exact, {} concealed); mismatched: {} joint-frames marked decoded \
         differ from the lossless decoding",
        m.frames,
        frames * u64::from(a.streams),
        m.exact,
        m.concealed,
        m.mismatched
    );
    println!(
        "latency:   p50 {} p99 {} (send to decode, per segment packet)",
        ms(0.5),
        ms(0.99)
    );
    let secs = m.elapsed.as_secs_f64().max(1e-9);
    println!(
        "receiver:  {:.0} frames/s, {:.0} datagrams/s over {:.2} s; busy {:.2} % ({:.1} us per datagram, \
         with the exactness check); \
         state peak {} B ({} B per stream); peak RSS {}",
        m.frames as f64 / secs,
        m.datagrams as f64 / secs,
        secs,
        100.0 * m.busy.as_secs_f64() / secs,
        m.busy.as_secs_f64() * 1e6 / (m.datagrams.max(1) as f64),
        m.peak_state,
        m.peak_state / (m.streams.max(1)),
        peak_rss().map_or("-".into(), |b| format!("{:.1} MB", b as f64 / 1e6)),
    );
    if m.mismatched > 0 {
        bail!(
            "{} decoded joint-frames differ from the lossless decoding",
            m.mismatched
        );
    }
    Ok(())
}
