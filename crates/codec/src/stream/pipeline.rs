//! A stream encoder that codes on its own thread, so the caller's
//! `push_frame` only copies the frame.
//!
//! [`StreamEncoder::push_frame`] codes every joint of a period in the push
//! that closes it (milliseconds for a 31-joint skeleton), so a capture or
//! game loop that pushes on its own thread stalls once per period.
//! [`PipelinedEncoder`] moves that work to a coding thread: a push checks
//! and copies the frame, the push that closes a period hands the period's
//! frames over, and the packets come back through [`PipelinedEncoder::try_next`].
//! The packets are the same bytes as the encoder's on the caller's thread
//! (the coding thread runs it unchanged); only when they are available
//! differs: after the coding of their period, as before, but without the
//! caller waiting for it.
//!
//! The hand-off queue is bounded ([`PipelinedEncoder::QUEUE`] periods): a
//! caller that pushes faster than the thread codes blocks at the hand-off
//! instead of growing the queue.
//!
//! ```
//! use mocap_codec::stream::{PipelinedEncoder, StreamDecoder, StreamEncoder, StreamInfo};
//! use mocap_codec::Settings;
//! use mocap_io::{amc, asf, Limits};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/asf-amc");
//! let skel = asf::read(format!("{dir}/tiny.asf").as_ref(), &Limits::default())?;
//! let motion = amc::read(format!("{dir}/tiny.amc").as_ref(), &skel, 30.0, &Limits::default())?;
//! let settings = Settings::stream();
//! let enc = StreamEncoder::new(None, settings, &skel, StreamInfo::of(&motion))?;
//! let mut dec = StreamDecoder::new(None)?;
//! std::thread::scope(|scope| -> Result<(), Box<dyn std::error::Error>> {
//!     let mut enc = PipelinedEncoder::spawn(scope, enc)?;
//!     for f in 0..motion.frame_count() {
//!         enc.push_frame(motion.frame(f).unwrap_or(&[]))?;
//!         while let Some(coded) = enc.try_next()? {
//!             for p in &coded.packets {
//!                 dec.push_packet(&p.bytes)?;
//!             }
//!         }
//!     }
//!     let (rest, _encoder) = enc.finish()?;
//!     for p in rest.iter().flat_map(|c| &c.packets) {
//!         dec.push_packet(&p.bytes)?;
//!     }
//!     Ok(())
//! })?;
//! dec.finish()?;
//! let mut frames = 0;
//! while dec.next_frame().is_some() {
//!     frames += 1;
//! }
//! assert_eq!(frames, motion.frame_count());
//! # Ok(())
//! # }
//! ```

use std::sync::mpsc::{self, Receiver, RecvError, RecvTimeoutError, SyncSender, TryRecvError};
use std::thread::{Scope, ScopedJoinHandle};
use std::time::{Duration, Instant};

use super::encoder::{check_frame, StreamEncoder};
use super::packet::Packet;
use crate::error::{Error, Result};

/// Packets of one hand-off, with when the period was handed over and when
/// its packets were ready.
#[derive(Debug, Clone)]
pub struct Coded {
    /// The packets, in stream order (a header where one is due, copies,
    /// segment packets; after [`PipelinedEncoder::finish`], the end packet).
    pub packets: Vec<Packet>,
    /// When the push that closed the period handed it over.
    pub queued_at: Instant,
    /// When the coding thread had its packets.
    pub ready_at: Instant,
}

/// Work for the coding thread: the frames of a period, channel values
/// frame after frame.
struct Job {
    frames: Vec<f64>,
    /// Frames in `frames` (a skeleton may have no channels).
    count: usize,
    queued_at: Instant,
    /// The open period's frames (possibly none), then the end.
    last: bool,
}

/// What the coding thread sends back.
enum Reply {
    /// A period's packets and its emptied frame buffer, for reuse.
    Coded(Coded, Vec<f64>),
    Failed(Error),
}

/// A [`StreamEncoder`] running on a scoped coding thread (see the module
/// docs).
#[derive(Debug)]
pub struct PipelinedEncoder<'scope, 'env> {
    jobs: Option<SyncSender<Job>>,
    replies: Receiver<Reply>,
    thread: Option<ScopedJoinHandle<'scope, StreamEncoder<'env>>>,
    channels: usize,
    s_m: usize,
    /// Frames of the open period.
    buf: Vec<f64>,
    open: usize,
    /// Emptied buffers sent back by the coding thread.
    spare: Vec<Vec<f64>>,
    /// Hand-offs whose packets have not come back yet.
    pending: usize,
    /// Set once the coding thread failed or a misuse was reported.
    failed: bool,
}

impl<'scope, 'env: 'scope> PipelinedEncoder<'scope, 'env> {
    /// Periods the hand-off queue holds before a push blocks.
    pub const QUEUE: usize = 4;

    /// Starts a coding thread in `scope` for `encoder`, which has no frames
    /// yet.
    pub fn spawn(scope: &'scope Scope<'scope, 'env>, encoder: StreamEncoder<'env>) -> Result<Self> {
        if encoder.frames() > 0 {
            return Err(Error::Misuse("pipelined encoder given frames already"));
        }
        let channels = encoder.channels();
        let s_m = encoder.settings().segments.s_m;
        let (jobs, job_rx) = mpsc::sync_channel(Self::QUEUE);
        let (reply_tx, replies) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("mocap-stream-encoder".into())
            .spawn_scoped(scope, move || code(encoder, &job_rx, &reply_tx))
            .map_err(|_| Error::Internal("cannot start the coding thread"))?;
        Ok(PipelinedEncoder {
            jobs: Some(jobs),
            replies,
            thread: Some(thread),
            channels,
            s_m,
            buf: Vec::with_capacity(channels * s_m),
            open: 0,
            spare: Vec::new(),
            pending: 0,
            failed: false,
        })
    }

    /// Adds one frame (as [`StreamEncoder::push_frame`]). The push that
    /// closes a period hands it to the coding thread; it blocks only when
    /// [`Self::QUEUE`] periods wait there. A coding error of an earlier
    /// period is returned here or from [`Self::try_next`].
    pub fn push_frame(&mut self, values: &[f64]) -> Result<()> {
        if self.failed {
            return Err(Error::Misuse("push after a failure"));
        }
        if self.jobs.is_none() {
            return Err(Error::Misuse("push after finish"));
        }
        check_frame(values, self.channels)?;
        self.buf.extend_from_slice(values);
        self.open += 1;
        if self.open == self.s_m {
            let fresh = self
                .spare
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(self.channels * self.s_m));
            let frames = std::mem::replace(&mut self.buf, fresh);
            let count = std::mem::take(&mut self.open);
            self.hand_off(Job {
                frames,
                count,
                queued_at: Instant::now(),
                last: false,
            })?;
        }
        Ok(())
    }

    /// The packets of the next coded period, if they are ready (never
    /// blocks).
    pub fn try_next(&mut self) -> Result<Option<Coded>> {
        match self.replies.try_recv() {
            Ok(r) => self.reply(r).map(Some),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => self.lost_thread(),
        }
    }

    /// The packets of the next coded period, waiting for them at most
    /// `timeout` (a loop that waits for its next frame can wait here
    /// instead, and send packets as soon as they are coded). `None` at
    /// once when nothing is pending.
    pub fn wait_next(&mut self, timeout: Duration) -> Result<Option<Coded>> {
        if self.pending == 0 {
            return self.try_next();
        }
        match self.replies.recv_timeout(timeout) {
            Ok(r) => self.reply(r).map(Some),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => self.lost_thread(),
        }
    }

    /// Periods handed over whose packets were not taken yet.
    pub fn pending(&self) -> usize {
        self.pending
    }

    /// Frames held for the open period.
    pub fn buffered_frames(&self) -> usize {
        self.open
    }

    /// Codes the open period, ends the stream and waits for the coding
    /// thread: every packet not taken yet, ending with the end packet (as
    /// [`StreamEncoder::finish`]), and the encoder (its reports and
    /// figures).
    pub fn finish(mut self) -> Result<(Vec<Coded>, StreamEncoder<'env>)> {
        if self.failed {
            return Err(Error::Misuse("finish after a failure"));
        }
        let frames = std::mem::take(&mut self.buf);
        let count = std::mem::take(&mut self.open);
        self.hand_off(Job {
            frames,
            count,
            queued_at: Instant::now(),
            last: true,
        })?;
        // The thread ends after the last job: the queue closes.
        self.jobs = None;
        let mut out = Vec::with_capacity(self.pending);
        while self.pending > 0 {
            match self.replies.recv() {
                Ok(r) => out.push(self.reply(r)?),
                Err(RecvError) => return self.lost_thread(),
            }
        }
        let encoder = self
            .thread
            .take()
            .ok_or(Error::Internal("coding thread joined twice"))?
            .join()
            .map_err(|_| Error::Internal("the coding thread panicked"))?;
        Ok((out, encoder))
    }

    fn hand_off(&mut self, job: Job) -> Result<()> {
        let Some(jobs) = &self.jobs else {
            return Err(Error::Misuse("push after finish"));
        };
        self.pending += 1;
        if jobs.send(job).is_err() {
            // The thread stopped: it failed, and said why after the
            // packets of the periods before (lost with the stream).
            while let Ok(r) = self.replies.recv() {
                if let Reply::Failed(e) = r {
                    self.failed = true;
                    return Err(e);
                }
            }
            return self.lost_thread();
        }
        Ok(())
    }

    fn reply(&mut self, r: Reply) -> Result<Coded> {
        match r {
            Reply::Coded(c, mut buf) => {
                self.pending = self.pending.saturating_sub(1);
                buf.clear();
                self.spare.push(buf);
                Ok(c)
            }
            Reply::Failed(e) => {
                self.failed = true;
                Err(e)
            }
        }
    }

    fn lost_thread<T>(&mut self) -> Result<T> {
        self.failed = true;
        Err(Error::Internal(
            "the coding thread stopped without a reason",
        ))
    }
}

/// The coding thread: codes each job's frames and sends their packets back
/// until the end or the first error, and returns the encoder.
fn code<'env>(
    mut enc: StreamEncoder<'env>,
    jobs: &Receiver<Job>,
    replies: &mpsc::Sender<Reply>,
) -> StreamEncoder<'env> {
    let channels = enc.channels();
    // A closed reply channel means the caller is gone: stop quietly.
    while let Ok(job) = jobs.recv() {
        let Job {
            frames,
            count,
            queued_at,
            last,
        } = job;
        let mut packets = Vec::new();
        let mut run = || -> Result<()> {
            for k in 0..count {
                let frame = frames.get(k * channels..(k + 1) * channels).unwrap_or(&[]);
                packets.extend(enc.push_frame(frame)?);
            }
            if last {
                packets.extend(enc.finish()?);
            }
            Ok(())
        };
        let reply = match run() {
            Ok(()) => Reply::Coded(
                Coded {
                    packets,
                    queued_at,
                    ready_at: Instant::now(),
                },
                frames,
            ),
            Err(e) => {
                let _ = replies.send(Reply::Failed(e));
                break;
            }
        };
        if replies.send(reply).is_err() || last {
            break;
        }
    }
    enc
}
