//! Resampling and the quaternion helpers.

use glam::{DQuat, DVec3, DVec4};
use mocap_segment::{angular_speed, distance, resample, slerp, Error};
use proptest::prelude::*;

fn unit(v: [f64; 4]) -> DQuat {
    let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
    if q.length() < 0.1 {
        DQuat::IDENTITY
    } else {
        q.normalize()
    }
}

fn quat() -> impl Strategy<Value = DQuat> {
    prop::array::uniform4(-1.0f64..1.0).prop_map(unit)
}

/// Unit quaternions in arbitrary order and hemispheres.
fn track(max: usize) -> impl Strategy<Value = Vec<DQuat>> {
    prop::collection::vec(quat(), 1..max)
}

/// Samples of one geodesic `q0 * exp(t * omega)`, `t = 0..1`, with random
/// sign flips; consecutive samples are less than pi apart as rotations.
fn geodesic() -> impl Strategy<Value = Vec<DQuat>> {
    (
        quat(),
        prop::array::uniform3(-1.0f64..1.0),
        0.0f64..6.0,
        2usize..60,
        prop::collection::vec(prop::bool::ANY, 60),
    )
        .prop_filter("steps below pi", |(_, _, total, len, _)| {
            total / (*len as f64 - 1.0) < 3.0
        })
        .prop_map(|(q0, axis, total, len, flips)| {
            let axis = DVec3::from(axis).try_normalize().unwrap_or(DVec3::Y);
            (0..len)
                .map(|i| {
                    let t = i as f64 / (len - 1) as f64;
                    let q = q0 * DQuat::from_axis_angle(axis, total * t);
                    if flips[i] {
                        -q
                    } else {
                        q
                    }
                })
                .collect()
        })
}

fn max_dist(a: &[DQuat], b: &[DQuat]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| distance(*x, *y))
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn own_length_is_identity(t in track(80)) {
        let mut out = Vec::new();
        resample(&t, t.len(), &mut out).unwrap();
        prop_assert_eq!(out.len(), t.len());
        for (a, b) in t.iter().zip(&out) {
            // Same sign too, not only the same rotation.
            prop_assert!((DVec4::from(*a) - DVec4::from(*b)).length() < 1e-12);
        }
    }

    #[test]
    fn constant_stays_constant(q in quat(), len in 1usize..40, n in 1usize..80) {
        let t = vec![q; len];
        let mut out = Vec::new();
        resample(&t, n, &mut out).unwrap();
        prop_assert_eq!(out.len(), n);
        for o in &out {
            prop_assert!((DVec4::from(*o) - DVec4::from(q)).length() < 1e-12);
        }
    }

    #[test]
    fn geodesic_round_trip(g in geodesic(), n in 2usize..70) {
        // Both sample grids must step less than pi along the path, or the
        // short arc between neighbours is another geodesic.
        let total = angular_speed(g[0], g[1]) * (g.len() - 1) as f64;
        prop_assume!(total / (n - 1) as f64 <= 3.0);
        let (mut there, mut back) = (Vec::new(), Vec::new());
        resample(&g, n, &mut there).unwrap();
        resample(&there, g.len(), &mut back).unwrap();
        prop_assert!(max_dist(&g, &back) < 1e-9, "{}", max_dist(&g, &back));
        // Points in between lie on the same geodesic at uniform parameters.
        let mut direct = Vec::new();
        let dense = 3 * n;
        resample(&there, dense, &mut direct).unwrap();
        let mut from_g = Vec::new();
        resample(&g, dense, &mut from_g).unwrap();
        prop_assert!(max_dist(&direct, &from_g) < 1e-9);
    }

    #[test]
    fn output_is_unit_and_keeps_endpoints(t in track(50), n in 1usize..100) {
        let mut out = vec![DQuat::IDENTITY; 3];
        resample(&t, n, &mut out).unwrap();
        prop_assert_eq!(out.len(), n);
        for q in &out {
            prop_assert!((q.length() - 1.0).abs() < 1e-14);
        }
        prop_assert!((DVec4::from(out[0]) - DVec4::from(t[0])).length() < 1e-12);
        if n > 1 {
            let (a, b) = (out[n - 1], t[t.len() - 1]);
            prop_assert!((DVec4::from(a) - DVec4::from(b)).length() < 1e-12);
        }
    }

    #[test]
    fn slerp_is_uniform_on_the_short_arc(a in quat(), b in quat(), u in 0.0f64..1.0) {
        let q = slerp(a, b, u);
        prop_assert!((q.length() - 1.0).abs() < 1e-14);
        let whole = angular_speed(a, b);
        prop_assert!((angular_speed(a, q) - u * whole).abs() < 1e-9);
        prop_assert!((angular_speed(q, b) - (1.0 - u) * whole).abs() < 1e-9);
        prop_assert!(distance(slerp(a, b, 0.0), a) < 1e-12);
        prop_assert!(distance(slerp(a, b, 1.0), b) < 1e-12);
    }

    #[test]
    fn distance_equals_mocap_io(a in quat(), b in quat()) {
        prop_assert_eq!(distance(a, b), mocap_io::rotation::distance(a, b));
        prop_assert_eq!(distance(a, -b), distance(a, b));
    }

    #[test]
    fn angular_speed_is_the_rotation_angle(a in quat(), axis in prop::array::uniform3(-1.0f64..1.0), angle in 0.0f64..3.1) {
        let axis = DVec3::from(axis).try_normalize().unwrap_or(DVec3::Z);
        let b = a * DQuat::from_axis_angle(axis, angle);
        prop_assert!((angular_speed(a, b) - angle).abs() < 1e-12);
        prop_assert!((angular_speed(a, -b) - angle).abs() < 1e-12);
        prop_assert!((angular_speed(a, b) - mocap_io::rotation::angle_between(a, b)).abs() < 1e-7);
    }
}

#[test]
fn angular_speed_keeps_small_angles() {
    // acos-based formulas return 0 or 2e-8 here; atan2 keeps the digits.
    let a = DQuat::from_rotation_x(0.4);
    for angle in [1e-12, 1e-9, 1e-6] {
        let b = a * DQuat::from_rotation_y(angle);
        let got = angular_speed(a, b);
        assert!((got - angle).abs() < 1e-6 * angle, "{angle}: {got}");
    }
}

#[test]
fn special_lengths() {
    let q = DQuat::from_rotation_z(1.0);
    let mut out = vec![DQuat::IDENTITY];
    resample(&[], 0, &mut out).unwrap();
    assert!(out.is_empty());
    resample(&[q, q], 0, &mut out).unwrap();
    assert!(out.is_empty());
    // len = 1: copies.
    resample(&[q], 4, &mut out).unwrap();
    assert_eq!(out, [q.normalize(); 4]);
    // n = 1: the first frame.
    let t = [q, DQuat::IDENTITY, DQuat::from_rotation_x(1.0)];
    resample(&t, 1, &mut out).unwrap();
    assert_eq!(out, [q.normalize()]);
    // 2 -> 3: the midpoint.
    let a = DQuat::from_rotation_y(0.2);
    let b = DQuat::from_rotation_y(1.0);
    resample(&[a, b], 3, &mut out).unwrap();
    assert!(distance(out[1], DQuat::from_rotation_y(0.6)) < 1e-15);
    // 16 -> 5: parameters 0, 3.75, 7.5, 11.25, 15 on a uniform rotation.
    let t: Vec<DQuat> = (0..16)
        .map(|f| DQuat::from_rotation_x(0.1 * f as f64))
        .collect();
    resample(&t, 5, &mut out).unwrap();
    for (i, o) in out.iter().enumerate() {
        let want = DQuat::from_rotation_x(0.1 * 3.75 * i as f64);
        assert!(distance(*o, want) < 1e-14, "{i}");
    }
}

#[test]
fn sign_flips_take_the_short_arc() {
    let a = DQuat::from_rotation_x(0.2);
    let b = -DQuat::from_rotation_x(0.4);
    let mut out = Vec::new();
    resample(&[a, b], 3, &mut out).unwrap();
    assert!(distance(out[1], DQuat::from_rotation_x(0.3)) < 1e-15);
    // Nodes keep their own sign.
    assert_eq!(out[2], b);
}

#[test]
fn nearly_parallel_neighbours() {
    let a = DQuat::from_rotation_x(0.5);
    let b = a * DQuat::from_rotation_z(1e-9);
    let mut out = Vec::new();
    resample(&[a, b, b], 9, &mut out).unwrap();
    for (i, o) in out.iter().enumerate() {
        assert!((o.length() - 1.0).abs() < 1e-15);
        let t = (i as f64 * 2.0 / 8.0).min(1.0);
        assert!((angular_speed(a, *o) - t * 1e-9).abs() < 1e-15, "{i}");
    }
    // Identical neighbours: no division by zero.
    resample(&[a, a], 4, &mut out).unwrap();
    assert!(out.iter().all(|o| distance(*o, a) < 1e-15));
}

#[test]
fn invalid_input_is_an_error_and_keeps_out() {
    let mut out = vec![DQuat::IDENTITY; 2];
    assert!(matches!(
        resample(&[], 3, &mut out),
        Err(Error::InvalidArgument(_))
    ));
    let nan = DQuat::from_xyzw(0.0, f64::NAN, 0.0, 1.0);
    assert_eq!(
        resample(&[DQuat::IDENTITY, nan], 3, &mut out),
        Err(Error::NonFinite { index: 1 })
    );
    assert!(matches!(
        resample(&[DQuat::from_xyzw(0.0, 0.0, 0.0, 0.5)], 3, &mut out),
        Err(Error::NotUnit { index: 0, .. })
    ));
    assert_eq!(out, [DQuat::IDENTITY; 2]);
    // Slightly off-unit input (within tolerance) gives unit output.
    let off = DQuat::from_xyzw(0.0, 0.0, 0.0, 1.0 + 5e-7);
    resample(&[off, DQuat::from_rotation_x(1.0)], 5, &mut out).unwrap();
    assert!(out.iter().all(|q| (q.length() - 1.0).abs() < 1e-15));
}
