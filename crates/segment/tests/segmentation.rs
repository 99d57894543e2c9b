//! Segmentation: the batch result against an independent reference of the
//! documented rule, streaming equivalence and delay, invariants, edge cases.

use std::collections::BTreeSet;

use glam::{DQuat, DVec3};
use mocap_segment::{
    binomial_kernel, crossings, fixed, segment, Error, IncrementalSegmenter, Segment,
    SegmentConfig, MAX_SMOOTHING_RADIUS,
};
use proptest::prelude::*;

/// The documented rule written directly over whole arrays.
fn reference(track: &[DQuat], cfg: &SegmentConfig) -> Vec<Segment> {
    let n = track.len();
    if n == 0 {
        return Vec::new();
    }
    let cross: BTreeSet<usize> = crossings(track, cfg).unwrap().into_iter().collect();
    let mut segs = Vec::new();
    let mut start = 0;
    for f in 1..n {
        let len = f - start;
        if len >= cfg.s_max || (cross.contains(&f) && len >= cfg.s_min) {
            segs.push(Segment { start, end: f });
            start = f;
        }
    }
    segs.push(Segment { start, end: n });
    let k = segs.len();
    if k >= 2 && segs[k - 1].len() < cfg.s_min {
        let p = segs[k - 2];
        if n - p.start <= cfg.s_max {
            segs.truncate(k - 2);
            segs.push(Segment {
                start: p.start,
                end: n,
            });
        } else {
            segs[k - 2].end = n - cfg.s_min;
            segs[k - 1].start = n - cfg.s_min;
        }
    }
    segs
}

/// Runs the streaming segmenter, recording the push index of each segment
/// (`track.len()` for those returned by `finish`).
fn stream(track: &[DQuat], cfg: &SegmentConfig) -> Vec<(Segment, usize)> {
    let mut s = IncrementalSegmenter::new(*cfg).unwrap();
    let mut out = Vec::new();
    for (i, &q) in track.iter().enumerate() {
        if let Some(seg) = s.push(q).unwrap() {
            out.push((seg, i));
        }
        assert_eq!(s.frames(), i + 1);
    }
    out.extend(s.finish().into_iter().map(|seg| (seg, track.len())));
    out
}

fn check_partition(segs: &[Segment], n: usize, cfg: &SegmentConfig) {
    if n == 0 {
        assert!(segs.is_empty());
        return;
    }
    assert_eq!(segs.first().unwrap().start, 0);
    assert_eq!(segs.last().unwrap().end, n);
    assert!(segs.windows(2).all(|p| p[0].end == p[1].start));
    assert!(segs.iter().all(|s| !s.is_empty()));
    if n >= cfg.s_min {
        for s in segs {
            assert!(
                (cfg.s_min..=cfg.s_max).contains(&s.len()),
                "{s:?} outside [{}, {}]",
                cfg.s_min,
                cfg.s_max
            );
        }
    } else {
        assert_eq!(segs, [Segment { start: 0, end: n }]);
    }
}

fn unit(v: [f64; 4]) -> DQuat {
    let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3]);
    if q.length() < 0.1 {
        DQuat::IDENTITY
    } else {
        q.normalize()
    }
}

/// Random tracks: a rotation walk with per-frame steps of random size
/// (including exact repeats, for zero accelerations) and random sign flips.
fn track_strategy(max_len: usize) -> impl Strategy<Value = Vec<DQuat>> {
    (
        prop::array::uniform4(-1.0f64..1.0),
        prop::collection::vec(
            (
                prop::array::uniform3(-1.0f64..1.0),
                prop_oneof![Just(0.0), 0.0f64..0.02, 0.0f64..0.3],
                prop::bool::weighted(0.1),
            ),
            0..max_len,
        ),
    )
        .prop_map(|(q0, steps)| {
            let mut q = unit(q0);
            let mut out = Vec::with_capacity(steps.len());
            for (axis, angle, flip) in steps {
                let axis = DVec3::from(axis).try_normalize().unwrap_or(DVec3::X);
                q = (q * DQuat::from_axis_angle(axis, angle)).normalize();
                out.push(if flip { -q } else { q });
            }
            out
        })
}

fn config_strategy() -> impl Strategy<Value = SegmentConfig> {
    (
        1usize..=10,
        prop_oneof![Just(None), Just(Some(16)), Just(Some(32)), Just(Some(64))],
        0usize..40,
        0usize..=MAX_SMOOTHING_RADIUS,
        prop_oneof![Just(0.0), Just(1e-9), Just(1e-3)],
    )
        .prop_map(|(s_min, fixed_max, extra, smoothing, dead_band)| {
            let least = 2 * s_min - 1;
            let s_max = fixed_max.map_or(least + extra, |m| m.max(least));
            SegmentConfig {
                s_min,
                s_max,
                smoothing,
                dead_band,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn batch_matches_reference_and_stream(track in track_strategy(300), cfg in config_strategy()) {
        let batch = segment(&track, &cfg).unwrap();
        prop_assert_eq!(&batch, &reference(&track, &cfg));
        let streamed: Vec<Segment> = stream(&track, &cfg).into_iter().map(|(s, _)| s).collect();
        prop_assert_eq!(&batch, &streamed);
        check_partition(&batch, track.len(), &cfg);
    }

    #[test]
    fn default_config_partitions(track in track_strategy(400), s_max in prop::sample::select(vec![16usize, 32, 64])) {
        let cfg = SegmentConfig::with_s_max(s_max);
        check_partition(&segment(&track, &cfg).unwrap(), track.len(), &cfg);
    }

    #[test]
    fn delay_is_bounded(track in track_strategy(300), cfg in config_strategy()) {
        let la = cfg.lookahead();
        let n = track.len();
        let out = stream(&track, &cfg);
        let mut returned_to = 0;
        for &(seg, at) in &out {
            if at < n {
                // Returned by a push: exactly when frame `end + lookahead` arrives.
                prop_assert_eq!(at, seg.end + la, "{:?}", seg);
                // Every frame of it waited at most s_max + lookahead frames.
                prop_assert!(at - seg.start <= cfg.s_max + la);
            } else {
                // Returned by finish (counted as arrival index n).
                prop_assert!(n - seg.start <= cfg.s_max + la, "{:?} n={}", seg, n);
            }
            returned_to = seg.end;
        }
        prop_assert_eq!(returned_to, n);
        // Frames pending after each push never exceed s_max + lookahead.
        let mut next = 0;
        for i in 0..n {
            while next < out.len() && out[next].1 <= i {
                next += 1;
            }
            let done = if next == 0 { 0 } else { out[next - 1].0.end };
            prop_assert!(i + 1 - done <= cfg.s_max + la);
        }
    }

    #[test]
    fn crossings_alternate_and_lie_inside(track in track_strategy(200), cfg in config_strategy()) {
        let c = crossings(&track, &cfg).unwrap();
        prop_assert!(c.windows(2).all(|p| p[0] < p[1]));
        prop_assert!(c.iter().all(|&f| f >= 1 && f + 1 < track.len()));
    }
}

#[test]
fn short_tracks() {
    let cfg = SegmentConfig::default();
    assert_eq!(segment(&[], &cfg).unwrap(), []);
    assert_eq!(
        segment(&[DQuat::IDENTITY], &cfg).unwrap(),
        [Segment { start: 0, end: 1 }]
    );
    let two = [DQuat::IDENTITY, DQuat::from_rotation_x(0.1)];
    assert_eq!(segment(&two, &cfg).unwrap(), [Segment { start: 0, end: 2 }]);
    let every = SegmentConfig {
        s_min: 1,
        s_max: 1,
        ..SegmentConfig::default()
    };
    assert_eq!(
        segment(&two, &every).unwrap(),
        [Segment { start: 0, end: 1 }, Segment { start: 1, end: 2 }]
    );
    let s = IncrementalSegmenter::new(cfg).unwrap();
    assert!(s.finish().is_empty());
}

#[test]
fn still_track_is_cut_at_s_max_and_tail_merged() {
    // No motion: no crossings, only forced cuts; the 100 - 96 = 4 frame tail
    // is shorter than s_min = 8 and 32 + 4 > 32, so the boundary moves.
    let track = vec![DQuat::from_rotation_z(0.3); 100];
    let segs = segment(&track, &SegmentConfig::default()).unwrap();
    let lens: Vec<usize> = segs.iter().map(Segment::len).collect();
    assert_eq!(lens, [32, 32, 28, 8]);
    // 16-frame limit and a 4-frame tail: 16 + 4 > 16, boundary moves too.
    let segs = segment(&track, &SegmentConfig::with_s_max(16)).unwrap();
    let lens: Vec<usize> = segs.iter().map(Segment::len).collect();
    assert_eq!(lens, [16, 16, 16, 16, 16, 12, 8]);
}

#[test]
fn short_tail_merges_when_it_fits() {
    // The speed between frames j and j+1 is proportional to
    // |cos(pi (j + 1) / 20)|: extrema at j + 1 = 10, 20, .., so crossings at
    // frames 10, 20, 30, 40. Segments of 10 and a 3-frame tail, merged into
    // 13 <= 32.
    let track: Vec<DQuat> = (0..43)
        .map(|f| {
            let t = (f as f64 + 0.5) * std::f64::consts::PI / 20.0;
            DQuat::from_rotation_x(0.5 * t.sin())
        })
        .collect();
    let segs = segment(&track, &SegmentConfig::default()).unwrap();
    let lens: Vec<usize> = segs.iter().map(Segment::len).collect();
    assert_eq!(lens.iter().sum::<usize>(), 43);
    assert_eq!(*lens.last().unwrap(), 13, "{lens:?}");
    assert!(lens[..lens.len() - 1].iter().all(|&l| l == 10), "{lens:?}");
}

#[test]
fn cuts_land_on_speed_extrema() {
    // angle(f) = A sin(2 pi f / 64): the speed between frames j and j+1 is
    // proportional to |cos(2 pi (j + 1/2) / 64)|, extremal (a peak or zero)
    // between two equal samples j = 16m - 1 and j = 16m, so the crossing
    // lands on frame 16m or 16m + 1, whichever way rounding tips the tie.
    let track: Vec<DQuat> = (0..320)
        .map(|f| {
            let a = 1.2 * (f as f64 * std::f64::consts::TAU / 64.0).sin();
            DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 2.0) / 3.0, a)
        })
        .collect();
    for smoothing in 0..=4 {
        let cfg = SegmentConfig {
            smoothing,
            ..SegmentConfig::default()
        };
        let segs = segment(&track, &cfg).unwrap();
        for s in &segs[1..] {
            let off = (s.start as i64 + 8).rem_euclid(16) - 8;
            assert!(off.abs() <= 1, "radius {smoothing}: cut at {}", s.start);
        }
        assert_eq!(segs.len(), 20, "radius {smoothing}");
    }
}

#[test]
fn dead_band_ignores_rounding_noise() {
    // A still joint whose quaternion alternates between two roundings.
    let a = DQuat::from_rotation_y(0.7);
    let b = DQuat::from_xyzw(a.x, a.y * (1.0 + 1e-12), a.z, a.w).normalize();
    let track: Vec<DQuat> = (0..200).map(|f| if f % 3 == 0 { a } else { b }).collect();
    assert!(crossings(&track, &SegmentConfig::default())
        .unwrap()
        .is_empty());
    let no_band = SegmentConfig {
        dead_band: 0.0,
        smoothing: 0,
        ..SegmentConfig::default()
    };
    // Without a dead band the noise itself makes crossings (so the test
    // above is meaningful).
    assert!(!crossings(&track, &no_band).unwrap().is_empty());
}

#[test]
fn invalid_frames_are_errors() {
    let cfg = SegmentConfig::default();
    let mut track = vec![DQuat::IDENTITY; 20];
    track[7] = DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0);
    assert_eq!(segment(&track, &cfg), Err(Error::NonFinite { index: 7 }));
    track[7] = DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0);
    assert_eq!(
        segment(&track, &cfg),
        Err(Error::NotUnit {
            index: 7,
            norm: 2.0
        })
    );
    track[7] = DQuat::from_xyzw(0.0, f64::INFINITY, 0.0, 0.0);
    assert!(matches!(
        crossings(&track, &cfg),
        Err(Error::NonFinite { index: 7 })
    ));
    assert!(matches!(
        segment(&[DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0)], &cfg),
        Err(Error::NotUnit { index: 0, .. })
    ));
}

#[test]
fn rejected_push_leaves_state_unchanged() {
    let cfg = SegmentConfig::with_s_max(16);
    let track: Vec<DQuat> = (0..150)
        .map(|f| DQuat::from_rotation_x((f as f64 * 0.13).sin()))
        .collect();
    let mut s = IncrementalSegmenter::new(cfg).unwrap();
    let mut got = Vec::new();
    for (i, &q) in track.iter().enumerate() {
        if i % 10 == 5 {
            let bad = DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0);
            assert_eq!(s.push(bad), Err(Error::NonFinite { index: i }));
        }
        got.extend(s.push(q).unwrap());
    }
    got.extend(s.finish());
    assert_eq!(got, segment(&track, &cfg).unwrap());
}

#[test]
fn config_validation() {
    let ok = SegmentConfig::default();
    assert_eq!(ok.validate(), Ok(()));
    assert_eq!(ok.lookahead(), 7);
    for s_max in [16, 32, 64] {
        assert!(SegmentConfig::with_s_max(s_max).validate().is_ok());
    }
    let bad = [
        SegmentConfig { s_min: 0, ..ok },
        SegmentConfig { s_max: 14, ..ok },
        SegmentConfig {
            s_min: usize::MAX,
            s_max: usize::MAX,
            ..ok
        },
        SegmentConfig {
            smoothing: MAX_SMOOTHING_RADIUS + 1,
            ..ok
        },
        SegmentConfig {
            dead_band: f64::NAN,
            ..ok
        },
        SegmentConfig {
            dead_band: -1.0,
            ..ok
        },
    ];
    for cfg in bad {
        assert!(
            matches!(cfg.validate(), Err(Error::InvalidConfig(_))),
            "{cfg:?}"
        );
        assert!(IncrementalSegmenter::new(cfg).is_err());
        assert!(segment(&[DQuat::IDENTITY; 3], &cfg).is_err());
        assert!(crossings(&[DQuat::IDENTITY; 3], &cfg).is_err());
    }
    let la = |s_min, smoothing| {
        SegmentConfig {
            s_min,
            smoothing,
            ..ok
        }
        .lookahead()
    };
    assert_eq!(la(4, 2), 3);
    assert_eq!(la(1, 0), 1);
    assert_eq!(la(8, 8), 9);
}

#[test]
fn binomial_kernels() {
    assert_eq!(binomial_kernel(0).unwrap(), [1.0]);
    assert_eq!(binomial_kernel(1).unwrap(), [0.25, 0.5, 0.25]);
    assert_eq!(
        binomial_kernel(2).unwrap(),
        [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0]
    );
    for r in 0..=MAX_SMOOTHING_RADIUS {
        let k = binomial_kernel(r).unwrap();
        assert_eq!(k.len(), 2 * r + 1);
        assert_eq!(k.iter().sum::<f64>(), 1.0);
        assert!(k.iter().zip(k.iter().rev()).all(|(a, b)| a == b));
    }
    assert!(binomial_kernel(MAX_SMOOTHING_RADIUS + 1).is_none());
}

#[test]
fn fixed_runs() {
    let runs: Vec<Segment> = fixed(70, 32).unwrap().collect();
    assert_eq!(
        runs,
        [
            Segment { start: 0, end: 32 },
            Segment { start: 32, end: 64 },
            Segment { start: 64, end: 70 }
        ]
    );
    assert_eq!(fixed(64, 32).unwrap().len(), 2);
    assert_eq!(fixed(0, 32).unwrap().count(), 0);
    assert_eq!(fixed(usize::MAX, usize::MAX).unwrap().count(), 1);
    assert_eq!(fixed(5, 1).unwrap().len(), 5);
    assert!(matches!(fixed(10, 0), Err(Error::InvalidArgument(_))));
    let big = fixed(usize::MAX, 1 << 60).unwrap();
    assert_eq!(big.len(), 16);
    assert_eq!(big.last().map(|s| s.end), Some(usize::MAX));
}

#[test]
fn segment_helpers() {
    let s = Segment { start: 3, end: 7 };
    assert_eq!(s.len(), 4);
    assert_eq!(s.range(), 3..7);
    assert!(s.contains(3) && s.contains(6) && !s.contains(7) && !s.contains(2));
    assert!(!s.is_empty());
    assert!(Segment { start: 5, end: 5 }.is_empty());
    assert_eq!(Segment { start: 9, end: 5 }.len(), 0);
}
