//! `mocap encode` and `mocap decode` in batch mode: what one clip yields,
//! the summary and the JSON report (machinery in [`crate::batch`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use mocap_codec::WorstErrors;
use mocap_codec::{Encoder, StreamDecoder};
use mocap_io::{amc, asf, bvh, Convention, Skeleton};
use serde::Serialize;

use crate::batch::{self, ratio_of, show_ratio, Batch, Done, Worst};
use crate::codec_args::Target;
use crate::common::{self, ChosenDb};
use crate::decode::{self, DecodeArgs, EventSummary};
use crate::encode::{self, EncodeArgs};
use crate::packets;

/// The smoothness figures `mocap encode` prints, for the JSON report.
#[derive(Debug, Serialize)]
struct SmoothFigures {
    accel_p99_ratio: f64,
    accel_p99_decoded: f64,
    accel_p99_original: f64,
    accel_p99_ratio_seams: f64,
    accel_p99_ratio_inside: f64,
    jump_p99_cm: f64,
    jump_p99_seams_cm: f64,
    jump_p99_inside_cm: f64,
    jump_max_cm: f64,
    seam_inside_ratio: f64,
}

/// The figures of one encoded clip.
#[derive(Debug, Serialize, Default)]
struct Encoded {
    format: String,
    joints: usize,
    frames: usize,
    fps: f64,
    raw_bytes: u64,
    payload_bytes: u64,
    total_bytes: u64,
    max_d_lower: f64,
    max_d_upper: f64,
    max_translation_cm: Option<f64>,
    smoothness: Option<SmoothFigures>,
}

/// One clip in the JSON report: its figures flattened beside the paths.
#[derive(Serialize)]
struct Entry<'a, T: Serialize> {
    input: String,
    outputs: Vec<String>,
    #[serde(flatten)]
    figures: Option<&'a T>,
    #[serde(skip_serializing_if = "Option::is_none")]
    payload_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    total_ratio: Option<f64>,
    error: Option<&'a str>,
    warnings: &'a [String],
    seconds: f64,
}

/// One clip encoded as single-file `mocap encode` would.
fn encode_clip(
    a: &EncodeArgs,
    chosen: &ChosenDb,
    target: Target,
    input: &Path,
) -> Result<Done<Encoded>> {
    let (c, warnings) = {
        // `--animation` names a glTF file's animation; other inputs have one.
        let animation = a
            .animation
            .as_deref()
            .filter(|_| mocap_gltf::is_gltf_path(input));
        common::load_quiet(input, a.asf.as_deref(), a.fps, animation)?
    };
    let (skel, motion) = (&c.skeleton, &c.motion);
    let (cm, _) = common::cm_per_unit(a.codec.cm_per_unit, skel)?;
    let (db, _) = common::fitted_database(chosen, skel, input)?;
    let settings = a.codec.settings(target)?;
    let s_m = settings.segments.s_m;
    let mut f = Encoded {
        format: c.format.to_string(),
        joints: skel.joints.len(),
        frames: motion.frame_count(),
        fps: motion.fps,
        raw_bytes: motion.raw_bytes(),
        ..Encoded::default()
    };
    let bytes = if a.stream {
        let (packets, payload, reports) = encode::stream_packets(a, input, &c, db, &settings)?;
        let bytes: Vec<u8> = packets
            .iter()
            .flat_map(|p| p.bytes.iter().copied())
            .collect();
        let worst = WorstErrors::of(&reports);
        f.max_d_lower = worst.lower;
        f.max_d_upper = worst.upper;
        f.max_translation_cm = worst.translation_cm;
        f.payload_bytes = payload as u64;
        // As in single-file mode: measured on what a receiver decodes, which
        // needs an embedded skeleton.
        if let Ok(d) = StreamDecoder::new(db).and_then(|d| d.decode_all(&bytes)) {
            f.smoothness = Some(smooth(&encode::measure_smoothness(&c, &d.tracks, s_m, cm)?));
        }
        bytes
    } else {
        let enc = Encoder::new(db, settings)
            .context("bad encoder settings")?
            .encode(skel, motion)
            .with_context(|| format!("cannot encode {}", input.display()))?;
        let r = &enc.report;
        f.payload_bytes = r.payload_bytes as u64;
        f.max_d_lower = r.max_distance_lower;
        f.max_d_upper = r.max_distance_upper;
        f.max_translation_cm = WorstErrors::of(&r.joints).translation_cm;
        f.smoothness = Some(smooth(&encode::measure_smoothness(
            &c,
            &enc.decoded,
            s_m,
            cm,
        )?));
        enc.bytes
    };
    f.total_bytes = bytes.len() as u64;
    let ext = if a.stream { "mcs" } else { "mcz" };
    Ok(Done {
        outputs: vec![(ext, bytes)],
        figures: f,
        warnings,
    })
}

fn smooth(s: &mocap_io::smoothness::Smoothness) -> SmoothFigures {
    SmoothFigures {
        accel_p99_ratio: s.accel.all.ratio(),
        accel_p99_decoded: s.accel.all.decoded_p99,
        accel_p99_original: s.accel.all.original_p99,
        accel_p99_ratio_seams: s.accel.seams.ratio(),
        accel_p99_ratio_inside: s.accel.inside.ratio(),
        jump_p99_cm: s.jump.all.p99,
        jump_p99_seams_cm: s.jump.seams.p99,
        jump_p99_inside_cm: s.jump.inside.p99,
        jump_max_cm: s.jump.all.max,
        seam_inside_ratio: s.seam_inside_ratio(),
    }
}

/// The totals of an encoding batch.
#[derive(Serialize, Default)]
struct EncodeSummary {
    files: usize,
    encoded: usize,
    failed: usize,
    frames: usize,
    raw_bytes: u64,
    payload_bytes: u64,
    total_bytes: u64,
    payload_ratio: Option<f64>,
    total_ratio: Option<f64>,
    max_d_lower: Option<Worst>,
    max_d_upper: Option<Worst>,
    max_translation_cm: Option<Worst>,
    failures: Vec<String>,
    jobs: usize,
    seconds: f64,
}

/// `mocap encode` in batch mode.
pub(crate) fn encode(a: &EncodeArgs) -> Result<()> {
    if a.report {
        bail!("--report applies to one input (batch mode reports with --json)");
    }
    common::check_fps(a.fps)?;
    let target = if a.stream {
        Target::Stream
    } else {
        Target::Container
    };
    a.codec.settings(target)?;
    let chosen = common::choose_database(&a.codec.db)?;
    let jobs = batch::plan(&a.inputs, &["amc", "bvh", "glb", "gltf"])?;
    let b = batch::run(&jobs, &a.output, &a.batch, "encode", |input| {
        encode_clip(a, &chosen, target, input)
    })?;
    let mut s = EncodeSummary {
        files: b.outcomes.len(),
        jobs: b.jobs,
        seconds: b.seconds,
        ..EncodeSummary::default()
    };
    for o in &b.outcomes {
        match &o.result {
            Ok(f) => {
                s.encoded += 1;
                s.frames += f.frames;
                s.raw_bytes += f.raw_bytes;
                s.payload_bytes += f.payload_bytes;
                s.total_bytes += f.total_bytes;
                Worst::add(&mut s.max_d_lower, Some(f.max_d_lower), &o.input);
                Worst::add(&mut s.max_d_upper, Some(f.max_d_upper), &o.input);
                Worst::add(&mut s.max_translation_cm, f.max_translation_cm, &o.input);
            }
            Err(_) => s.failures.push(o.input.display().to_string()),
        }
    }
    s.failed = s.failures.len();
    s.payload_ratio = ratio_of(s.raw_bytes, s.payload_bytes);
    s.total_ratio = ratio_of(s.raw_bytes, s.total_bytes);
    if a.batch.json {
        let clips: Vec<_> = b
            .outcomes
            .iter()
            .map(|o| {
                let f = o.result.as_ref().ok();
                Entry {
                    input: o.input.display().to_string(),
                    outputs: paths(&o.outputs),
                    figures: f,
                    payload_ratio: f.and_then(|f| ratio_of(f.raw_bytes, f.payload_bytes)),
                    total_ratio: f.and_then(|f| ratio_of(f.raw_bytes, f.total_bytes)),
                    error: o.result.as_ref().err().map(String::as_str),
                    warnings: &o.warnings,
                    seconds: o.seconds,
                }
            })
            .collect();
        batch::print_json(&Report {
            command: "encode",
            output_dir: a.output.display().to_string(),
            clips,
            summary: &s,
        })?;
    } else {
        println!(
            "files:     {} encoded, {} failed, into {}",
            s.encoded,
            s.failed,
            a.output.display()
        );
        println!("frames:    {}", s.frames);
        println!("raw:       {} B (DOF values x 4 B x frames)", s.raw_bytes);
        println!(
            "payload:   {} B, ratio {} vs raw",
            s.payload_bytes,
            show_ratio(s.payload_ratio)
        );
        println!(
            "total:     {} B, ratio {} vs raw",
            s.total_bytes,
            show_ratio(s.total_ratio)
        );
        println!("max d lower: {}", Worst::show(&s.max_d_lower, ""));
        println!("max d upper: {}", Worst::show(&s.max_d_upper, ""));
        println!(
            "max translation: {}",
            Worst::show(&s.max_translation_cm, " cm")
        );
        print_time(&b);
    }
    batch::report_failures(&b.outcomes)
}

/// The JSON report of a batch.
#[derive(Serialize)]
struct Report<'a, C: Serialize, S: Serialize> {
    command: &'static str,
    output_dir: String,
    clips: Vec<C>,
    summary: &'a S,
}

fn paths(p: &[PathBuf]) -> Vec<String> {
    p.iter().map(|p| p.display().to_string()).collect()
}

fn print_time<T>(b: &Batch<T>) {
    println!(
        "time:      {:.2} s with {}",
        b.seconds,
        common::plural(b.jobs, "job")
    );
}

/// The figures of one decoded clip.
#[derive(Debug, Serialize, Default)]
struct Decoded {
    /// `container` or `packets`.
    kind: &'static str,
    format: String,
    joints: usize,
    frames: usize,
    fps: f64,
    input_bytes: u64,
    raw_bytes: u64,
    /// Packet files: rejected stretches, lost packets, concealed joint-frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    rejected: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    lost_packets: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    concealed_joint_frames: Option<usize>,
}

/// One file decoded as single-file `mocap decode` would, written as AMC +
/// ASF for an Acclaim skeleton and as BVH for a BVH one.
fn decode_clip(
    a: &DecodeArgs,
    chosen: &ChosenDb,
    skel: Option<&Skeleton>,
    input: &Path,
) -> Result<Done<Decoded>> {
    let bytes = decode::read_stream(input)?;
    let mut f = Decoded {
        input_bytes: bytes.len() as u64,
        ..Decoded::default()
    };
    let (skeleton, motion) = if packets::is_packet_file(&bytes) {
        let scan = packets::scan(&bytes);
        let d =
            decode::decode_packets(input, &bytes, &scan, chosen.db.as_ref(), skel, a.stream_id)?;
        let concealed = decode::status_counts(&d).concealed;
        f.kind = "packets";
        f.rejected = Some(d.rejected);
        f.lost_packets = Some(EventSummary::of(&d.events).lost.len());
        f.concealed_joint_frames = Some(concealed);
        (d.skeleton, d.motion)
    } else {
        if a.stream_id.is_some() {
            bail!(
                "--stream-id applies to packet files; {} is not one",
                input.display()
            );
        }
        let d = decode::decode_bytes(input, &bytes, chosen.db.as_ref(), skel)?;
        f.kind = "container";
        (d.skeleton, d.motion)
    };
    f.joints = skeleton.joints.len();
    f.frames = motion.frame_count();
    f.fps = motion.fps;
    f.raw_bytes = motion.raw_bytes();
    let fail = || format!("cannot write the decoded {}", input.display());
    let outputs = match skeleton.convention {
        Convention::Acclaim => {
            f.format = "AMC".into();
            vec![
                (
                    "asf",
                    asf::write(&skeleton).with_context(fail)?.into_bytes(),
                ),
                (
                    "amc",
                    amc::write(&skeleton, &motion)
                        .with_context(fail)?
                        .into_bytes(),
                ),
            ]
        }
        Convention::Bvh => {
            f.format = "BVH".into();
            vec![(
                "bvh",
                bvh::write(&skeleton, &motion)
                    .with_context(fail)?
                    .into_bytes(),
            )]
        }
    };
    Ok(Done {
        outputs,
        figures: f,
        warnings: Vec::new(),
    })
}

/// The totals of a decoding batch.
#[derive(Serialize, Default)]
struct DecodeSummary {
    files: usize,
    decoded: usize,
    failed: usize,
    frames: usize,
    input_bytes: u64,
    raw_bytes: u64,
    ratio: Option<f64>,
    lost_packets: usize,
    concealed_joint_frames: usize,
    failures: Vec<String>,
    jobs: usize,
    seconds: f64,
}

/// `mocap decode` in batch mode.
pub(crate) fn decode(a: &DecodeArgs) -> Result<()> {
    if a.skeleton_out.is_some() {
        bail!(
            "--skeleton-out applies to one input (batch mode writes each skeleton beside its clip)"
        );
    }
    let chosen = common::choose_database(&a.db)?;
    let skel = a.asf.as_deref().map(common::load_skeleton).transpose()?;
    let jobs = batch::plan(&a.inputs, &["mcz", "mcs"])?;
    let b = batch::run(&jobs, &a.output, &a.batch, "decode", |input| {
        decode_clip(a, &chosen, skel.as_ref(), input)
    })?;
    let mut s = DecodeSummary {
        files: b.outcomes.len(),
        jobs: b.jobs,
        seconds: b.seconds,
        ..DecodeSummary::default()
    };
    for o in &b.outcomes {
        match &o.result {
            Ok(f) => {
                s.decoded += 1;
                s.frames += f.frames;
                s.input_bytes += f.input_bytes;
                s.raw_bytes += f.raw_bytes;
                s.lost_packets += f.lost_packets.unwrap_or(0);
                s.concealed_joint_frames += f.concealed_joint_frames.unwrap_or(0);
            }
            Err(_) => s.failures.push(o.input.display().to_string()),
        }
    }
    s.failed = s.failures.len();
    s.ratio = ratio_of(s.raw_bytes, s.input_bytes);
    if a.batch.json {
        let clips: Vec<_> = b
            .outcomes
            .iter()
            .map(|o| {
                let f = o.result.as_ref().ok();
                Entry {
                    input: o.input.display().to_string(),
                    outputs: paths(&o.outputs),
                    figures: f,
                    payload_ratio: None,
                    total_ratio: f.and_then(|f| ratio_of(f.raw_bytes, f.input_bytes)),
                    error: o.result.as_ref().err().map(String::as_str),
                    warnings: &o.warnings,
                    seconds: o.seconds,
                }
            })
            .collect();
        batch::print_json(&Report {
            command: "decode",
            output_dir: a.output.display().to_string(),
            clips,
            summary: &s,
        })?;
    } else {
        println!(
            "files:     {} decoded, {} failed, into {}",
            s.decoded,
            s.failed,
            a.output.display()
        );
        println!("frames:    {}", s.frames);
        println!(
            "read:      {} B; raw {} B (DOF values x 4 B x frames), ratio {}",
            s.input_bytes,
            s.raw_bytes,
            show_ratio(s.ratio)
        );
        if s.lost_packets > 0 || s.concealed_joint_frames > 0 {
            println!(
                "losses:    {} packets lost, {} joint-frames concealed",
                s.lost_packets, s.concealed_joint_frames
            );
        }
        print_time(&b);
    }
    batch::report_failures(&b.outcomes)
}
