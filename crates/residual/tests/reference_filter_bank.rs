//! Cross-check of the lifting transforms against an independent, direct convolution
//! implementation of the CDF 9/7 and CDF 5/3 analysis filter banks with whole-sample
//! symmetric extension (coefficients as tabulated for JPEG 2000, ITU-T T.800 Table F.4 and
//! the LeGall 5/3 pair).

use mocap_residual::{forward, subbands, BandKind, Wavelet};

/// Half of the symmetric 9-tap analysis low-pass, centre first.
const H0_97: [f64; 5] = [
    0.602_949_018_236_357_9,
    0.266_864_118_442_872_3,
    -0.078_223_266_528_987_85,
    -0.016_864_118_442_874_95,
    0.026_748_757_410_809_76,
];
/// Half of the symmetric 7-tap analysis high-pass, centre first.
const H1_97: [f64; 4] = [
    1.115_087_052_456_994,
    -0.591_271_763_114_247,
    -0.057_543_526_228_499_57,
    0.091_271_763_114_249_48,
];
const H0_53: [f64; 3] = [0.75, 0.25, -0.125];
const H1_53: [f64; 2] = [1.0, -0.5];

/// Whole-sample symmetric extension: index into `0..n` for any integer position.
fn ext(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let p = 2 * (n as isize - 1);
    let m = i.rem_euclid(p);
    (if m >= n as isize { p - m } else { m }) as usize
}

/// Symmetric FIR filter (half taps, centre first) evaluated at position `c`.
fn fir(x: &[f64], half: &[f64], c: isize) -> f64 {
    let n = x.len();
    let mut acc = half[0] * x[ext(c, n)];
    for (k, &h) in half.iter().enumerate().skip(1) {
        let k = k as isize;
        acc += h * (x[ext(c - k, n)] + x[ext(c + k, n)]);
    }
    acc
}

/// One analysis level: low-pass at even positions, high-pass at odd positions,
/// output `[approx | detail]`.
fn analysis(x: &[f64], wavelet: Wavelet) -> Vec<f64> {
    let (h0, h1): (&[f64], &[f64]) = match wavelet {
        Wavelet::Cdf97 => (&H0_97, &H1_97),
        _ => (&H0_53, &H1_53),
    };
    let n = x.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n.div_ceil(2) {
        out.push(fir(x, h0, 2 * i as isize));
    }
    for i in 0..n / 2 {
        out.push(fir(x, h1, 2 * i as isize + 1));
    }
    out
}

/// Mallat decomposition by repeated analysis of the approximation band.
fn reference(x: &[f64], wavelet: Wavelet, levels: usize) -> Vec<f64> {
    let mut out = x.to_vec();
    let mut n = x.len();
    for _ in 0..levels {
        let y = analysis(&out[..n], wavelet);
        out[..n].copy_from_slice(&y);
        n = n.div_ceil(2);
    }
    out
}

fn signal(n: usize, seed: f64) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64;
            (t * 0.61 + seed).sin() * 2.0 + (t * t * 0.013 + seed).cos() - 0.002 * t
        })
        .collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn reference_taps_are_normalized() {
    // Sanity of the reference itself: low-pass DC gain 1, high-pass DC gain 0 and Nyquist
    // gain 2 (the JPEG 2000 normalization the lifting is documented to follow).
    for (h0, h1) in [(&H0_97[..], &H1_97[..]), (&H0_53[..], &H1_53[..])] {
        let dc0 = h0[0] + 2.0 * h0[1..].iter().sum::<f64>();
        let dc1 = h1[0] + 2.0 * h1[1..].iter().sum::<f64>();
        let ny1: f64 = h1[0]
            + 2.0
                * h1[1..]
                    .iter()
                    .enumerate()
                    .map(|(k, h)| if k % 2 == 0 { -h } else { *h })
                    .sum::<f64>();
        assert!((dc0 - 1.0).abs() < 1e-12);
        assert!(dc1.abs() < 1e-12);
        assert!((ny1 - 2.0).abs() < 1e-12);
    }
}

#[test]
fn lifting_equals_convolution_single_level() {
    for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
        for n in [
            1usize, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 15, 16, 17, 31, 32, 33, 64, 100, 127,
        ] {
            let x = signal(n, n as f64 * 0.1);
            let mut y = x.clone();
            forward(&mut y, wavelet, 1).unwrap();
            let r = reference(&x, wavelet, 1.min(mocap_residual::max_levels(n)));
            let err = max_abs_diff(&y, &r);
            assert!(err <= 1e-12, "{wavelet:?} n={n}: {err}");
        }
    }
}

#[test]
fn lifting_equals_convolution_multi_level() {
    for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
        for n in [
            2usize, 3, 5, 9, 13, 16, 17, 24, 32, 33, 50, 63, 64, 65, 128, 200,
        ] {
            let x = signal(n, 1.7);
            for levels in 1..=5 {
                let mut y = x.clone();
                let applied = forward(&mut y, wavelet, levels).unwrap();
                let r = reference(&x, wavelet, applied);
                let err = max_abs_diff(&y, &r);
                assert!(err <= 1e-12, "{wavelet:?} n={n} L={levels}: {err}");
            }
        }
    }
}

#[test]
fn length_one_reference_is_identity() {
    // The symmetric extension of one sample is constant; the low-pass has DC gain 1.
    for wavelet in [Wavelet::Cdf97, Wavelet::Cdf53] {
        let r = analysis(&[3.5], wavelet);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 3.5).abs() < 1e-12);
        let mut y = [3.5];
        forward(&mut y, wavelet, 1).unwrap();
        assert_eq!(y, [3.5]);
    }
}

#[test]
fn smooth_signal_energy_compacts_into_approximation() {
    // Not a reference check but a behavioural one: a slow sine puts almost nothing in the
    // finest detail band (4 vanishing moments), except near the right edge where the mirror
    // creates a kink.
    let n = 64;
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
    let mut y = x.clone();
    forward(&mut y, Wavelet::Cdf97, 4).unwrap();
    let fine = subbands(n, 4)
        .into_iter()
        .find(|b| b.kind == BandKind::Detail && b.level == 1)
        .unwrap();
    let band = &y[fine.range];
    let interior = &band[2..band.len() - 3];
    let max_interior = interior.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(max_interior < 1e-4, "{max_interior}");
    let max_edge = band.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(
        max_edge > 1e-3,
        "the edge kink should be visible: {max_edge}"
    );
}
