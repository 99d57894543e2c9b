//! The `mocap` command-line tool: inspect and convert motion-capture clips,
//! train primitive databases, encode and decode `.mcz` containers and
//! real-time packet files, simulate a lossy channel, benchmark the stream
//! codec, and compare a decoded clip with its original.

mod batch;
mod batch_cmds;
mod bench;
mod codec_args;
mod common;
mod compare;
mod decode;
mod encode;
mod inspect;
mod net;
mod netbench;
mod packets;
mod simulate;
mod train;
mod viewer_cmds;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "mocap",
    version,
    about = "Motion-capture codec tools (ASF/AMC and BVH)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// Where the primitive database comes from.
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct DbArgs {
    /// Primitive database file (`.mcdb`, from `mocap train`); default: the
    /// built-in database.
    #[arg(long, value_name = "DB", conflicts_with = "no_db")]
    pub db: Option<PathBuf>,
    /// Use no primitive database.
    #[arg(long)]
    pub no_db: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Print what a clip, an `.mcz` container or a packet file holds.
    ///
    /// For `.bvh`/`.amc`: format, joints, DOFs, frames, frame rate, duration
    /// and raw size. For `.mcz` (recognised by extension or content): the
    /// container header, sizes, bits per frame, and whether the payload
    /// decodes. For a packet file (recognised by content): the stream
    /// header, packet counts and bytes by kind, damage and sequence gaps,
    /// and a check decode with its losses.
    Inspect {
        /// A `.bvh`, `.amc` or `.mcz` file.
        file: PathBuf,
        /// Skeleton of an AMC file (default: found next to it), or of an
        /// `.mcz` stream that does not embed its own (`.asf` or `.bvh`).
        #[arg(long)]
        asf: Option<PathBuf>,
        /// Frame rate of an AMC file (default 120; 60 for CMU subjects 60, 61, 79, 88).
        #[arg(long)]
        fps: Option<f64>,
        #[command(flatten)]
        db: DbArgs,
        /// Packet files: the stream id to show (default: that of the first header).
        #[arg(long, value_name = "N")]
        stream_id: Option<u32>,
    },
    /// Convert between AMC, BVH and glTF (or rewrite in the same format).
    Convert {
        /// Input `.bvh`, `.amc`, `.glb` or `.gltf`.
        input: PathBuf,
        /// Output `.bvh`, `.amc` or `.glb`.
        #[arg(short, long)]
        output: PathBuf,
        /// Skeleton of an AMC input.
        #[arg(long)]
        asf: Option<PathBuf>,
        /// Frame rate of an AMC input.
        #[arg(long)]
        fps: Option<f64>,
        /// Where to write the skeleton of an AMC output (default: OUT with .asf).
        #[arg(long)]
        skeleton_out: Option<PathBuf>,
        /// The animation of a glTF input, by name or index (default: the first).
        #[arg(long, value_name = "NAME|INDEX")]
        animation: Option<String>,
        /// Centimetres per skeleton unit for a `.glb` output (glTF is in metres;
        /// default: the ASF units, or 1 for a BVH, which states none).
        #[arg(long, value_name = "X")]
        cm_per_unit: Option<f64>,
    },
    /// Train a primitive database from clips (one skeleton family).
    Train(train::TrainArgs),
    /// Encode a clip into an `.mcz` container, or with `--stream` a packet file;
    /// or a library of clips in batch mode (several inputs or a directory).
    Encode(encode::EncodeArgs),
    /// Decode an `.mcz` container or a packet file to `.amc` (with `.asf`) or `.bvh`;
    /// or many in batch mode (several inputs or a directory).
    Decode(decode::DecodeArgs),
    /// Drop and damage packets of a packet file as a lossy channel would
    /// (reproducible for a seed).
    SimulateLoss(simulate::SimulateArgs),
    /// Stream encoder and decoder figures on a clip: per-frame latency
    /// percentiles, throughput, bytes and state, for one or many streams.
    StreamBench(bench::BenchArgs),
    /// Send a clip as a packet stream over UDP, optionally paced at its frame
    /// rate and impaired (drop, reorder, duplicate) reproducibly for a seed.
    Send(net::SendArgs),
    /// Receive a packet stream over UDP, decode it live with per-second
    /// figures, and write the clip.
    Receive(net::ReceiveArgs),
    /// Streams of a clip over loopback UDP into one receiver, end to end with
    /// impairments: exact and concealed frames, latency, throughput, memory.
    NetBench(netbench::NetBenchArgs),
    /// Compare a decoded clip with its original: rotation error per joint and
    /// joint position error.
    Compare(compare::CompareArgs),
    /// Write a self-contained HTML page that plays one clip, or two side by
    /// side with per-joint error colours and an error plot.
    View(viewer_cmds::ViewCmd),
    /// Write a per-joint error-over-time figure (SVG).
    Plot(viewer_cmds::PlotCmd),
    /// The paper's 2AFC perceptual study: prepare a study page, analyze results.
    #[command(subcommand)]
    Study(viewer_cmds::StudyCmd),
    /// Estimated share of viewers who notice the distortion at a t_L.
    Jnd(viewer_cmds::JndCmd),
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Inspect {
            file,
            asf,
            fps,
            db,
            stream_id,
        } => inspect::run(&file, asf.as_deref(), fps, &db, stream_id),
        Cmd::Convert {
            input,
            output,
            asf,
            fps,
            skeleton_out,
            animation,
            cm_per_unit,
        } => {
            let c = common::load_with(&input, asf.as_deref(), fps, animation.as_deref())?;
            let written = common::save_with(
                &output,
                &c.skeleton,
                &c.motion,
                skeleton_out.as_deref(),
                cm_per_unit,
            )?;
            for p in written {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
        Cmd::Train(a) => train::run(&a),
        Cmd::Encode(a) => encode::run(&a),
        Cmd::Decode(a) => decode::run(&a),
        Cmd::SimulateLoss(a) => simulate::run(&a),
        Cmd::StreamBench(a) => bench::run(&a),
        Cmd::Send(a) => net::run_send(&a),
        Cmd::Receive(a) => net::run_receive(&a),
        Cmd::NetBench(a) => netbench::run(&a),
        Cmd::Compare(a) => compare::run(&a),
        Cmd::View(c) => viewer_cmds::run_view(&c),
        Cmd::Plot(c) => viewer_cmds::run_plot(&c),
        Cmd::Study(c) => viewer_cmds::run_study(&c),
        Cmd::Jnd(c) => viewer_cmds::run_jnd(&c),
    }
}

/// The error chain on one line, skipping causes already spelled out by the
/// message before them.
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if out.contains(&c) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&c);
    }
    // A multi-line cause must not break the one-line contract.
    out.replace(['\n', '\r'], " ")
}

/// A command-line usage error on one line: clap's message up to its usage
/// block, with the indented continuation lines joined on.
fn usage_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let mut parts = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if l.is_empty() || l.starts_with("Usage:") || l.starts_with("For more information") {
            break;
        }
        parts.push(l.strip_prefix("error:").unwrap_or(l).trim().to_string());
    }
    let msg = parts.join(" ");
    if msg.is_empty() {
        "invalid command line (try --help)".to_string()
    } else {
        format!("{msg} (try --help)")
    }
}

/// A reader that stops reading (`mocap inspect x | head`) is not an error of
/// ours: `println!` reports the closed pipe by panicking, so that one panic
/// ends the process quietly, as a killed-by-SIGPIPE tool would.
fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141); // 128 + SIGPIPE, what shells report for it
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    quiet_on_broken_pipe();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                e.exit();
            }
            eprintln!("error: {}", usage_line(&e));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::{Args, Command, CommandFactory};

    use super::Cli;
    use crate::codec_args::{CodecArgs, SegmentArgs};

    /// What a user sees of an option: its name, default and help.
    fn describe(cmd: &Command, id: &str) -> (Option<String>, Vec<String>, String) {
        let arg = cmd
            .get_arguments()
            .find(|a| a.get_id() == id)
            .unwrap_or_else(|| panic!("`{}` has no option `{id}`", cmd.get_name()));
        (
            arg.get_long().map(str::to_string),
            arg.get_default_values()
                .iter()
                .map(|v| v.to_string_lossy().into_owned())
                .collect(),
            arg.get_help().map(|h| h.to_string()).unwrap_or_default(),
        )
    }

    fn ids(cmd: &Command) -> Vec<String> {
        cmd.get_arguments()
            .map(|a| a.get_id().to_string())
            .collect()
    }

    #[test]
    fn command_line_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    /// Every command that encodes offers every codec option, spelled,
    /// defaulted and explained as `CodecArgs` defines it, so `encode` and
    /// `stream-bench` in particular cannot drift apart.
    #[test]
    fn encoding_commands_expose_the_same_codec_options() {
        let codec = CodecArgs::augment_args(Command::new("codec"));
        let cli = Cli::command();
        let sub = |name: &str| cli.find_subcommand(name).unwrap().clone();
        let (encode, bench) = (sub("encode"), sub("stream-bench"));
        for id in ids(&codec) {
            let want = describe(&codec, &id);
            for cmd in [&encode, &bench, &sub("view")] {
                assert_eq!(describe(cmd, &id), want, "{} --{id}", cmd.get_name());
            }
        }
        for long in [
            "tl",
            "tu-ratio",
            "tpos-cm",
            "sm",
            "db",
            "no-db",
            "intra-period",
        ] {
            for cmd in [&encode, &bench] {
                assert!(
                    cmd.get_arguments().any(|a| a.get_long() == Some(long)),
                    "{} lacks --{long}",
                    cmd.get_name()
                );
            }
        }
        // `train` segments as the encoder will: the same `--sm`.
        let segment = SegmentArgs::augment_args(Command::new("segment"));
        assert_eq!(describe(&sub("train"), "sm"), describe(&segment, "sm"));
    }
}
