//! Per-segment prediction and reconstruction, shared by the encoder and the
//! decoder so both compute bit-identical results.

use glam::{DQuat, DVec3};
use mocap_io::{Axis, Convention};
use mocap_residual::{StepGrid, Wavelet, Workspace};

use crate::error::{Error, Result};

/// Wavelet used for residuals (the paper's CDF 9/7).
pub const WAVELET: Wavelet = Wavelet::Cdf97;
/// Wavelet levels requested per segment (capped for short segments).
pub const LEVELS: usize = 4;
/// Steps in a residual grid (4 per octave: 2^16 range).
pub const GRID_LEN: u32 = 64;
/// Smallest grid step relative to the error bound.
pub const GRID_MIN_REL: f64 = 1.0 / 64.0;
/// Frames of a normalized primitive.
pub const PRIMITIVE_FRAMES: usize = 16;

/// Coefficient context classes: the approximation band and each detail level.
pub const CLASSES: u8 = LEVELS as u8 + 1;

/// Residual mode symbols: predictor and whether a residual follows.
pub const MODES: u32 = 8;
/// Translation mode symbols.
pub const TMODES: u32 = 4;

/// How a segment is predicted before any residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Predictor {
    /// Every frame equals the last decoded frame.
    Hold,
    /// The last decoded frame-to-frame change continued at half rate (damped:
    /// measured slightly better than the full rate on the CMU clips).
    Extrapolate,
    /// A database primitive, stretched to the segment length.
    Primitive(u32),
    /// A database primitive's motion relative to its first frame, applied
    /// from the last decoded frame (continuity instead of absolute pose).
    Anchored(u32),
}

impl Predictor {
    /// Mode symbol for this predictor with or without a residual.
    pub fn mode(self, residual: bool) -> u32 {
        let base = match self {
            Predictor::Hold => 0,
            Predictor::Extrapolate => 2,
            Predictor::Primitive(_) => 4,
            Predictor::Anchored(_) => 6,
        };
        base + u32::from(residual)
    }
}

/// Rotation vector (axis * angle) of a unit quaternion, shortest arc.
pub fn log(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-300 {
        return v * 2.0;
    }
    let angle = 2.0 * s.atan2(q.w);
    v * (angle / s)
}

/// Unit quaternion of a rotation vector.
pub fn exp(v: DVec3) -> DQuat {
    let a = v.length();
    if a < 1e-300 {
        return DQuat::IDENTITY;
    }
    let (s, c) = (a * 0.5).sin_cos();
    let k = s / a;
    DQuat::from_xyzw(v.x * k, v.y * k, v.z * k, c)
}

/// A joint's rotation DOFs: decoded rotations are projected onto them so the
/// checked error is the error of what the output file will hold.
#[derive(Debug, Clone)]
pub struct Dofs {
    axes: Vec<Axis>,
    convention: Convention,
}

impl Dofs {
    /// DOFs with these rotation axes (file order) under a convention.
    pub fn new(axes: Vec<Axis>, convention: Convention) -> Self {
        Dofs { axes, convention }
    }

    /// The rotation the joint's own DOFs can hold closest to `q`.
    pub fn project(&self, q: DQuat) -> DQuat {
        mocap_io::rotation::project_to_axes(q, &self.axes, self.convention)
    }
}

/// The step grid for an error bound.
pub fn grid_for(bound: f64) -> Result<StepGrid> {
    Ok(StepGrid::new(bound * GRID_MIN_REL, GRID_LEN)?)
}

/// Fills `out` with the rotation prediction of a segment of `len` frames.
pub fn predict_rotation(
    p: Predictor,
    prev: DQuat,
    prev2: DQuat,
    primitive: Option<&[DQuat]>,
    len: usize,
    out: &mut Vec<DQuat>,
) -> Result<()> {
    predict_rotation_with(p, prev, prev2, primitive, None, len, out)
}

/// [`predict_rotation`] with the primitive already resampled to `len`
/// frames (from a [`PrimitiveCache`](crate::cache::PrimitiveCache)); the
/// result is the same.
pub fn predict_rotation_with(
    p: Predictor,
    prev: DQuat,
    prev2: DQuat,
    primitive: Option<&[DQuat]>,
    resampled: Option<&[DQuat]>,
    len: usize,
    out: &mut Vec<DQuat>,
) -> Result<()> {
    out.clear();
    match p {
        Predictor::Hold => out.extend(std::iter::repeat(prev).take(len)),
        Predictor::Extrapolate => {
            let w = log(prev2.inverse() * prev);
            for i in 0..len {
                out.push((prev * exp(w * (0.5 * (i + 1) as f64))).normalize());
            }
        }
        Predictor::Primitive(_) | Predictor::Anchored(_) => {
            let prim = primitive.ok_or_else(|| {
                Error::Malformed("primitive predictor without a primitive".into())
            })?;
            match resampled {
                Some(r) if r.len() == len => out.extend_from_slice(r),
                _ => mocap_segment::resample(prim, len, out)?,
            }
            if let (Predictor::Anchored(_), Some(&first)) = (p, prim.first()) {
                let base = prev * first.inverse();
                for q in out.iter_mut() {
                    *q = (base * *q).normalize();
                }
            }
        }
    }
    Ok(())
}

/// Fills `out` with the translation prediction of a segment.
pub fn predict_translation(
    p: Predictor,
    prev: DVec3,
    prev2: DVec3,
    len: usize,
    out: &mut Vec<DVec3>,
) {
    out.clear();
    match p {
        Predictor::Extrapolate => {
            let d = prev - prev2;
            out.extend((0..len).map(|i| prev + d * (i + 1) as f64));
        }
        _ => out.extend(std::iter::repeat(prev).take(len)),
    }
}

/// Quantizer step multiplier per subband: index 0 the approximation, `k` the
/// detail band of level `k` (1 = finest). Finer detail bands tolerate a
/// coarser step under a per-frame error bound.
pub const BAND_WEIGHTS: [f64; LEVELS + 1] = [1.0, 3.0, 2.0, 1.5, 1.0];

/// Step multiplier of every coefficient of a `len`-frame, 3-channel segment
/// (frame-major layout of the wavelet coefficients).
pub fn band_weights(len: usize, out: &mut Vec<f64>) {
    out.clear();
    out.resize(len * 3, 1.0);
    for b in mocap_residual::subbands(len, LEVELS) {
        let w = match b.kind {
            mocap_residual::BandKind::Approx => BAND_WEIGHTS[0],
            _ => BAND_WEIGHTS[b.level.min(LEVELS)],
        };
        for f in b.range {
            for c in 0..3 {
                if let Some(o) = out.get_mut(f * 3 + c) {
                    *o = w;
                }
            }
        }
    }
}

/// Decodes quantized residual coefficients of `len` frames x 3 channels into
/// `res` (frame-major). `weights` comes from [`band_weights`].
pub fn decode_coeffs(
    q: &[i32],
    len: usize,
    step: f64,
    weights: &[f64],
    res: &mut Vec<f64>,
    ws: &mut Workspace,
) -> Result<()> {
    if q.len() != len * 3 || weights.len() != len * 3 {
        return Err(Error::Malformed("coefficient count".into()));
    }
    res.clear();
    res.extend(q.iter().zip(weights).map(|(v, w)| f64::from(*v) * step * w));
    let levels = mocap_residual::effective_levels(len, LEVELS);
    mocap_residual::inverse_frame_major(res, 3, WAVELET, levels, ws)?;
    Ok(())
}

/// Quantizes with a dead zone: `|c| < ratio * s` gives 0, else `round(c / s)`,
/// with `s = step * weight`.
pub fn quantize_weighted(
    coeffs: &[f64],
    weights: &[f64],
    step: f64,
    ratio: f64,
    out: &mut Vec<i32>,
) {
    out.clear();
    out.extend(coeffs.iter().zip(weights).map(|(c, w)| {
        let s = step * w;
        if c.abs() < ratio * s {
            0
        } else {
            (c / s).round().clamp(-1e9, 1e9) as i32
        }
    }));
}

/// Rough bit cost of quantized coefficients, to compare candidates.
pub fn cost_estimate(q: &[i32]) -> f64 {
    q.iter()
        .map(|&v| {
            if v == 0 {
                0.4
            } else {
                2.0 + 2.0 * f64::from(v.unsigned_abs() + 1).log2()
            }
        })
        .sum()
}

/// Dead-zone ratios tried by the step search (0.5 is plain rounding; small
/// dead zones measured best with the context-coded coefficients).
pub const ZERO_RATIOS: [f64; 3] = [0.5, 0.6, 0.7];

/// Finds, for each dead-zone ratio, the largest grid step the caller's
/// check accepts (galloping from `hint`, then bisection, assuming finer steps
/// never fail when a coarser one passes), and returns the cheapest by
/// [`cost_estimate`]: grid index and quantized values. `check` receives
/// candidate quantized values.
pub fn search_step(
    coeffs: &[f64],
    weights: &[f64],
    grid: &StepGrid,
    hint: Option<u32>,
    mut check: impl FnMut(&[i32], f64) -> bool,
) -> Option<(u32, Vec<i32>)> {
    let mut q = Vec::with_capacity(coeffs.len());
    let mut best: Option<(f64, u32, Vec<i32>)> = None;
    let len = grid.len();
    // Dead-zone ratios often quantize to the same values at a step: the
    // check is a full decode, so its outcome is remembered per (step, values).
    let mut memo: Vec<(u32, Vec<i32>, bool)> = Vec::new();
    'ratios: for ratio in ZERO_RATIOS {
        let mut test = |k: u32, q: &mut Vec<i32>| -> bool {
            let step = grid.step(k).unwrap_or(f64::MAX);
            quantize_weighted(coeffs, weights, step, ratio, q);
            if let Some((_, _, ok)) = memo.iter().find(|(mk, mq, _)| *mk == k && mq == q) {
                return *ok;
            }
            let ok = check(q, step);
            memo.push((k, q.clone(), ok));
            ok
        };
        // Bracket [lo passes, hi fails]: gallop from the hint (a joint's
        // step changes little between segments), else from the finest step.
        let (mut lo, mut hi) = match hint.filter(|h| *h < len) {
            Some(h) if test(h, &mut q) => {
                let (mut lo, mut d) = (h, 1u32);
                loop {
                    let k = lo.saturating_add(d);
                    if k >= len {
                        break (lo, len);
                    }
                    if test(k, &mut q) {
                        lo = k;
                        d = d.saturating_mul(2);
                    } else {
                        break (lo, k);
                    }
                }
            }
            Some(h) => {
                let (mut hi, mut d) = (h, 1u32);
                loop {
                    if hi <= d {
                        if !test(0, &mut q) {
                            continue 'ratios;
                        }
                        break (0, hi);
                    }
                    let k = hi - d;
                    if test(k, &mut q) {
                        break (k, hi);
                    }
                    hi = k;
                    d = d.saturating_mul(2);
                }
            }
            None => {
                if !test(0, &mut q) {
                    continue;
                }
                (0, len)
            }
        };
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if test(mid, &mut q) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Leave `q` holding the choice, verified (the check may be non-monotone).
        while lo > 0 && !test(lo, &mut q) {
            lo -= 1;
        }
        if lo == 0 && !test(0, &mut q) {
            continue;
        }
        let c = cost_estimate(&q);
        if best.as_ref().map_or(true, |(bc, _, _)| c < *bc) {
            best = Some((c, lo, q.clone()));
        }
    }
    best.map(|(_, k, q)| (k, q))
}

/// Applies a decoded rotation residual to a prediction and projects to DOFs.
pub fn apply_rotation(pred: &[DQuat], res: &[f64], dofs: &Dofs, out: &mut Vec<DQuat>) {
    out.clear();
    for (i, p) in pred.iter().enumerate() {
        let r = DVec3::new(res[3 * i], res[3 * i + 1], res[3 * i + 2]);
        out.push(dofs.project(*p * exp(r)));
    }
}

/// The paper's coefficient rule on one segment: zero the smallest half (by
/// magnitude; ties: earlier first), quantize the rest uniformly to 10 bits
/// (the step is the smallest grid step with `max |c| / step <= 511`).
/// Returns the grid index of the step used.
pub fn quantize_paper(coeffs: &[f64], weights: &[f64], grid: &StepGrid, out: &mut Vec<i32>) -> u32 {
    let max_abs = coeffs
        .iter()
        .zip(weights)
        .fold(0.0f64, |a, (c, w)| a.max(c.abs() / w));
    let want = max_abs / 511.0;
    let mut k = 0;
    while k + 1 < grid.len() && grid.step(k).unwrap_or(f64::MAX) < want {
        k += 1;
    }
    let step = grid.step(k).unwrap_or(1.0);
    let mut order: Vec<usize> = (0..coeffs.len()).collect();
    order.sort_by(|&a, &b| coeffs[a].abs().total_cmp(&coeffs[b].abs()).then(a.cmp(&b)));
    quantize_weighted(coeffs, weights, step, 0.0, out);
    for v in out.iter_mut() {
        *v = (*v).clamp(-511, 511);
    }
    for &i in order.iter().take(coeffs.len() / 2) {
        out[i] = 0;
    }
    k
}

/// Codes one residual segment (`len` frames x 3, frame-major): wavelet
/// transform, then either the bounded step search (`check_frame(frame,
/// residual)` must accept every fully decoded frame) or the paper's rule. Returns the step
/// index and quantized coefficients, or `None` when no step passes.
pub fn code_residual(
    res: &[f64],
    len: usize,
    grid: &StepGrid,
    paper: bool,
    hint: Option<u32>,
    ws: &mut Workspace,
    mut check_frame: impl FnMut(usize, &[f64]) -> bool,
) -> Result<Option<(u32, Vec<i32>)>> {
    let mut c = res.to_vec();
    let levels = mocap_residual::effective_levels(len, LEVELS);
    mocap_residual::forward_frame_major(&mut c, 3, WAVELET, levels, ws)?;
    let mut w = Vec::new();
    band_weights(len, &mut w);
    if paper {
        let mut q = Vec::new();
        let k = quantize_paper(&c, &w, grid, &mut q);
        return Ok(Some((k, q)));
    }
    let mut dec = Vec::with_capacity(res.len());
    let mut ws2 = Workspace::new();
    // The frame that failed last is tried first: failures tend to recur on
    // the same frame, and the outcome (all frames pass) does not depend on
    // the order.
    let mut last_fail = 0usize;
    Ok(search_step(&c, &w, grid, hint, |q, step| {
        if decode_coeffs(q, len, step, &w, &mut dec, &mut ws2).is_err() {
            return false;
        }
        let first = last_fail.min(len.saturating_sub(1));
        if len > 0 && !check_frame(first, &dec[3 * first..3 * first + 3]) {
            return false;
        }
        for t in (0..len).filter(|&t| t != first) {
            if !check_frame(t, &dec[3 * t..3 * t + 3]) {
                last_fail = t;
                return false;
            }
        }
        true
    }))
}

/// Spends the slack the bound leaves after the step search: tries to zero
/// each nonzero coefficient (smallest magnitude first), then to move each
/// remaining one a unit towards zero (twice), keeping every change after
/// which every decoded frame still passes `check_frame(frame, residual)`.
/// Deterministic. The result is verified with a full decode; should that
/// ever disagree, the unrefined coefficients are kept.
pub fn refine_residual(
    q: &mut [i32],
    len: usize,
    step: f64,
    mut check_frame: impl FnMut(usize, &[f64]) -> bool,
) -> Result<()> {
    if q.len() != len * 3 {
        return Err(Error::Malformed("coefficient count".into()));
    }
    let mut w = Vec::new();
    band_weights(len, &mut w);
    let mut ws = Workspace::new();
    let levels = mocap_residual::effective_levels(len, LEVELS);
    // Synthesis vector of every coefficient position (the transform is
    // linear and per channel): one coefficient change moves the decoded
    // residual of its channel by a known vector, and only the frames in that
    // vector's support need checking again.
    let mut basis = vec![0.0; len * len];
    for (f, row) in basis.chunks_mut(len.max(1)).enumerate() {
        row[f] = 1.0;
        mocap_residual::inverse_with(row, WAVELET, levels, &mut ws)?;
    }
    let original = q.to_vec();
    let mut dec = Vec::with_capacity(q.len());
    decode_coeffs(q, len, step, &w, &mut dec, &mut ws)?;
    let mut order: Vec<usize> = (0..q.len()).filter(|&i| q[i] != 0).collect();
    order.sort_by_key(|&i| (q[i].unsigned_abs(), i));
    let mut saved = vec![0.0; len];
    for pass in 0..3 {
        for &i in &order {
            let old = q[i];
            if old == 0 {
                continue;
            }
            let new = if pass == 0 { 0 } else { old - old.signum() };
            let (f, c) = (i / 3, i % 3);
            let delta = f64::from(new - old) * step * w[i];
            let row = &basis[f * len..(f + 1) * len];
            let mut ok = true;
            for (t, b) in row.iter().enumerate() {
                saved[t] = dec[3 * t + c];
                if *b != 0.0 {
                    dec[3 * t + c] += delta * b;
                }
            }
            for (t, b) in row.iter().enumerate() {
                if *b != 0.0 && !check_frame(t, &dec[3 * t..3 * t + 3]) {
                    ok = false;
                    break;
                }
            }
            if ok {
                q[i] = new;
            } else {
                for (t, v) in saved.iter().enumerate() {
                    dec[3 * t + c] = *v;
                }
            }
        }
    }
    // The incremental sums differ from the decoder's by rounding only (far
    // below the bound margin); verify with the decoder's own arithmetic.
    decode_coeffs(q, len, step, &w, &mut dec, &mut ws)?;
    if !(0..len).all(|t| check_frame(t, &dec[3 * t..3 * t + 3])) {
        q.copy_from_slice(&original);
    }
    Ok(())
}

/// Context class of every coefficient of a `len`-frame, 3-channel segment
/// (frame-major): 0 for the approximation band, then the detail bands from
/// coarse to fine (`CLASSES - level`), equal for the 3 channels of a frame.
pub fn coeff_classes(len: usize, out: &mut Vec<u8>) {
    out.clear();
    out.resize(len * 3, 0);
    for b in mocap_residual::subbands(len, LEVELS) {
        let class = match b.kind {
            mocap_residual::BandKind::Approx => 0,
            _ => CLASSES.saturating_sub(b.level.min(LEVELS) as u8),
        };
        for f in b.range {
            for c in 0..3 {
                if let Some(o) = out.get_mut(f * 3 + c) {
                    *o = class;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refinement_keeps_the_bound_and_only_shrinks() {
        let len = 32;
        let res: Vec<f64> = (0..len * 3)
            .map(|i| 0.05 * ((i as f64) * 0.37).sin() + 0.01 * ((i * i) as f64 * 0.11).cos())
            .collect();
        let grid = grid_for(0.01).unwrap();
        let bound = 0.004;
        let ok = |dec: &[f64]| res.iter().zip(dec).all(|(a, b)| (a - b).abs() <= bound);
        let frame_ok = |f: usize, r: &[f64]| (0..3).all(|c| (res[3 * f + c] - r[c]).abs() <= bound);
        let mut ws = Workspace::new();
        let (k, q0) = code_residual(&res, len, &grid, false, None, &mut ws, frame_ok)
            .unwrap()
            .unwrap();
        let step = grid.step(k).unwrap();
        let mut q = q0.clone();
        refine_residual(&mut q, len, step, frame_ok).unwrap();
        assert!(q
            .iter()
            .zip(&q0)
            .all(|(a, b)| a.unsigned_abs() <= b.unsigned_abs()));
        assert!(q.iter().filter(|v| **v != 0).count() < q0.iter().filter(|v| **v != 0).count());
        let mut w = Vec::new();
        band_weights(len, &mut w);
        let mut dec = Vec::new();
        decode_coeffs(&q, len, step, &w, &mut dec, &mut ws).unwrap();
        assert!(ok(&dec));
        // A warm-started search finds the same step as a cold one here.
        let (k2, _) = code_residual(&res, len, &grid, false, Some(k + 5), &mut ws, frame_ok)
            .unwrap()
            .unwrap();
        assert_eq!(k2, k);
    }

    #[test]
    fn log_exp_inverse() {
        for v in [
            DVec3::ZERO,
            DVec3::new(0.1, -0.2, 0.3),
            DVec3::new(3.0, 0.0, 0.0),
        ] {
            let q = exp(v);
            assert!((log(q) - v).length() < 1e-12, "{v:?}");
        }
        let q = DQuat::from_xyzw(0.0, 0.6, 0.0, -0.8);
        assert!(mocap_io::rotation::distance(exp(log(q)), q) < 1e-12);
    }

    #[test]
    fn projection_onto_one_dof() {
        let d = Dofs::new(vec![Axis::X], Convention::Acclaim);
        let q = mocap_io::rotation::axis_quat(Axis::X, 0.5)
            * mocap_io::rotation::axis_quat(Axis::Y, 0.1);
        let p = d.project(q);
        assert!(p.y.abs() < 1e-15 && p.z.abs() < 1e-15);
    }

    #[test]
    fn extrapolation_continues_half_rate() {
        let a = mocap_io::rotation::axis_quat(Axis::Z, 0.1);
        let b = mocap_io::rotation::axis_quat(Axis::Z, 0.2);
        let mut out = Vec::new();
        predict_rotation(Predictor::Extrapolate, b, a, None, 3, &mut out).unwrap();
        // Damped: half of the 0.1 step per frame, three frames on.
        let want = mocap_io::rotation::axis_quat(Axis::Z, 0.35);
        assert!(mocap_io::rotation::distance(out[2], want) < 1e-12);
    }
}
