//! `best_match` against brute force, and its argument checks.

mod common;

use common::Rng;
use glam::DQuat;
use mocap_primitives::{segment_distance, Database, Error, JointParts, JointSpec, TrainParams};
use proptest::prelude::*;

fn params(frames: usize) -> TrainParams {
    TrainParams {
        frames,
        k_min: 5,
        k_max: 25,
        err_threshold: 0.01,
        seed: 0,
        max_iterations: 50,
        min_segments: 1,
        clip_names: vec![],
    }
}

/// A database with random primitives (joint 1 has none).
fn random_db(rng: &mut Rng, frames: usize, k: usize) -> Database {
    let prims: Vec<Vec<DQuat>> = (0..k)
        .map(|p| {
            if p % 3 == 0 {
                rng.smooth_segment(frames)
            } else {
                (0..frames).map(|_| rng.quat()).collect()
            }
        })
        .collect();
    let joints = vec![
        JointParts {
            spec: JointSpec::new("a", 3),
            usage: vec![1; k],
            primitives: prims,
            training_error: Some(0.0),
        },
        JointParts {
            spec: JointSpec::new("b", 2),
            primitives: vec![],
            usage: vec![],
            training_error: None,
        },
    ];
    Database::from_parts(params(frames), joints).unwrap()
}

fn brute_force(db: &Database, joint: usize, seg: &[DQuat]) -> (usize, f64) {
    let j = db.joint(joint).unwrap();
    let mut best = (usize::MAX, f64::INFINITY);
    for (id, prim) in j.primitives().enumerate() {
        let d = segment_distance(seg, prim).unwrap();
        if d < best.1 {
            best = (id, d);
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn best_match_equals_brute_force(seed in any::<u64>(), k in 1usize..40, frames in 1usize..24) {
        let mut rng = Rng(seed);
        let db = random_db(&mut rng, frames, k);
        for t in 0..8 {
            let pick = rng.below(k);
            let seg: Vec<DQuat> = match t % 3 {
                // Near a stored primitive, so the early exit is exercised against a tight best.
                0 => rng.perturb(db.primitive(0, pick).unwrap(), 0.05),
                1 => rng.smooth_segment(frames),
                // Exactly a stored primitive, sign-flipped.
                _ => db.primitive(0, pick).unwrap().iter().map(|&q| -q).collect(),
            };
            let got = db.best_match(0, &seg).unwrap();
            prop_assert_eq!(got, brute_force(&db, 0, &seg));
            if t % 3 == 2 {
                prop_assert_eq!(got.1, 0.0);
            }
        }
    }
}

#[test]
fn ties_go_to_the_lowest_id() {
    let seg = vec![DQuat::IDENTITY; 4];
    let other = vec![DQuat::from_rotation_x(0.5); 4];
    let joints = vec![JointParts {
        spec: JointSpec::new("a", 3),
        primitives: vec![
            other.clone(),
            seg.clone(),
            seg.iter().map(|&q| -q).collect(),
            other,
        ],
        usage: vec![1; 4],
        training_error: Some(0.0),
    }];
    let db = Database::from_parts(params(4), joints).unwrap();
    assert_eq!(db.best_match(0, &seg), Ok((1, 0.0)));
}

#[test]
fn best_match_argument_errors() {
    let mut rng = Rng(5);
    let db = random_db(&mut rng, 16, 6);
    let seg = rng.smooth_segment(16);
    assert_eq!(
        db.best_match(2, &seg),
        Err(Error::UnknownJoint {
            joint: 2,
            joints: 2
        })
    );
    assert_eq!(
        db.best_match(0, &seg[..15]),
        Err(Error::SegmentLength {
            expected: 16,
            found: 15
        })
    );
    assert_eq!(
        db.best_match(1, &seg),
        Err(Error::NoPrimitives { joint: 1 })
    );
    let mut bad = seg.clone();
    bad[7].y = f64::INFINITY;
    assert_eq!(db.best_match(0, &bad), Err(Error::NonFinite { frame: 7 }));
    // Non-unit but finite input is accepted (the metric is defined on R^4).
    let scaled: Vec<DQuat> = seg.iter().map(|&q| q * 2.0).collect();
    assert!(db.best_match(0, &scaled).is_ok());
}
