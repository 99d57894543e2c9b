//! Property tests (bounded case counts).

use mocap_residual::{
    dequantize_weighted, effective_levels, forward, forward_frame_major, inverse,
    inverse_frame_major, max_levels, quantize_paper, quantize_weighted, search_step, subbands,
    ResidualCoder, StepGrid, Wavelet, Workspace, ZERO_RATIOS,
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
    fn weighted_quantizer_error_bound(
        c in prop::collection::vec(-50.0f64..50.0, 0..=100),
        step in 1e-4f64..10.0,
        ratio in 0.0f64..3.0,
    ) {
        let w: Vec<f64> = (0..c.len()).map(|i| [1.0, 3.0, 2.0, 1.5][i % 4]).collect();
        let (mut q, mut r) = (Vec::new(), Vec::new());
        quantize_weighted(&c, &w, step, ratio, &mut q);
        dequantize_weighted(&q, &w, step, &mut r);
        for (((&ci, &qi), &ri), &wi) in c.iter().zip(&q).zip(&r).zip(&w) {
            if ci.abs() < ratio * step * wi {
                prop_assert_eq!(qi, 0);
            } else {
                prop_assert!((ci - ri).abs() <= step * wi * 0.5 * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn paper_rule_properties(c in prop::collection::vec(-5.0f64..5.0, 1..=100)) {
        let grid = StepGrid::new(1e-5, 128).unwrap();
        let mut q = Vec::new();
        let k = quantize_paper(&c, &vec![1.0; c.len()], &grid, &mut q);
        prop_assert!(k < grid.len());
        prop_assert!(q.iter().all(|v| v.abs() <= 511));
        prop_assert!(q.iter().filter(|&&v| v == 0).count() >= c.len() / 2);
    }

    #[test]
    fn search_result_passes_and_the_next_step_does_not(
        c in prop::collection::vec(-1.0f64..1.0, 1..=64),
        tol in 1e-3f64..0.1,
        hint in prop::option::of(0u32..80),
    ) {
        let grid = StepGrid::new(1e-4, 64).unwrap();
        let w = vec![1.0; c.len()];
        let ok = |q: &[i32], s: f64| {
            c.iter().zip(q).all(|(a, v)| (a - f64::from(*v) * s).abs() <= tol)
        };
        let r = search_step(&c, &w, &grid, &[0.5], hint, ok);
        let r = r.expect("the finest step rounds within 5e-5");
        prop_assert!(ok(&r.quantized, grid.step(r.index).unwrap()));
        if let Some(next) = grid.step(r.index + 1) {
            let mut q = Vec::new();
            quantize_weighted(&c, &w, next, 0.5, &mut q);
            prop_assert!(!ok(&q, next));
        }
        let all = search_step(&c, &w, &grid, &ZERO_RATIOS, hint, ok).unwrap();
        prop_assert!(ok(&all.quantized, grid.step(all.index).unwrap()));
    }

    #[test]
    fn coded_segments_meet_the_per_frame_bound(
        frames in 1usize..=40,
        seed in 0u32..1000,
        tol in 1e-3f64..0.05,
        refine in any::<bool>(),
    ) {
        let coder = ResidualCoder::default();
        let res: Vec<f64> = (0..frames * 3)
            .map(|i| 0.1 * ((i as f64 + f64::from(seed)) * 0.61).sin())
            .collect();
        let grid = StepGrid::new(tol / 64.0, 64).unwrap();
        let check = |f: usize, d: &[f64]| (0..3).all(|c| (res[3 * f + c] - d[c]).abs() <= tol);
        let mut ws = Workspace::new();
        let choice = coder.code(&res, frames, &grid, None, &mut ws, check).unwrap().unwrap();
        let step = grid.step(choice.index).unwrap();
        let mut q = choice.quantized.clone();
        if refine {
            coder.refine(&mut q, frames, step, check).unwrap();
        }
        let mut w = Vec::new();
        coder.weights(frames, &mut w);
        let mut dec = Vec::new();
        coder.decode(&q, frames, step, &w, &mut dec, &mut ws).unwrap();
        for f in 0..frames {
            prop_assert!(check(f, &dec[3 * f..3 * f + 3]));
        }
    }
}
