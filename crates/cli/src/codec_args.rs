//! The codec options, defined once for every command that encodes, and the
//! one function that turns them into [`Settings`]: a command cannot miss an
//! option or fill a field differently from another.

use anyhow::{Context, Result};
use clap::Args;
use mocap_codec::stream::StreamConfig;
use mocap_codec::{ResidualMode, Settings};

use crate::DbArgs;

/// Segment length: shared by the encoders and by `train`, which must
/// segment its clips as the encoder will.
#[derive(Args, Clone, Debug)]
pub(crate) struct SegmentArgs {
    /// Longest segment S_M in frames: a stream's delay bound and the longest
    /// transform window [default: 64 for a container (a file has no delay to
    /// bound), 32 for a stream and for training, the paper's]
    #[arg(long, value_name = "FRAMES")]
    pub sm: Option<usize>,
}

impl SegmentArgs {
    /// `--sm`, else the default of what is made.
    pub(crate) fn s_m(&self, target: Target) -> usize {
        self.sm.unwrap_or(match target {
            Target::Container => mocap_codec::DEFAULT_S_M,
            Target::Stream => mocap_codec::PAPER_S_M,
        })
    }

    /// `--sm` for training a database: else the paper's, as the built-in
    /// database is trained.
    pub(crate) fn training_s_m(&self) -> usize {
        self.sm.unwrap_or(mocap_codec::PAPER_S_M)
    }
}

/// How often a stream repeats its header and embeds the skeleton in it:
/// shared by the commands that make streams (`send`, `stream-bench`;
/// `encode --stream` declares the same options, tied to `--stream`).
#[derive(Args, Clone, Copy, Debug)]
pub(crate) struct HeaderArgs {
    /// Repeat the header packet every N periods so a receiver may join late
    /// (0: only at the start).
    #[arg(long, value_name = "N", default_value_t = StreamConfig::default().header_interval)]
    pub header_interval: usize,
    /// Embed the skeleton in every N-th header packet (0: only the first);
    /// the others carry its fingerprint.
    #[arg(long, value_name = "N", default_value_t = StreamConfig::default().skeleton_interval)]
    pub skeleton_interval: usize,
    /// Send every segment packet again one period later, coded at K times
    /// t_L, so a receiver that lost it decodes the copy instead of
    /// concealing (0: off; costs bandwidth, see docs/streaming.md).
    #[arg(long, value_name = "K", default_value_t = StreamConfig::default().redundancy)]
    pub redundancy: u32,
    /// Frame packets with two sync bytes and a CRC32, as earlier versions
    /// did, instead of one sync byte and a CRC-16 (3 bytes more per packet).
    #[arg(long)]
    pub crc32: bool,
}

/// The packet check a `--crc32` flag asks for.
pub(crate) fn packet_check(crc32: bool) -> mocap_codec::stream::packet::PacketCheck {
    use mocap_codec::stream::packet::PacketCheck;
    if crc32 {
        PacketCheck::Crc32
    } else {
        PacketCheck::Crc16
    }
}

/// How a header interval reads in a summary line.
pub(crate) fn header_note(header_interval: usize) -> String {
    if header_interval == 0 {
        "header only at the start".to_string()
    } else {
        format!("header every {header_interval} periods")
    }
}

/// Options of every command that encodes (`encode`, `stream-bench`,
/// `view --encode`).
#[derive(Args, Clone, Debug)]
#[command(next_help_heading = "Codec options")]
pub(crate) struct CodecArgs {
    #[command(flatten)]
    pub db: DbArgs,
    /// Lower-body threshold t_L (quaternion distance).
    #[arg(long, value_name = "T_L", default_value_t = Settings::default().thresholds.t_l)]
    pub tl: f64,
    /// Upper-body threshold t_U as a multiple of t_L.
    #[arg(long, value_name = "RATIO", default_value_t = Settings::default().thresholds.t_u_ratio)]
    pub tu_ratio: f64,
    /// Translation error bound in centimetres.
    #[arg(long, value_name = "CM", default_value_t = Settings::default().thresholds.t_pos_cm)]
    pub tpos_cm: f64,
    #[command(flatten)]
    pub segment: SegmentArgs,
    /// Centimetres per skeleton length unit (default: from the ASF units; 1 for BVH).
    #[arg(long, value_name = "CM")]
    pub cm_per_unit: Option<f64>,
    /// Use the paper's fixed residual rule (zero the smallest half, 10-bit
    /// quantizer) instead of the bounded search; the error bound no longer holds.
    #[arg(long)]
    pub paper_residual: bool,
    /// Store only the skeleton's fingerprint; decoding then needs `--asf`.
    #[arg(long)]
    pub no_skeleton: bool,
    /// Code every N-th segment of a track without reference to earlier ones
    /// (1: every segment, so a lost packet costs only its own frames and the
    /// next packet's blended first ones; 0: only
    /// the first). Default 1 for a stream (`encode --stream`,
    /// `stream-bench`), else 0.
    #[arg(long, value_name = "N")]
    pub intra_period: Option<usize>,
    /// Blend the first N frames of each rotation segment from the previous
    /// segment's decoded motion (smooth seams; 0: off). Intra segments after
    /// the first are blended too unless `--no-intra-blend`.
    #[arg(long, value_name = "N", default_value_t = Settings::default().seam_blend)]
    pub seam_blend: usize,
    /// Turn off the in-loop filter of rotation frames (smooth motion; the
    /// bound is checked on the filtered frames). Containers only: streams
    /// are never filtered.
    #[arg(long)]
    pub no_smoothing: bool,
    /// Do not blend intra segments' seams (the codec before the intra
    /// blend: every intra seam, every stream packet's, then pops; a lost
    /// packet touches no frame of the next one).
    #[arg(long)]
    pub no_intra_blend: bool,
    /// Code a container's payload with its own tables only, not the
    /// built-in trained payload models (the containers of earlier
    /// versions; the motion decodes the same). Streams always use their
    /// stream models.
    #[arg(long)]
    pub own_tables: bool,
    /// Search as earlier versions did (the refinement smallest coefficients
    /// first, primitive ids estimated at 4): what they wrote, slightly
    /// larger; the motion stays within the bound either way.
    #[arg(long)]
    pub earlier_search: bool,
    /// Code a container's rotation coefficients without the contexts of
    /// each joint's parent, mirror joint and previous segments (container
    /// version 2, as earlier versions wrote; slightly larger). Streams are
    /// coded as their models say.
    #[arg(long)]
    pub no_joint_contexts: bool,
    /// Parent compensation: code each joint towards its input rotated
    /// against its parent's decoded error, by at most K times its threshold
    /// (0: off). Smoother motion and smaller position errors for more bytes
    /// (0.5: about 1.5 times the payload); the bound holds as without it.
    /// Containers only.
    #[arg(long, value_name = "K", default_value_t = 0.0)]
    pub compensate: f64,
}

/// What an encoding produces: the two have different loss needs, hence
/// different default intra periods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Target {
    /// An `.mcz` container, read whole: only the first segment is intra.
    Container,
    /// A packet stream, which may lose packets: every segment is intra.
    Stream,
}

impl CodecArgs {
    /// The codec settings these options select, checked. `use_database` is
    /// off only for `--no-db`; which database is used (if any fits the
    /// skeleton) is the caller's choice through [`crate::common::choose_database`].
    pub(crate) fn settings(&self, target: Target) -> Result<Settings> {
        let default_intra = match target {
            Target::Container => 0,
            Target::Stream => 1,
        };
        let s = Settings::default()
            .with_t_l(self.tl)
            .with_t_u_ratio(self.tu_ratio)
            .with_t_pos_cm(self.tpos_cm)
            .with_cm_per_unit(self.cm_per_unit)
            .with_residual(if self.paper_residual {
                ResidualMode::Paper
            } else {
                ResidualMode::Bounded
            })
            .with_database(!self.db.no_db)
            .with_embedded_skeleton(!self.no_skeleton)
            .with_seam_blend(self.seam_blend)
            .with_smoothing(!self.no_smoothing)
            .with_intra_blend(!self.no_intra_blend)
            .with_trained_tables(!self.own_tables)
            .with_joint_contexts(!self.no_joint_contexts)
            .with_search(if self.earlier_search {
                mocap_codec::Search::EARLIER
            } else {
                mocap_codec::Search::default()
            })
            .with_compensation(self.compensate)
            .with_s_m(self.segment.s_m(target))
            .with_intra_period(self.intra_period.unwrap_or(default_intra));
        s.validate().context("bad codec options")?;
        Ok(s)
    }
}
