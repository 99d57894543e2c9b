//! Training: determinism, K search, degenerate joints, parameter validation.

mod common;

use common::Rng;
use glam::DQuat;
use mocap_primitives::{segment_distance, train, Error, JointSpec, TrainConfig, TrainingSet};

const N: usize = 16;

/// `clusters` well-separated centres (pairwise distance > 0.3), `per` members each within
/// `eps` rad of their centre (distance <= eps / 2). Returns the one-joint set and each
/// segment's true cluster.
fn clustered(seed: u64, clusters: usize, per: usize, eps: f64) -> (TrainingSet, Vec<usize>) {
    let mut rng = Rng(seed);
    let mut centres: Vec<Vec<DQuat>> = Vec::new();
    while centres.len() < clusters {
        let c = rng.smooth_segment(N);
        if centres
            .iter()
            .all(|o| segment_distance(o, &c).unwrap() > 0.3)
        {
            centres.push(c);
        }
    }
    let mut set = TrainingSet::new(vec![JointSpec::new("j", 3)], N).unwrap();
    let mut truth = Vec::new();
    for i in 0..clusters * per {
        let c = i % clusters;
        set.add_segment(0, &rng.perturb(&centres[c], eps)).unwrap();
        truth.push(c);
    }
    (set, truth)
}

/// A multi-joint set with unstructured data (joint 2 has no DOFs).
fn random_set(seed: u64, joints: usize, segments: usize) -> TrainingSet {
    let mut rng = Rng(seed);
    let specs = (0..joints)
        .map(|j| JointSpec::new(format!("joint{j}"), if j == 2 { 0 } else { 3 }))
        .collect();
    let mut set = TrainingSet::new(specs, N).unwrap();
    set.add_clip("clip_a").unwrap();
    set.add_clip("clip_b").unwrap();
    for j in 0..joints {
        for _ in 0..segments + j {
            let s = rng.smooth_segment(N);
            set.add_segment(j, &s).unwrap();
        }
    }
    set
}

fn one_joint(segs: &[Vec<DQuat>]) -> TrainingSet {
    let mut set = TrainingSet::new(vec![JointSpec::new("j", 3)], N).unwrap();
    for s in segs {
        set.add_segment(0, s).unwrap();
    }
    set
}

#[test]
fn same_seed_gives_identical_bytes() {
    let set = random_set(1, 5, 60);
    let cfg = TrainConfig {
        seed: 42,
        threads: 1,
        ..TrainConfig::default()
    };
    let a = train(&set, &cfg).unwrap().to_bytes();
    let b = train(&set, &cfg).unwrap().to_bytes();
    assert_eq!(a, b);
    let other = train(&set, &TrainConfig { seed: 43, ..cfg })
        .unwrap()
        .to_bytes();
    assert_ne!(a, other, "the seed must matter on unstructured data");
}

#[test]
fn thread_count_does_not_change_bytes() {
    let set = random_set(2, 7, 50);
    let base = TrainConfig {
        seed: 9,
        ..TrainConfig::default()
    };
    let one = train(
        &set,
        &TrainConfig {
            threads: 1,
            ..base.clone()
        },
    )
    .unwrap()
    .to_bytes();
    for threads in [0, 2, 3, 8, 64] {
        let t = train(
            &set,
            &TrainConfig {
                threads,
                ..base.clone()
            },
        )
        .unwrap()
        .to_bytes();
        assert_eq!(one, t, "threads = {threads}");
    }
}

#[test]
fn trained_database_is_consistent() {
    let set = random_set(3, 4, 80);
    let db = train(&set, &TrainConfig::default()).unwrap();
    assert_eq!(db.params().clip_names, vec!["clip_a", "clip_b"]);
    assert_eq!(db.frames_per_primitive(), N);
    assert!(db.is_compatible(set.joints()));
    for (j, jp) in db.joints().iter().enumerate() {
        let m = set.segment_count(j);
        if jp.spec().dof == 0 {
            assert_eq!(jp.primitive_count(), 0);
            assert_eq!(jp.training_error(), None);
            continue;
        }
        let k = jp.primitive_count();
        assert!((5..=25).contains(&k), "joint {j}: K = {k}");
        // Usage counts are the nearest-primitive assignment of the training segments.
        let mut counts = vec![0u32; k];
        let mut sum = 0.0;
        for i in 0..m {
            let (id, d) = db.best_match(j, set.segment(j, i).unwrap()).unwrap();
            counts[id] += 1;
            sum += d;
        }
        assert_eq!(jp.usage(), counts.as_slice());
        assert!(counts.iter().all(|&c| c > 0));
        let err = jp.training_error().unwrap();
        assert!(
            (err - sum / m as f64).abs() < 1e-12,
            "{err} vs {}",
            sum / m as f64
        );
        // Unstructured data with this threshold runs to k_max unless it got below it.
        assert!(k == 25 || err < 0.01);
        // Stored primitives are unit, f32-exact and sign-continuous.
        for prim in jp.primitives() {
            assert!(prim[0].w >= 0.0);
            for w in prim.windows(2) {
                assert!(w[0].dot(w[1]) >= 0.0);
            }
            for q in prim {
                assert!((q.length() - 1.0).abs() < 1e-6);
                assert_eq!(f64::from(q.x as f32), q.x);
            }
        }
    }
}

#[test]
fn k_search_stops_at_first_k_below_threshold() {
    // 7 clusters, k_min 5: K = 5 and 6 must merge clusters (error far above 0.01), K = 7
    // separates them (error <= 0.002), so the search stops at exactly 7.
    for (seed, clusters) in [(10u64, 7usize), (11, 9), (12, 5)] {
        let (set, truth) = clustered(seed, clusters, 12, 0.004);
        let db = train(&set, &TrainConfig::default()).unwrap();
        let j = db.joint(0).unwrap();
        assert_eq!(j.primitive_count(), clusters, "seed {seed}");
        assert!(j.training_error().unwrap() <= 0.002);
        assert_eq!(j.usage(), vec![12u32; clusters].as_slice());
        // Same partition as the ground truth.
        let mut map = vec![None; clusters];
        for (i, &c) in truth.iter().enumerate() {
            let (id, d) = db.best_match(0, set.segment(0, i).unwrap()).unwrap();
            // Member to centre <= 0.002, centre to centroid <= 0.002.
            assert!(d <= 0.004, "{d}");
            match map[c] {
                None => map[c] = Some(id),
                Some(prev) => assert_eq!(prev, id, "cluster {c} split"),
            }
        }
        let mut ids: Vec<usize> = map.into_iter().map(Option::unwrap).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), clusters, "clusters merged");
    }
}

#[test]
fn k_search_respects_threshold_and_k_max() {
    let (set, _) = clustered(20, 9, 8, 0.004);
    // A threshold every K meets: stop at k_min.
    let loose = TrainConfig {
        err_threshold: 10.0,
        ..TrainConfig::default()
    };
    assert_eq!(
        train(&set, &loose)
            .unwrap()
            .joint(0)
            .unwrap()
            .primitive_count(),
        5
    );
    // k_max below the true cluster count caps K.
    let capped = TrainConfig {
        k_max: 6,
        ..TrainConfig::default()
    };
    let db = train(&set, &capped).unwrap();
    assert_eq!(db.joint(0).unwrap().primitive_count(), 6);
    assert!(db.joint(0).unwrap().training_error().unwrap() > 0.01);
    // Threshold 0 is never met by noisy data: K runs up to k_max.
    let strict = TrainConfig {
        err_threshold: 0.0,
        k_max: 12,
        ..TrainConfig::default()
    };
    assert_eq!(
        train(&set, &strict)
            .unwrap()
            .joint(0)
            .unwrap()
            .primitive_count(),
        12
    );
}

#[test]
fn fewer_distinct_segments_than_k() {
    let mut rng = Rng(30);
    let distinct: Vec<Vec<DQuat>> = (0..3).map(|_| rng.smooth_segment(N)).collect();
    // Each appears twice, once with every sign flipped (the same rotations).
    let mut segs = distinct.clone();
    segs.extend(
        distinct
            .iter()
            .map(|s| s.iter().map(|&q| -q).collect::<Vec<_>>()),
    );
    let db = train(&one_joint(&segs), &TrainConfig::default()).unwrap();
    let j = db.joint(0).unwrap();
    assert_eq!(j.primitive_count(), 3);
    assert_eq!(j.usage(), &[2, 2, 2]);
    assert!(j.training_error().unwrap() < 1e-6);

    let single = train(&one_joint(&distinct[..1]), &TrainConfig::default()).unwrap();
    assert_eq!(single.joint(0).unwrap().primitive_count(), 1);
}

#[test]
fn joints_without_primitives() {
    let mut rng = Rng(40);
    let specs = vec![
        JointSpec::new("none", 3),
        JointSpec::new("few", 3),
        JointSpec::new("fixed", 0),
        JointSpec::new("ok", 1),
    ];
    let mut set = TrainingSet::new(specs, N).unwrap();
    for _ in 0..4 {
        set.add_segment(1, &rng.smooth_segment(N)).unwrap();
    }
    for _ in 0..20 {
        set.add_segment(2, &rng.smooth_segment(N)).unwrap();
        set.add_segment(3, &rng.smooth_segment(N)).unwrap();
    }
    let cfg = TrainConfig {
        min_segments: 5,
        ..TrainConfig::default()
    };
    let db = train(&set, &cfg).unwrap();
    let counts: Vec<usize> = db.joints().iter().map(|j| j.primitive_count()).collect();
    assert_eq!(&counts[..3], &[0, 0, 0]);
    assert!(counts[3] >= 5);
    let probe = rng.smooth_segment(N);
    for j in 0..3 {
        assert_eq!(
            db.best_match(j, &probe),
            Err(Error::NoPrimitives { joint: j })
        );
    }
    assert!(db.best_match(3, &probe).is_ok());
}

#[test]
fn invalid_inputs_are_rejected() {
    assert!(matches!(
        TrainingSet::new(vec![JointSpec::new("a", 3)], 0),
        Err(Error::InvalidArgument(_))
    ));
    assert!(matches!(
        TrainingSet::new(vec![JointSpec::new("a", 4)], N),
        Err(Error::InvalidArgument(_))
    ));
    assert!(matches!(
        TrainingSet::new(vec![JointSpec::new("a", 3), JointSpec::new("a", 1)], N),
        Err(Error::InvalidArgument(_))
    ));
    let mut set = TrainingSet::new(vec![JointSpec::new("a", 3)], N).unwrap();
    let good = vec![DQuat::IDENTITY; N];
    assert_eq!(
        set.add_segment(1, &good),
        Err(Error::UnknownJoint {
            joint: 1,
            joints: 1
        })
    );
    assert_eq!(
        set.add_segment(0, &good[1..]),
        Err(Error::SegmentLength {
            expected: N,
            found: N - 1
        })
    );
    let mut bad = good.clone();
    bad[3] = DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0);
    assert_eq!(set.add_segment(0, &bad), Err(Error::NonFinite { frame: 3 }));
    bad[3] = DQuat::from_xyzw(0.0, 0.0, 0.0, 1.1);
    assert!(matches!(
        set.add_segment(0, &bad),
        Err(Error::NotUnit { frame: 3, .. })
    ));
    assert_eq!(set.segment_count(0), 0);

    for cfg in [
        TrainConfig {
            k_min: 0,
            ..TrainConfig::default()
        },
        TrainConfig {
            k_min: 30,
            ..TrainConfig::default()
        },
        TrainConfig {
            err_threshold: f64::NAN,
            ..TrainConfig::default()
        },
        TrainConfig {
            err_threshold: -1.0,
            ..TrainConfig::default()
        },
        TrainConfig {
            max_iterations: 0,
            ..TrainConfig::default()
        },
        TrainConfig {
            min_segments: 0,
            ..TrainConfig::default()
        },
    ] {
        assert!(
            matches!(train(&set, &cfg), Err(Error::InvalidArgument(_))),
            "{cfg:?}"
        );
    }
}
