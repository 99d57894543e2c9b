//! Rotation tracks, forward kinematics and AMC <-> BVH conversion, checked on
//! the shared real clips (skipped with a printed reason when absent).

use std::path::{Path, PathBuf};

use glam::DVec3;
use mocap_io::fk::{self, Pose};
use mocap_io::tracks::Tracks;
use mocap_io::{amc, asf, bvh, clip, convert, Limits, Motion, Skeleton};

fn data() -> Option<PathBuf> {
    mocap_test_support::for_tests(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."))
}

fn amc_clips(d: &Path) -> Vec<(PathBuf, PathBuf)> {
    let mut v = Vec::new();
    let root = d.join("cmu/asf-amc");
    let mut subjects: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    subjects.sort();
    for s in subjects {
        let mut files: Vec<_> = std::fs::read_dir(&s)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        let asf = files
            .iter()
            .find(|p| p.extension().is_some_and(|e| e == "asf"))
            .unwrap()
            .clone();
        for f in files
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "amc"))
        {
            v.push((asf.clone(), f.clone()));
        }
    }
    v
}

fn bvh_files(d: &Path) -> Vec<PathBuf> {
    fn walk(p: &Path, out: &mut Vec<PathBuf>) {
        let mut es: Vec<_> = std::fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        es.sort();
        for e in es {
            if e.is_dir() {
                walk(&e, out);
            } else if e.extension().is_some_and(|x| x == "bvh") {
                out.push(e);
            }
        }
    }
    let mut v = Vec::new();
    walk(d, &mut v);
    v
}

fn load_amc(asf_p: &Path, amc_p: &Path) -> (Skeleton, Motion) {
    let s = asf::read(asf_p, &Limits::default()).unwrap();
    let m = amc::read(amc_p, &s, clip::default_amc_fps(amc_p), &Limits::default()).unwrap();
    (s, m)
}

/// values -> quaternion -> values, with the original as the branch hint.
fn assert_round_trip(name: &str, s: &Skeleton, m: &Motion) {
    let t = Tracks::from_motion(s, m).unwrap();
    let back = t.to_motion(s, m.angle, Some(m)).unwrap();
    let mut worst = 0.0f64;
    for (a, b) in m.values.iter().zip(&back.values) {
        let diff = m.angle.to_radians(a - b).to_degrees().abs();
        worst = worst.max(diff);
    }
    assert!(
        worst < 1e-9,
        "{name}: values round trip off by {worst:e} deg"
    );
}

#[test]
fn amc_values_quaternion_values_round_trip() {
    let Some(d) = data() else { return };
    for (a, c) in amc_clips(&d) {
        let (s, m) = load_amc(&a, &c);
        assert_round_trip(&c.display().to_string(), &s, &m);
    }
}

#[test]
fn bvh_values_quaternion_values_round_trip() {
    let Some(d) = data() else { return };
    let files = bvh_files(&d);
    assert!(
        files.len() >= 25,
        "expected the shared BVH files, found {}",
        files.len()
    );
    for f in files {
        let b = bvh::read(&f, &Limits::default()).unwrap();
        assert_round_trip(&f.display().to_string(), &b.skeleton, &b.motion);
    }
}

fn max_dist(a: &Pose, b: &Pose) -> f64 {
    a.points()
        .iter()
        .zip(b.points())
        .map(|(p, q)| (*p - q).length())
        .fold(0.0, f64::max)
}

/// Without a hint the angles may take another branch, but the pose is the same.
#[test]
fn continuity_hint_preserves_positions() {
    let Some(d) = data() else { return };
    for (a, c) in amc_clips(&d).into_iter().take(3) {
        let (s, m) = load_amc(&a, &c);
        let t = Tracks::from_motion(&s, &m).unwrap();
        let back = t.to_motion(&s, m.angle, None).unwrap();
        let p0 = fk::poses(&s, &m).unwrap();
        let p1 = fk::poses(&s, &back).unwrap();
        let worst = p0
            .iter()
            .zip(&p1)
            .map(|(x, y)| max_dist(x, y))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{}: {worst:e}", c.display());
    }
}

const MB_NAMES: [(&str, &str); 31] = [
    ("root", "Hips"),
    ("lhipjoint", "LHipJoint"),
    ("lfemur", "LeftUpLeg"),
    ("ltibia", "LeftLeg"),
    ("lfoot", "LeftFoot"),
    ("ltoes", "LeftToeBase"),
    ("rhipjoint", "RHipJoint"),
    ("rfemur", "RightUpLeg"),
    ("rtibia", "RightLeg"),
    ("rfoot", "RightFoot"),
    ("rtoes", "RightToeBase"),
    ("lowerback", "LowerBack"),
    ("upperback", "Spine"),
    ("thorax", "Spine1"),
    ("lowerneck", "Neck"),
    ("upperneck", "Neck1"),
    ("head", "Head"),
    ("lclavicle", "LeftShoulder"),
    ("lhumerus", "LeftArm"),
    ("lradius", "LeftForeArm"),
    ("lwrist", "LeftHand"),
    ("lhand", "LeftFingerBase"),
    ("lfingers", "LFingers|LeftHandIndex1"),
    ("lthumb", "LThumb"),
    ("rclavicle", "RightShoulder"),
    ("rhumerus", "RightArm"),
    ("rradius", "RightForeArm"),
    ("rwrist", "RightHand"),
    ("rhand", "RightFingerBase"),
    ("rfingers", "RFingers|RightHandIndex1"),
    ("rthumb", "RThumb"),
];

/// Independent cross-check of both parsers and FK: the cgspeed MotionBuilder
/// BVH of a clip (frame k+1) against the CMU AMC (frame k).
///
/// The BVH conversion gives zero offsets to the children of some branching
/// bones (thorax, wrists), dropping those bones' lengths, so world positions
/// are compared on the joints whose chain of offsets agrees in both files;
/// global rotations are compared on every joint.
#[test]
fn fk_agrees_between_amc_and_motionbuilder_bvh() {
    let Some(d) = data() else { return };
    for clip_id in ["01_01", "05_20"] {
        let subject = clip_id.split('_').next().unwrap();
        let dir = d.join("cmu/asf-amc").join(subject);
        let (s, m) = load_amc(
            &dir.join(format!("{subject}.asf")),
            &dir.join(format!("{clip_id}.amc")),
        );
        let b = bvh::read(
            d.join(format!("cmu/bvh/cgspeed-mb/{clip_id}.bvh")),
            &Limits::default(),
        )
        .unwrap();
        assert_eq!(
            b.motion.frame_count(),
            m.frame_count() + 1,
            "{clip_id}: T-pose frame"
        );
        let map: Vec<(usize, usize)> = MB_NAMES
            .iter()
            .map(|(a, bn)| {
                let ia = s.joint_index(a).unwrap();
                let ib = bn
                    .split('|')
                    .find_map(|n| b.skeleton.joint_index(n))
                    .unwrap();
                (ia, ib)
            })
            .collect();
        // A joint's position is comparable when its offset and all its
        // ancestors' offsets agree between the files (to the BVH's 5 decimals).
        let bvh_of = |ia: usize| map.iter().find(|(a, _)| *a == ia).map(|(_, b)| *b).unwrap();
        let comparable: Vec<(usize, usize)> = map
            .iter()
            .copied()
            .filter(|&(ia, _)| {
                let mut j = Some(ia);
                while let Some(x) = j {
                    let off_b = b.skeleton.joints[bvh_of(x)].offset;
                    if (s.joints[x].offset - off_b).length() > 1e-4 {
                        return false;
                    }
                    j = s.joints[x].parent;
                }
                true
            })
            .collect();
        assert!(
            comparable.len() >= 14,
            "{clip_id}: only {} comparable joints",
            comparable.len()
        );
        let pa = fk::poses(&s, &m).unwrap();
        let pb = fk::poses(&b.skeleton, &b.motion).unwrap();
        // Least-squares uniform scale of BVH positions onto AMC positions.
        let (mut num, mut den) = (0.0, 0.0);
        for (k, p) in pa.iter().enumerate() {
            let q = &pb[k + 1];
            for &(ia, ib) in &comparable {
                num += p.origins[ia].dot(q.origins[ib]);
                den += q.origins[ib].length_squared();
            }
        }
        let scale = num / den;
        let cm = s.units.cm_per_unit().unwrap();
        let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0usize);
        let mut worst_rot = 0.0f64;
        for (k, p) in pa.iter().enumerate() {
            let q = &pb[k + 1];
            for &(ia, ib) in &comparable {
                let r = (p.origins[ia] - q.origins[ib] * scale).length() * cm;
                worst = worst.max(r);
                sum += r;
                n += 1;
            }
            for &(ia, ib) in &map {
                worst_rot = worst_rot.max(mocap_io::rotation::angle_between(
                    p.rotations[ia],
                    q.rotations[ib],
                ));
            }
        }
        println!(
            "{clip_id}: {} frames, {} of {} joints position-comparable, scale {scale:.6}, \
             FK residual max {worst:.5} cm, mean {:.6} cm; global rotations max {:.5} deg apart",
            m.frame_count(),
            comparable.len(),
            map.len(),
            sum / n as f64,
            worst_rot.to_degrees()
        );
        assert!((scale - 1.0).abs() < 1e-3, "{clip_id}: scale {scale}");
        assert!(worst < 0.01, "{clip_id}: max FK residual {worst} cm");
        assert!(
            worst_rot.to_degrees() < 0.01,
            "{clip_id}: rotations differ by {worst_rot}"
        );
    }
}

fn poses_match(
    s0: &Skeleton,
    m0: &Motion,
    s1: &Skeleton,
    m1: &Motion,
    origin_map: &[(usize, usize)],
) -> f64 {
    let p0 = fk::poses(s0, m0).unwrap();
    let p1 = fk::poses(s1, m1).unwrap();
    assert_eq!(p0.len(), p1.len());
    let mut worst = 0.0f64;
    for (a, b) in p0.iter().zip(&p1) {
        for &(i, j) in origin_map {
            worst = worst.max((a.origins[i] - b.origins[j]).length());
        }
    }
    worst
}

fn by_name(s0: &Skeleton, s1: &Skeleton) -> Vec<(usize, usize)> {
    s0.joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            (
                i,
                if i == 0 {
                    0
                } else {
                    s1.joint_index(&j.name).unwrap()
                },
            )
        })
        .collect()
}

fn bone_scale(s: &Skeleton) -> f64 {
    s.joints
        .iter()
        .map(|j| j.offset.length())
        .fold(0.0, f64::max)
        .max(1e-9)
}

/// AMC -> BVH -> text -> parse keeps every joint position (within 1e-6 of the
/// bone scale), and so does BVH -> AMC -> text -> parse.
#[test]
fn conversions_preserve_positions() {
    let Some(d) = data() else { return };
    for (a, c) in amc_clips(&d) {
        let (s, m) = load_amc(&a, &c);
        let (bs, bm) = convert::acclaim_to_bvh(&s, &m).unwrap();
        let text = bvh::write(&bs, &bm).unwrap();
        let b = bvh::parse_str(&text, &Limits::default()).unwrap();
        let w = poses_match(&s, &m, &b.skeleton, &b.motion, &by_name(&s, &b.skeleton));
        assert!(w <= 1e-6 * bone_scale(&s), "{}: {w:e}", c.display());
    }
    for f in bvh_files(&d) {
        let b = bvh::read(&f, &Limits::default()).unwrap();
        if b.skeleton
            .joints
            .iter()
            .skip(1)
            .any(|j| j.has_translation())
        {
            assert!(convert::bvh_to_acclaim(&b.skeleton, &b.motion).is_err());
            continue;
        }
        let (s, m) = convert::bvh_to_acclaim(&b.skeleton, &b.motion).unwrap();
        let s2 = asf::parse_str(&asf::write(&s).unwrap(), &Limits::default()).unwrap();
        let m2 = amc::parse_str(
            &amc::write(&s2, &m).unwrap(),
            &s2,
            m.fps,
            &Limits::default(),
        )
        .unwrap();
        let w = poses_match(&b.skeleton, &b.motion, &s2, &m2, &by_name(&b.skeleton, &s2));
        assert!(
            w <= 1e-6 * bone_scale(&b.skeleton),
            "{}: {w:e}",
            f.display()
        );
    }
}

#[test]
fn fk_of_rest_pose_follows_offsets() {
    // A 3-joint chain with identity rotations: origins are the summed offsets.
    let mut s = Skeleton {
        name: None,
        convention: mocap_io::Convention::Bvh,
        units: Default::default(),
        joints: vec![
            mocap_io::Joint::new("a", None, DVec3::ZERO),
            mocap_io::Joint::new("b", Some(0), DVec3::new(0.0, 1.0, 0.0)),
            mocap_io::Joint::new("c", Some(1), DVec3::new(2.0, 0.0, 0.0)),
        ],
        asf: None,
    };
    s.joints[1].channels = vec![mocap_io::Channel::Rotation(mocap_io::Axis::Z)];
    s.joints[2].tip = Some(DVec3::new(1.0, 0.0, 0.0));
    let mut p = Pose::default();
    fk::pose_from_values(&s, &[90.0], mocap_io::AngleUnit::Degrees, &mut p).unwrap();
    assert!((p.origins[2] - DVec3::new(0.0, 3.0, 0.0)).length() < 1e-12);
    assert!((p.tips[2].unwrap() - DVec3::new(0.0, 4.0, 0.0)).length() < 1e-12);
}
