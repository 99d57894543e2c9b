//! Compressed sizes stay close to the empirical entropy of the data.

use mocap_entropy::{CategoricalEncoder, CategoricalModel, CoefficientEncoder};

mod common;
use common::XorShift;

/// Empirical (order-0) entropy of `symbols` in bits.
fn empirical_entropy_bits<T: Ord + Copy>(symbols: &[T]) -> f64 {
    let mut sorted = symbols.to_vec();
    sorted.sort_unstable();
    let n = sorted.len() as f64;
    let mut bits = 0.0;
    for run in sorted.chunk_by(|a, b| a == b) {
        let c = run.len() as f64;
        bits -= c * (c / n).log2();
    }
    bits
}

const N: usize = 200_000;

#[test]
fn skewed_categorical_stream_is_near_entropy() {
    let weights = [5000u64, 2500, 1200, 600, 300, 200, 100, 60, 30, 10];
    let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
    let symbols: Vec<u32> = (0..N).map(|_| rng.pick(&weights) as u32).collect();
    let entropy = empirical_entropy_bits(&symbols);

    let mut enc = CategoricalEncoder::new(weights.len() as u32).unwrap();
    enc.extend_from_slice(&symbols).unwrap();
    let bytes = enc.finish().unwrap();
    let bits = (bytes.len() * 8) as f64;
    println!(
        "categorical: {} bytes, {:.5} bits/symbol vs entropy {:.5} ({:+.3}%)",
        bytes.len(),
        bits / N as f64,
        entropy / N as f64,
        100.0 * (bits - entropy) / entropy
    );
    // Fixed overhead: ~30 header bytes plus the 64-bit final ANS state.
    assert!(bits <= entropy * 1.005 + 8.0 * 40.0, "{bits} vs {entropy}");

    // With the model supplied externally the stream drops the table.
    let model = CategoricalModel::from_symbols(&symbols, weights.len() as u32).unwrap();
    let mut enc = CategoricalEncoder::with_model(model);
    enc.extend_from_slice(&symbols).unwrap();
    let external = enc.finish().unwrap();
    assert!(external.len() < bytes.len());
    assert!((external.len() * 8) as f64 <= entropy * 1.005 + 8.0 * 20.0);
}

#[test]
fn sparse_coefficient_stream_is_near_entropy() {
    // Laplacian-like residuals: mostly zeros, small magnitudes, occasional large outliers.
    let weights = [
        7000u64, 900, 900, 350, 350, 120, 120, 45, 45, 20, 20, 10, 10, 5, 5,
    ];
    let values_by_index = [0i32, 1, -1, 2, -2, 3, -3, 4, -4, 6, -6, 9, -9, 30, -30];
    let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
    let values: Vec<i32> = (0..N)
        .map(|_| values_by_index[rng.pick(&weights)])
        .collect();
    let entropy = empirical_entropy_bits(&values);

    let mut enc = CoefficientEncoder::new();
    enc.extend_from_slice(&values).unwrap();
    let bytes = enc.finish().unwrap();
    let bits = (bytes.len() * 8) as f64;
    println!(
        "coefficients: {} bytes, {:.5} bits/value vs order-0 entropy {:.5} ({:+.3}%)",
        bytes.len(),
        bits / N as f64,
        entropy / N as f64,
        100.0 * (bits - entropy) / entropy
    );
    assert!(bits <= entropy * 1.01 + 8.0 * 80.0, "{bits} vs {entropy}");
}

#[test]
fn long_zero_runs_cost_almost_nothing() {
    let mut enc = CoefficientEncoder::new();
    for i in 0..1000 {
        enc.push_zeros(10_000 + (i % 7)).unwrap();
        enc.push(if i % 2 == 0 { 1 } else { -1 }).unwrap();
    }
    let bytes = enc.finish().unwrap();
    // Per run: one token (~2.8 bits for 7 equiprobable lengths sharing a bucket, plus the
    // shared raw bits) and one ~1-bit sign token: a few bytes per thousand values.
    assert!(bytes.len() < 2200, "{} bytes", bytes.len());
}
