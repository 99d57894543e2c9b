//! A jitter buffer: puts packets that a datagram link reordered back in
//! sequence order before they reach a [`StreamDecoder`](super::StreamDecoder).
//!
//! The decoder takes packets in the order they were sent and counts one that
//! arrives after a later one as lost. Between a socket and the decoder, a
//! [`JitterBuffer`] holds packets that arrive early and releases them by
//! sequence number (pull style: [`push`](JitterBuffer::push) what arrives,
//! then [`pop`](JitterBuffer::pop) until `None`):
//!
//! * a packet that arrives before `W` packets with higher sequence numbers
//!   than its own is released in order, where `W` is the window in packets
//!   (`window_periods` x packets per period, + 1 for a repeated header);
//! * a missing sequence number is declared lost once a packet `W` or more
//!   numbers past it has arrived (or on [`flush`](JitterBuffer::flush)); when
//!   it arrives after that it is counted late and dropped;
//! * duplicates are dropped;
//! * damaged bytes and packets of other stream ids are rejected and counted.
//!
//! Added delay: none while packets arrive in order (a packet is released as
//! soon as its predecessor is). After a loss, the packets behind the gap wait
//! until `W` more packets have arrived, about `window_periods` periods of
//! `S_M` frames, or until the caller flushes (on an idle timeout, say).
//!
//! Memory is bounded: at most `window_periods x max_packets_per_period + 1`
//! packets of at most `max_packet_bytes` each are held; a flood of future
//! sequence numbers declares the gap lost and releases packets, it does not
//! grow the buffer.
//!
//! ```
//! use mocap_codec::stream::{JitterBuffer, JitterConfig, StreamDecoder};
//! # fn run(datagrams: Vec<Vec<u8>>) -> mocap_codec::Result<()> {
//! let mut jitter = JitterBuffer::new(JitterConfig::default());
//! let mut dec = StreamDecoder::new(None)?;
//! for d in &datagrams {
//!     let _ = jitter.push(d, 0); // garbage is counted in `jitter.stats()`
//!     while let Some(p) = jitter.pop() {
//!         let _ = dec.push_packet(&p.bytes);
//!     }
//! }
//! jitter.flush();
//! while let Some(p) = jitter.pop() {
//!     let _ = dec.push_packet(&p.bytes);
//! }
//! dec.finish()?;
//! # Ok(()) }
//! ```

use std::collections::{BTreeMap, VecDeque};

use crate::error::Result;
use crate::Limits;

use super::packet::{self, PacketKind};

/// Options of a [`JitterBuffer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JitterConfig {
    /// Reordering tolerated, in periods (0: none, every gap is a loss at
    /// once). Default 2.
    pub window_periods: usize,
    /// Segment packets per period (joint groups), if known; otherwise it is
    /// learnt from the packets released (starting at 1).
    pub packets_per_period: Option<usize>,
    /// Upper bound of the learnt packets per period, so forged packets
    /// cannot widen the window (and the memory) without bound. Default 64.
    pub max_packets_per_period: usize,
    /// Largest packet accepted (default: [`Limits::max_packet_bytes`]).
    pub max_packet_bytes: usize,
    /// Accept only this stream id (default: the id of the first header).
    pub stream_id: Option<u32>,
}

impl Default for JitterConfig {
    fn default() -> Self {
        JitterConfig {
            window_periods: 2,
            packets_per_period: None,
            max_packets_per_period: 64,
            max_packet_bytes: Limits::default().max_packet_bytes,
            stream_id: None,
        }
    }
}

/// What [`JitterBuffer::push`] did with a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Pushed {
    /// Held until it is its turn (possibly released by the next `pop`).
    Held,
    /// Its sequence number was already declared lost: dropped.
    Late,
    /// Already held or released: dropped.
    Duplicate,
    /// Of another stream id: dropped.
    OtherStream(u32),
    /// The buffer was full (the caller did not `pop`): dropped.
    Overflow,
}

/// A packet released in sequence order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Released {
    /// The packet's bytes, for [`StreamDecoder::push_packet`](super::StreamDecoder::push_packet).
    pub bytes: Vec<u8>,
    /// Sequence number.
    pub seq: u64,
    /// Kind.
    pub kind: PacketKind,
    /// The caller's tag given to [`push`](JitterBuffer::push) (a send or
    /// arrival time, say).
    pub tag: u64,
}

/// Counts of what a [`JitterBuffer`] saw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JitterStats {
    /// Packets pushed (valid or not).
    pub pushed: u64,
    /// Packets released in order.
    pub released: u64,
    /// Sequence numbers skipped: declared lost.
    pub lost: u64,
    /// Packets that arrived after their sequence number was declared lost.
    pub late: u64,
    /// Duplicates dropped.
    pub duplicates: u64,
    /// Damaged or malformed packets (bad sync, CRC, size).
    pub rejected: u64,
    /// Packets of other stream ids.
    pub other_stream: u64,
    /// Packets dropped because the buffer was full.
    pub overflow: u64,
    /// Packets released out of arrival order: reordering repaired.
    pub reordered: u64,
}

#[derive(Debug, Clone)]
struct Held {
    bytes: Vec<u8>,
    kind: PacketKind,
    stream_id: u32,
    tag: u64,
    /// Period of a segment packet ([`packet::period_key`], to learn packets
    /// per period).
    period: Option<u64>,
    /// Arrival order, to count repaired reorderings.
    arrival: u64,
}

/// Reorders packets by sequence number within a window (see the [module
/// documentation](self)).
#[derive(Debug, Clone)]
pub struct JitterBuffer {
    config: JitterConfig,
    stream_id: Option<u32>,
    /// Sequence number released next (`None` before the start is known).
    next: Option<u64>,
    /// Highest sequence number accepted.
    newest: Option<u64>,
    held: BTreeMap<u64, Held>,
    /// For the sequence numbers just below `next` (oldest first): whether
    /// each was released (a copy is a duplicate) or skipped (a copy is late).
    recent: VecDeque<bool>,
    per_period: usize,
    /// First frame and count of the run of segment packets released last.
    run: Option<(u64, usize)>,
    last_arrival: u64,
    arrivals: u64,
    flushing: bool,
    stats: JitterStats,
}

impl JitterBuffer {
    /// An empty buffer.
    pub fn new(config: JitterConfig) -> Self {
        let per_period = config
            .packets_per_period
            .unwrap_or(1)
            .clamp(1, config.max_packets_per_period.max(1));
        JitterBuffer {
            config,
            stream_id: config.stream_id,
            next: None,
            newest: None,
            held: BTreeMap::new(),
            recent: VecDeque::new(),
            per_period,
            run: None,
            last_arrival: 0,
            arrivals: 0,
            flushing: false,
            stats: JitterStats::default(),
        }
    }

    /// The window in packets: a gap is declared lost once a packet this many
    /// sequence numbers past it has arrived.
    pub fn window_packets(&self) -> u64 {
        (self.config.window_periods as u64).saturating_mul(self.per_period as u64) + 1
    }

    /// Most packets ever held at once.
    pub fn capacity(&self) -> usize {
        self.config
            .window_periods
            .saturating_mul(self.config.max_packets_per_period.max(1))
            .saturating_add(1)
    }

    /// Sets the segment packets per period (from
    /// [`StreamDecoder::joint_groups`](super::StreamDecoder::joint_groups)
    /// once a header is decoded, say), bounded by `max_packets_per_period`.
    pub fn set_packets_per_period(&mut self, n: usize) {
        self.per_period = n.clamp(1, self.config.max_packets_per_period.max(1));
    }

    /// The stream id accepted, once known.
    pub fn stream_id(&self) -> Option<u32> {
        self.stream_id
    }

    /// Packets held now.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// Bytes of packets held now.
    pub fn held_bytes(&self) -> usize {
        self.held.values().map(|h| h.bytes.len()).sum()
    }

    /// What the buffer saw so far.
    pub fn stats(&self) -> JitterStats {
        self.stats
    }

    /// Takes one packet's bytes (exactly one packet) with a caller's tag
    /// returned on release. Damaged bytes are an error (counted as
    /// rejected); everything else is an outcome.
    pub fn push(&mut self, bytes: &[u8], tag: u64) -> Result<Pushed> {
        self.stats.pushed += 1;
        let raw = match packet::parse(bytes, self.config.max_packet_bytes) {
            Ok(r) if r.len == bytes.len() => r,
            Ok(r) => {
                self.stats.rejected += 1;
                return Err(crate::Error::malformed_at(
                    "bytes after the packet",
                    format!("{} bytes after the packet", bytes.len() - r.len),
                ));
            }
            Err(e) => {
                self.stats.rejected += 1;
                return Err(e);
            }
        };
        match self.stream_id {
            Some(id) if id != raw.stream_id => {
                self.stats.other_stream += 1;
                return Ok(Pushed::OtherStream(raw.stream_id));
            }
            None if raw.kind == PacketKind::Header => self.lock(raw.stream_id),
            _ => {}
        }
        if let Some(next) = self.next {
            if raw.seq < next {
                let back = next - raw.seq;
                let released = usize::try_from(back)
                    .ok()
                    .and_then(|b| self.recent.len().checked_sub(b))
                    .and_then(|i| self.recent.get(i).copied())
                    .unwrap_or(false);
                return Ok(if released {
                    self.stats.duplicates += 1;
                    Pushed::Duplicate
                } else {
                    self.stats.late += 1;
                    Pushed::Late
                });
            }
        }
        if let Some(h) = self.held.get(&raw.seq) {
            // Before the stream id is known two streams may share a number.
            return Ok(if h.stream_id == raw.stream_id {
                self.stats.duplicates += 1;
                Pushed::Duplicate
            } else {
                self.stats.other_stream += 1;
                Pushed::OtherStream(raw.stream_id)
            });
        }
        if self.held.len() >= self.capacity() {
            self.stats.overflow += 1;
            return Ok(Pushed::Overflow);
        }
        let period = packet::period_key(&raw);
        self.arrivals += 1;
        self.held.insert(
            raw.seq,
            Held {
                bytes: bytes.to_vec(),
                kind: raw.kind,
                stream_id: raw.stream_id,
                tag,
                period,
                arrival: self.arrivals,
            },
        );
        self.newest = Some(self.newest.map_or(raw.seq, |n| n.max(raw.seq)));
        Ok(Pushed::Held)
    }

    /// Releases everything held on the following `pop`s, declaring the gaps
    /// lost: call it at the end of a stream, or when nothing arrived for a
    /// while. Packets pushed afterwards are handled as before.
    pub fn flush(&mut self) {
        self.flushing = true;
    }

    /// The next packet in sequence order, if it may leave now.
    pub fn pop(&mut self) -> Option<Released> {
        let (&first, _) = self.held.first_key_value()?;
        let newest = self.newest.unwrap_or(first);
        let w = self.window_packets();
        let next = match self.next {
            Some(n) => n,
            // The stream's first packet, or the oldest once the window has
            // filled (joined late, or the first packets were lost).
            None if first == 0 || self.flushing || newest - first >= w => first,
            None => return None,
        };
        if first != next {
            // A gap: lost once a packet a window past it has arrived.
            if !(self.flushing || newest.saturating_sub(next) >= w) {
                return None;
            }
            let skipped = first - next;
            self.stats.lost = self.stats.lost.saturating_add(skipped);
            self.mark(skipped, false);
        }
        let h = self.held.remove(&first)?;
        self.next = Some(first.saturating_add(1));
        self.mark(1, true);
        if self.held.is_empty() {
            self.flushing = false;
        }
        if h.arrival < self.last_arrival {
            self.stats.reordered += 1;
        }
        self.last_arrival = self.last_arrival.max(h.arrival);
        self.learn(h.period);
        self.stats.released += 1;
        Some(Released {
            bytes: h.bytes,
            seq: first,
            kind: h.kind,
            tag: h.tag,
        })
    }

    /// Accepts only `id` from now on, dropping what is held of others.
    fn lock(&mut self, id: u32) {
        self.stream_id = Some(id);
        let before = self.held.len();
        self.held.retain(|_, h| h.stream_id == id);
        self.stats.other_stream += (before - self.held.len()) as u64;
        self.newest = self.held.keys().next_back().copied();
    }

    /// Records `n` sequence numbers passed (released or skipped), keeping
    /// only a window's worth.
    fn mark(&mut self, n: u64, released: bool) {
        let keep = usize::try_from(self.window_packets())
            .unwrap_or(usize::MAX)
            .min(self.capacity());
        let n = usize::try_from(n).unwrap_or(usize::MAX).min(keep);
        self.recent.extend((0..n).map(|_| released));
        while self.recent.len() > keep {
            self.recent.pop_front();
        }
    }

    /// Learns packets per period from runs of segment packets of one
    /// period, unless it was given.
    fn learn(&mut self, period: Option<u64>) {
        let Some(f) = period else {
            return;
        };
        let count = match self.run {
            Some((g, c)) if g == f => c + 1,
            _ => 1,
        };
        self.run = Some((f, count));
        if self.config.packets_per_period.is_none() && count > self.per_period {
            self.set_packets_per_period(count);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stream::packet::PacketCheck;

    fn seg(seq: u64, period: usize) -> Vec<u8> {
        let mut body = Vec::new();
        packet::PeriodBody {
            period,
            group: 0,
            short: None,
            payload: &[1, 2, 3],
        }
        .write(1, &mut body);
        packet::write_period(7, seq, false, &body, PacketCheck::Crc16)
    }

    fn header(seq: u64, id: u32) -> Vec<u8> {
        packet::write(PacketKind::Header, id, seq, &[0], PacketCheck::Crc32)
    }

    fn drain(j: &mut JitterBuffer, out: &mut Vec<u64>) {
        while let Some(p) = j.pop() {
            out.push(p.seq);
        }
    }

    fn packets(n: u64) -> Vec<Vec<u8>> {
        std::iter::once(header(0, 7))
            .chain((1..n).map(|s| seg(s, s as usize)))
            .collect()
    }

    #[test]
    fn in_order_passes_straight_through() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        let mut out = Vec::new();
        for p in packets(10) {
            assert_eq!(j.push(&p, 0).unwrap(), Pushed::Held);
            let before = out.len();
            drain(&mut j, &mut out);
            assert_eq!(out.len(), before + 1, "no delay in order");
        }
        assert_eq!(out, (0..10).collect::<Vec<_>>());
        assert_eq!(j.held(), 0);
    }

    #[test]
    fn swaps_within_the_window_are_repaired() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        let ps = packets(8);
        let mut out = Vec::new();
        for i in [0, 2, 1, 3, 5, 4, 7, 6] {
            j.push(&ps[i], 0).unwrap();
            drain(&mut j, &mut out);
        }
        assert_eq!(out, (0..8).collect::<Vec<_>>());
        let s = j.stats();
        assert_eq!((s.lost, s.late, s.reordered), (0, 0, 3));
    }

    #[test]
    fn beyond_the_window_is_lost_then_late() {
        let mut j = JitterBuffer::new(JitterConfig {
            packets_per_period: Some(1),
            ..JitterConfig::default()
        });
        assert_eq!(j.window_packets(), 3);
        let ps = packets(10);
        let mut out = Vec::new();
        for i in [0, 2, 3, 4, 5, 1, 6] {
            let r = j.push(&ps[i], 0).unwrap();
            if i == 1 {
                assert_eq!(r, Pushed::Late);
            }
            drain(&mut j, &mut out);
        }
        assert_eq!(out, vec![0, 2, 3, 4, 5, 6]);
        assert_eq!((j.stats().lost, j.stats().late), (1, 1));
    }

    #[test]
    fn duplicates_are_dropped() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        let ps = packets(4);
        let mut out = Vec::new();
        for i in [0, 0, 2, 2, 1, 1, 3, 1] {
            j.push(&ps[i], 0).unwrap();
            drain(&mut j, &mut out);
        }
        assert_eq!(out, vec![0, 1, 2, 3]);
        assert_eq!(j.stats().duplicates, 4);
    }

    #[test]
    fn flush_releases_across_gaps() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        let ps = packets(6);
        let mut out = Vec::new();
        for i in [0, 1, 3, 4] {
            j.push(&ps[i], 0).unwrap();
            drain(&mut j, &mut out);
        }
        assert_eq!(out, vec![0, 1], "3 and 4 wait for 2 (within the window)");
        j.flush();
        drain(&mut j, &mut out);
        assert_eq!(out, vec![0, 1, 3, 4]);
        assert_eq!(j.stats().lost, 1);
        // Afterwards the buffer waits at gaps again.
        j.push(&ps[5], 0).unwrap();
        drain(&mut j, &mut out);
        assert_eq!(out.last(), Some(&5));
    }

    #[test]
    fn garbage_and_other_streams_are_counted() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        assert!(j.push(b"not a packet", 0).is_err());
        let mut flipped = seg(1, 1);
        flipped[5] ^= 1;
        assert!(j.push(&flipped, 0).is_err());
        j.push(&header(0, 7), 0).unwrap();
        assert_eq!(j.push(&header(1, 9), 0).unwrap(), Pushed::OtherStream(9));
        let s = j.stats();
        assert_eq!((s.rejected, s.other_stream), (2, 1));
    }

    #[test]
    fn a_flood_of_future_numbers_stays_bounded() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        j.push(&header(0, 7), 0).unwrap();
        let mut out = Vec::new();
        drain(&mut j, &mut out);
        let mut most = 0;
        for k in 0..10_000u64 {
            j.push(&seg(1000 + k * 997, 1), 0).unwrap();
            drain(&mut j, &mut out);
            most = most.max(j.held());
        }
        assert!(most <= j.capacity(), "held {most}");
        // Without popping, pushes beyond the capacity are dropped.
        let mut j = JitterBuffer::new(JitterConfig::default());
        for k in 0..10_000u64 {
            let _ = j.push(&seg(1 + k * 3, 1), 0);
        }
        assert_eq!(j.held(), j.capacity());
        assert!(j.stats().overflow > 0);
    }

    #[test]
    fn learns_packets_per_period() {
        let mut j = JitterBuffer::new(JitterConfig::default());
        j.push(&header(0, 7), 0).unwrap();
        for s in 1..=3 {
            j.push(&seg(s, 0), 0).unwrap();
        }
        while j.pop().is_some() {}
        assert_eq!(j.window_packets(), 2 * 3 + 1);
    }
}
