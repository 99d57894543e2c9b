//! Temporal smoothness of a decoded clip against its original: how much the
//! decoded motion accelerates compared with the original, and how suddenly
//! its position error changes from one frame to the next, overall and split
//! between segment seams and segment insides.
//!
//! Everything is measured on world positions of joint points (every joint
//! origin and tip by forward kinematics, as the position error is), given as
//! `points[frame][point]`; `p` is a point's position, `e = decoded -
//! original` its error vector.
//!
//! - **acceleration** at frame `t` (for `1 <= t <= frames - 2`):
//!   `|p(t+1) - 2 p(t) + p(t-1)|`, per point, in position units per frame².
//!   [`Accel::ratio`] is the decoded p99 over the original p99.
//! - **error jump** at transition `t -> t+1` (for `t <= frames - 2`):
//!   `|e(t+1) - e(t)|` (length of the vector difference), per point.
//!   A constant error, however large, has no jump.
//! - **seams** of fixed-run segments of `S_M` frames: a frame `s` is a
//!   segment start when `s > 0` and `s` is a multiple of `S_M`. A jump
//!   `t -> t+1` is at a seam when `t + 1` is a segment start; an
//!   acceleration at `t` is at a seam when `t` or `t + 1` is a segment start
//!   (its three frames then straddle a boundary). Everything else is
//!   inside. `S_M = 0` means no seams.
//! - **percentiles** use the nearest-rank rule ([`percentile`]): the
//!   `ceil(q n)`-th smallest of `n` values (the smallest for `q = 0`);
//!   0 for no values.
//! - **seam/inside ratio** ([`Smoothness::seam_inside_ratio`]): per frame
//!   transition, the largest jump over points; the mean of that over seam
//!   transitions divided by its mean over inside transitions.
//!
//! ```
//! use glam::DVec3;
//! use mocap_io::smoothness::measure;
//!
//! // One point moving steadily; the decoded copy steps 1 unit at frame 32.
//! let orig: Vec<Vec<DVec3>> = (0..64).map(|f| vec![DVec3::X * f as f64]).collect();
//! let dec: Vec<Vec<DVec3>> = orig
//!     .iter()
//!     .enumerate()
//!     .map(|(f, p)| vec![p[0] + DVec3::Y * if f >= 32 { 1.0 } else { 0.0 }])
//!     .collect();
//! let s = measure(&orig, &dec, 32).unwrap();
//! assert_eq!(s.jump.seams.max, 1.0);
//! assert_eq!(s.jump.inside.max, 0.0);
//! ```

use glam::DVec3;

use crate::error::{Error, Result};
use crate::fk::{self, Pose};
use crate::model::{Motion, Skeleton};
use crate::tracks::Tracks;

/// The percentile the summaries report (p99).
pub const Q: f64 = 0.99;

/// Nearest-rank percentile of `values` (`q` in `0..=1`): the `ceil(q n)`-th
/// smallest value, the smallest for `q = 0`, 0 when `values` is empty.
/// Reorders `values`.
pub fn percentile(values: &mut [f64], q: f64) -> f64 {
    let n = values.len();
    if n == 0 {
        return 0.0;
    }
    let rank = (q.clamp(0.0, 1.0) * n as f64).ceil() as usize;
    let k = rank.clamp(1, n) - 1;
    let (_, v, _) = values.select_nth_unstable_by(k, f64::total_cmp);
    *v
}

/// Whether frame `f` starts a fixed-run segment of `s_m` frames (never for
/// frame 0, never when `s_m` is 0).
pub fn is_segment_start(f: usize, s_m: usize) -> bool {
    s_m > 0 && f > 0 && f % s_m == 0
}

/// `a / b`, with 0 / 0 = 1 (no change) and x / 0 = infinity.
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else if a > 0.0 {
        f64::INFINITY
    } else {
        1.0
    }
}

/// One figure overall, at seams and inside segments.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Split<T> {
    /// Over everything.
    pub all: T,
    /// At segment seams only.
    pub seams: T,
    /// Away from seams only.
    pub inside: T,
}

/// p99 of the acceleration of the original and of the decoded motion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accel {
    /// Original, position units per frame².
    pub original_p99: f64,
    /// Decoded, position units per frame².
    pub decoded_p99: f64,
    /// (point, frame) pairs measured.
    pub count: usize,
}

impl Accel {
    /// Decoded p99 over original p99 (1: as smooth as the original; 0 / 0
    /// counts as 1).
    pub fn ratio(&self) -> f64 {
        ratio(self.decoded_p99, self.original_p99)
    }
}

/// Statistics of the error jumps `|e(t+1) - e(t)|`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jump {
    /// p99, position units.
    pub p99: f64,
    /// Largest, position units.
    pub max: f64,
    /// (point, transition) pairs measured.
    pub count: usize,
}

/// The smoothness figures of a decoded clip against its original.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Smoothness {
    /// Segment length the seams were placed with (0: none).
    pub s_m: usize,
    /// Acceleration p99s.
    pub accel: Split<Accel>,
    /// Error jumps.
    pub jump: Split<Jump>,
    /// Mean over seam transitions of the largest jump over points.
    pub mean_largest_jump_seams: f64,
    /// Mean over inside transitions of the largest jump over points.
    pub mean_largest_jump_inside: f64,
}

impl Smoothness {
    /// `mean_largest_jump_seams / mean_largest_jump_inside` (1: seams are
    /// no worse than the rest; 0 / 0 counts as 1).
    pub fn seam_inside_ratio(&self) -> f64 {
        ratio(self.mean_largest_jump_seams, self.mean_largest_jump_inside)
    }
}

fn check_shapes(original: &[Vec<DVec3>], decoded: &[Vec<DVec3>]) -> Result<()> {
    if original.len() != decoded.len() {
        return Err(Error::Mismatch(format!(
            "{} frames against {}",
            original.len(),
            decoded.len()
        )));
    }
    let n = original.first().map_or(0, Vec::len);
    for (f, (a, b)) in original.iter().zip(decoded).enumerate() {
        if a.len() != n || b.len() != n {
            return Err(Error::Mismatch(format!(
                "frame {f}: {} and {} points, frame 0 has {n}",
                a.len(),
                b.len()
            )));
        }
    }
    Ok(())
}

/// Per frame transition `t -> t+1`, the largest error jump over points
/// (`frames - 1` values; none for fewer than 2 frames).
pub fn largest_jumps(original: &[Vec<DVec3>], decoded: &[Vec<DVec3>]) -> Result<Vec<f64>> {
    check_shapes(original, decoded)?;
    Ok((1..original.len())
        .map(|t| {
            let (a0, a1, b0, b1) = (&original[t - 1], &original[t], &decoded[t - 1], &decoded[t]);
            (0..a0.len())
                .map(|p| ((b1[p] - a1[p]) - (b0[p] - a0[p])).length())
                .fold(0.0, f64::max)
        })
        .collect())
}

/// Measures `decoded` against `original` (`points[frame][point]`, same
/// shapes), with seams of fixed runs of `s_m` frames.
pub fn measure(original: &[Vec<DVec3>], decoded: &[Vec<DVec3>], s_m: usize) -> Result<Smoothness> {
    check_shapes(original, decoded)?;
    let frames = original.len();
    let accel = |pts: &[Vec<DVec3>], t: usize, p: usize| {
        (pts[t + 1][p] - 2.0 * pts[t][p] + pts[t - 1][p]).length()
    };
    // Accelerations, split by where their three frames lie.
    let (mut acc_o, mut acc_d) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    for t in 1..frames.saturating_sub(1) {
        let k = usize::from(!(is_segment_start(t, s_m) || is_segment_start(t + 1, s_m)));
        for p in 0..original[t].len() {
            acc_o[k].push(accel(original, t, p));
            acc_d[k].push(accel(decoded, t, p));
        }
    }
    let mut jumps = [Vec::new(), Vec::new()];
    let (mut largest_sum, mut largest_n) = ([0.0f64; 2], [0usize; 2]);
    for t in 1..frames {
        let k = usize::from(!is_segment_start(t, s_m));
        let mut largest = 0.0f64;
        for p in 0..original[t].len() {
            let e1 = decoded[t][p] - original[t][p];
            let e0 = decoded[t - 1][p] - original[t - 1][p];
            let j = (e1 - e0).length();
            largest = largest.max(j);
            jumps[k].push(j);
        }
        largest_sum[k] += largest;
        largest_n[k] += 1;
    }
    let accel_of = |o: &mut Vec<f64>, d: &mut Vec<f64>| Accel {
        original_p99: percentile(o, Q),
        decoded_p99: percentile(d, Q),
        count: o.len(),
    };
    let jump_of = |v: &mut Vec<f64>| Jump {
        p99: percentile(v, Q),
        max: v.iter().copied().fold(0.0, f64::max),
        count: v.len(),
    };
    let [mut so, mut io] = acc_o;
    let [mut sd, mut id] = acc_d;
    let [mut sj, mut ij] = jumps;
    let seams_accel = accel_of(&mut so, &mut sd);
    let inside_accel = accel_of(&mut io, &mut id);
    let seams_jump = jump_of(&mut sj);
    let inside_jump = jump_of(&mut ij);
    so.append(&mut io);
    sd.append(&mut id);
    sj.append(&mut ij);
    let mean = |k: usize| {
        if largest_n[k] == 0 {
            0.0
        } else {
            largest_sum[k] / largest_n[k] as f64
        }
    };
    Ok(Smoothness {
        s_m,
        accel: Split {
            all: accel_of(&mut so, &mut sd),
            seams: seams_accel,
            inside: inside_accel,
        },
        jump: Split {
            all: jump_of(&mut sj),
            seams: seams_jump,
            inside: inside_jump,
        },
        mean_largest_jump_seams: mean(0),
        mean_largest_jump_inside: mean(1),
    })
}

fn pose_points(pose: &Pose, scale: f64) -> Vec<DVec3> {
    pose.points().into_iter().map(|x| x * scale).collect()
}

/// World positions of every joint origin and then every existing tip, per
/// frame, scaled by `scale` (e.g. centimetres per skeleton unit).
pub fn points(skel: &Skeleton, motion: &Motion, scale: f64) -> Result<Vec<Vec<DVec3>>> {
    Ok(fk::poses(skel, motion)?
        .iter()
        .map(|p| pose_points(p, scale))
        .collect())
}

/// [`points`] of rotation/translation tracks (e.g. a codec's decoded ones).
pub fn points_of_tracks(skel: &Skeleton, tracks: &Tracks, scale: f64) -> Result<Vec<Vec<DVec3>>> {
    let mut pose = Pose::default();
    let mut out = Vec::with_capacity(tracks.frames);
    for f in 0..tracks.frames {
        fk::pose_from_tracks(skel, tracks, f, &mut pose)?;
        out.push(pose_points(&pose, scale));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two points on smooth curves, 100 frames.
    fn motion() -> Vec<Vec<DVec3>> {
        (0..100)
            .map(|f| {
                let t = f as f64 * 0.05;
                vec![
                    DVec3::new(t.sin(), t.cos(), 0.1 * t * t),
                    DVec3::new(2.0 * t, (2.0 * t).sin(), 1.0),
                ]
            })
            .collect()
    }

    fn add(m: &[Vec<DVec3>], e: impl Fn(usize, usize) -> DVec3) -> Vec<Vec<DVec3>> {
        m.iter()
            .enumerate()
            .map(|(f, ps)| ps.iter().enumerate().map(|(p, x)| *x + e(f, p)).collect())
            .collect()
    }

    #[test]
    fn nearest_rank_percentile() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        assert_eq!(percentile(&mut v, 0.99), 99.0);
        assert_eq!(percentile(&mut v, 1.0), 100.0);
        assert_eq!(percentile(&mut v, 0.0), 1.0);
        assert_eq!(percentile(&mut v, 0.5), 50.0);
        assert_eq!(percentile(&mut [7.0], 0.99), 7.0);
        assert_eq!(percentile(&mut [], 0.99), 0.0);
        // Three values: ceil(0.99 * 3) = 3rd smallest.
        assert_eq!(percentile(&mut [3.0, 1.0, 2.0], 0.99), 3.0);
    }

    #[test]
    fn seams_are_multiples_of_s_m() {
        assert!(!is_segment_start(0, 32));
        assert!(!is_segment_start(31, 32));
        assert!(is_segment_start(32, 32));
        assert!(is_segment_start(64, 32));
        assert!(!is_segment_start(32, 0));
    }

    #[test]
    fn identical_motion_is_ratio_one_without_jumps() {
        let m = motion();
        let s = measure(&m, &m, 32).unwrap();
        for a in [s.accel.all, s.accel.seams, s.accel.inside] {
            assert_eq!(a.ratio(), 1.0);
            assert!(a.original_p99 > 0.0);
        }
        assert_eq!(
            s.jump.all,
            Jump {
                count: 99 * 2,
                ..Jump::default()
            }
        );
        assert_eq!(s.seam_inside_ratio(), 1.0);
        // Transitions 31->32 and 63->64 and 95->96 are seams.
        assert_eq!(s.jump.seams.count, 3 * 2);
        assert_eq!(s.jump.inside.count, 96 * 2);
        // Accelerations at 31, 32, 63, 64, 95, 96 straddle a seam.
        assert_eq!(s.accel.seams.count, 6 * 2);
        assert_eq!(s.accel.all.count, 98 * 2);
    }

    #[test]
    fn constant_offset_has_no_jump() {
        let m = motion();
        let d = add(&m, |_, p| DVec3::new(3.0, -1.0, 0.5 * p as f64));
        let s = measure(&m, &d, 32).unwrap();
        assert!(s.jump.all.max < 1e-12, "{:?}", s.jump.all);
        assert!((s.accel.all.ratio() - 1.0).abs() < 1e-9);
        assert!(largest_jumps(&m, &d).unwrap().iter().all(|j| *j < 1e-12));
    }

    #[test]
    fn step_at_a_segment_start_is_a_seam_jump() {
        let m = motion();
        let d = add(&m, |f, p| {
            if f >= 32 && p == 1 {
                DVec3::new(0.0, 0.0, 0.25)
            } else {
                DVec3::ZERO
            }
        });
        let s = measure(&m, &d, 32).unwrap();
        assert!((s.jump.seams.max - 0.25).abs() < 1e-12);
        assert!((s.jump.all.max - 0.25).abs() < 1e-12);
        assert!(s.jump.inside.max < 1e-12);
        assert!(s.accel.seams.ratio() > 1.0);
        assert!((s.accel.inside.ratio() - 1.0).abs() < 1e-9);
        // One of three seam transitions jumps 0.25; no inside one does.
        assert!((s.mean_largest_jump_seams - 0.25 / 3.0).abs() < 1e-12);
        assert_eq!(s.seam_inside_ratio(), f64::INFINITY);
        let l = largest_jumps(&m, &d).unwrap();
        assert_eq!(l.len(), 99);
        assert!((l[31] - 0.25).abs() < 1e-12);
        // The same step inside a segment is not a seam jump.
        let s = measure(&m, &d, 40).unwrap();
        assert!(s.jump.seams.max < 1e-12);
        assert!((s.jump.inside.max - 0.25).abs() < 1e-12);
    }

    #[test]
    fn noise_everywhere_gives_a_seam_inside_ratio_near_one() {
        let m = motion();
        // The same jump pattern at every transition.
        let d = add(&m, |f, _| DVec3::X * if f % 2 == 0 { 0.1 } else { -0.1 });
        let s = measure(&m, &d, 32).unwrap();
        assert!((s.seam_inside_ratio() - 1.0).abs() < 1e-9);
        assert!((s.jump.all.p99 - 0.2).abs() < 1e-12);
        assert!(s.accel.all.ratio() > 1.0);
    }

    #[test]
    fn shapes_must_agree() {
        let m = motion();
        assert!(measure(&m, &m[..50], 32).is_err());
        let mut d = m.clone();
        d[3].pop();
        assert!(measure(&m, &d, 32).is_err());
        assert!(largest_jumps(&m, &d).is_err());
        let short = measure(&m[..1], &m[..1], 32).unwrap();
        assert_eq!(short.jump.all.count, 0);
        assert_eq!(short.accel.all.ratio(), 1.0);
    }
}
