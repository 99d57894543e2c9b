//! `mocap inspect`: what a clip or an `.mcz` stream holds.

use std::io::Read;
use std::path::Path;

use anyhow::{anyhow, Result};
use mocap_codec::container::{self, MAGIC};
use mocap_codec::settings::BodyGroup;
use mocap_codec::{Limits, ResidualMode};
use mocap_io::Convention;

use crate::common::{self, bits_per_frame, num, ratio};
use crate::decode::{decode_bytes, explain, read_stream};
use crate::DbArgs;

/// Whether `path` is a codec stream: by its `.mcz` extension or its magic.
fn is_stream(path: &Path) -> bool {
    let by_ext = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcz"));
    if by_ext {
        return true;
    }
    let mut head = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| head == MAGIC)
}

pub(crate) fn run(file: &Path, asf: Option<&Path>, fps: Option<f64>, db: &DbArgs) -> Result<()> {
    if is_stream(file) {
        inspect_stream(file, asf, db)
    } else {
        inspect_clip(file, asf, fps)
    }
}

fn inspect_clip(file: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<()> {
    let c = common::load(file, asf, fps)?;
    let s = &c.skeleton;
    let m = &c.motion;
    let rot: usize = s.joints.iter().map(|j| j.rotation_dofs()).sum();
    let dofs = s.channel_count();
    println!("file:      {}", file.display());
    println!("format:    {}", c.format);
    println!(
        "joints:    {} ({} with rotation DOFs)",
        s.joints.len(),
        s.joints.iter().filter(|j| j.rotation_dofs() > 0).count()
    );
    println!(
        "DOFs:      {dofs} ({rot} rotational, {} translational)",
        dofs - rot
    );
    println!("frames:    {}", m.frame_count());
    println!("fps:       {}", m.fps);
    println!("duration:  {:.3} s", m.duration());
    println!(
        "raw size:  {} bytes ({dofs} DOF values x 4 bytes x {} frames)",
        m.raw_bytes(),
        m.frame_count()
    );
    match s.units.cm_per_unit() {
        Some(cm) => println!("units:     1 length unit = {cm:.4} cm"),
        None => println!("units:     length unit not stated by the file"),
    }
    Ok(())
}

fn inspect_stream(file: &Path, asf: Option<&Path>, db_args: &DbArgs) -> Result<()> {
    let bytes = read_stream(file)?;
    let given = asf.map(common::load_skeleton).transpose()?;
    let parsed = container::read(&bytes, given.as_ref(), &Limits::default())
        .map_err(|e| anyhow!("cannot read {}: {}", file.display(), explain(&e)))?;
    let h = &parsed.header;
    let skel = &parsed.skeleton;
    let builtin = common::builtin_database()?;
    let version = bytes.get(MAGIC.len()).copied().unwrap_or(0);
    let frames = h.frames;
    let dofs = skel.channel_count();
    let raw = (frames as u64) * (dofs as u64) * 4;
    let payload = parsed.payload.len();
    let total = bytes.len();

    println!("file:       {}", file.display());
    println!("format:     mocap-codec stream, container version {version}");
    println!("t_L:        {} (lower body)", h.t_l);
    println!(
        "t_U:        {} x t_L = {} (upper body)",
        h.t_u_ratio,
        h.t_l * h.t_u_ratio
    );
    match skel.units.cm_per_unit() {
        Some(cm) => println!(
            "t_pos:      {} skeleton units ({:.6} cm with the ASF units)",
            h.t_pos,
            h.t_pos * cm
        ),
        None => println!("t_pos:      {} skeleton units", h.t_pos),
    }
    println!("S_M:        {} frames (s_min {})", h.s_m, h.s_min);
    println!(
        "residual:   {}",
        match h.residual {
            ResidualMode::Bounded => "bounded (quantizer searched so every frame meets its bound)",
            ResidualMode::Paper => "paper (fixed: smallest half zeroed, 10 bits; no bound)",
        }
    );
    let db_note = if h.database == 0 {
        "none".to_string()
    } else if h.database == builtin.fingerprint() {
        format!("{:016x} (the built-in database)", h.database)
    } else {
        format!("{:016x} (not the built-in database)", h.database)
    };
    println!("database:   {db_note}");
    println!("fps:        {} (frame time {} s)", num(h.fps), h.frame_time);
    println!(
        "frames:     {frames} ({:.3} s)",
        frames as f64 / h.fps.max(f64::MIN_POSITIVE)
    );
    let kind = match skel.convention {
        Convention::Acclaim => "ASF",
        Convention::Bvh => "BVH",
    };
    if h.skeleton_embedded {
        println!(
            "skeleton:   embedded {kind}, {} joints, {} B in the stream (fingerprint {:016x})",
            skel.joints.len(),
            h.skeleton_bytes,
            h.skeleton_fingerprint
        );
    } else {
        println!(
            "skeleton:   by fingerprint {:016x} ({kind}, {} joints, supplied with --asf)",
            h.skeleton_fingerprint,
            skel.joints.len()
        );
    }
    let lower = h.groups.iter().filter(|g| **g == BodyGroup::Lower).count();
    println!(
        "groups:     {lower} lower-body joints, {} upper-body",
        h.groups.len() - lower
    );
    println!(
        "size:       total {total} B, payload {payload} B, skeleton {} B, header and checksum {} B",
        h.skeleton_bytes,
        total.saturating_sub(payload + h.skeleton_bytes)
    );
    println!(
        "bits/frame: payload {:.1}, total {:.1}",
        bits_per_frame(payload, frames),
        bits_per_frame(total, frames)
    );
    println!(
        "raw:        {raw} B ({dofs} DOF values x 4 B x {frames} frames): ratio {} payload, {} total",
        ratio(raw, payload),
        ratio(raw, total)
    );

    // The payload is checked by decoding it, when the database it needs is at hand.
    let db = if h.database == 0 {
        Ok(None)
    } else if db_args.no_db {
        Err(format!("stream needs database {:016x}", h.database))
    } else if let Some(p) = &db_args.db {
        Ok(Some(common::read_database(p)?))
    } else if h.database == builtin.fingerprint() {
        Ok(Some(builtin))
    } else {
        Err(format!(
            "stream needs database {:016x}; pass it with --db",
            h.database
        ))
    };
    match db {
        Ok(db) => {
            let d = decode_bytes(file, &bytes, db.as_ref(), Some(skel))?;
            println!("decode:     ok, {} frames", d.motion.frame_count());
            print_joint_stats(&d);
        }
        Err(why) => println!("decode:     not checked ({why})"),
    }
    Ok(())
}

/// Per-joint segment counts found by the decoder.
fn print_joint_stats(d: &mocap_codec::Decoded) {
    println!();
    println!(
        "{:<12} {:>6} {:>9} {:>9} {:>10} {:>9} {:>12}",
        "joint", "group", "segments", "residual", "primitive", "nonzero", "translation"
    );
    let pct = |a: usize, b: usize| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    let (mut segs, mut res) = (0, 0);
    for ((j, st), g) in d
        .skeleton
        .joints
        .iter()
        .zip(&d.joints)
        .zip(&d.header.groups)
    {
        if st.segments == 0 && st.translation_segments.0 == 0 {
            continue;
        }
        segs += st.segments;
        res += st.residual_segments;
        let group = match g {
            mocap_codec::BodyGroup::Lower => "lower",
            mocap_codec::BodyGroup::Upper => "upper",
        };
        let trans = if st.translation_segments.0 > 0 {
            format!(
                "{} ({:.0}% res.)",
                st.translation_segments.0,
                pct(st.translation_segments.1, st.translation_segments.0)
            )
        } else {
            "-".to_string()
        };
        println!(
            "{:<12} {:>6} {:>9} {:>8.1}% {:>9.1}% {:>9} {:>12}",
            j.name,
            group,
            st.segments,
            pct(st.residual_segments, st.segments),
            pct(st.primitive_segments, st.segments),
            st.nonzero,
            trans
        );
    }
    println!(
        "rotation segments: {segs}, {:.1}% with a residual (per-joint bit shares: `mocap encode --report`)",
        pct(res, segs)
    );
}
