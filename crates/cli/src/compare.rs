//! `mocap compare`: rotation and position error of a decoded clip against
//! its original.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use glam::{DQuat, DVec3};
use mocap_codec::settings::{BodyGroup, BodyMap, Settings};
use mocap_io::fk::{pose_from_values, Pose};
use mocap_io::rotation::{angle_between, distance};
use mocap_io::smoothness::{self, Smoothness};
use mocap_io::tracks::Tracks;
use mocap_io::{Motion, Skeleton};

use crate::common::{self, num};

/// Options of `mocap compare`.
#[derive(Args, Debug)]
pub(crate) struct CompareArgs {
    /// The original clip (`.amc` or `.bvh`).
    original: PathBuf,
    /// The clip to measure against it, e.g. a decoded one.
    decoded: PathBuf,
    /// Skeleton of the original AMC (default: found next to it).
    #[arg(long)]
    asf: Option<PathBuf>,
    /// Skeleton of the second AMC (default: found next to it).
    #[arg(long)]
    asf2: Option<PathBuf>,
    /// Frame rate of AMC clips (default 120; 60 for CMU subjects 60, 61, 79, 88).
    #[arg(long)]
    fps: Option<f64>,
    /// Centimetres per skeleton length unit, for both clips (default: from
    /// the ASF units of either clip; 1 when neither states one).
    #[arg(long)]
    cm_per_unit: Option<f64>,
    /// Segment length S_M in frames that places the segment seams of the
    /// smoothness figures (fixed runs; 0: no seams; a container's default,
    /// 32 for a decoded stream).
    #[arg(long, default_value_t = Settings::default().segments.s_m)]
    sm: usize,
}

/// A joint of the original and its counterpart in the other clip.
struct Pair {
    a: usize,
    b: usize,
}

/// Joints matched by name; the roots match each other whatever their names
/// (BVH-to-Acclaim conversion renames the root).
fn match_joints(sa: &Skeleton, sb: &Skeleton) -> Result<Vec<Pair>> {
    let mut pairs = Vec::new();
    let mut used = vec![false; sb.joints.len()];
    for (ia, j) in sa.joints.iter().enumerate() {
        let ib = sb
            .joint_index(&j.name)
            .or_else(|| (ia == 0 && !sb.joints.is_empty()).then_some(0));
        match ib {
            Some(ib) if !used[ib] => {
                used[ib] = true;
                pairs.push(Pair { a: ia, b: ib });
            }
            _ if j.rotation_dofs() > 0 => {
                bail!(
                    "joint `{}` of the original is missing from the other clip",
                    j.name
                )
            }
            _ => {}
        }
    }
    for (ib, j) in sb.joints.iter().enumerate() {
        if !used[ib] && j.rotation_dofs() > 0 {
            bail!(
                "joint `{}` of the other clip has rotation channels but no counterpart in the original",
                j.name
            );
        }
    }
    if pairs.is_empty() {
        bail!("the clips have no joint in common");
    }
    Ok(pairs)
}

/// Per-joint rotation error.
struct JointError {
    name: String,
    group: BodyGroup,
    max_d: f64,
    max_angle: f64,
    frame: usize,
}

/// The rotation each joint compares: its DOF rotation `M` when both sides
/// share the joint's axis frame, else the local rotation `C M C^-1`, which
/// survives conversion between the Acclaim and BVH models. Conjugation does
/// not change quaternion distances, so both give the same figure when they
/// both apply.
fn rotation(skel: &Skeleton, tracks: &Tracks, j: usize, f: usize, local: bool) -> DQuat {
    let m = tracks
        .rotations
        .get(j)
        .and_then(|t| t.get(f))
        .copied()
        .unwrap_or(DQuat::IDENTITY);
    match skel.joints.get(j) {
        Some(joint) if local => joint.axis * m * joint.axis.inverse(),
        _ => m,
    }
}

fn rotation_errors(
    sa: &Skeleton,
    ma: &Motion,
    sb: &Skeleton,
    mb: &Motion,
    pairs: &[Pair],
) -> Result<Vec<JointError>> {
    let ta = Tracks::from_motion(sa, ma).context("original")?;
    let tb = Tracks::from_motion(sb, mb).context("other clip")?;
    let groups = BodyMap::default();
    let mut out = Vec::new();
    for p in pairs {
        let (ja, jb) = (&sa.joints[p.a], &sb.joints[p.b]);
        match (ja.rotation_dofs() > 0, jb.rotation_dofs() > 0) {
            (false, false) => continue,
            (true, true) => {}
            (true, false) | (false, true) => bail!(
                "joint `{}` has rotation channels in only one of the clips; they cannot be compared",
                ja.name
            ),
        }
        let local = ja.axis != jb.axis;
        let mut e = JointError {
            name: ja.name.clone(),
            group: groups.group(p.a, &ja.name),
            max_d: 0.0,
            max_angle: 0.0,
            frame: 0,
        };
        for f in 0..ta.frames {
            let qa = rotation(sa, &ta, p.a, f, local);
            let qb = rotation(sb, &tb, p.b, f, local);
            let d = distance(qa, qb);
            if d > e.max_d {
                e.max_d = d;
                e.frame = f;
            }
            e.max_angle = e.max_angle.max(angle_between(qa, qb).to_degrees());
        }
        out.push(e);
    }
    Ok(out)
}

/// Max (with joint and frame) and mean joint-origin distance in centimetres,
/// and the world points both clips share, per frame, for the smoothness
/// figures.
struct PositionError {
    max_cm: f64,
    max_joint: usize,
    max_frame: usize,
    mean_cm: f64,
    /// Matched origins, then the tips both clips have, in cm.
    points_a: Vec<Vec<DVec3>>,
    /// The same points of the other clip.
    points_b: Vec<Vec<DVec3>>,
}

fn position_errors(
    a: (&Skeleton, &Motion, f64),
    b: (&Skeleton, &Motion, f64),
    pairs: &[Pair],
) -> Result<PositionError> {
    let (sa, ma, ca) = a;
    let (sb, mb, cb) = b;
    let (mut pa, mut pb) = (Pose::default(), Pose::default());
    let mut e = PositionError {
        max_cm: 0.0,
        max_joint: 0,
        max_frame: 0,
        mean_cm: 0.0,
        points_a: Vec::with_capacity(ma.frame_count()),
        points_b: Vec::with_capacity(ma.frame_count()),
    };
    let mut sum = 0.0;
    let mut n = 0usize;
    for f in 0..ma.frame_count() {
        let (Some(fa), Some(fb)) = (ma.frame(f), mb.frame(f)) else {
            bail!("frame {f} missing");
        };
        pose_from_values(sa, fa, ma.angle, &mut pa).context("original")?;
        pose_from_values(sb, fb, mb.angle, &mut pb).context("other clip")?;
        let (mut xa, mut xb) = (Vec::new(), Vec::new());
        for p in pairs {
            if let (Some(oa), Some(ob)) = (pa.origins.get(p.a), pb.origins.get(p.b)) {
                xa.push(*oa * ca);
                xb.push(*ob * cb);
            }
        }
        for p in pairs {
            if let (Some(Some(ta)), Some(Some(tb))) = (pa.tips.get(p.a), pb.tips.get(p.b)) {
                xa.push(*ta * ca);
                xb.push(*tb * cb);
            }
        }
        e.points_a.push(xa);
        e.points_b.push(xb);
        for p in pairs {
            let (Some(oa), Some(ob)) = (pa.origins.get(p.a), pb.origins.get(p.b)) else {
                continue;
            };
            let d = (*oa * ca - *ob * cb).length();
            sum += d;
            n += 1;
            if d > e.max_cm {
                e.max_cm = d;
                e.max_joint = p.a;
                e.max_frame = f;
            }
        }
    }
    e.mean_cm = if n > 0 { sum / n as f64 } else { 0.0 };
    Ok(e)
}

/// Centimetres per unit of each clip and a note saying where they came from.
fn scales(over: Option<f64>, sa: &Skeleton, sb: &Skeleton) -> Result<(f64, f64, String)> {
    if over.is_some() {
        let (c, why) = common::cm_per_unit(over, sa)?;
        return Ok((c, c, format!("{} for both clips (from {why})", num(c))));
    }
    let (ua, ub) = (sa.units.cm_per_unit(), sb.units.cm_per_unit());
    // A BVH states no unit; one converted from an ASF keeps the ASF's unit.
    let ca = ua.or(ub).unwrap_or(1.0);
    let cb = ub.or(ua).unwrap_or(1.0);
    let why = match (ua, ub) {
        (Some(_), Some(_)) if ca == cb => format!("{} (from the ASF units of both clips)", num(ca)),
        (Some(_), Some(_)) => format!(
            "{} and {} (from the ASF units of each clip)",
            num(ca),
            num(cb)
        ),
        (Some(_), None) => format!(
            "{} (from the ASF units of the original, for both clips)",
            num(ca)
        ),
        (None, Some(_)) => format!(
            "{} (from the ASF units of the other clip, for both clips)",
            num(cb)
        ),
        (None, None) => "1 (default 1 for BVH; use --cm-per-unit for another unit)".to_string(),
    };
    Ok((ca, cb, why))
}

pub(crate) fn run(a: &CompareArgs) -> Result<()> {
    let ca = common::load(&a.original, a.asf.as_deref(), a.fps)?;
    let cb = common::load(&a.decoded, a.asf2.as_deref(), a.fps)?;
    let (fa, fb) = (ca.motion.frame_count(), cb.motion.frame_count());
    if fa != fb {
        bail!(
            "frame counts differ: {} has {fa}, {} has {fb}",
            a.original.display(),
            a.decoded.display()
        );
    }
    let (sa, sb) = (&ca.skeleton, &cb.skeleton);
    let pairs = match_joints(sa, sb)?;
    let rot = rotation_errors(sa, &ca.motion, sb, &cb.motion, &pairs)?;
    let (cma, cmb, scale_note) = scales(a.cm_per_unit, sa, sb)?;
    let pos = position_errors((sa, &ca.motion, cma), (sb, &cb.motion, cmb), &pairs)?;
    let smooth =
        smoothness::measure(&pos.points_a, &pos.points_b, a.sm).context("smoothness figures")?;

    println!("frames:      {fa}");
    println!(
        "joints:      {} matched, {} with rotations compared",
        pairs.len(),
        rot.len()
    );
    let width = rot.iter().map(|e| e.name.len()).max().unwrap_or(5).max(5);
    println!(
        "{:<width$}  {:<5}  {:>10}  {:>12}  {:>8}",
        "joint", "group", "max d", "max angle", "at frame"
    );
    for e in &rot {
        let g = match e.group {
            BodyGroup::Lower => "lower",
            BodyGroup::Upper => "upper",
        };
        println!(
            "{:<width$}  {g:<5}  {:>10.6}  {:>8.4} deg  {:>8}",
            e.name, e.max_d, e.max_angle, e.frame
        );
    }
    for (label, g) in [("lower", BodyGroup::Lower), ("upper", BodyGroup::Upper)] {
        let worst = rot
            .iter()
            .filter(|e| e.group == g)
            .max_by(|x, y| x.max_d.total_cmp(&y.max_d));
        match worst {
            Some(e) => println!("max d {label}: {:.6} ({})", e.max_d, e.name),
            None => println!("max d {label}: - (no {label}-body joints with rotations)"),
        }
    }
    println!("cm per unit: {scale_note}");
    let name = sa
        .joints
        .get(pos.max_joint)
        .map_or("-", |j| j.name.as_str());
    println!(
        "position max:  {:.6} cm ({name}, frame {})",
        pos.max_cm, pos.max_frame
    );
    println!(
        "position mean: {:.6} cm over {} joints x {fa} frames",
        pos.mean_cm,
        pairs.len()
    );
    let points = pos.points_a.first().map_or(0, Vec::len);
    print_smoothness(&smooth, points);
    Ok(())
}

/// The smoothness figures: acceleration against the original and error
/// jumps, overall and split at the segment seams.
fn print_smoothness(s: &Smoothness, points: usize) {
    let seams = if s.s_m == 0 {
        "no seams".to_string()
    } else {
        format!("seams every S_M = {} frames", s.s_m)
    };
    println!("smoothness:    {points} joint origins and tips, {seams}; p99 nearest-rank");
    for (label, a) in [
        ("all", &s.accel.all),
        ("seams", &s.accel.seams),
        ("inside", &s.accel.inside),
    ] {
        println!(
            "accel p99 {label:<6}  ratio {:.4} (decoded {:.6} / original {:.6} cm/frame^2)",
            a.ratio(),
            a.decoded_p99,
            a.original_p99
        );
    }
    for (label, j) in [
        ("all", &s.jump.all),
        ("seams", &s.jump.seams),
        ("inside", &s.jump.inside),
    ] {
        println!(
            "error jump {label:<6} p99 {:.6} cm, max {:.6} cm ({} point-transitions)",
            j.p99, j.max, j.count
        );
    }
    println!(
        "seam/inside:   {:.4} (mean largest jump per transition: seams {:.6} cm, inside {:.6} cm)",
        s.seam_inside_ratio(),
        s.mean_largest_jump_seams,
        s.mean_largest_jump_inside
    );
}
