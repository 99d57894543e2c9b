//! K-means++ seeding, Lloyd iterations and the K search for one joint.
//!
//! Segments are stored flat: segment `i` is `segs[i * n..(i + 1) * n]`. All loops run in
//! index order and ties go to the lowest index, so the result depends only on the input
//! and the random stream.

use glam::DQuat;

use crate::distance::{dot, segment_dist2, segment_dist2_bounded};
use crate::rng::SplitMix64;

/// Clustering parameters for one joint (already validated).
#[derive(Debug, Clone, Copy)]
pub(crate) struct KParams {
    pub k_min: usize,
    pub k_max: usize,
    pub err_threshold: f64,
    pub max_iterations: usize,
}

/// The outcome for one joint: `primitives.len() == usage.len() * n`, values already
/// rounded to f32 (what the database stores), every usage count >= 1.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Clustering {
    pub primitives: Vec<DQuat>,
    pub usage: Vec<u32>,
    /// Mean over segments of the distance to the assigned (stored) primitive.
    pub error: f64,
}

fn seg(segs: &[DQuat], n: usize, i: usize) -> &[DQuat] {
    &segs[i * n..(i + 1) * n]
}

/// Number of distinct segments (distance > 0 from all earlier distinct ones), counting no
/// further than `cap + 1`.
pub(crate) fn count_distinct(segs: &[DQuat], n: usize, cap: usize) -> usize {
    let m = segs.len() / n;
    let mut reps: Vec<usize> = Vec::new();
    for i in 0..m {
        let s = seg(segs, n, i);
        // Bound MIN_POSITIVE: stop comparing as soon as the segments are known to differ.
        let dup = reps
            .iter()
            .any(|&r| segment_dist2_bounded(s, seg(segs, n, r), f64::MIN_POSITIVE) == 0.0);
        if !dup {
            reps.push(i);
            if reps.len() > cap {
                break;
            }
        }
    }
    reps.len()
}

/// Nearest centroid of every segment (ties to the lowest index). Writes the exact squared
/// distance to it and returns whether any assignment changed.
fn assign_all(
    segs: &[DQuat],
    n: usize,
    centers: &[DQuat],
    assign: &mut [usize],
    dist2: &mut [f64],
) -> bool {
    let mut changed = false;
    for (i, (a, d)) in assign.iter_mut().zip(dist2.iter_mut()).enumerate() {
        let s = seg(segs, n, i);
        let mut best = f64::INFINITY;
        let mut idx = 0;
        for (c, center) in centers.chunks_exact(n).enumerate() {
            // The winner's loop never exits early, so `best` ends up exact.
            let dc = segment_dist2_bounded(s, center, best);
            if dc < best {
                best = dc;
                idx = c;
            }
        }
        if *a != idx {
            *a = idx;
            changed = true;
        }
        *d = best;
    }
    changed
}

fn mean_distance(dist2: &[f64]) -> f64 {
    if dist2.is_empty() {
        return 0.0;
    }
    dist2.iter().map(|d| d.sqrt()).sum::<f64>() / dist2.len() as f64
}

/// Appends one centre drawn with probability proportional to `mindist2` (the D^2 step of
/// k-means++) and updates `mindist2`. Returns false when every segment already coincides
/// with a centre.
fn add_d2_center(
    segs: &[DQuat],
    n: usize,
    centers: &mut Vec<DQuat>,
    mindist2: &mut [f64],
    rng: &mut SplitMix64,
) -> bool {
    let total: f64 = mindist2.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return false;
    }
    let r = rng.next_f64() * total;
    let mut acc = 0.0;
    let mut pick = None;
    for (i, &w) in mindist2.iter().enumerate() {
        if w > 0.0 {
            acc += w;
            pick = Some(i);
            if acc > r {
                break;
            }
        }
    }
    // Rounding can leave `acc <= r` at the end; `pick` is then the last positive weight.
    let Some(i) = pick else { return false };
    let new = seg(segs, n, i);
    centers.extend_from_slice(new);
    for (j, md) in mindist2.iter_mut().enumerate() {
        let d = segment_dist2_bounded(seg(segs, n, j), new, *md);
        if d < *md {
            *md = d;
        }
    }
    true
}

/// Per-frame quaternion mean of each cluster: members are sign-aligned to the current
/// centroid frame, summed and normalised. Empty clusters are re-seeded with the segment
/// farthest from its centroid (then the next farthest from everything chosen so far).
fn update_centers(
    segs: &[DQuat],
    n: usize,
    centers: &mut [DQuat],
    assign: &[usize],
    dist2: &[f64],
) {
    let k = centers.len() / n;
    let mut sums = vec![[0.0f64; 4]; k * n];
    let mut counts = vec![0usize; k];
    for (i, &c) in assign.iter().enumerate() {
        counts[c] += 1;
        for (f, &q) in seg(segs, n, i).iter().enumerate() {
            let r = centers[c * n + f];
            let s = if dot(q, r) < 0.0 { -1.0 } else { 1.0 };
            let acc = &mut sums[c * n + f];
            acc[0] += s * q.x;
            acc[1] += s * q.y;
            acc[2] += s * q.z;
            acc[3] += s * q.w;
        }
    }
    for (idx, (center, sum)) in centers.iter_mut().zip(&sums).enumerate() {
        if counts[idx / n] == 0 {
            continue;
        }
        let norm2 = sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2] + sum[3] * sum[3];
        // A (near) zero sum means members cancel out; keeping the old centre is safer.
        if norm2 > 1e-200 && norm2.is_finite() {
            let inv = 1.0 / norm2.sqrt();
            *center = DQuat::from_xyzw(sum[0] * inv, sum[1] * inv, sum[2] * inv, sum[3] * inv);
        }
    }
    if counts.iter().all(|&c| c > 0) {
        return;
    }
    let mut far = dist2.to_vec();
    for c in 0..k {
        if counts[c] > 0 {
            continue;
        }
        let mut pick = None;
        let mut best = 0.0;
        for (i, &d) in far.iter().enumerate() {
            if d > best {
                best = d;
                pick = Some(i);
            }
        }
        let Some(i) = pick else { return };
        let s = seg(segs, n, i);
        centers[c * n..(c + 1) * n].copy_from_slice(s);
        for (j, fd) in far.iter_mut().enumerate() {
            let d = segment_dist2_bounded(seg(segs, n, j), s, *fd);
            if d < *fd {
                *fd = d;
            }
        }
    }
}

/// Lloyd iterations from `centers`; returns the centres of the iterate with the lowest mean
/// distance. The mean update does not minimise the max-over-frames metric, so the error is
/// not guaranteed to decrease monotonically; keeping the best iterate makes that harmless.
fn lloyd(segs: &[DQuat], n: usize, centers: &[DQuat], max_iterations: usize) -> Vec<DQuat> {
    let m = segs.len() / n;
    let mut cur = centers.to_vec();
    let mut best = cur.clone();
    let mut best_err = f64::INFINITY;
    let mut assign = vec![usize::MAX; m];
    let mut dist2 = vec![0.0; m];
    for it in 0..max_iterations {
        let changed = assign_all(segs, n, &cur, &mut assign, &mut dist2);
        let err = mean_distance(&dist2);
        if err < best_err {
            best_err = err;
            best.clone_from(&cur);
        }
        if !changed || it + 1 == max_iterations {
            break;
        }
        update_centers(segs, n, &mut cur, &assign, &dist2);
    }
    best
}

/// Normalises each frame, fixes the sign (first frame in the w >= 0 hemisphere, later frames
/// continuous with the previous one, which keeps primitives smooth for residual coding) and
/// rounds to f32, the stored precision.
pub(crate) fn canonical_f32(centers: &[DQuat], n: usize) -> Vec<DQuat> {
    let mut out = Vec::with_capacity(centers.len());
    for prim in centers.chunks_exact(n) {
        let mut prev: Option<DQuat> = None;
        for &q in prim {
            let norm = dot(q, q).sqrt();
            let mut q = if norm > 0.0 { q * (1.0 / norm) } else { q };
            let flip = match prev {
                Some(p) => dot(q, p) < 0.0,
                None => first_negative(q),
            };
            if flip {
                q = -q;
            }
            prev = Some(q);
            out.push(round_f32(q));
        }
    }
    out
}

/// True when `q` lies in the "negative" half of the sign convention: w < 0, or w == 0 and
/// the first non-zero of x, y, z is negative.
fn first_negative(q: DQuat) -> bool {
    for c in [q.w, q.x, q.y, q.z] {
        if c != 0.0 {
            return c < 0.0;
        }
    }
    false
}

/// Rounds every component to the nearest f32 (the database's storage precision).
pub(crate) fn round_f32(q: DQuat) -> DQuat {
    DQuat::from_xyzw(
        f64::from(q.x as f32),
        f64::from(q.y as f32),
        f64::from(q.z as f32),
        f64::from(q.w as f32),
    )
}

/// Assigns every segment to the stored (rounded) primitives: usage counts and mean error.
fn evaluate(segs: &[DQuat], n: usize, prims: &[DQuat]) -> (Vec<u32>, f64) {
    let m = segs.len() / n;
    let k = prims.len() / n;
    let mut assign = vec![usize::MAX; m];
    let mut dist2 = vec![0.0; m];
    assign_all(segs, n, prims, &mut assign, &mut dist2);
    let mut usage = vec![0u32; k];
    for &a in &assign {
        usage[a] = usage[a].saturating_add(1);
    }
    (usage, mean_distance(&dist2))
}

/// Clusters one joint's segments (`segs.len()` a non-zero multiple of `n`, `n >= 1`): K from
/// `k_min` up by one until the mean distance is below the threshold or K reaches
/// `min(k_max, distinct segments)`. Each larger K starts from the previous K's centres plus
/// one D^2-sampled centre, which is the k-means++ seeding continued.
pub(crate) fn cluster_joint(
    segs: &[DQuat],
    n: usize,
    p: &KParams,
    rng: &mut SplitMix64,
) -> Clustering {
    let m = segs.len() / n;
    let k_hi = p.k_max.min(count_distinct(segs, n, p.k_max));
    let mut k_target = p.k_min.min(k_hi);

    let first = rng.below(m);
    let mut centers: Vec<DQuat> = seg(segs, n, first).to_vec();
    let mut mindist2: Vec<f64> = (0..m)
        .map(|j| segment_dist2(seg(segs, n, j), &centers))
        .collect();
    while centers.len() / n < k_target {
        if !add_d2_center(segs, n, &mut centers, &mut mindist2, rng) {
            break;
        }
    }

    loop {
        let refined = lloyd(segs, n, &centers, p.max_iterations);
        let stored = canonical_f32(&refined, n);
        let (usage, error) = evaluate(segs, n, &stored);
        let k = stored.len() / n;
        if error < p.err_threshold || k >= k_hi || k < k_target {
            return prune_unused(stored, usage, error, n);
        }
        k_target = k + 1;
        centers = refined;
        for (j, md) in mindist2.iter_mut().enumerate() {
            let s = seg(segs, n, j);
            *md = centers
                .chunks_exact(n)
                .map(|c| segment_dist2(s, c))
                .fold(f64::INFINITY, f64::min);
        }
        if !add_d2_center(segs, n, &mut centers, &mut mindist2, rng) {
            return prune_unused(stored, usage, error, n);
        }
    }
}

/// Drops primitives no training segment chose. No assignment changes: a segment's nearest
/// primitive (lowest index on ties) was never one of them.
fn prune_unused(prims: Vec<DQuat>, usage: Vec<u32>, error: f64, n: usize) -> Clustering {
    let mut primitives = Vec::with_capacity(prims.len());
    let mut kept = Vec::with_capacity(usage.len());
    for (chunk, &u) in prims.chunks_exact(n).zip(&usage) {
        if u > 0 {
            primitives.extend_from_slice(chunk);
            kept.push(u);
        }
    }
    Clustering {
        primitives,
        usage: kept,
        error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(segs: &[Vec<DQuat>]) -> Vec<DQuat> {
        segs.concat()
    }

    #[test]
    fn distinct_counts_sign_flips_as_equal() {
        let a = vec![DQuat::from_rotation_x(0.1), DQuat::from_rotation_y(0.2)];
        let neg: Vec<DQuat> = a.iter().map(|&q| -q).collect();
        let b = vec![DQuat::from_rotation_x(0.1), DQuat::from_rotation_y(0.3)];
        let segs = flat(&[a.clone(), neg, b.clone(), a, b]);
        assert_eq!(count_distinct(&segs, 2, 10), 2);
        assert_eq!(count_distinct(&segs, 2, 0), 1);
    }

    #[test]
    fn canonical_form_is_sign_continuous_and_f32() {
        let prim = vec![
            -DQuat::from_rotation_z(0.1),
            DQuat::from_rotation_z(0.2),
            -DQuat::from_rotation_z(0.3),
        ];
        let c = canonical_f32(&prim, 3);
        assert!(c[0].w > 0.0 && c[1].w > 0.0 && c[2].w > 0.0);
        for q in &c {
            assert_eq!(*q, round_f32(*q));
            assert!((q.length() - 1.0).abs() < 1e-6);
        }
        assert!(first_negative(DQuat::from_xyzw(0.0, -1.0, 0.0, 0.0)));
        assert!(!first_negative(DQuat::from_xyzw(0.0, 0.0, 1.0, 0.0)));
    }

    #[test]
    fn empty_cluster_is_reseeded_with_farthest_segment() {
        let s0 = vec![DQuat::IDENTITY];
        let s1 = vec![DQuat::from_rotation_x(0.1)];
        let s2 = vec![DQuat::from_rotation_x(1.0)];
        let segs = flat(&[s0.clone(), s1, s2.clone()]);
        // Both centres at s0: cluster 1 is empty after assignment.
        let mut centers = flat(&[s0.clone(), s0]);
        let mut assign = vec![usize::MAX; 3];
        let mut dist2 = vec![0.0; 3];
        assign_all(&segs, 1, &centers, &mut assign, &mut dist2);
        assert_eq!(assign, vec![0, 0, 0]);
        update_centers(&segs, 1, &mut centers, &assign, &dist2);
        assert_eq!(centers[1], s2[0]);
    }

    #[test]
    fn prune_keeps_order_and_drops_unused() {
        let prims = vec![
            DQuat::IDENTITY,
            DQuat::from_rotation_x(1.0),
            DQuat::from_rotation_y(1.0),
        ];
        let c = prune_unused(prims.clone(), vec![3, 0, 1], 0.5, 1);
        assert_eq!(c.primitives, vec![prims[0], prims[2]]);
        assert_eq!(c.usage, vec![3, 1]);
    }
}
