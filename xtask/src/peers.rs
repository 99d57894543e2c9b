//! Peers at the codec's guarantee: two general error-bounded float
//! compressors on the same clips, each held to exactly the codec's bound.
//!
//! - SZ3 (the `sz3` crate, bundled SZ3 3.3.2) with an absolute error bound,
//!   on `f32` values: interpolation + Lorenzo (its default) and Lorenzo +
//!   regression, each in three layouts; the smallest is reported.
//! - Quantization + pcodec: every value rounded to a uniform grid of step
//!   `2 b` (so within `b`), the integers compressed with `pco`'s standalone
//!   format (default level); decoding multiplies back.
//!
//! What is compressed is the AMC channel matrix only (frames x channels, the
//! root's 6 values and every bone's DOFs, no skeleton): one array per
//! channel, or one array per group (SZ3: 2-D channels x frames or frames x
//! channels; pco: the group's channels concatenated). Channels fall in three
//! groups with one absolute bound each: root translation (skeleton units),
//! lower-body rotation and upper-body rotation (the motion's angle unit),
//! groups as `BodyMap::group` assigns them.
//!
//! Each bound is searched (doubling or halving, then bisection on a log
//! scale) for the largest value at which the decoded motion still meets the
//! codec's guarantee on every joint and frame, as [`measure::guarantee`]
//! checks it: `Tracks::from_motion` of the decoded values against the
//! original's tracks. The groups are independent (a group's channels drive
//! only its own joints' rotations or the root translation), so each is
//! searched with the other groups exact; the three found bounds are then
//! verified together. [`a_priori`] gives the bounds a user could set from
//! `t_L` alone, without the checker in the loop.

use anyhow::{bail, ensure, Context, Result};
use mocap_codec::{BodyGroup, BodyMap, Settings};
use mocap_io::tracks::Tracks;
use mocap_io::{AngleUnit, Motion, Skeleton};

use crate::measure::{self, Guarantee, Loaded, Timing};

/// A peer compressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Peer {
    /// SZ3, interpolation + Lorenzo, absolute bound.
    Sz3,
    /// Quantization to step `2 b`, then pcodec.
    Pco,
}

impl Peer {
    /// Both peers.
    pub const ALL: [Peer; 2] = [Peer::Sz3, Peer::Pco];

    /// Short label.
    pub fn label(self) -> &'static str {
        match self {
            Peer::Sz3 => "SZ3",
            Peer::Pco => "quantize + pco",
        }
    }
}

/// How the channel arrays are handed to the compressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Arrays {
    /// One 1-D array per channel.
    PerChannel,
    /// One array per group, channel-major: SZ3 2-D (channels x frames), pco
    /// the channels concatenated.
    PerGroup,
    /// One 2-D array per group, frame-major (frames x channels, the AMC's
    /// own order); SZ3 only, pco has no multi-dimensional mode.
    FrameMajor,
}

/// SZ3's predictor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Predictor {
    /// Interpolation with a Lorenzo fallback (SZ3's default).
    InterpLorenzo,
    /// Lorenzo with linear regression per block (SZ3's classic path).
    LorenzoRegression,
}

/// One way of running a peer: array layout and, for SZ3, its predictor.
/// SZ3's ratio on these clips depends on both by up to 2x, so every
/// combination is measured and the smallest shown, the best case for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Layout {
    /// The arrays.
    pub arrays: Arrays,
    /// SZ3's predictor; `None` for pco.
    pub predictor: Option<Predictor>,
}

impl Layout {
    /// Every layout measured for `peer`.
    pub fn all(peer: Peer) -> Vec<Layout> {
        match peer {
            // Lorenzo + regression on 1-D arrays is left out: SZ3 3.3.2's
            // decoder aborts on some of its streams (seen on CMU channels),
            // and on these clips it is the weakest combination anyway.
            Peer::Sz3 => [
                (Arrays::PerChannel, Predictor::InterpLorenzo),
                (Arrays::PerGroup, Predictor::InterpLorenzo),
                (Arrays::PerGroup, Predictor::LorenzoRegression),
                (Arrays::FrameMajor, Predictor::InterpLorenzo),
                (Arrays::FrameMajor, Predictor::LorenzoRegression),
            ]
            .map(|(arrays, p)| Layout {
                arrays,
                predictor: Some(p),
            })
            .to_vec(),
            Peer::Pco => [Arrays::PerChannel, Arrays::PerGroup]
                .map(|arrays| Layout {
                    arrays,
                    predictor: None,
                })
                .to_vec(),
        }
    }

    /// Short label.
    pub fn label(self, peer: Peer) -> String {
        let arrays = match (self.arrays, peer) {
            (Arrays::PerChannel, _) => "per channel",
            (Arrays::PerGroup, Peer::Sz3) => "2-D channels x frames per group",
            (Arrays::PerGroup, Peer::Pco) => "concatenated per group",
            (Arrays::FrameMajor, _) => "2-D frames x channels per group",
        };
        match self.predictor {
            Some(Predictor::InterpLorenzo) => format!("{arrays}, interpolation + Lorenzo"),
            Some(Predictor::LorenzoRegression) => format!("{arrays}, Lorenzo + regression"),
            None => arrays.to_string(),
        }
    }
}

/// The channel groups, each with its own absolute bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Translation channels (the root's), skeleton units.
    Translation,
    /// Rotation channels of lower-body joints (the root's included).
    Lower,
    /// Rotation channels of the other joints.
    Upper,
}

/// The groups in bound order.
pub const GROUPS: [Group; 3] = [Group::Translation, Group::Lower, Group::Upper];

/// One absolute bound per group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bounds {
    /// Translation channels, skeleton units.
    pub translation: f64,
    /// Lower-body rotation channels, the motion's angle unit.
    pub lower: f64,
    /// Upper-body rotation channels, the motion's angle unit.
    pub upper: f64,
}

impl Bounds {
    /// The bound of `g`.
    pub fn get(&self, g: Group) -> f64 {
        match g {
            Group::Translation => self.translation,
            Group::Lower => self.lower,
            Group::Upper => self.upper,
        }
    }

    fn set(&mut self, g: Group, v: f64) {
        match g {
            Group::Translation => self.translation = v,
            Group::Lower => self.lower = v,
            Group::Upper => self.upper = v,
        }
    }
}

/// Most rotation DOFs of one ASF/BVH joint.
const MAX_ROTATION_DOFS: f64 = 3.0;

/// Bounds that meet the guarantee by construction, from the thresholds
/// alone (the same for every clip of a unit system). A rotation error of
/// angle `theta` has quaternion distance `2 sin(theta / 4)`, so `t` allows
/// `theta = 4 asin(t / 2)`; a joint's rotation is a product of at most 3
/// axis rotations, and by the metric's bi-invariance its error angle is at
/// most the sum of theirs, so each channel gets a third. A translation
/// error of at most `b` per axis is at most `sqrt(3) b` long.
pub fn a_priori(settings: &Settings, cm_per_unit: f64, angle: AngleUnit) -> Bounds {
    let rot =
        |g| angle.from_radians(4.0 * (settings.threshold(g) / 2.0).asin() / MAX_ROTATION_DOFS);
    Bounds {
        translation: settings.thresholds.t_pos_cm / (3f64.sqrt() * cm_per_unit),
        lower: rot(BodyGroup::Lower),
        upper: rot(BodyGroup::Upper),
    }
}

/// The group of every channel of `skel`, in frame order.
pub fn channel_groups(skel: &Skeleton, map: &BodyMap) -> Vec<Group> {
    let mut out = Vec::with_capacity(skel.channel_count());
    for (j, joint) in skel.joints.iter().enumerate() {
        let body = match map.group(j, &joint.name) {
            BodyGroup::Lower => Group::Lower,
            BodyGroup::Upper => Group::Upper,
        };
        for ch in &joint.channels {
            out.push(if ch.is_rotation() {
                body
            } else {
                Group::Translation
            });
        }
    }
    out
}

fn indices(groups: &[Group], g: Group) -> Vec<usize> {
    (0..groups.len()).filter(|&c| groups[c] == g).collect()
}

/// The channels `idx` of `motion` as channel-major columns.
fn columns(motion: &Motion, idx: &[usize]) -> Vec<Vec<f64>> {
    let (n, frames) = (motion.channels, motion.frame_count());
    idx.iter()
        .map(|&c| (0..frames).map(|f| motion.values[f * n + c]).collect())
        .collect()
}

fn put(motion: &mut Motion, idx: &[usize], cols: &[Vec<f64>]) {
    let n = motion.channels;
    for (&c, col) in idx.iter().zip(cols) {
        for (f, v) in col.iter().enumerate() {
            motion.values[f * n + c] = *v;
        }
    }
}

/// A compressed clip: per group (in [`GROUPS`] order) its streams.
#[derive(Debug, Clone, PartialEq)]
pub struct Packed {
    /// `streams[group]`: one per channel or one for the group.
    pub streams: Vec<Vec<Vec<u8>>>,
    /// The grid step of each group (pco; 0 for SZ3, whose bound is in its header).
    pub steps: Vec<f64>,
}

impl Packed {
    /// Bytes a container of these streams needs: the streams, a 4-byte
    /// length before each, and pco's grid step (8 bytes) per non-empty group.
    pub fn bytes(&self) -> usize {
        let streams: usize = self.streams.iter().flatten().map(|s| 4 + s.len()).sum();
        let steps = self
            .streams
            .iter()
            .zip(&self.steps)
            .filter(|(s, step)| !s.is_empty() && **step > 0.0)
            .count();
        streams + 8 * steps
    }
}

fn sz3_compress(values: &[f32], dims: &[usize], b: f64, predictor: Predictor) -> Result<Vec<u8>> {
    let mut d = sz3::DimensionedData::build(&values);
    // SZ3 rejects a dimension of 1 unless it is the only one.
    for &n in dims.iter().filter(|&&n| n > 1) {
        d = d.dim(n)?;
    }
    if values.len() == 1 {
        d = d.dim(1)?;
    }
    // SZ3 3.3.2 writes a stream its own decoder aborts on (an assertion in
    // C++, not an error) for a constant array under Lorenzo + regression;
    // the predictor is recorded in the stream, so such arrays take the
    // default one.
    let constant = values.windows(2).all(|w| w[0] == w[1]);
    let algorithm = match predictor {
        Predictor::LorenzoRegression if !constant => {
            sz3::CompressionAlgorithm::lorenzo_regression()
        }
        _ => sz3::CompressionAlgorithm::interpolation_lorenzo(),
    };
    let config = sz3::Config::new(sz3::ErrorBound::Absolute(b)).compression_algorithm(algorithm);
    Ok(sz3::compress_with_config(&d.finish()?, &config)?)
}

fn sz3_decompress(bytes: &[u8], len: usize) -> Result<Vec<f32>> {
    let (_, d) = sz3::decompress::<f32, _>(bytes)?;
    let v = d.into_data();
    ensure!(v.len() == len, "SZ3 decoded {} values, want {len}", v.len());
    Ok(v)
}

fn quantize(col: &[f64], step: f64) -> Vec<i64> {
    col.iter().map(|v| (v / step).round() as i64).collect()
}

fn pco_compress(q: &[i64]) -> Result<Vec<u8>> {
    Ok(pco::standalone::simple_compress(
        q,
        &pco::ChunkConfig::default(),
    )?)
}

fn pco_decompress(bytes: &[u8], len: usize) -> Result<Vec<i64>> {
    let v = pco::standalone::simple_decompress::<i64>(bytes)?;
    ensure!(v.len() == len, "pco decoded {} values, want {len}", v.len());
    Ok(v)
}

/// Grid step of quantization to bound `b`.
fn grid_step(b: f64) -> f64 {
    2.0 * b
}

fn encode_group(peer: Peer, layout: Layout, cols: &[Vec<f64>], b: f64) -> Result<Vec<Vec<u8>>> {
    if cols.is_empty() {
        return Ok(Vec::new());
    }
    let frames = cols[0].len();
    match peer {
        Peer::Sz3 => {
            let predictor = layout.predictor.unwrap_or(Predictor::InterpLorenzo);
            let f32s = |c: &[f64]| c.iter().map(|&x| x as f32).collect::<Vec<_>>();
            match layout.arrays {
                Arrays::PerChannel => cols
                    .iter()
                    .map(|c| sz3_compress(&f32s(c), &[frames], b, predictor))
                    .collect(),
                Arrays::PerGroup => {
                    let v = f32s(&cols.concat());
                    Ok(vec![sz3_compress(&v, &[cols.len(), frames], b, predictor)?])
                }
                Arrays::FrameMajor => {
                    let v: Vec<f32> = (0..frames)
                        .flat_map(|f| cols.iter().map(move |c| c[f] as f32))
                        .collect();
                    Ok(vec![sz3_compress(&v, &[frames, cols.len()], b, predictor)?])
                }
            }
        }
        Peer::Pco => match layout.arrays {
            Arrays::PerChannel => cols
                .iter()
                .map(|c| pco_compress(&quantize(c, grid_step(b))))
                .collect(),
            Arrays::PerGroup | Arrays::FrameMajor => {
                let q: Vec<i64> = cols
                    .iter()
                    .flat_map(|c| quantize(c, grid_step(b)))
                    .collect();
                Ok(vec![pco_compress(&q)?])
            }
        },
    }
}

fn decode_group(
    peer: Peer,
    layout: Layout,
    streams: &[Vec<u8>],
    channels: usize,
    frames: usize,
    step: f64,
) -> Result<Vec<Vec<f64>>> {
    if channels == 0 {
        return Ok(Vec::new());
    }
    let mut flat: Vec<f64> = match (peer, layout.arrays) {
        (Peer::Sz3, Arrays::PerChannel) => {
            let mut out = Vec::with_capacity(channels * frames);
            for s in streams {
                out.extend(sz3_decompress(s, frames)?.into_iter().map(f64::from));
            }
            out
        }
        (Peer::Sz3, Arrays::PerGroup | Arrays::FrameMajor) => {
            let s = streams.first().context("missing SZ3 stream")?;
            let v = sz3_decompress(s, channels * frames)?;
            v.into_iter().map(f64::from).collect()
        }
        (Peer::Pco, Arrays::PerChannel) => {
            let mut out = Vec::with_capacity(channels * frames);
            for s in streams {
                out.extend(
                    pco_decompress(s, frames)?
                        .into_iter()
                        .map(|q| q as f64 * step),
                );
            }
            out
        }
        (Peer::Pco, Arrays::PerGroup | Arrays::FrameMajor) => {
            let s = streams.first().context("missing pco stream")?;
            let v = pco_decompress(s, channels * frames)?;
            v.into_iter().map(|q| q as f64 * step).collect()
        }
    };
    ensure!(
        flat.len() == channels * frames,
        "decoded {} values, want {}",
        flat.len(),
        channels * frames
    );
    if peer == Peer::Sz3 && layout.arrays == Arrays::FrameMajor {
        // Back to channel-major.
        flat = (0..channels)
            .flat_map(|c| (0..frames).map(move |f| (f, c)))
            .map(|(f, c)| flat[f * channels + c])
            .collect();
    }
    Ok(flat.chunks(frames.max(1)).map(|c| c.to_vec()).collect())
}

/// Compresses the channel matrix of `motion` under `bounds`.
pub fn encode(
    peer: Peer,
    layout: Layout,
    motion: &Motion,
    groups: &[Group],
    bounds: &Bounds,
) -> Result<Packed> {
    let mut streams = Vec::with_capacity(GROUPS.len());
    let mut steps = Vec::with_capacity(GROUPS.len());
    for g in GROUPS {
        let cols = columns(motion, &indices(groups, g));
        let b = bounds.get(g);
        streams.push(encode_group(peer, layout, &cols, b)?);
        steps.push(match peer {
            Peer::Sz3 => 0.0,
            Peer::Pco => grid_step(b),
        });
    }
    Ok(Packed { streams, steps })
}

/// Decompresses into a motion with the frame rate and header of `like`
/// (what a container would carry beside the arrays).
pub fn decode(
    peer: Peer,
    layout: Layout,
    packed: &Packed,
    like: &Motion,
    groups: &[Group],
) -> Result<Motion> {
    let frames = like.frame_count();
    let mut m = Motion::new(like.channels, like.fps, like.angle);
    m.frame_time = like.frame_time;
    m.first_frame_number = like.first_frame_number;
    m.amc_header = like.amc_header.clone();
    m.values = vec![0.0; like.channels * frames];
    for (k, g) in GROUPS.into_iter().enumerate() {
        let idx = indices(groups, g);
        let cols = decode_group(
            peer,
            layout,
            &packed.streams[k],
            idx.len(),
            frames,
            packed.steps[k],
        )?;
        put(&mut m, &idx, &cols);
    }
    Ok(m)
}

/// The decoded values of one group's channels at bound `b`. For pco this is
/// the quantizer alone: pco is lossless on the integers, and the final
/// measurement decodes the real streams.
fn reconstruct_group(
    peer: Peer,
    layout: Layout,
    cols: &[Vec<f64>],
    b: f64,
) -> Result<Vec<Vec<f64>>> {
    match peer {
        Peer::Sz3 => {
            let frames = cols.first().map_or(0, |c| c.len());
            let s = encode_group(peer, layout, cols, b)?;
            decode_group(peer, layout, &s, cols.len(), frames, 0.0)
        }
        Peer::Pco => {
            let step = grid_step(b);
            Ok(cols
                .iter()
                .map(|c| {
                    quantize(c, step)
                        .into_iter()
                        .map(|q| q as f64 * step)
                        .collect()
                })
                .collect())
        }
    }
}

/// Doublings or halvings from the start before giving up.
const BRACKET_STEPS: usize = 12;
/// Bisection steps on a log scale within a factor-2 bracket: the found
/// bound is within 2^(1/256) (0.3 %) of the largest passing one.
pub const BISECT_STEPS: usize = 8;

/// Bounds found by [`search`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    /// The largest passing bound per group.
    pub bounds: Bounds,
    /// Checks run (compress, decompress, guarantee).
    pub checks: usize,
}

/// Whether group `g` at bound `b` (the others exact) meets the guarantee.
#[allow(clippy::too_many_arguments)]
fn group_passes(
    clip: &Loaded,
    settings: &Settings,
    peer: Peer,
    layout: Layout,
    idx: &[usize],
    cols: &[Vec<f64>],
    b: f64,
    checks: &mut usize,
) -> Result<bool> {
    *checks += 1;
    let rec = reconstruct_group(peer, layout, cols, b)?;
    let mut m = clip.motion.clone();
    put(&mut m, idx, &rec);
    let tracks = Tracks::from_motion(&clip.skeleton, &m)?;
    let w = measure::guarantee(clip, &tracks, &settings.thresholds.body_map)?;
    Ok(w.met(settings))
}

/// Searches each group's bound from `start`: doubling while it passes (or
/// halving until it does), then bisecting the factor-2 bracket.
pub fn search(
    clip: &Loaded,
    settings: &Settings,
    peer: Peer,
    layout: Layout,
    groups: &[Group],
    start: &Bounds,
) -> Result<Found> {
    let mut found = *start;
    let mut checks = 0;
    for g in GROUPS {
        let idx = indices(groups, g);
        if idx.is_empty() {
            continue;
        }
        let cols = columns(&clip.motion, &idx);
        let mut pass =
            |b: f64| group_passes(clip, settings, peer, layout, &idx, &cols, b, &mut checks);
        let a = start.get(g);
        let (mut lo, mut hi) = if pass(a)? {
            let (mut lo, mut hi) = (a, 2.0 * a);
            let mut n = 0;
            while pass(hi)? {
                n += 1;
                if n >= BRACKET_STEPS {
                    break;
                }
                lo = hi;
                hi *= 2.0;
            }
            (lo, hi)
        } else {
            let (mut lo, mut hi) = (a / 2.0, a);
            let mut n = 0;
            while !pass(lo)? {
                n += 1;
                if n >= BRACKET_STEPS {
                    bail!(
                        "{} {}: no passing {g:?} bound down to {lo:e}",
                        clip.entry.name,
                        peer.label()
                    );
                }
                hi = lo;
                lo /= 2.0;
            }
            (lo, hi)
        };
        for _ in 0..BISECT_STEPS {
            let mid = (lo * hi).sqrt();
            if pass(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        found.set(g, lo);
    }
    Ok(Found {
        bounds: found,
        checks,
    })
}

/// One peer, layout and bound set, measured on a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerRow {
    /// The compressor.
    pub peer: Peer,
    /// The array layout.
    pub layout: Layout,
    /// `true`: the [`a_priori`] bounds; `false`: the searched ones.
    pub a_priori: bool,
    /// The bounds used.
    pub bounds: Bounds,
    /// Checks the search ran (0 for the a-priori row).
    pub checks: usize,
    /// Compressed bytes ([`Packed::bytes`]).
    pub bytes: usize,
    /// Errors of the decoded motion.
    pub worst: Guarantee,
    /// Whether they are within the guarantee.
    pub met: bool,
    /// Encode and decode times, when measured.
    pub timing: Option<Timing>,
}

/// Every peer x layout x bound set of one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerResults {
    /// In `Peer::ALL` x `Layout::all` x (searched, a priori) order.
    pub rows: Vec<PeerRow>,
}

impl PeerResults {
    /// The smaller layout of `peer` under one bound set.
    pub fn best(&self, peer: Peer, a_priori: bool) -> Option<&PeerRow> {
        self.rows
            .iter()
            .filter(|r| r.peer == peer && r.a_priori == a_priori)
            .min_by_key(|r| r.bytes)
    }
}

/// Encodes and decodes `clip` (timed with `runs > 0`) and checks the result.
fn measure_row(
    clip: &Loaded,
    settings: &Settings,
    peer: Peer,
    layout: Layout,
    groups: &[Group],
    bounds: Bounds,
    runs: usize,
) -> Result<(Packed, Motion, Guarantee, Option<Timing>)> {
    let (packed, te) =
        measure::timed(runs, || encode(peer, layout, &clip.motion, groups, &bounds))?;
    let (motion, td) =
        measure::timed(runs, || decode(peer, layout, &packed, &clip.motion, groups))?;
    let tracks = Tracks::from_motion(&clip.skeleton, &motion)?;
    let worst = measure::guarantee(clip, &tracks, &settings.thresholds.body_map)?;
    let timing = Timing::per_frame(runs, te, td, clip.frames());
    Ok((packed, motion, worst, timing))
}

/// Both peers in both layouts on `clip`, at the searched bounds (which
/// must meet the guarantee) and at the a-priori ones (reported as they fall).
pub fn measure(clip: &Loaded, settings: &Settings, runs: usize) -> Result<PeerResults> {
    let groups = channel_groups(&clip.skeleton, &settings.thresholds.body_map);
    let start = a_priori(settings, clip.cm_per_unit(), clip.motion.angle);
    let mut rows = Vec::new();
    for peer in Peer::ALL {
        // The quantizer does not depend on the layout: pco searches once.
        let mut pco_found = None;
        for layout in Layout::all(peer) {
            let found = match (peer, pco_found) {
                (Peer::Pco, Some(f)) => f,
                _ => search(clip, settings, peer, layout, &groups, &start)?,
            };
            if peer == Peer::Pco {
                pco_found = Some(found);
            }
            for (a_priori, bounds) in [(false, found.bounds), (true, start)] {
                let (packed, _, worst, timing) =
                    measure_row(clip, settings, peer, layout, &groups, bounds, runs)?;
                let met = worst.met(settings);
                ensure!(
                    met || a_priori,
                    "{} {} {}: searched bounds {bounds:?} fail together: {worst:?}",
                    clip.entry.name,
                    peer.label(),
                    layout.label(peer)
                );
                rows.push(PeerRow {
                    peer,
                    layout,
                    a_priori,
                    bounds,
                    checks: if a_priori { 0 } else { found.checks },
                    bytes: packed.bytes(),
                    worst,
                    met,
                    timing,
                });
            }
        }
    }
    Ok(PeerResults { rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_priori_bounds_follow_the_thresholds() {
        let s = Settings::default().with_t_l(0.01);
        let b = a_priori(&s, 2.0, AngleUnit::Degrees);
        // 4 asin(0.005) / 3 rad = 0.38197 deg; the upper bound about twice that.
        assert!((b.lower - 0.381_97).abs() < 1e-4, "{b:?}");
        assert!((b.upper / b.lower - 2.0).abs() < 1e-3, "{b:?}");
        assert!((b.translation * 3f64.sqrt() * 2.0 - 0.1).abs() < 1e-12);
    }

    #[test]
    fn peers_round_trip_within_their_bounds() {
        let frames = 200;
        let cols: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                (0..frames)
                    .map(|f| (f as f64 * 0.05 + c as f64).sin() * 40.0)
                    .collect()
            })
            .collect();
        for peer in Peer::ALL {
            for layout in Layout::all(peer) {
                let b = 0.01;
                let s = encode_group(peer, layout, &cols, b).unwrap();
                let back = decode_group(peer, layout, &s, 3, frames, grid_step(b)).unwrap();
                let rec = reconstruct_group(peer, layout, &cols, b).unwrap();
                for ((a, d), r) in cols.iter().zip(&back).zip(&rec) {
                    for ((x, y), z) in a.iter().zip(d).zip(r) {
                        // f32 input to SZ3 adds its rounding to the bound.
                        assert!((x - y).abs() <= b * (1.0 + 1e-6) + 1e-5, "{peer:?} {x} {y}");
                        assert_eq!(y, z, "{peer:?} {layout:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn constant_and_partly_constant_arrays_round_trip() {
        // SZ3's Lorenzo + regression aborts on constant arrays; they must
        // take the fallback and decode.
        let frames = 300;
        for kind in 0..4 {
            let cols: Vec<Vec<f64>> = (0..3)
                .map(|c| {
                    (0..frames)
                        .map(|f| match kind {
                            0 => 5.0,
                            3 => (f as f64 * 0.05).sin() * 0.4,
                            1 if c == 0 => 0.0,
                            _ if f < frames / 2 => 0.0,
                            _ => (f as f64 * 0.05).sin() * 40.0,
                        })
                        .collect()
                })
                .collect();
            for layout in Layout::all(Peer::Sz3) {
                let s = encode_group(Peer::Sz3, layout, &cols, 0.5).unwrap();
                let back = decode_group(Peer::Sz3, layout, &s, 3, frames, 0.0).unwrap();
                for (a, d) in cols.iter().zip(&back) {
                    for (x, y) in a.iter().zip(d) {
                        assert!((x - y).abs() <= 0.5 + 1e-5, "{kind} {layout:?} {x} {y}");
                    }
                }
            }
        }
    }
}
