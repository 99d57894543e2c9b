//! Property tests of Euler <-> quaternion conversion for every channel order,
//! both conventions, 1-, 2- and 3-DOF joints.

use mocap_io::rotation::{distance, euler_to_quat, project_to_axes, quat_to_euler};
use mocap_io::{Axis, Convention};
use proptest::prelude::*;

const AXES: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

fn axes_strategy() -> impl Strategy<Value = Vec<Axis>> {
    (1usize..=3, 0usize..6).prop_map(|(n, perm)| {
        let orders = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        orders[perm][..n].iter().map(|&i| AXES[i]).collect()
    })
}

fn conv() -> impl Strategy<Value = Convention> {
    prop_oneof![Just(Convention::Acclaim), Just(Convention::Bvh)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// values -> quaternion -> values reproduces the values (hint = values),
    /// including near and at gimbal lock and beyond +-180 degrees.
    #[test]
    fn round_trip_with_hint(axes in axes_strategy(), c in conv(),
                            a in -400.0f64..400.0, b in -400.0f64..400.0, d in -400.0f64..400.0,
                            snap in 0u8..4) {
        let mut ang = [a.to_radians(), b.to_radians(), d.to_radians()];
        if snap == 1 { ang[1] = std::f64::consts::FRAC_PI_2; }
        if snap == 2 { ang[1] = -std::f64::consts::FRAC_PI_2 + 1e-9; }
        let n = axes.len();
        let q = euler_to_quat(&axes, &ang[..n], c);
        let mut out = [0.0; 3];
        prop_assert!(quat_to_euler(q, &axes, c, Some(&ang[..n]), &mut out[..n]));
        for t in 0..n {
            prop_assert!((out[t] - ang[t]).abs().to_degrees() < 1e-9, "{:?} {:?} -> {:?}", axes, &ang[..n], &out[..n]);
        }
    }

    /// Without a hint the angles may differ, the rotation may not.
    #[test]
    fn same_rotation_without_hint(axes in axes_strategy(), c in conv(),
                                  a in -7.0f64..7.0, b in -7.0f64..7.0, d in -7.0f64..7.0) {
        let n = axes.len();
        let ang = [a, b, d];
        let q = euler_to_quat(&axes, &ang[..n], c);
        let mut out = [0.0; 3];
        quat_to_euler(q, &axes, c, None, &mut out[..n]);
        prop_assert!(distance(euler_to_quat(&axes, &out[..n], c), q) < 1e-12);
        prop_assert!(distance(project_to_axes(q, &axes, c), q) < 1e-12);
    }

    /// Back-conversion of an arbitrary rotation lands on the joint's DOFs at
    /// the projection, never farther than the rotation itself from identity
    /// plus the distance to the manifold.
    #[test]
    fn arbitrary_rotation_projects(axes in axes_strategy(), c in conv(),
                                   x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, w in -1.0f64..1.0) {
        let q = glam::DQuat::from_xyzw(x, y, z, w);
        prop_assume!(q.length() > 1e-3);
        let q = q.normalize();
        let n = axes.len();
        let mut out = [0.0; 3];
        quat_to_euler(q, &axes, c, None, &mut out[..n]);
        let back = euler_to_quat(&axes, &out[..n], c);
        prop_assert!(distance(back, project_to_axes(q, &axes, c)) < 1e-9);
    }
}
