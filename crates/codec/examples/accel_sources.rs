//! Where a decoding's acceleration comes from: the accel p99 ratio of the
//! decoded tracks against tracks swapped with the original or filtered
//! outside the codec (the table "Where the acceleration that is left comes
//! from" in the design notes):
//! `cargo run --release -p mocap-codec --example accel_sources -- CLIP.amc [fps]`.
//!
//! Columns: the decoding; the original with only the root's rotation
//! filtered by `[1, 2, 1] / 4`; the original with every joint filtered; the
//! decoding with one more pass on frames 1 to `len - 3` of every window,
//! everywhere (the bound broken), only on the frames it keeps within the
//! bound, and only in windows where it keeps every frame within it; the
//! share of joint-frames that pass would have to leave alone. Then, per
//! joint, the ratio of the original with that joint's decoded track alone.

use std::path::Path;

use glam::{DQuat, DVec3, DVec4};
use mocap_codec::{Decoder, Encoder, Settings};
use mocap_io::rotation::distance;
use mocap_io::smoothness::{measure, points_of_tracks};
use mocap_io::tracks::Tracks;
use mocap_io::{clip, Limits, Skeleton};

/// `[1, 2, 1] / 4` in R^4 (neighbours sign-aligned), the first and last
/// frame kept.
fn smooth(v: &[DQuat]) -> Vec<DQuat> {
    let mut out = v.to_vec();
    for f in 1..v.len().saturating_sub(1) {
        let b = v[f];
        let near = |q: DQuat| if q.dot(b) < 0.0 { -q } else { q };
        let sum = DVec4::from(near(v[f - 1])) + 2.0 * DVec4::from(b) + DVec4::from(near(v[f + 1]));
        out[f] = DQuat::from_vec4(sum.normalize());
    }
    out
}

struct Probe<'a> {
    skel: &'a Skeleton,
    cm: f64,
    s_m: usize,
    orig_points: Vec<Vec<DVec3>>,
}

impl Probe<'_> {
    fn ratio(&self, t: &Tracks) -> Result<f64, Box<dyn std::error::Error>> {
        let p = points_of_tracks(self.skel, t, self.cm)?;
        Ok(measure(&self.orig_points, &p, self.s_m)?.accel.all.ratio())
    }
}

/// How the extra pass is applied in a window.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    Everywhere,
    FramesWithinBound,
    WholeWindowsWithinBound,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: accel_sources CLIP.amc|CLIP.bvh [fps]")?;
    let fps = args.get(2).map(|s| s.parse::<f64>()).transpose()?;
    let c = clip::load(Path::new(path), None, fps, &Limits::default())?;
    let db = mocap_codec::default_database()?;
    let s = Settings::default();
    let bytes = Encoder::new(Some(&db), s.clone())?
        .encode(&c.skeleton, &c.motion)?
        .bytes;
    let dec = Decoder::new(Some(&db)).decode_tracks(&bytes, None)?.tracks;
    let orig = Tracks::from_motion(&c.skeleton, &c.motion)?;
    let cm = s
        .thresholds
        .cm_per_unit
        .or_else(|| c.skeleton.units.cm_per_unit())
        .unwrap_or(1.0);
    let probe = Probe {
        skel: &c.skeleton,
        cm,
        s_m: s.segments.s_m,
        orig_points: points_of_tracks(&c.skeleton, &orig, cm)?,
    };
    let bound = |j: usize| {
        let name = c.skeleton.joints.get(j).map_or("", |jt| jt.name.as_str());
        s.thresholds.threshold(s.thresholds.body_map.group(j, name))
    };

    let mut root = orig.clone();
    if let Some(r) = root.rotations.first_mut() {
        *r = smooth(r);
    }
    let mut every = orig.clone();
    for r in &mut every.rotations {
        *r = smooth(r);
    }
    let mut cols = vec![
        probe.ratio(&dec)?,
        probe.ratio(&root)?,
        probe.ratio(&every)?,
    ];
    let mut left_alone = (0usize, 0usize);
    for how in [
        Pass::Everywhere,
        Pass::FramesWithinBound,
        Pass::WholeWindowsWithinBound,
    ] {
        let mut t = dec.clone();
        for (j, track) in dec.rotations.iter().enumerate() {
            let n = track.len();
            let mut w0 = 0;
            while w0 < n {
                let w1 = (w0 + probe.s_m).min(n);
                let y = smooth(&track[w0..w1]);
                let frames = w0 + 1..(w1.saturating_sub(3) + 1).max(w0 + 1);
                let ok = |f: usize| distance(y[f - w0], orig.rotations[j][f]) <= bound(j);
                let all_ok = frames.clone().all(ok);
                for f in frames {
                    let keep = ok(f);
                    if how == Pass::FramesWithinBound {
                        left_alone.1 += 1;
                        left_alone.0 += usize::from(!keep);
                    }
                    let apply = match how {
                        Pass::Everywhere => true,
                        Pass::FramesWithinBound => keep,
                        Pass::WholeWindowsWithinBound => all_ok,
                    };
                    if apply {
                        t.rotations[j][f] = y[f - w0];
                    }
                }
                w0 = w1;
            }
        }
        cols.push(probe.ratio(&t)?);
    }
    println!(
        "| clip | decoded | original, root alone [1, 2, 1] | original, every joint [1, 2, 1] | decoded + one more pass, every frame | same, only on frames it keeps within the bound | same, only in windows where every frame keeps it | joint-frames it must leave alone |"
    );
    println!(
        "| {} | {} | {:.1} % |",
        Path::new(path)
            .file_stem()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        cols.iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(" | "),
        100.0 * left_alone.0 as f64 / left_alone.1.max(1) as f64
    );
    let mut line = Vec::new();
    for (j, track) in dec.rotations.iter().enumerate() {
        if track.is_empty() {
            continue;
        }
        let mut t = orig.clone();
        t.rotations[j] = track.clone();
        line.push(format!(
            "{} {:.3}",
            c.skeleton.joints[j].name,
            probe.ratio(&t)?
        ));
    }
    println!(
        "original with one joint's decoded track: {}",
        line.join(", ")
    );
    Ok(())
}
