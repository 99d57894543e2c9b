//! `mocap encode`: a clip into an `.mcz` stream, with its size and error figures.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use mocap_codec::settings::BodyGroup;
use mocap_codec::tally::Kind;
use mocap_codec::{Encoder, Report, ResidualMode, Settings};

use crate::common::{self, bits_per_frame, num, percent, ratio};
use crate::DbArgs;

/// Options of `mocap encode`.
#[derive(Args, Debug)]
pub(crate) struct EncodeArgs {
    /// Input `.amc` or `.bvh`.
    input: PathBuf,
    /// Output stream (`.mcz`).
    #[arg(short, long, value_name = "OUT.mcz")]
    output: PathBuf,
    /// Skeleton of an AMC input (default: found next to it).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Frame rate of an AMC input (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    #[command(flatten)]
    db: DbArgs,
    /// Lower-body threshold t_L (quaternion distance).
    #[arg(long, default_value_t = Settings::default().t_l)]
    tl: f64,
    /// Upper-body threshold as a multiple of t_L.
    #[arg(long, default_value_t = Settings::default().t_u_ratio)]
    tu_ratio: f64,
    /// Translation error bound in centimetres.
    #[arg(long, default_value_t = Settings::default().t_pos_cm)]
    tpos_cm: f64,
    /// Longest segment S_M in frames (the delay bound).
    #[arg(long, default_value_t = Settings::default().s_m)]
    sm: usize,
    /// Centimetres per skeleton length unit (default: from the ASF units; 1 for BVH).
    #[arg(long)]
    cm_per_unit: Option<f64>,
    /// Use the paper's fixed residual rule (zero the smallest half, 10-bit
    /// quantizer) instead of the bounded search; the error bound no longer holds.
    #[arg(long)]
    paper_residual: bool,
    /// Store only the skeleton's fingerprint; decoding then needs `--asf`.
    #[arg(long)]
    no_skeleton: bool,
    /// Also print where the bits go: per joint (segments, share of segments
    /// with a residual and with a primitive predictor, estimated bits per
    /// frame and share) and per kind of symbol. Bits are the encoder's
    /// estimates from its symbol statistics; the real payload is shown next
    /// to their total.
    #[arg(long)]
    report: bool,
}

pub(crate) fn run(a: &EncodeArgs) -> Result<()> {
    let c = common::load(&a.input, a.asf.as_deref(), a.fps)?;
    let (skel, motion) = (&c.skeleton, &c.motion);
    let (cm, cm_origin) = common::cm_per_unit(a.cm_per_unit, skel)?;
    let chosen = common::choose_database(&a.db)?;
    let map = mocap_codec::streams::database_map(skel, chosen.db.as_ref());
    let fitted = map.iter().filter(|m| m.is_some()).count();
    let (db, db_line) = match &chosen.db {
        None => (None, "none".to_string()),
        Some(_) if fitted == 0 && chosen.explicit => bail!(
            "database {} knows none of the joints of {} (matched by name and rotation DOF count); \
             use another --db or --no-db",
            chosen.origin,
            a.input.display()
        ),
        Some(_) if fitted == 0 => (
            None,
            "none (the built-in database knows none of these joints)".to_string(),
        ),
        Some(d) => (
            Some(d),
            format!(
                "{} (fingerprint {:016x}), primitives for {fitted} of {} joints",
                chosen.origin,
                d.fingerprint(),
                skel.joints.len()
            ),
        ),
    };
    let settings = Settings {
        t_l: a.tl,
        t_u_ratio: a.tu_ratio,
        t_pos_cm: a.tpos_cm,
        cm_per_unit: a.cm_per_unit,
        residual: if a.paper_residual {
            ResidualMode::Paper
        } else {
            ResidualMode::Bounded
        },
        use_database: db.is_some(),
        embed_skeleton: !a.no_skeleton,
        ..Settings::default()
    }
    .with_s_m(a.sm);
    let enc = Encoder::new(db, settings.clone())
        .context("bad encoder settings")?
        .encode(skel, motion)
        .with_context(|| format!("cannot encode {}", a.input.display()))?;
    std::fs::write(&a.output, &enc.bytes)
        .with_context(|| format!("cannot write {}", a.output.display()))?;

    let r = &enc.report;
    let dofs = skel.channel_count();
    println!(
        "input:     {} ({}, {} joints, {} frames at {} fps)",
        a.input.display(),
        c.format,
        skel.joints.len(),
        r.frames,
        num(motion.fps)
    );
    println!("database:  {db_line}");
    println!(
        "raw:       {} B ({dofs} DOF values x 4 B x {} frames)",
        r.raw_bytes, r.frames
    );
    println!(
        "payload:   {} B, ratio {} vs raw, {:.1} bits/frame",
        r.payload_bytes,
        ratio(r.raw_bytes, r.payload_bytes),
        bits_per_frame(r.payload_bytes, r.frames)
    );
    let skel_note = if settings.embed_skeleton {
        format!("skeleton embedded, {} B", r.skeleton_bytes)
    } else {
        "skeleton by fingerprint".to_string()
    };
    println!(
        "total:     {} B, ratio {} vs raw, {:.1} bits/frame ({skel_note})",
        r.total_bytes,
        ratio(r.raw_bytes, r.total_bytes),
        bits_per_frame(r.total_bytes, r.frames)
    );
    let bounded = settings.residual == ResidualMode::Bounded;
    let bound = |b: String| {
        if bounded {
            b
        } else {
            format!("{b}, not enforced")
        }
    };
    println!(
        "max d lower: {:.6} (t_L {})",
        r.max_distance_lower,
        bound(format!("{}", settings.t_l))
    );
    println!(
        "max d upper: {:.6} (t_U {})",
        r.max_distance_upper,
        bound(format!("{}", settings.threshold(BodyGroup::Upper)))
    );
    if r.joints.iter().any(|j| j.max_translation_cm.is_some()) {
        println!(
            "max translation: {:.6} cm (t_pos {}; {} cm per unit from {cm_origin})",
            r.max_translation_cm,
            bound(format!("{} cm", settings.t_pos_cm)),
            num(cm)
        );
    }
    if a.report {
        print_report(r);
    }
    println!("wrote {}", a.output.display());
    Ok(())
}

/// The per-joint and per-kind tables of estimated bits.
fn print_report(r: &Report) {
    let frames = r.frames.max(1) as f64;
    let est_total: f64 = r
        .joints
        .iter()
        .map(|j| j.estimated_bits.iter().sum::<f64>())
        .sum();
    let width = r
        .joints
        .iter()
        .map(|j| j.name.len())
        .max()
        .unwrap_or(5)
        .max(5);
    println!();
    println!(
        "{:<width$}  {:<5}  {:>8}  {:>8}  {:>9}  {:>10}  {:>6}",
        "joint", "group", "segments", "residual", "primitive", "bits/frame", "share"
    );
    for j in &r.joints {
        let bits: f64 = j.estimated_bits.iter().sum();
        if j.segments == 0 && bits == 0.0 {
            continue; // no channels: nothing coded
        }
        let group = match j.group {
            BodyGroup::Lower => "lower",
            BodyGroup::Upper => "upper",
        };
        let segs = j.segments as f64;
        println!(
            "{:<width$}  {group:<5}  {:>8}  {:>8}  {:>9}  {:>10.2}  {:>6}",
            j.name,
            j.segments,
            percent(j.residual_segments as f64, segs),
            percent(j.primitive_segments as f64, segs),
            bits / frames,
            percent(bits, est_total)
        );
    }
    println!();
    println!(
        "{:<24}  {:>12}  {:>10}  {:>6}",
        "kind", "est. bits", "bits/frame", "share"
    );
    for (k, kind) in Kind::ALL.iter().enumerate() {
        let bits: f64 = r
            .joints
            .iter()
            .map(|j| j.estimated_bits.get(k).copied().unwrap_or(0.0))
            .sum();
        println!(
            "{:<24}  {:>12.0}  {:>10.2}  {:>6}",
            kind.label(),
            bits,
            bits / frames,
            percent(bits, est_total)
        );
    }
    println!(
        "{:<24}  {:>12.0}  {:>10.2}  (actual payload {} bits)",
        "estimated total",
        est_total,
        est_total / frames,
        r.payload_bytes * 8
    );
    println!();
}
