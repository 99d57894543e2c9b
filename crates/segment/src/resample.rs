//! Resampling a segment to another number of frames by SLERP.

use glam::DQuat;

use crate::error::{Error, Result};
use glam::DVec4;

use crate::quat::{check_unit, normalized, slerp};

/// Resamples `seg` (length `len`) to `n` frames, writing them to `out`
/// (cleared first; its allocation is reused).
///
/// Output frame `i` is the track at parameter `t_i = i * (len - 1) / (n - 1)`
/// (in input frames): with `k = floor(t_i)` and `u = t_i - k`, it is
/// `slerp(seg[k], seg[k + 1], u)` along the short arc (see
/// [`slerp`](crate::slerp)), or exactly `seg[k]` when `u = 0`. `t_i` is
/// computed in integers, so the first and last output frames are the first
/// and last input frames and resampling to `n = len` is the identity. Every
/// output is normalized. Used both ways: to normalize a segment to a fixed
/// length for matching, and to stretch a fixed-length primitive back to a
/// segment's length.
///
/// Special cases: `n = 0` gives an empty `out` (for any `seg`); `n = 1`
/// gives `seg[0]` (the `i = 0` term); `len = 1` gives `n` copies of
/// `seg[0]`. Output frames keep their input's sign: at `u = 1` the short-arc
/// interpolant would be `-seg[k + 1]` when consecutive inputs lie in
/// opposite hemispheres, which is the same rotation.
///
/// Errors (with `out` left unchanged): [`Error::InvalidArgument`] for an
/// empty `seg` with `n > 0`; [`Error::NonFinite`] / [`Error::NotUnit`]
/// for the first bad input quaternion.
pub fn resample(seg: &[DQuat], n: usize, out: &mut Vec<DQuat>) -> Result<()> {
    if n == 0 {
        out.clear();
        return Ok(());
    }
    for (i, &q) in seg.iter().enumerate() {
        check_unit(q, i)?;
    }
    let Some(&first) = seg.first() else {
        return Err(Error::InvalidArgument(
            "cannot resample an empty segment to a non-zero length",
        ));
    };
    out.clear();
    out.reserve(n);
    let len = seg.len();
    if len == 1 || n == 1 {
        out.extend(std::iter::repeat(unit(first)).take(n));
        return Ok(());
    }
    // u128 keeps i * (len - 1) exact for any usize lengths.
    let span = (len - 1) as u128;
    let steps = (n - 1) as u128;
    for i in 0..n {
        let num = i as u128 * span;
        let k = (num / steps) as usize;
        let rem = num % steps;
        let q = match (seg.get(k), seg.get(k + 1)) {
            (Some(&a), _) if rem == 0 => a,
            (Some(&a), Some(&b)) => slerp(a, b, rem as f64 / steps as f64),
            // k < len - 1 whenever rem > 0; kept total for safety.
            (Some(&a), None) => a,
            (None, _) => first,
        };
        out.push(unit(q));
    }
    Ok(())
}

fn unit(q: DQuat) -> DQuat {
    DQuat::from_vec4(normalized(DVec4::from(q)))
}
