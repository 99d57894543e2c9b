//! `mocap send` and `mocap receive`: the packet stream over UDP.
//!
//! Every datagram is an envelope around one packet:
//!
//! ```text
//! send time u64 (little-endian, microseconds since the Unix epoch) | packet
//! ```
//!
//! The send time lets the receiver measure latency (sender and receiver
//! clocks must agree, as on one host); it stays outside the packet so the
//! packet bytes are exactly those of a packet file.

use std::collections::VecDeque;
use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::stream::{
    default_stream_models, joint_groups, Accepted, JitterBuffer, JitterConfig, JointStatus, Packet,
    PacketKind, StreamConfig, StreamDecoder, StreamEncoder, StreamInfo,
};
use mocap_codec::{Limits, Settings};
use mocap_io::clip;

use crate::codec_args::{CodecArgs, HeaderArgs, Target};
use crate::common::{self, num};
use crate::simulate::{check_probability, SplitMix};
use crate::DbArgs;

/// Bytes of the envelope before the packet.
pub(crate) const ENVELOPE: usize = 8;

/// Default largest datagram: fits an ordinary MTU with room for IP and UDP
/// headers and tunnels.
const DEFAULT_DATAGRAM: usize = 1200;

/// Wraps a packet in an envelope stamped now.
pub(crate) fn envelope(packet: &[u8]) -> Vec<u8> {
    let mut d = Vec::with_capacity(ENVELOPE + packet.len());
    d.extend_from_slice(&now_micros().to_le_bytes());
    d.extend_from_slice(packet);
    d
}

/// Microseconds since the Unix epoch (0 if the clock is before it).
pub(crate) fn now_micros() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX))
}

/// Options of `mocap send`.
#[derive(Args, Debug)]
pub(crate) struct SendArgs {
    /// Input `.amc` or `.bvh`.
    input: PathBuf,
    /// Receiver address, HOST:PORT.
    #[arg(long, value_name = "HOST:PORT")]
    to: String,
    /// Skeleton of an AMC input (default: found next to it).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Frame rate of an AMC input (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    /// Send each packet when its last frame would have been captured (at the
    /// clip's frame rate); default: as fast as possible.
    #[arg(long)]
    realtime: bool,
    /// Joints (with channels) per segment packet; 0 = the fewest packets per
    /// period whose datagrams all fit `--max-datagram`.
    #[arg(long, value_name = "N", default_value_t = 0)]
    joints_per_packet: usize,
    #[command(flatten)]
    header: HeaderArgs,
    /// Stream id written in every packet.
    #[arg(long, value_name = "N", default_value_t = 0)]
    stream_id: u32,
    /// Largest datagram in bytes (envelope and packet).
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_DATAGRAM)]
    max_datagram: usize,
    /// Impairment: probability of dropping each segment packet (0..=1).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    loss: f64,
    /// Impairment: probability of holding a packet back behind the next one
    /// or two (0..=1).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    reorder: f64,
    /// Impairment: probability of sending a packet twice (0..=1).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    duplicate: f64,
    /// Seed of the impairments: the same seed and input send the same
    /// datagrams in the same order.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    // Last: its help heading would also cover any option declared after it.
    #[command(flatten)]
    codec: CodecArgs,
}

/// A packet and the number of frames captured when it was emitted.
pub(crate) struct Timed {
    pub(crate) packet: Packet,
    pub(crate) at_frame: usize,
}

/// Encodes the whole clip with `joints_per_packet`, noting when each packet
/// left the encoder.
pub(crate) fn encode(
    c: &clip::Clip,
    db: Option<&mocap_codec::primitives::Database>,
    settings: &Settings,
    config: StreamConfig,
) -> Result<Vec<Timed>> {
    let models = default_stream_models().context("cannot load the stream models")?;
    let motion = &c.motion;
    let mut enc = StreamEncoder::with_options(
        db,
        settings.clone(),
        &c.skeleton,
        StreamInfo::of(motion),
        config,
        &models,
    )
    .context("bad stream settings")?;
    let mut out = Vec::new();
    for f in 0..motion.frame_count() {
        for packet in enc.push_frame(motion.frame(f).unwrap_or(&[]))? {
            out.push(Timed {
                packet,
                at_frame: f + 1,
            });
        }
    }
    for packet in enc.finish()? {
        out.push(Timed {
            packet,
            at_frame: motion.frame_count(),
        });
    }
    Ok(out)
}

/// The encoded stream whose datagrams all fit `max`: with the joints per
/// packet asked for, or else the fewest packets per period that fit.
fn encode_fitting(
    a: &SendArgs,
    c: &clip::Clip,
    db: Option<&mocap_codec::primitives::Database>,
    settings: &Settings,
) -> Result<(Vec<Timed>, usize)> {
    let channel_joints = joint_groups(&c.skeleton, 1).len().max(1);
    let largest = |ps: &[Timed], kind: Option<PacketKind>| {
        ps.iter()
            .filter(|p| kind.map_or(true, |k| p.packet.kind == k))
            .map(|p| p.packet.bytes.len() + ENVELOPE)
            .max()
            .unwrap_or(0)
    };
    let config = |per: usize| StreamConfig {
        stream_id: a.stream_id,
        joints_per_packet: per,
        header_interval: a.header.header_interval,
        skeleton_interval: a.header.skeleton_interval,
        redundancy: a.header.redundancy,
        packet_check: crate::codec_args::packet_check(a.header.crc32),
    };
    let fail = || format!("cannot encode {}", a.input.display());
    let mut tried = if a.joints_per_packet > 0 {
        vec![a.joints_per_packet]
    } else {
        // One packet per period first, then ever more groups.
        let mut v = vec![0];
        let mut last = channel_joints;
        for groups in 2..=channel_joints {
            let per = channel_joints.div_ceil(groups);
            if per < last {
                v.push(per);
                last = per;
            }
        }
        v
    };
    tried.dedup();
    let mut smallest = None;
    for per in tried {
        let ps = encode(c, db, settings, config(per)).with_context(fail)?;
        let header = largest(&ps, Some(PacketKind::Header));
        if header > a.max_datagram {
            bail!(
                "the header packet needs a {header} B datagram, more than --max-datagram {}; \
                 send the skeleton by fingerprint (--no-skeleton, and give the receiver --asf) \
                 or raise --max-datagram",
                a.max_datagram
            );
        }
        let seg = largest(&ps, Some(PacketKind::Segment));
        if seg <= a.max_datagram {
            return Ok((ps, per));
        }
        smallest = Some((per, seg));
    }
    let (per, seg) = smallest.unwrap_or((a.joints_per_packet, 0));
    bail!(
        "a segment packet needs a {seg} B datagram even with {per} joint(s) per packet, more \
         than --max-datagram {}; raise it or lower --sm",
        a.max_datagram
    )
}

pub(crate) fn run_send(a: &SendArgs) -> Result<()> {
    for (name, p) in [
        ("--loss", a.loss),
        ("--reorder", a.reorder),
        ("--duplicate", a.duplicate),
    ] {
        check_probability(name, p)?;
    }
    if a.max_datagram <= ENVELOPE + 16 || a.max_datagram > 65_507 {
        bail!(
            "--max-datagram must be in {}..=65507 (a UDP datagram), got {}",
            ENVELOPE + 17,
            a.max_datagram
        );
    }
    let to: SocketAddr =
        a.to.to_socket_addrs()
            .with_context(|| format!("bad --to address {}", a.to))?
            .next()
            .with_context(|| format!("--to {} resolves to no address", a.to))?;
    let c = common::load(&a.input, a.asf.as_deref(), a.fps)?;
    let chosen = common::choose_database(&a.codec.db)?;
    let (db, db_line) = common::fitted_database(&chosen, &c.skeleton, &a.input)?;
    let settings = a.codec.settings(Target::Stream)?;
    let (packets, per) = encode_fitting(a, &c, db, &settings)?;
    let groups = joint_groups(&c.skeleton, per).len();
    let fps = c.motion.fps;
    println!(
        "input:     {} ({} frames at {} fps), database {db_line}",
        a.input.display(),
        c.motion.frame_count(),
        num(fps)
    );
    let biggest = packets
        .iter()
        .map(|p| p.packet.bytes.len() + ENVELOPE)
        .max()
        .unwrap_or(0);
    println!(
        "packets:   {} ({} per period, {} joints per packet), largest datagram {biggest} B of {}",
        packets.len(),
        common::plural(groups, "segment packet"),
        if per == 0 {
            "all".to_string()
        } else {
            per.to_string()
        },
        a.max_datagram
    );

    let bind = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
    let socket = UdpSocket::bind(bind).context("cannot open a UDP socket")?;
    socket
        .connect(to)
        .with_context(|| format!("cannot address {to}"))?;
    let mut rng = SplitMix(a.seed);
    // Packets held back by the reorder impairment: (packets still to pass
    // before it, packet).
    let mut held: VecDeque<(usize, Vec<u8>)> = VecDeque::new();
    let (mut sent, mut dropped, mut reordered, mut duplicated, mut bytes) = (0, 0, 0, 0, 0);
    let start = Instant::now();
    let send = |p: &[u8], sent: &mut usize, bytes: &mut usize| -> Result<()> {
        let d = envelope(p);
        // A receiver not yet listening refuses datagrams on some systems;
        // UDP does not care, neither does the sender.
        match socket.send(&d) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
            Err(e) => return Err(e).with_context(|| format!("cannot send to {to}")),
        }
        *sent += 1;
        *bytes += d.len();
        Ok(())
    };
    for t in &packets {
        if a.realtime {
            let due = Duration::from_secs_f64(t.at_frame as f64 / fps);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        // Four draws per packet whatever happens, so a seed's pattern of one
        // impairment does not depend on the others' probabilities.
        let (u_drop, u_reorder, u_dup, shift) =
            (rng.unit(), rng.unit(), rng.unit(), rng.next() % 2);
        let p = &t.packet.bytes;
        let data = matches!(t.packet.kind, PacketKind::Segment | PacketKind::Redundant);
        if data && u_drop < a.loss {
            dropped += 1;
        } else if u_reorder < a.reorder {
            reordered += 1;
            held.push_back((1 + shift as usize, p.clone()));
            if u_dup < a.duplicate {
                duplicated += 1;
                send(p, &mut sent, &mut bytes)?;
            }
            continue;
        } else {
            send(p, &mut sent, &mut bytes)?;
            if u_dup < a.duplicate {
                duplicated += 1;
                send(p, &mut sent, &mut bytes)?;
            }
        }
        // One more packet has passed those held back.
        for h in held.iter_mut() {
            h.0 -= 1;
        }
        while let Some(i) = held.iter().position(|h| h.0 == 0) {
            if let Some((_, p)) = held.remove(i) {
                send(&p, &mut sent, &mut bytes)?;
            }
        }
    }
    while let Some((_, p)) = held.pop_front() {
        send(&p, &mut sent, &mut bytes)?;
    }
    println!(
        "sent:      {sent} datagrams, {bytes} B to {to} in {:.3} s; impaired (seed {}): \
         {dropped} dropped, {reordered} held back, {duplicated} duplicated",
        start.elapsed().as_secs_f64(),
        a.seed
    );
    Ok(())
}

/// Options of `mocap receive`.
#[derive(Args, Debug)]
pub(crate) struct ReceiveArgs {
    /// Address to listen on, HOST:PORT (port 0: any free port, printed).
    #[arg(long, value_name = "HOST:PORT")]
    listen: String,
    /// Output `.amc` (with `.asf`) or `.bvh`.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
    /// Skeleton (`.asf`, or a `.bvh` for its hierarchy) of a stream that
    /// carries only its fingerprint.
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Where to write the skeleton of an AMC output (default: OUT with .asf).
    #[arg(long)]
    skeleton_out: Option<PathBuf>,
    /// Stop when nothing arrived for this long (seconds), if the end packet
    /// did not come.
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    idle_timeout: f64,
    /// Reordering repaired, in periods (0: none).
    #[arg(long, value_name = "PERIODS", default_value_t = 2)]
    jitter_window: usize,
    /// Longest a packet waits behind a gap before the gap is declared lost
    /// (milliseconds; default: the jitter window's duration, from the
    /// stream's S_M and frame rate). Lower it to bound the delay a loss
    /// adds; a packet reordered by more than this then counts as lost.
    #[arg(long, value_name = "MS")]
    hold_ms: Option<u64>,
    /// Decode only this stream id (default: that of the first header).
    #[arg(long, value_name = "N")]
    stream_id: Option<u32>,
    /// Largest datagram accepted in bytes; larger ones are rejected.
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_DATAGRAM)]
    max_datagram: usize,
    #[command(flatten)]
    db: DbArgs,
}

/// Latencies in buckets of about 1 % width: percentiles in fixed memory
/// however many packets arrive.
pub(crate) struct Histogram {
    counts: Vec<u64>,
    total: u64,
}

impl Histogram {
    const BUCKETS: usize = 2400; // 1.01^2400 us: beyond any latency

    pub(crate) fn new() -> Self {
        Histogram {
            counts: vec![0; Self::BUCKETS],
            total: 0,
        }
    }

    pub(crate) fn add(&mut self, micros: u64) {
        let b = ((micros.max(1) as f64).ln() / 1.01f64.ln()) as usize;
        if let Some(c) = self.counts.get_mut(b.min(Self::BUCKETS - 1)) {
            *c += 1;
        }
        self.total += 1;
    }

    /// The `q`-quantile in milliseconds (upper edge of its bucket).
    pub(crate) fn quantile_ms(&self, q: f64) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let want = ((self.total as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= want {
                return Some(1.01f64.powi(b as i32 + 1) / 1000.0);
            }
        }
        None
    }

    fn clear(&mut self) {
        self.counts.iter_mut().for_each(|c| *c = 0);
        self.total = 0;
    }
}

/// Figures of a receive run.
#[derive(Default, Clone, Copy)]
struct Counts {
    datagrams: u64,
    garbage: u64,
    packets: u64,
    frames: u64,
    exact: u64,
    concealed: u64,
    /// Frames not exact, some joint from a redundant copy and none
    /// concealed.
    recovered: u64,
}

fn ms(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.2} ms"))
}

pub(crate) fn run_receive(a: &ReceiveArgs) -> Result<()> {
    if !(a.idle_timeout.is_finite() && a.idle_timeout > 0.0) {
        bail!(
            "--idle-timeout must be a positive number, got {}",
            a.idle_timeout
        );
    }
    if a.max_datagram <= ENVELOPE || a.max_datagram > 65_507 {
        bail!(
            "--max-datagram must be in {}..=65507, got {}",
            ENVELOPE + 1,
            a.max_datagram
        );
    }
    let chosen = common::choose_database(&a.db)?;
    let skeleton = a.asf.as_deref().map(common::load_skeleton).transpose()?;
    let limits = Limits {
        max_packet_bytes: a.max_datagram - ENVELOPE,
        ..Limits::default()
    };
    let make_decoder = || -> Result<StreamDecoder<'_>> {
        let mut d = StreamDecoder::new(chosen.db.as_ref())
            .context("cannot load the stream models")?
            .with_limits(limits);
        if let Some(s) = &skeleton {
            d = d.with_skeleton(s.clone());
        }
        if let Some(id) = a.stream_id {
            d = d.with_stream_id(id);
        }
        Ok(d)
    };
    let mut dec = make_decoder()?;
    let mut jitter = JitterBuffer::new(JitterConfig {
        window_periods: a.jitter_window,
        max_packet_bytes: limits.max_packet_bytes,
        stream_id: a.stream_id,
        ..JitterConfig::default()
    });
    let socket =
        UdpSocket::bind(&a.listen).with_context(|| format!("cannot listen on {}", a.listen))?;
    let local = socket
        .local_addr()
        .context("cannot read the bound address")?;
    println!("listening: {local}");
    std::io::stdout().flush().ok();
    // Until a header tells the period's duration.
    let mut hold = Duration::from_millis(a.hold_ms.unwrap_or(200));
    let idle = Duration::from_secs_f64(a.idle_timeout);
    // Wake often enough to flush held packets and print the stats.
    socket
        .set_read_timeout(Some(Duration::from_millis(20)))
        .context("cannot set the socket timeout")?;

    // The released packets in order, for the output (bounded like a stream
    // file); frames are counted as the decoder hands them out.
    let mut log: Vec<u8> = Vec::new();
    let mut log_full = false;
    let mut buf = vec![0u8; 65_536];
    let (mut all, mut second) = (Histogram::new(), Histogram::new());
    let mut counts = Counts::default();
    let mut last_print = Counts::default();
    let start = Instant::now();
    let mut last_arrival = Instant::now();
    // Since when packets have been held without any being released.
    let mut stalled: Option<Instant> = None;
    let mut next_report = Duration::from_secs(1);
    let mut ended = false;
    let mut frame = mocap_codec::Frame {
        index: 0,
        rotations: Vec::new(),
        translations: Vec::new(),
        status: Vec::new(),
    };
    let mut groups_known = false;
    let mut copies_seen = false;
    let mut heard = false;
    // Why the decoder first refused a packet: the reason a stream does not
    // decode (no skeleton, another database) when nothing else is said.
    let mut refused: Option<String> = None;
    let mut deliver = |p: mocap_codec::stream::Released,
                       hold: &mut Duration,
                       dec: &mut StreamDecoder,
                       jitter: &mut JitterBuffer,
                       counts: &mut Counts,
                       all: &mut Histogram,
                       second: &mut Histogram|
     -> bool {
        let accepted = dec.push_packet(&p.bytes);
        if let Err(e) = &accepted {
            // Framed and checked, but the decoder refused it (a malformed
            // body, a header it cannot use).
            counts.garbage += 1;
            refused.get_or_insert_with(|| crate::decode::explain(e));
        }
        if let Ok(acc) = accepted {
            if acc != Accepted::Ignored {
                counts.packets += 1;
                if (log.len() + p.bytes.len()) as u64 <= limits.max_stream_bytes {
                    log.extend_from_slice(&p.bytes);
                } else {
                    log_full = true;
                }
            }
            if acc == Accepted::Segment {
                let lat = now_micros().saturating_sub(p.tag);
                all.add(lat);
                second.add(lat);
            }
            // A stream with redundant copies sends one more packet per
            // period: the reorder window counts it once the first is seen.
            if p.kind == PacketKind::Redundant && !copies_seen {
                jitter.set_packets_per_period(dec.joint_groups().len() + 1);
                copies_seen = true;
            }
            if let (false, Some(h)) = (groups_known, dec.header()) {
                let per = dec.joint_groups().len() + usize::from(copies_seen);
                jitter.set_packets_per_period(per);
                if a.hold_ms.is_none() && h.fps > 0.0 {
                    let period = h.s_m as f64 / h.fps;
                    let secs = (a.jitter_window as f64 * period).clamp(0.001, 10.0);
                    *hold = Duration::from_secs_f64(secs);
                }
                groups_known = true;
            }
        }
        matches!(accepted, Ok(Accepted::End))
    };
    let count_frames = |dec: &mut StreamDecoder, frame: &mut mocap_codec::Frame, c: &mut Counts| {
        while dec.next_frame_into(frame) {
            c.frames += 1;
            if frame.is_exact() {
                c.exact += 1;
            } else if frame
                .status
                .iter()
                .all(|s| matches!(s, JointStatus::Decoded | JointStatus::Recovered))
            {
                c.recovered += 1;
            } else {
                c.concealed += 1;
            }
        }
    };
    while !ended {
        match socket.recv_from(&mut buf) {
            Ok((n, _from)) => {
                last_arrival = Instant::now();
                heard = true;
                counts.datagrams += 1;
                let d = &buf[..n];
                if n > a.max_datagram || n <= ENVELOPE {
                    counts.garbage += 1;
                } else {
                    let (stamp, packet) = d.split_at(ENVELOPE);
                    let mut t = [0u8; ENVELOPE];
                    t.copy_from_slice(stamp);
                    if jitter.push(packet, u64::from_le_bytes(t)).is_err() {
                        counts.garbage += 1;
                    }
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return Err(e).context("cannot receive"),
        }
        // Packets wait behind a gap for at most `hold`, whatever the window
        // in packets says: a stream paced at its frame rate may not send a
        // window's worth for a long time.
        for pass in 0..2 {
            let mut progress = false;
            while let Some(p) = jitter.pop() {
                progress = true;
                if deliver(
                    p,
                    &mut hold,
                    &mut dec,
                    &mut jitter,
                    &mut counts,
                    &mut all,
                    &mut second,
                ) {
                    ended = true;
                }
                count_frames(&mut dec, &mut frame, &mut counts);
            }
            if progress || jitter.held() == 0 {
                stalled = None;
            }
            let since = *stalled.get_or_insert_with(Instant::now);
            if pass == 0 && jitter.held() > 0 && since.elapsed() >= hold {
                jitter.flush();
            } else {
                break;
            }
        }
        if start.elapsed() >= next_report {
            let s = jitter.stats();
            println!(
                "t={:>3}s     packets {} (+{}), lost {}, late {}, duplicates {}, rejected {}, \
                 frames {} (+{}), concealed {}, latency p50 {} p99 {}",
                next_report.as_secs(),
                counts.packets,
                counts.packets - last_print.packets,
                s.lost,
                s.late,
                s.duplicates,
                counts.garbage,
                counts.frames,
                counts.frames - last_print.frames,
                counts.concealed,
                ms(second.quantile_ms(0.5)),
                ms(second.quantile_ms(0.99)),
            );
            second.clear();
            last_print = counts;
            next_report = Duration::from_secs(start.elapsed().as_secs() + 1);
        }
        if !ended && last_arrival.elapsed() >= idle {
            break;
        }
    }
    jitter.flush();
    while let Some(p) = jitter.pop() {
        deliver(
            p,
            &mut hold,
            &mut dec,
            &mut jitter,
            &mut counts,
            &mut all,
            &mut second,
        );
        count_frames(&mut dec, &mut frame, &mut counts);
    }
    if let (0, Some(why)) = (counts.packets, &refused) {
        bail!("no packet of the stream on {local} could be decoded: {why}");
    }
    if !heard || counts.packets == 0 {
        bail!(
            "no packet of a stream arrived on {local} within {} s",
            num(a.idle_timeout)
        );
    }
    dec.finish().context("cannot finish the stream")?;
    count_frames(&mut dec, &mut frame, &mut counts);
    let s = jitter.stats();
    let why = if ended {
        "end packet".to_string()
    } else {
        format!("idle for {} s", num(a.idle_timeout))
    };
    println!(
        "received:  {} datagrams in {:.3} s (stopped: {why}); {} packets decoded, {} lost, \
         {} late, {} duplicates dropped, {} reordered and repaired, {} rejected, {} of other streams",
        counts.datagrams,
        start.elapsed().as_secs_f64(),
        counts.packets,
        s.lost,
        s.late,
        s.duplicates,
        s.reordered,
        counts.garbage,
        s.other_stream
    );
    let recovered = if counts.recovered > 0 {
        format!(", {} from redundant copies", counts.recovered)
    } else {
        String::new()
    };
    println!(
        "frames:    {} ({} exact, {} concealed{recovered})",
        counts.frames, counts.exact, counts.concealed
    );
    println!(
        "latency:   p50 {} p99 {} (send to decode, per segment packet)",
        ms(all.quantile_ms(0.5)),
        ms(all.quantile_ms(0.99))
    );
    if log_full {
        println!(
            "warning:   the stream exceeded {} B; the output holds its beginning",
            limits.max_stream_bytes
        );
    }
    let d = make_decoder()?
        .decode_all(&log)
        .context("cannot decode the received stream")?;
    let written = common::save(&a.output, &d.skeleton, &d.motion, a.skeleton_out.as_deref())?;
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
