//! Encodes one clip and prints sizes, ratio and errors:
//! `cargo run --release -p mocap-codec --example encode_clip -- CLIP.amc [t_L]`.

use std::path::Path;
use std::time::Instant;

use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::{clip, Limits};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: encode_clip CLIP [t_L]")?;
    let t_l: f64 = args.get(2).map_or(Ok(0.01), |s| s.parse())?;
    let c = clip::load(Path::new(path), None, None, &Limits::default())?;
    let mut settings = Settings::default().with_t_l(t_l);
    if let Ok(v) = std::env::var("S_MIN") {
        settings.segments.s_min = Some(v.parse()?);
    }
    if let Ok(v) = std::env::var("S_M") {
        settings.segments.s_m = v.parse()?;
    }
    let db = match std::env::var("DB") {
        Ok(p) => Some(mocap_primitives::Database::from_bytes(
            &std::fs::read(p)?,
            &mocap_primitives::Limits::default(),
        )?),
        Err(_) => None,
    };
    let t0 = Instant::now();
    let enc = Encoder::new(db.as_ref(), settings)?.encode(&c.skeleton, &c.motion)?;
    let te = t0.elapsed();
    let t1 = Instant::now();
    let dec = Decoder::new(db.as_ref()).decode(&enc.bytes, None)?;
    let td = t1.elapsed();
    let r = &enc.report;
    let n = r.frames as f64;
    println!(
        "{path}: {} frames, raw {} B, payload {} B ({:.1}:1), total {} B ({:.1}:1), {:.1} bits/frame",
        r.frames,
        r.raw_bytes,
        r.payload_bytes,
        r.payload_ratio(),
        r.total_bytes,
        r.total_ratio(),
        r.payload_bytes as f64 * 8.0 / n
    );
    println!(
        "  max d lower {:.5} upper {:.5}, translation {:.4} cm; encode {:.1} us/frame, decode {:.2} us/frame",
        r.max_distance_lower,
        r.max_distance_upper,
        r.max_translation_cm,
        te.as_secs_f64() * 1e6 / n,
        td.as_secs_f64() * 1e6 / n
    );
    let segs: usize = r.joints.iter().map(|j| j.segments).sum();
    let res: usize = r.joints.iter().map(|j| j.residual_segments).sum();
    let prim: usize = r.joints.iter().map(|j| j.primitive_segments).sum();
    let nz: usize = r.joints.iter().map(|j| j.nonzero).sum();
    println!("  segments {segs}, with residual {res}, primitive {prim}, nonzero coeffs {nz}");
    let mut kinds = [0.0f64; 7];
    for j in &r.joints {
        for (k, b) in kinds.iter_mut().zip(j.estimated_bits) {
            *k += b;
        }
    }
    let total: f64 = kinds.iter().sum();
    for (k, b) in mocap_codec::SymbolKind::ALL.iter().zip(kinds) {
        print!("  {}: {:.1}%", k.label(), 100.0 * b / total);
    }
    println!("  (estimated {:.0} B)", total / 8.0);
    if std::env::var("JOINTS").is_ok() {
        for j in &r.joints {
            let b: f64 = j.estimated_bits.iter().sum();
            println!(
                "    {:10} {:?} segs {:4} res {:4} nz {:5} bits/frame {:5.2} maxd {:.4}",
                j.name,
                j.group,
                j.segments,
                j.residual_segments,
                j.nonzero,
                b / n,
                j.max_distance
            );
        }
    }
    assert_eq!(dec.tracks, enc.decoded);
    Ok(())
}
