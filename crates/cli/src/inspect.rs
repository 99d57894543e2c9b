//! `mocap inspect`: what a clip, an `.mcz` container or a packet file holds.

use std::io::Read;
use std::path::Path;

use anyhow::{anyhow, Context, Result};
use mocap_codec::container::{self, Header, MAGIC};
use mocap_codec::primitives::Database;
use mocap_codec::settings::BodyGroup;
use mocap_codec::stream::{default_stream_models, joint_groups, packet, PacketKind};
use mocap_codec::{Limits, ResidualMode};
use mocap_io::{clip, Convention, Skeleton};

use crate::common::{self, bits_per_frame, num, ratio};
use crate::decode::{decode_bytes, decode_packets, explain, print_losses, read_stream};
use crate::{packets, DbArgs};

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

/// Whether `path` is a packet file (by content; clips are told by their
/// extension).
fn is_packet_file(path: &Path) -> bool {
    clip::format_of(path).is_none()
        && std::fs::read(path).is_ok_and(|b| packets::is_packet_file(&b))
}

pub(crate) fn run(
    file: &Path,
    asf: Option<&Path>,
    fps: Option<f64>,
    db: &DbArgs,
    stream_id: Option<u32>,
) -> Result<()> {
    if is_packet_file(file) {
        inspect_packets(file, asf, db, stream_id)
    } else if stream_id.is_some() {
        Err(anyhow!(
            "--stream-id applies to packet files; {} is not one",
            file.display()
        ))
    } else if is_stream(file) {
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
    if mocap_gltf::is_gltf_path(file) {
        // The reader gives glTF skeletons the BVH convention (ZYX channels).
        println!("format:    glTF 2.0 (read as {})", c.format);
    } else {
        println!("format:    {}", c.format);
    }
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
    print_header(h, skel, builtin.fingerprint(), frames, "in the stream");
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
    let db = database_for_check(h.database, db_args, builtin)?;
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

fn inspect_packets(
    file: &Path,
    asf: Option<&Path>,
    db_args: &DbArgs,
    stream_id: Option<u32>,
) -> Result<()> {
    let bytes = read_stream(file)?;
    let given = asf.map(common::load_skeleton).transpose()?;
    let scan = packets::scan(&bytes);
    let cannot = || format!("cannot read {}", file.display());
    let id = scan.choose_stream(stream_id).with_context(cannot)?;
    let mine: Vec<&packets::Item> = scan.of_stream(id).collect();
    let first_header = mine
        .iter()
        .find(|p| p.kind == PacketKind::Header)
        .ok_or_else(|| {
            anyhow!(
                "{}: no intact header packet of stream id {id}",
                file.display()
            )
        })?;
    let sh = packets::read_header(
        bytes.get(first_header.at.clone()).unwrap_or(&[]),
        given.as_ref(),
    )
    .map_err(|e| anyhow!("cannot read {}: {}", file.display(), explain(&e)))?;
    let (h, skel) = (&sh.header, &sh.skeleton);
    let builtin = common::builtin_database()?;

    println!("file:       {}", file.display());
    let ids = scan.stream_ids();
    let others: Vec<String> = ids
        .iter()
        .filter(|(k, _)| **k != id)
        .map(|(k, n)| format!("{k} ({})", common::plural(*n, "packet")))
        .collect();
    let others = if others.is_empty() {
        String::new()
    } else {
        format!(
            "; also stream ids {} (pick one with --stream-id)",
            packets::list(&others, 8)
        )
    };
    println!("format:     mocap-codec packet file, stream id {id}{others}");
    let end_frames = mine.iter().find_map(|p| p.end_frames);
    let covered = mine.iter().map(|p| p.frames.end).max().unwrap_or(0);
    let frames = end_frames.unwrap_or(covered);
    print_header(h, skel, builtin.fingerprint(), frames, "in each header");
    println!(
        "intra:      period {} ({})",
        h.intra_period,
        match h.intra_period {
            0 => "only the first segment of a track is coded on its own".to_string(),
            1 => "every segment is coded on its own".to_string(),
            n => format!("every {n}th segment is coded on its own"),
        }
    );
    let groups = joint_groups(skel, sh.joints_per_packet).len();
    if sh.joints_per_packet == 0 {
        println!("packets:    all joints in one segment packet per period");
    } else {
        println!(
            "packets:    {} joints per segment packet, {groups} per period",
            sh.joints_per_packet
        );
    }
    let models_note = match default_stream_models() {
        Ok(m) if m.fingerprint() == sh.models => "the built-in stream models",
        Ok(_) if mocap_codec::stream::legacy_stream_models(sh.models).is_some() => {
            "the built-in stream models of an earlier version"
        }
        Ok(_) => "not the built-in stream models",
        Err(_) => "built-in stream models unavailable",
    };
    println!("models:     {:016x} ({models_note})", sh.models);
    let of = |k: PacketKind| {
        let n = mine.iter().filter(|p| p.kind == k).count();
        let b: usize = mine
            .iter()
            .filter(|p| p.kind == k)
            .map(|p| p.at.len())
            .sum();
        (n, b)
    };
    let (hn, hb) = of(PacketKind::Header);
    let (sn, sb) = of(PacketKind::Segment);
    let (en, eb) = of(PacketKind::End);
    let (rn, rb) = of(PacketKind::Redundant);
    let payload: usize = mine.iter().map(|p| p.payload).sum();
    let header_body = |p: &packets::Item| {
        bytes
            .get(p.at.clone())
            .and_then(|b| packet::parse(b, usize::MAX).ok())
            .map(|r| r.body.to_vec())
    };
    let first_body = header_body(first_header);
    let identical = mine
        .iter()
        .filter(|p| p.kind == PacketKind::Header)
        .all(|p| header_body(p) == first_body);
    let same = match (hn, identical) {
        (0 | 1, _) => "",
        (_, true) => ", identical",
        (_, false) => ", NOT identical: a decoder refuses the changed ones",
    };
    let copies = if rn > 0 {
        format!(", {rn} redundant ({rb} B)")
    } else {
        String::new()
    };
    println!(
        "kinds:      {hn} header ({hb} B{same}), {sn} segment ({sb} B, payload {payload} B), \
         {en} end ({eb} B){copies}"
    );
    let damaged: usize = scan.damaged.iter().map(|d| d.at.len()).sum();
    if scan.damaged.is_empty() {
        println!("damaged:    none (every packet's CRC holds)");
    } else {
        println!(
            "damaged:    {} {}, {damaged} B (first at byte {}: {})",
            scan.damaged.len(),
            if scan.damaged.len() == 1 {
                "stretch"
            } else {
                "stretches"
            },
            scan.damaged[0].at.start,
            scan.damaged[0].why
        );
    }
    let (gaps, missing) = packets::sequence_gaps(mine.iter().copied());
    println!("gaps:       {gaps} sequence gaps, {missing} packets missing");
    let end_note = end_frames.map_or_else(
        || "no end packet".to_string(),
        |n| format!("end packet says {n}"),
    );
    println!("covered:    segments reach frame {covered}; {end_note}");
    let total = bytes.len();
    let dofs = skel.channel_count();
    let raw = (frames as u64) * (dofs as u64) * 4;
    println!(
        "size:       total {total} B, payload {payload} B, headers {hb} B, other framing {} B",
        total.saturating_sub(payload + hb)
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
    match database_for_check(h.database, db_args, builtin)? {
        Ok(db) => {
            let d = decode_packets(file, &bytes, &scan, db.as_ref(), given.as_ref(), Some(id))?;
            println!(
                "decode:     ok, {} frames from frame {}",
                d.motion.frame_count(),
                d.first_frame
            );
            print_losses(&d, groups, 12, false);
        }
        Err(why) => println!("decode:     not checked ({why})"),
    }
    Ok(())
}

/// The settings, frame rate, skeleton and body groups of a header.
fn print_header(h: &Header, skel: &Skeleton, builtin: u64, frames: usize, skel_where: &str) {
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
        "seam blend: {}",
        match (h.seam_blend, h.intra_blend) {
            (0, _) => "off".to_string(),
            (n, false) => format!("{n} frames from the previous segment's continuation"),
            (n, true) =>
                format!("{n} frames from the previous segment's continuation, at intra seams too"),
        }
    );
    println!(
        "filter:     {}",
        if h.smoothing {
            "in the loop: rotation frames averaged with their neighbours, the bound checked on them"
        } else {
            "off"
        }
    );
    println!(
        "residual:   {}",
        match h.residual {
            ResidualMode::Bounded => "bounded (quantizer searched so every frame meets its bound)",
            ResidualMode::Paper => "paper (fixed: smallest half zeroed, 10 bits; no bound)",
        }
    );
    let db_note = if h.database == 0 {
        "none".to_string()
    } else if h.database == builtin {
        format!("{:016x} (the built-in database)", h.database)
    } else {
        format!("{:016x} (not the built-in database)", h.database)
    };
    println!("database:   {db_note}");
    if let Some(m) = h.payload_models {
        let known = match mocap_codec::stream::payload_models(m.fingerprint) {
            Some(_) => "the built-in payload models",
            None => "payload models this build does not have",
        };
        println!(
            "tables:     trained ({:016x}, {known}), {}; tables the payload codes better are its own",
            m.fingerprint,
            if m.pooled { "pooled" } else { "per joint class" }
        );
    } else if h.frames > 0 {
        println!("tables:     the payload's own");
    }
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
            "skeleton:   embedded {kind}, {} joints, {} B {skel_where} (fingerprint {:016x})",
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
}

/// The database a check decode needs, or why it is not at hand.
fn database_for_check(
    fingerprint: u64,
    db_args: &DbArgs,
    builtin: Database,
) -> Result<std::result::Result<Option<Database>, String>> {
    Ok(if fingerprint == 0 {
        Ok(None)
    } else if db_args.no_db {
        Err(format!("stream needs database {fingerprint:016x}"))
    } else if let Some(p) = &db_args.db {
        Ok(Some(common::read_database(p)?))
    } else if fingerprint == builtin.fingerprint() {
        Ok(Some(builtin))
    } else {
        Err(format!(
            "stream needs database {fingerprint:016x}; pass it with --db"
        ))
    })
}

/// Per-joint segment counts found by the decoder.
fn print_joint_stats(d: &mocap_codec::Decoded) {
    println!();
    println!(
        "{:<12} {:>6} {:>9} {:>9} {:>10} {:>9} {:>9} {:>12}",
        "joint", "group", "segments", "residual", "primitive", "filtered", "nonzero", "translation"
    );
    let pct = |a: usize, b: usize| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    let (mut segs, mut res, mut filt) = (0, 0, 0);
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
        filt += st.filtered_segments;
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
            "{:<12} {:>6} {:>9} {:>8.1}% {:>9.1}% {:>8.1}% {:>9} {:>12}",
            j.name,
            group,
            st.segments,
            pct(st.residual_segments, st.segments),
            pct(st.primitive_segments, st.segments),
            pct(st.filtered_segments, st.segments),
            st.nonzero,
            trans
        );
    }
    println!(
        "rotation segments: {segs}, {:.1}% with a residual, {:.1}% filtered (per-joint bit shares: \
         `mocap encode --report`)",
        pct(res, segs),
        pct(filt, segs)
    );
}
