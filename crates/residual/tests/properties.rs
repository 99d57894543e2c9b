//! Property tests (bounded case counts).

use mocap_residual::{
    decode_residual, dequantize, dequantize_paper, effective_levels, encode_residual, forward,
    forward_frame_major, frame_max_abs_error, inverse, inverse_frame_major, max_abs_per_frame,
    max_levels, quantize, quantize_paper, search_step, search_step_joint, subbands, ResidualConfig,
    StepGrid, Wavelet, Workspace, DEFAULT_ZERO_RATIOS,
};
use proptest::prelude::*;

fn wavelet() -> impl Strategy<Value = Wavelet> {
    prop_oneof![Just(Wavelet::Cdf97), Just(Wavelet::Cdf53)]
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn perfect_reconstruction(
        x in prop::collection::vec(-100.0f64..100.0, 1..=300),
        levels in 0usize..=8,
        w in wavelet(),
    ) {
        let mut y = x.clone();
        let applied = forward(&mut y, w, levels).unwrap();
        prop_assert_eq!(applied, levels.min(max_levels(x.len())));
        inverse(&mut y, w, levels).unwrap();
        let err = max_abs_diff(&x, &y);
        prop_assert!(err <= 1e-12, "err {}", err);
    }

    #[test]
    fn transform_is_linear_and_bands_cover(
        x in prop::collection::vec(-10.0f64..10.0, 1..=64),
        a in -3.0f64..3.0,
        levels in 0usize..=5,
        w in wavelet(),
    ) {
        let mut y = x.clone();
        let mut z: Vec<f64> = x.iter().map(|v| v * a).collect();
        forward(&mut y, w, levels).unwrap();
        forward(&mut z, w, levels).unwrap();
        for (p, q) in y.iter().zip(&z) {
            prop_assert!((p * a - q).abs() <= 1e-12 * (1.0 + p.abs()));
        }
        let bands = subbands(x.len(), levels);
        prop_assert_eq!(bands.last().map(|b| b.range.end), Some(x.len()));
        prop_assert_eq!(bands.len(), effective_levels(x.len(), levels) + 1);
    }

    #[test]
    fn frame_major_roundtrip(
        frames in 1usize..=40,
        channels in 3usize..=4,
        seed in any::<u32>(),
        levels in 0usize..=5,
        w in wavelet(),
    ) {
        let x: Vec<f64> = (0..frames * channels)
            .map(|i| ((i as f64 + f64::from(seed % 1000)) * 0.77).sin())
            .collect();
        let mut ws = Workspace::new();
        let mut y = x.clone();
        forward_frame_major(&mut y, channels, w, levels, &mut ws).unwrap();
        inverse_frame_major(&mut y, channels, w, levels, &mut ws).unwrap();
        prop_assert!(max_abs_diff(&x, &y) <= 1e-12);
    }

    #[test]
    fn uniform_quantizer_error_bound(
        c in prop::collection::vec(-50.0f64..50.0, 0..=100),
        step in 1e-4f64..10.0,
        ratio in 0.0f64..3.0,
    ) {
        let t = ratio * step;
        let q = quantize(&c, step, t).unwrap();
        let r = dequantize(&q, step).unwrap();
        for ((&ci, &qi), &ri) in c.iter().zip(&q).zip(&r) {
            if ci.abs() < t {
                prop_assert_eq!(qi, 0);
            } else {
                prop_assert!((ci - ri).abs() <= step * 0.5 * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn paper_quantizer_properties(c in prop::collection::vec(-5.0f64..5.0, 1..=100)) {
        let mut q = vec![0; c.len()];
        let max_abs = quantize_paper(&c, &mut q).unwrap();
        prop_assert_eq!(max_abs, c.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        prop_assert!(q.iter().all(|v| v.abs() <= 511));
        prop_assert!(q.iter().filter(|&&v| v == 0).count() >= c.len() / 2);
        let mut r = vec![0.0; c.len()];
        dequantize_paper(&q, max_abs, &mut r).unwrap();
        let step = max_abs / 511.0;
        // Every kept coefficient is within half a step; every zeroed one is no larger than
        // any kept one (ranking by magnitude).
        let mut min_kept = f64::INFINITY;
        let mut max_zeroed = 0.0f64;
        for ((&ci, &qi), &ri) in c.iter().zip(&q).zip(&r) {
            if qi != 0 {
                prop_assert!((ci - ri).abs() <= step * 0.5 * (1.0 + 1e-12));
                min_kept = min_kept.min(ci.abs());
            } else if (ci / step).round() != 0.0 {
                max_zeroed = max_zeroed.max(ci.abs());
            }
        }
        prop_assert!(max_zeroed <= min_kept);
    }

    #[test]
    fn search_finds_largest_step_below_limit(
        len in 1u32..=200,
        min_step in 1e-4f64..1.0,
        limit_exp in -2.0f64..60.0,
        ratio in 0.0f64..2.0,
    ) {
        let grid = StepGrid::new(min_step, len).unwrap();
        let limit = min_step * 2f64.powf(limit_exp / 4.0);
        let mut log = Vec::new();
        let r = search_step(&[1.0, -2.0], &grid, ratio, |_, s| {
            log.push(s);
            s <= limit
        })
        .unwrap();
        let oracle = (0..len).rev().find(|&k| grid.step(k).unwrap() <= limit);
        prop_assert_eq!(r.as_ref().map(|c| c.index), oracle);
        let max_calls = 2 + (32 - (len - 1).leading_zeros());
        prop_assert!(log.len() as u32 <= max_calls);
        if let Some(c) = r {
            prop_assert_eq!(log.last().copied(), Some(c.step));
            prop_assert_eq!(c.calls as usize, log.len());
        }
    }

    #[test]
    fn joint_search_matches_brute_force(
        c in prop::collection::vec(-4.0f64..4.0, 1..=16),
        need in 1usize..=8,
        cap in 0.01f64..8.0,
    ) {
        // Criterion monotone in the step for every ratio: enough non-zeros and a step cap.
        let ok = |q: &[i32], s: f64| q.iter().filter(|&&v| v != 0).count() >= need && s <= cap;
        let grid = StepGrid::new(1.0 / 128.0, 48).unwrap();
        let mut last = None;
        let got = search_step_joint(&c, &grid, &DEFAULT_ZERO_RATIOS, |q, s| {
            last = Some((q.to_vec(), s));
            ok(q, s)
        })
        .unwrap();
        let mut best: Option<(u32, f64)> = None;
        for &r in &DEFAULT_ZERO_RATIOS {
            for k in 0..grid.len() {
                let s = grid.step(k).unwrap();
                let q = quantize(&c, s, r * s).unwrap();
                if ok(&q, s) && best.map_or(true, |(bk, br)| k > bk || (k == bk && r > br)) {
                    best = Some((k, r));
                }
            }
        }
        prop_assert_eq!(got.as_ref().map(|g| (g.index, g.zero_ratio)), best);
        if let Some(g) = got {
            prop_assert_eq!(last, Some((g.quantized.clone(), g.step)));
        }
    }

    #[test]
    fn encoded_residual_meets_bound(
        frames in 1usize..=40,
        channels in 3usize..=4,
        amp in 1e-3f64..1.0,
        tol in 1e-4f64..1e-1,
        seed in 0u32..1000,
        w in wavelet(),
    ) {
        let x: Vec<f64> = (0..frames * channels)
            .map(|i| amp * ((i as f64 * 0.37 + f64::from(seed)).sin() + 0.2 * (i as f64).cos()))
            .collect();
        let grid = StepGrid::new(1e-6, 100).unwrap();
        let cfg = ResidualConfig::new(w, 4, grid);
        let enc = encode_residual(&x, channels, &cfg, max_abs_per_frame(tol)).unwrap();
        // The smallest step, 1e-6, is always fine enough for these tolerances.
        prop_assert!(enc.is_some());
        let enc = enc.unwrap();
        let dec = decode_residual(&enc.quantized, channels, w, enc.levels, enc.step).unwrap();
        for (o, d) in x.chunks(channels).zip(dec.chunks(channels)) {
            prop_assert!(frame_max_abs_error(o, d) <= tol);
        }
        let again = encode_residual(&x, channels, &cfg, max_abs_per_frame(tol)).unwrap();
        prop_assert_eq!(Some(enc), again);
    }
}
