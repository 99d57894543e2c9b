//! `mocap decode`: an `.mcz` container or a packet file back to AMC/ASF or BVH.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use mocap_codec::primitives::Database;
use mocap_codec::stream::{
    joint_groups, Event, JointStatus, PacketKind, StreamDecoded, StreamDecoder,
};
use mocap_codec::{Decoded, Decoder};
use mocap_io::Skeleton;

use crate::batch::{self, BatchArgs};
use crate::batch_cmds;
use crate::common::{self, num, percent};
use crate::{packets, DbArgs};

/// Options of `mocap decode`.
#[derive(Args, Debug)]
pub(crate) struct DecodeArgs {
    /// Input: an `.mcz` container or a packet file (`mocap encode --stream`),
    /// told apart by their first bytes; several files or directories
    /// (walked for `.mcz` and `.mcs`) select batch mode.
    #[arg(required = true, value_name = "INPUT")]
    pub(crate) inputs: Vec<PathBuf>,
    /// Output `.amc` (its skeleton goes next to it as `.asf`), `.bvh` or
    /// `.glb` (binary glTF: skinned skeleton, one animation); in
    /// batch mode a directory that mirrors the input tree, each clip written
    /// as `.amc` + `.asf` or `.bvh` by the kind of its skeleton.
    #[arg(short, long, value_name = "OUT.amc|OUT.bvh|OUT.glb|DIR")]
    pub(crate) output: PathBuf,
    #[command(flatten)]
    pub(crate) db: DbArgs,
    /// Skeleton (`.asf`, or a `.bvh` for its hierarchy) of a stream that
    /// does not embed its own.
    #[arg(long)]
    pub(crate) asf: Option<PathBuf>,
    /// Where to write the skeleton of an AMC output (default: OUT with .asf).
    #[arg(long, value_name = "S.asf")]
    pub(crate) skeleton_out: Option<PathBuf>,
    /// Packet files: decode this stream id (default: that of the first header).
    #[arg(long, value_name = "N")]
    pub(crate) stream_id: Option<u32>,
    #[command(flatten)]
    pub(crate) batch: BatchArgs,
}

impl DecodeArgs {
    /// The input of single-file mode.
    fn input(&self) -> &Path {
        &self.inputs[0]
    }
}

/// Reads a stream file.
pub(crate) fn read_stream(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

/// A codec error as one message, with a hint for the errors a user can fix.
pub(crate) fn explain(e: &mocap_codec::Error) -> String {
    let hint = match e {
        mocap_codec::Error::DatabaseMismatch { .. } => "; pass its database with --db",
        mocap_codec::Error::SkeletonRequired(_) => "; pass its skeleton with --asf",
        _ => "",
    };
    format!("{e}{hint}")
}

/// Decodes `bytes` read from `path`.
pub(crate) fn decode_bytes(
    path: &Path,
    bytes: &[u8],
    db: Option<&Database>,
    skeleton: Option<&Skeleton>,
) -> Result<Decoded> {
    Decoder::new(db)
        .decode(bytes, skeleton)
        .map_err(|e| anyhow::anyhow!("cannot decode {}: {}", path.display(), explain(&e)))
}

/// A stream decoder for stream `id`.
fn stream_decoder<'d>(
    db: Option<&'d Database>,
    skeleton: Option<&Skeleton>,
    id: u32,
) -> Result<StreamDecoder<'d>> {
    let mut d = StreamDecoder::new(db)
        .context("cannot load the stream models")?
        .with_stream_id(id);
    if let Some(s) = skeleton {
        d = d.with_skeleton(s.clone());
    }
    Ok(d)
}

/// Decodes a packet file read from `path`: every packet of one stream,
/// losses concealed.
pub(crate) fn decode_packets(
    path: &Path,
    bytes: &[u8],
    scan: &packets::Scan,
    db: Option<&Database>,
    skeleton: Option<&Skeleton>,
    stream_id: Option<u32>,
) -> Result<StreamDecoded> {
    let fail = |e: &mocap_codec::Error| anyhow!("cannot decode {}: {}", path.display(), explain(e));
    let id = scan
        .choose_stream(stream_id)
        .with_context(|| format!("cannot decode {}", path.display()))?;
    // A decoder that cannot use a header only records why; trying the
    // headers alone surfaces the reason (database, skeleton, stream models).
    // Repeated headers may carry only the skeleton's fingerprint, so one
    // that embeds it (or any, with `--asf`) is enough.
    let mut missing = None;
    for h in scan.of_stream(id).filter(|p| p.kind == PacketKind::Header) {
        let mut probe = stream_decoder(db, skeleton, id)?;
        match probe.push_packet(bytes.get(h.at.clone()).unwrap_or(&[])) {
            Ok(_) => {
                missing = None;
                break;
            }
            Err(e @ mocap_codec::Error::SkeletonRequired(_)) => {
                missing.get_or_insert(e);
            }
            Err(e) => return Err(fail(&e)),
        }
    }
    if let Some(e) = missing {
        return Err(fail(&e));
    }
    stream_decoder(db, skeleton, id)?
        .decode_all(bytes)
        .map_err(|e| fail(&e))
}

/// What the events of a decoded packet stream add up to.
#[derive(Debug, Default)]
pub(crate) struct EventSummary {
    /// Lost (period, joint group) packets.
    pub lost: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)>,
    /// Sequence gaps and the packets missing in them.
    pub gaps: usize,
    pub missing: u64,
    /// Why packets were rejected (in order).
    pub rejected: Vec<String>,
    /// Segment packets before any header.
    pub no_header: usize,
    /// Packets of periods already emitted.
    pub late: usize,
    /// Packets of other stream ids.
    pub other_stream: usize,
    /// Events of kinds not listed above.
    pub other: usize,
}

impl EventSummary {
    pub(crate) fn of(events: &[Event]) -> Self {
        let mut s = EventSummary::default();
        for e in events {
            match e {
                Event::SequenceGap { expected, found } => {
                    s.gaps += 1;
                    s.missing += found.saturating_sub(*expected);
                }
                Event::Rejected(why) => s.rejected.push(why.clone()),
                Event::Lost { frames, joints } => s.lost.push((frames.clone(), joints.clone())),
                Event::NoHeader => s.no_header += 1,
                Event::Late { .. } => s.late += 1,
                Event::OtherStream(_) => s.other_stream += 1,
                _ => s.other += 1,
            }
        }
        s
    }
}

/// Per-status joint-frame counts over the joints with channels:
/// Joint-frames of a decoded stream by status.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StatusCounts {
    pub(crate) concealed: usize,
    pub(crate) drifted: usize,
    /// From redundant copies.
    pub(crate) recovered: usize,
    /// Joint-frames with channels.
    pub(crate) total: usize,
    /// Frames with every joint decoded.
    pub(crate) exact: usize,
}

/// Counts the joint-frames of `d` by status.
pub(crate) fn status_counts(d: &StreamDecoded) -> StatusCounts {
    let coded: Vec<bool> = d
        .skeleton
        .joints
        .iter()
        .map(|j| !j.channels.is_empty())
        .collect();
    let mut n = StatusCounts::default();
    for frame in &d.status {
        let mut all = true;
        for (s, _) in frame.iter().zip(&coded).filter(|(_, c)| **c) {
            n.total += 1;
            all &= *s == JointStatus::Decoded;
            match s {
                JointStatus::Decoded => {}
                JointStatus::Concealed => n.concealed += 1,
                JointStatus::Drifted => n.drifted += 1,
                JointStatus::Recovered => n.recovered += 1,
            }
        }
        n.exact += usize::from(all);
    }
    n
}

/// Prints the loss figures of a decoded packet stream, labels padded to
/// `width`; the sequence gaps only with `gaps` (a caller may have shown them).
pub(crate) fn print_losses(d: &StreamDecoded, groups: usize, width: usize, gaps: bool) {
    let label = |l: &str| format!("{:<width$}", format!("{l}:"));
    let ev = EventSummary::of(&d.events);
    let reason = ev
        .rejected
        .first()
        .map(|r| format!(" (first: {r})"))
        .unwrap_or_default();
    println!(
        "{}{} (damaged stretches, adjacent damaged packets counting once, or malformed \
         packets){reason}",
        label("rejected"),
        d.rejected
    );
    let ranges: Vec<String> = ev
        .lost
        .iter()
        .map(|(f, j)| {
            if groups > 1 {
                format!(
                    "frames {}..{} joints {}..{}",
                    f.start, f.end, j.start, j.end
                )
            } else {
                format!("{}..{}", f.start, f.end)
            }
        })
        .collect();
    println!(
        "{}{} packets of a period and joint group{}",
        label("lost"),
        ev.lost.len(),
        if ranges.is_empty() {
            String::new()
        } else {
            format!(": {}", packets::list(&ranges, 8))
        }
    );
    if gaps {
        println!(
            "{}{} sequence gaps, {} packets missing",
            label("gaps"),
            ev.gaps,
            ev.missing
        );
    }
    let mut ignored = Vec::new();
    for (n, what) in [
        (ev.no_header, "before any header"),
        (ev.late, "late or duplicate"),
        (ev.other_stream, "of other stream ids"),
        (ev.other, "for other reasons"),
    ] {
        if n > 0 {
            ignored.push(format!("{n} {what}"));
        }
    }
    if !ignored.is_empty() {
        println!("{}{} packets", label("ignored"), ignored.join(", "));
    }
    let n = status_counts(d);
    let recovered = if n.recovered > 0 {
        format!(
            "recovered from redundant copies {} ({}); ",
            n.recovered,
            percent(n.recovered as f64, n.total as f64)
        )
    } else {
        String::new()
    };
    println!(
        "{}{} of {} joint-frames ({}); drifted {} ({}); {recovered}{} of {} frames exact",
        label("concealed"),
        n.concealed,
        n.total,
        percent(n.concealed as f64, n.total as f64),
        n.drifted,
        percent(n.drifted as f64, n.total as f64),
        n.exact,
        d.status.len()
    );
}

pub(crate) fn run(a: &DecodeArgs) -> Result<()> {
    if batch::is_batch(&a.inputs, &a.output) {
        return batch_cmds::decode(a);
    }
    a.batch.check_single()?;
    let bytes = read_stream(a.input())?;
    let chosen = common::choose_database(&a.db)?;
    let skel = a.asf.as_deref().map(common::load_skeleton).transpose()?;
    if packets::is_packet_file(&bytes) {
        return run_packets(a, &bytes, &chosen, skel.as_ref());
    }
    if a.stream_id.is_some() {
        bail!(
            "--stream-id applies to packet files; {} is not one",
            a.input().display()
        );
    }
    let d = decode_bytes(a.input(), &bytes, chosen.db.as_ref(), skel.as_ref())?;
    let written = common::save(&a.output, &d.skeleton, &d.motion, a.skeleton_out.as_deref())?;
    println!(
        "decoded {} frames at {} fps, {} joints, {}",
        d.motion.frame_count(),
        num(d.motion.fps),
        d.skeleton.joints.len(),
        db_note(d.header.database, &chosen.origin)
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn db_note(fingerprint: u64, origin: &str) -> String {
    if fingerprint == 0 {
        "no database".to_string()
    } else {
        format!("database {origin} ({fingerprint:016x})")
    }
}

fn run_packets(
    a: &DecodeArgs,
    bytes: &[u8],
    chosen: &common::ChosenDb,
    skel: Option<&Skeleton>,
) -> Result<()> {
    let scan = packets::scan(bytes);
    let d = decode_packets(
        a.input(),
        bytes,
        &scan,
        chosen.db.as_ref(),
        skel,
        a.stream_id,
    )?;
    let written = common::save(&a.output, &d.skeleton, &d.motion, a.skeleton_out.as_deref())?;
    let id = scan.choose_stream(a.stream_id)?;
    let stated = scan.of_stream(id).find_map(|p| p.end_frames).map_or_else(
        || "no end packet".to_string(),
        |n| format!("the end packet says {n}"),
    );
    println!(
        "decoded {} frames at {} fps ({stated}), {} joints, {}, stream id {id}",
        d.motion.frame_count(),
        num(d.motion.fps),
        d.skeleton.joints.len(),
        db_note(d.header.database, &chosen.origin)
    );
    println!(
        "first frame: {} (stream frame index; nonzero after a late join)",
        d.first_frame
    );
    let per = packets_per_period(&scan, bytes, id, &d.skeleton);
    print_losses(&d, per, 11, true);
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Segment packets per period (joint groups) of stream `id`, from its
/// first header.
pub(crate) fn packets_per_period(
    scan: &packets::Scan,
    bytes: &[u8],
    id: u32,
    skel: &Skeleton,
) -> usize {
    scan.of_stream(id)
        .find(|p| p.kind == PacketKind::Header)
        .and_then(|p| packets::read_header(bytes.get(p.at.clone())?, Some(skel)).ok())
        .map_or(1, |h| joint_groups(skel, h.joints_per_packet).len())
}
