//! gltfpack (meshoptimizer's glTF optimizer, npm `gltfpack`) as a peer on its
//! own ground: the clip as our `.glb` (`mocap_gltf::write_glb`), packed with
//! `-cc` (meshopt compression with its lossy filters) and `-af 0` (keys kept,
//! no resampling), at the rotation and translation bits (`-ar`, `-at`) found
//! to meet the codec's guarantee.
//!
//! The packed file is decoded back with meshoptimizer's own decoder
//! (`crates/gltf/tests/web/decompress.mjs`, the decoder three.js ships), read
//! by `mocap_gltf`, and its joint rotations and root translation are checked
//! as the codec's rows are ([`measure::guarantee`]: per joint and frame
//! against the original's tracks). Rotation bits affect only rotations and
//! translation bits only translations, so each is searched on its own
//! (bisection for the fewest passing bits, the other at its maximum) and the
//! pair is then verified together. Runs where `node` or the npm packages are
//! absent skip this peer with the reason.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, ensure, Context, Result};
use glam::DQuat;
use mocap_codec::Settings;
use mocap_io::tracks::Tracks;

use crate::measure::{self, Guarantee, Loaded};

/// gltfpack's ranges of `-ar` and `-at`.
const AR: (u32, u32) = (4, 16);
const AT: (u32, u32) = (1, 24);
/// gltfpack's defaults.
pub const DEFAULT_BITS: (u32, u32) = (12, 16);

/// One packing, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packed {
    /// `-ar` bits.
    pub ar: u32,
    /// `-at` bits.
    pub at: u32,
    /// Size of gltfpack's `.glb`.
    pub bytes: usize,
    /// Errors of the decoded file against the original.
    pub worst: Guarantee,
    /// Whether they meet the guarantee.
    pub met: bool,
}

/// gltfpack on one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfpackRow {
    /// Size of our `.glb` (the input: `f32` keys, the bone mesh).
    pub glb_bytes: usize,
    /// At the fewest bits that meet the guarantee.
    pub searched: Packed,
    /// At gltfpack's default bits.
    pub defaults: Packed,
    /// Packings run by the search.
    pub checks: usize,
}

/// Measured, or why not.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Measured.
    Measured(GltfpackRow),
    /// Skipped: the reason.
    Skipped(String),
}

struct Tools {
    node: PathBuf,
    cli: PathBuf,
    decompress: PathBuf,
}

/// The npm tools, or why they are absent.
fn tools() -> std::result::Result<Tools, String> {
    let web = crate::workspace_root().join("crates/gltf/tests/web");
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => return Err("`node` is not on PATH".into()),
    }
    let cli = web.join("node_modules/gltfpack/cli.js");
    let decoder = web.join("node_modules/three/examples/jsm/libs/meshopt_decoder.module.js");
    if !cli.is_file() || !decoder.is_file() {
        return Err(format!(
            "npm packages gltfpack and three are not installed (npm ci --prefix {})",
            "crates/gltf/tests/web"
        ));
    }
    Ok(Tools {
        node: "node".into(),
        cli,
        decompress: web.join("decompress.mjs"),
    })
}

fn run(cmd: &mut Command) -> Result<()> {
    let out = cmd.output().with_context(|| format!("running {cmd:?}"))?;
    ensure!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
    Ok(())
}

/// The tracks of a decoded glTF clip on the original's skeleton: each
/// joint's rotation `C^-1 L C` (`L` the node's local rotation, `C` the ASF
/// axis) and the root translation back in skeleton units.
fn tracks_on_original(clip: &Loaded, g: &mocap_gltf::GltfClip) -> Result<Tracks> {
    let name = &clip.entry.name;
    ensure!(
        g.motion.frame_count() == clip.frames(),
        "{name}: gltfpack's file has {} frames, the clip {}",
        g.motion.frame_count(),
        clip.frames()
    );
    let gt = Tracks::from_motion(&g.skeleton, &g.motion)?;
    let cm = clip.cm_per_unit();
    let mut t = clip.tracks.clone();
    for (j, joint) in clip.skeleton.joints.iter().enumerate() {
        let Some(k) = g.skeleton.joint_index(&joint.name) else {
            bail!("{name}: gltfpack's file lost joint {}", joint.name);
        };
        let c = joint.axis;
        for (f, r) in t.rotations[j].iter_mut().enumerate() {
            let local = gt.rotations[k].get(f).copied().unwrap_or(DQuat::IDENTITY);
            *r = c.inverse() * local * c;
        }
        let offset = g.skeleton.joints[k].offset;
        for (f, v) in t.translations[j].iter_mut().enumerate() {
            *v = gt.translations[k].get(f).copied().unwrap_or(offset) / cm;
        }
    }
    Ok(t)
}

fn pack(
    tools: &Tools,
    clip: &Loaded,
    settings: &Settings,
    glb: &Path,
    dir: &Path,
    (ar, at): (u32, u32),
) -> Result<Packed> {
    let stem = format!("{}-ar{ar}-at{at}", clip.entry.name);
    let packed = dir.join(format!("{stem}.glb"));
    let plain = dir.join(format!("{stem}-plain.glb"));
    run(Command::new(&tools.node)
        .arg(&tools.cli)
        .arg("-i")
        .arg(glb)
        .arg("-o")
        .arg(&packed)
        .args([
            "-cc",
            "-af",
            "0",
            "-ar",
            &ar.to_string(),
            "-at",
            &at.to_string(),
        ]))?;
    run(Command::new(&tools.node)
        .arg(&tools.decompress)
        .arg(&packed)
        .arg(&plain))?;
    let bytes = std::fs::metadata(&packed)?.len() as usize;
    let g = mocap_gltf::read_file(&plain, &mocap_gltf::ReadOptions::default())
        .with_context(|| format!("reading gltfpack's output {}", plain.display()))?;
    let tracks = tracks_on_original(clip, &g)?;
    let worst = measure::guarantee(clip, &tracks, &settings.thresholds.body_map)?;
    let _ = std::fs::remove_file(&packed);
    let _ = std::fs::remove_file(&plain);
    Ok(Packed {
        ar,
        at,
        bytes,
        worst,
        met: worst.met(settings),
    })
}

/// The fewest bits in `range` for which `pass` holds (the top when none does).
fn fewest(range: (u32, u32), mut pass: impl FnMut(u32) -> Result<bool>) -> Result<u32> {
    let (mut lo, mut hi) = range;
    if !pass(hi)? {
        return Ok(hi);
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if pass(mid)? {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Ok(hi)
}

/// gltfpack on `clip` at `settings`' guarantee; scratch files go to `scratch`.
pub fn measure(clip: &Loaded, settings: &Settings, scratch: &Path) -> Result<Outcome> {
    let tools = match tools() {
        Ok(t) => t,
        Err(why) => return Ok(Outcome::Skipped(why)),
    };
    let dir = scratch.join("gltfpack");
    std::fs::create_dir_all(&dir)?;
    let glb = dir.join(format!("{}.glb", clip.entry.name));
    let bytes = mocap_gltf::write_glb(
        &clip.skeleton,
        &clip.motion,
        &mocap_gltf::WriteOptions::default(),
    )?;
    std::fs::write(&glb, &bytes)?;
    let mut checks = 0;
    let mut try_bits = |bits: (u32, u32)| {
        checks += 1;
        pack(&tools, clip, settings, &glb, &dir, bits)
    };
    let t_pos = settings.thresholds.t_pos_cm;
    let rotations_pass = |w: &Guarantee| {
        w.max_d_lower <= settings.threshold(mocap_codec::BodyGroup::Lower)
            && w.max_d_upper <= settings.threshold(mocap_codec::BodyGroup::Upper)
    };
    let ar = fewest(AR, |ar| Ok(rotations_pass(&try_bits((ar, AT.1))?.worst)))?;
    let at = fewest(AT, |at| {
        Ok(try_bits((AR.1, at))?.worst.max_translation_cm <= t_pos)
    })?;
    // Together, stepping both up should the pair fall short.
    let (mut ar, mut at) = (ar, at);
    let mut searched = try_bits((ar, at))?;
    while !searched.met && (ar < AR.1 || at < AT.1) {
        ar = (ar + 1).min(AR.1);
        at = (at + 1).min(AT.1);
        searched = try_bits((ar, at))?;
    }
    let defaults = try_bits(DEFAULT_BITS)?;
    let _ = std::fs::remove_file(&glb);
    Ok(Outcome::Measured(GltfpackRow {
        glb_bytes: bytes.len(),
        searched,
        defaults,
        checks,
    }))
}
